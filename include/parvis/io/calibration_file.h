// Stereo calibration files: OpenCV FileStorage (YAML or XML, as cv::stereoCalibrate /
// cv::stereoRectify results are written with cv::FileStorage) and ROS camera_info YAML (one
// file per camera). Format, keys and errors: docs/calibration.md.
//
//   auto c = parvis::ReadStereoCalibration({"stereo.yaml"});               // OpenCV, one file
//   auto r = parvis::ReadStereoCalibration({"left.yaml", "right.yaml"});   // ROS, two files
//   if (!c.ok()) { std::cerr << c.status().message() << "\n"; return 2; }
//
// OpenCV files (YAML "%YAML:1.0" header or XML <opencv_storage>): matrices as !!opencv-matrix
// (rows, cols, dt "d" or "f", data), keys
//   K1 K2 (3x3; M1 M2 accepted as in OpenCV's stereo_calib sample), D1 D2 (4, 5, 8, 12 or 14
//   entries; the entries past k3 must be 0: only plumb-bob is modelled), R (3x3), T (3x1 / 1x3),
//   optional R1 R2 (3x3) P1 P2 (3x4) all four or none, optional Q (4x4), optional image size as
//   image_width + image_height (integers) or image_size / imageSize ([width, height]).
// ROS camera_info: image_width, image_height, camera_matrix (3x3), distortion_model
// ("plumb_bob" or "radtan"), distortion_coefficients (4 or 5), rectification_matrix (3x3),
// projection_matrix (3x4); each as rows / cols / data. The pair's R and T are recovered from the
// rectification: R = R2^T R1, T = R2^T (P2(0,3)/fx', P2(1,3)/fy', 0); Q from P1, P2.
//
// Hostile input: read with ReadFileBounded (kMaxCalibrationFileBytes); rows and cols are checked
// against the key's shape before any data is read; nesting is bounded by the parsers (yaml-cpp
// depth guard, tinyxml2 element depth); unknown keys are ignored, a key given twice is refused.
// Errors (every message starts with the path, names the key and says what was found):
//   DataLoss         not YAML / XML, or not a mapping at the top
//   InvalidArgument  a key missing, of the wrong shape or type, dt not d/f, a number that is
//                    not finite, a distortion model parvis does not model, or a calibration that
//                    breaks CheckStereoCalibration (parvis/core/calibration.h)
//   NotFound/IoError from ReadFileBounded
// Thread-safety: reentrant. Never throws.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "parvis/core/calibration.h"
#include "parvis/core/export.h"
#include "parvis/core/status.h"

namespace parvis {

inline constexpr uint64_t kMaxCalibrationFileBytes = uint64_t{1} << 20;

// One camera of a ROS camera_info file.
struct CameraInfo {
  int image_width = 0, image_height = 0;
  Mat3d K{};
  Distortion5 D{};
  Mat3d R{};   // rectification_matrix
  Mat34d P{};  // projection_matrix
};

// Parses an OpenCV FileStorage text (YAML or XML, told apart by the first non-blank byte '<');
// `source` names it in messages.
PARVIS_API Result<StereoCalibration> ParseOpenCvCalibration(std::string_view text,
                                                            const std::string& source);

// Parses one ROS camera_info YAML text.
PARVIS_API Result<CameraInfo> ParseRosCameraInfo(std::string_view text, const std::string& source);

// The stereo calibration of a ROS pair (left = camera 1). InvalidArgument when the image sizes
// differ or the result breaks CheckStereoCalibration; messages name the sources.
PARVIS_API Result<StereoCalibration> StereoCalibrationFromRos(const CameraInfo& left,
                                                              const CameraInfo& right,
                                                              const std::string& left_source,
                                                              const std::string& right_source);

// One path: an OpenCV file; two paths: ROS camera_info files, left then right. Other counts:
// InvalidArgument.
PARVIS_API Result<StereoCalibration> ReadStereoCalibration(const std::vector<std::string>& paths);

}  // namespace parvis
