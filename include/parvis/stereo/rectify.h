// Stereo rectification: the rectifying transforms of a calibrated pair (as cv::stereoRectify
// computes them), the undistort-rectify maps (as cv::initUndistortRectifyMap) and a SIMD
// bilinear remap (as cv::remap, INTER_LINEAR, BORDER_CONSTANT 0), for grey and RGB 8-bit.
//
//   auto calib = parvis::ReadStereoCalibration({"stereo.yaml"});        // parvis/io
//   auto rect = parvis::StereoRectifier::Create(*calib, 640, 480);       // maps made once
//   if (!rect.ok()) return rect.status();
//   // every frame: no allocation, fixed stripes of rows over the executor
//   PARVIS_RETURN_IF_ERROR(rect->Rectify(left, right, executor, left_rect, right_rect));
//   const parvis::Mat4d& Q = rect->calibration().Q;                     // depth: stereo/depth.h
//
// Contract (docs/calibration.md has the figures):
// - Rectifying transforms: when the calibration has no R1 R2 P1 P2, they are computed like
//   cv::stereoRectify(K1, D1, K2, D2, size, R, T, ..., flags = CALIB_ZERO_DISPARITY,
//   alpha = -1, newImageSize = size): the rotation split in halves, the baseline turned onto
//   the x axis, f' = (fy1 + fy2) / 2, principal points centring the undistorted image corners,
//   the same cx' for both (zero disparity at infinity), no scaling (alpha = -1). Agreement with
//   OpenCV 4.6: R1, R2 within 1e-9, P1, P2 within 1e-3 px, Q within 1e-6 relative
//   (tests/rectify_oracle_test.cc). Only horizontal pairs (|T'x| > |T'y| after the rotation).
// - Maps: map(u, v) is where rectified pixel (u, v) comes from in the raw image: plumb-bob
//   distortion (k1 k2 p1 p2 k3) of the ray (P[:, :3] R)^-1 (u, v, 1), in double, stored as
//   float. The skew K(0,1) is applied (OpenCV ignores it here; OpenCV's calibrations have 0).
//   Within 0.01 px of initUndistortRectifyMap (CV_32FC1) and of ref::InitUndistortRectifyMap.
// - Remap: each map value is rounded to 1/32 px (round half to even, as OpenCV's conversion
//   of float maps); the output is the bilinear blend of the 2x2 source pixels with 10-bit
//   weights, rounded to nearest: (sum + 512) >> 10. Source pixels outside the image count as 0
//   (BORDER_CONSTANT, value 0); a map value that is not finite gives 0. This is what cv::remap
//   computes from the same float maps, and it is bit-identical to ref::Remap and to itself for
//   any worker count (rows in fixed stripes of 16).
// Thread-safety: a StereoRectifier's Rectify is not reentrant (it owns its workspace); the maps
// and plans are read-only after Create. Free functions are reentrant.
#pragma once

#include <cstdint>
#include <vector>

#include "parvis/core/calibration.h"
#include "parvis/core/executor.h"
#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis {

// Fills R1 R2 P1 P2 and Q of `calibration` for images of width x height (the contract above)
// and sets has_rectification and has_q. InvalidArgument for a calibration CheckStereoCalibration
// refuses, a size out of range, or a vertical pair.
PARVIS_API Status ComputeStereoRectification(StereoCalibration& calibration, int width,
                                             int height);

// The undistort-rectify map of one camera: map_x, map_y (same size, the rectified image's)
// receive the raw-image coordinates in pixels. K, D: the camera; R: its rectifying rotation
// (R1 or R2); P: its rectified projection (P1 or P2; only the left 3x3 is used).
// InvalidArgument for mismatched or empty maps or a singular P[:, :3] R.
PARVIS_API Status InitUndistortRectifyMap(const Mat3d& K, const Distortion5& D, const Mat3d& R,
                                          const Mat34d& P, ImageView<float> map_x,
                                          ImageView<float> map_y);

// A remap prepared once from float maps for a source of src_width x src_height: per
// destination pixel the source position in 1/32 px. Move-only value; read-only once made, so
// one plan may serve several threads.
class PARVIS_API RemapPlan {
 public:
  // InvalidArgument for empty or mismatched maps, a source size out of range, or a source too
  // large for 32-bit offsets ((w + 4) * (h + 3) * 3 >= 2^31).
  static Result<RemapPlan> Create(ImageView<const float> map_x, ImageView<const float> map_y,
                                  int src_width, int src_height);
  RemapPlan() = default;
  int width() const { return width_; }    // destination size
  int height() const { return height_; }
  int src_width() const { return src_width_; }
  int src_height() const { return src_height_; }

