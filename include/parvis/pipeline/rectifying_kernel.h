// A stereo kernel that rectifies each raw pair inside its own frame: the undistort-rectify maps
// are made in Prepare (StereoRectifier, parvis/stereo/rectify.h), every Run remaps the pair into
// buffers sized there and hands the rectified pair to the wrapped kernel, so the remap is part
// of the timed frame and the loop allocates nothing.
//
//   auto calib = parvis::ReadStereoCalibration({"stereo.yaml"});
//   parvis::RectifyingKernel k(std::make_unique<parvis::CvfKernel>(parvis::CvfOptions{
//                                  .num_disparities = 64}), *calib, "stereo.yaml");
//   PARVIS_RETURN_IF_ERROR(k.Prepare(640, 480));   // InvalidArgument: wrong image size, ...
//   PARVIS_RETURN_IF_ERROR(k.Run(raw_pair, executor));
//
// Grey frames are remapped as grey, RGB as RGB (the wrapped kernel converts as it always does).
// Errors of Prepare name `source` (the calibration files) and the key, e.g. "stereo.yaml: key
// image_width/image_height: the calibration is for 640x480 images but the frames are 450x375".
// Thread-safety: as Kernel.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "parvis/core/calibration.h"
#include "parvis/core/export.h"
#include "parvis/pipeline/kernel.h"
#include "parvis/stereo/rectify.h"

namespace parvis {

class PARVIS_API RectifyingKernel final : public Kernel {
 public:
  RectifyingKernel(std::unique_ptr<Kernel> inner, StereoCalibration calibration,
                   std::string source)
      : inner_(std::move(inner)), calibration_(calibration), source_(std::move(source)) {}
  const char* name() const override { return inner_->name(); }
  bool stereo() const override { return true; }
  Status Prepare(int width, int height) override;
  Status Run(const FrameView& frame, Executor& executor) override;
  std::optional<double> NearDisparityPx(double percentile) const override {
    return inner_->NearDisparityPx(percentile);
  }
  double MaxDisparityPx() const override { return inner_->MaxDisparityPx(); }
  Result<std::vector<std::string>> WriteOutputs(const std::string& dir) const override {
    return inner_->WriteOutputs(dir);
  }
  const Kernel& inner() const { return *inner_; }
  // The rectification in use (valid after Prepare): R1 R2 P1 P2 Q.
  const StereoCalibration& calibration() const { return rectifier_.calibration(); }

 private:
  std::unique_ptr<Kernel> inner_;
  StereoCalibration calibration_;
  std::string source_;
  StereoRectifier rectifier_;
  Image<uint8_t> grey_[2];
  Image<Rgb8> rgb_[2];
};

}  // namespace parvis
