// A stereo camera's calibration as plain numbers: the data the calibration-file readers
// (parvis/io/calibration_file.h) fill and the rectification (parvis/stereo/rectify.h) uses.
// It lives in core so that neither io nor stereo depends on the other.
//
//   auto calib = parvis::ReadStereoCalibration({"stereo.yaml"});        // io
//   if (!calib.ok()) return calib.status();
//   auto rect = parvis::StereoRectifier::Create(*calib, 640, 480);       // stereo
//
// Conventions are OpenCV's (cv::stereoCalibrate / cv::stereoRectify): matrices row-major;
// a point X1 in camera 1's frame is X2 = R X1 + T in camera 2's; T in the calibration's length
// unit (parvis calibrate writes metres); distortion is plumb-bob (Brown-Conrady, "radtan" in
// ROS) with coefficients k1 k2 p1 p2 k3. R1/R2 rotate each camera into the common rectified
// frame; P1/P2 are the rectified 3x4 projections (P2(0,3) = fx' * Tx' with Tx' the baseline
// along x, negative when camera 2 is to the right); Q maps (x, y, disparity, 1) to homogeneous
// 3-D in camera 1's rectified frame.
// Thread-safety: a plain value.
#pragma once

#include <array>
#include <string>

#include "parvis/core/export.h"
#include "parvis/core/status.h"

namespace parvis {

using Mat3d = std::array<double, 9>;    // row-major 3x3
using Mat34d = std::array<double, 12>;  // row-major 3x4
using Mat4d = std::array<double, 16>;   // row-major 4x4
using Distortion5 = std::array<double, 5>;  // k1 k2 p1 p2 k3

struct StereoCalibration {
  // The image size the calibration was made for; 0 x 0 when the file did not say.
  int image_width = 0, image_height = 0;
  Mat3d K1{}, K2{};       // camera matrices [fx s cx; 0 fy cy; 0 0 1]
  Distortion5 D1{}, D2{};
  Mat3d R{};              // camera 1 -> camera 2 rotation
  std::array<double, 3> T{};
  // R1 R2 P1 P2 present (from the file); otherwise StereoRectifier computes them.
  bool has_rectification = false;
  Mat3d R1{}, R2{};
  Mat34d P1{}, P2{};
  bool has_q = false;  // Q present (from the file, or computed with the rectification)
  Mat4d Q{};
};

// The rules every calibration must meet before it is used (InvalidArgument naming `source`,
// the key as the struct and the OpenCV file call it, the rule and the value):
//   every number finite; K1, K2: fx > 0, fy > 0, bottom row 0 0 1, K(1,0) = 0;
//   R (and R1, R2 when present): a rotation, |R^T R - I| <= 1e-6 per entry and det R > 0;
//   T != 0; image size either 0 x 0 (unknown) or within CheckImageSize's bounds;
//   P1, P2 (when present): fx' > 0, fy' > 0, third row 0 0 1 0, P1's fourth column 0, and a
//   horizontal baseline (|P2(0,3)| > |P2(1,3)|: parvis matches along rows only).
PARVIS_API Status CheckStereoCalibration(const StereoCalibration& calibration,
                                         const std::string& source);

// Q as cv::stereoRectify writes it, from the rectified projections (horizontal baseline):
//   [1 0 0 -cx1; 0 1 0 -cy1; 0 0 0 f; 0 0 -1/Tx (cx1 - cx2)/Tx], Tx = P2(0,3) / P2(0,0).
PARVIS_API Mat4d QFromProjections(const Mat34d& P1, const Mat34d& P2);

}  // namespace parvis