  // Layout of the padded source copy the remap reads (an implementation detail, public for
  // the kernel): one zero column left, three right; one zero row above, two below.
  int padded_width() const { return src_width_ + 4; }
  int padded_height() const { return src_height_ + 3; }
  const int32_t* index() const { return index_.data(); }    // padded pixel of the top-left tap
  const uint16_t* frac() const { return frac_.data(); }     // fx | fy << 8, each 0..31

 private:
  int width_ = 0, height_ = 0, src_width_ = 0, src_height_ = 0;
  std::vector<int32_t> index_;
  std::vector<uint16_t> frac_;
};

// Scratch of Remap: the padded copy of the source. Sized on first use (or when the source
// size or channel count changes); reusing it keeps the frame loop allocation-free.
struct RemapWorkspace {
  std::vector<uint8_t> padded;
  int padded_width = 0, padded_height = 0, channels = 0;
};

// dst(x, y) = bilinear sample of src at the plan's position (the contract above). src must
// have the plan's source size, dst its destination size. Rows in fixed stripes over `ex`.
PARVIS_API Status Remap(ImageView<const uint8_t> src, const RemapPlan& plan, Executor& ex,
                        ImageView<uint8_t> dst, RemapWorkspace& workspace);
PARVIS_API Status Remap(ImageView<const Rgb8> src, const RemapPlan& plan, Executor& ex,
                        ImageView<Rgb8> dst, RemapWorkspace& workspace);

// Both cameras' maps and plans, made once; Rectify remaps a pair every frame.
class PARVIS_API StereoRectifier {
 public:
  // For frames of width x height. The calibration is checked (CheckStereoCalibration, source
  // "calibration"); an image size in it must equal the frames' (InvalidArgument naming the key
  // image_width/image_height and both sizes); R1 R2 P1 P2 Q are computed when absent.
  static Result<StereoRectifier> Create(const StereoCalibration& calibration, int width,
                                        int height);
  StereoRectifier() = default;

  // The calibration with the rectification filled in (R1 R2 P1 P2 Q).
  const StereoCalibration& calibration() const { return calibration_; }
  int width() const { return width_; }
  int height() const { return height_; }
  // Camera 0 (left) or 1 (right).
  ImageView<const float> map_x(int camera) const { return maps_[camera][0].cview(); }
  ImageView<const float> map_y(int camera) const { return maps_[camera][1].cview(); }
  const RemapPlan& plan(int camera) const { return plans_[camera]; }

  // Rectifies a raw pair into left_out, right_out (all of the prepared size).
  Status Rectify(ImageView<const uint8_t> left, ImageView<const uint8_t> right, Executor& ex,
                 ImageView<uint8_t> left_out, ImageView<uint8_t> right_out);
  Status Rectify(ImageView<const Rgb8> left, ImageView<const Rgb8> right, Executor& ex,
                 ImageView<Rgb8> left_out, ImageView<Rgb8> right_out);

 private:
  StereoCalibration calibration_;
  int width_ = 0, height_ = 0;
  Image<float> maps_[2][2];
  RemapPlan plans_[2];
  RemapWorkspace workspace_;
};

// Name of the Highway target Remap dispatches to on this CPU ("AVX2", "NEON", ...). Thread-safe.
PARVIS_API const char* RectifySimdTarget();

namespace ref {

// Plain double-precision statement of the map: the ray (P[:, :3] R)^-1 (u, v, 1) by explicit
// inverse, distorted, projected. Same contract as parvis::InitUndistortRectifyMap.
PARVIS_API Status InitUndistortRectifyMap(const Mat3d& K, const Distortion5& D, const Mat3d& R,
                                          const Mat34d& P, ImageView<float> map_x,
                                          ImageView<float> map_y);

// Per pixel, from the float maps, with an explicit bounds test per tap. Same contract as
// parvis::Remap; dst has the maps' size.
PARVIS_API Status Remap(ImageView<const uint8_t> src, ImageView<const float> map_x,
                        ImageView<const float> map_y, ImageView<uint8_t> dst);
PARVIS_API Status Remap(ImageView<const Rgb8> src, ImageView<const float> map_x,
                        ImageView<const float> map_y, ImageView<Rgb8> dst);

}  // namespace ref
}  // namespace parvis
