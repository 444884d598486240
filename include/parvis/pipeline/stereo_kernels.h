// The stereo kernels as paced-loop kernels (kernel.h): CVF (stereo/cvf.h) and the SSD family
// (stereo/ssd.h: plain, 5-window, left-right check), each with its full options struct and its
// workspace, so a stream allocates only in Prepare.
//
//   parvis::CvfKernel cvf({.num_disparities = 60});
//   parvis::SsdKernel ssd({.num_disparities = 64, .window = 9, .lr_check = true});
//   PARVIS_RETURN_IF_ERROR(cvf.Prepare(w, h));
//   PARVIS_RETURN_IF_ERROR(cvf.Run(FrameView::Stereo(l, r), executor));
//   ImageView<const float> d = cvf.disparity();          // pixels; non-finite = invalid
//
// Inputs: CVF works on RGB (a grey pair is replicated into a buffer sized in Prepare), SSD on grey
// (an RGB pair is converted with RgbToGrey likewise). Outputs (WriteOutputs): disparity.png at
// `parvis stereo -o`'s scale and disparity-color.png (jet, 0 .. D - 1).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/pipeline/kernel.h"
#include "parvis/stereo/cvf.h"
#include "parvis/stereo/ssd.h"

namespace parvis {

// What the stereo kernels share: the last frame's disparity (D levels), its near percentile for
// content-driven targets, and its outputs.
class PARVIS_API DisparityKernel : public Kernel {
 public:
  bool stereo() const override { return true; }
  std::optional<double> NearDisparityPx(double percentile) const override;
  double MaxDisparityPx() const override { return num_disparities_ - 1; }
  Result<std::vector<std::string>> WriteOutputs(const std::string& dir) const override;
  Status Render(Image<Rgb8>& out) const override;
  ImageView<const float> disparity() const { return disparity_.cview(); }

 protected:
  explicit DisparityKernel(int num_disparities) : num_disparities_(num_disparities) {}
  // Allocates disparity_ for width x height and forgets the last frame.
  Status PrepareDisparity(int width, int height);

  int num_disparities_ = 0;
  Image<float> disparity_;
  bool have_frame_ = false;
};

class PARVIS_API CvfKernel final : public DisparityKernel {
 public:
  explicit CvfKernel(CvfOptions options)
      : DisparityKernel(options.num_disparities), options_(options) {}
  const char* name() const override { return "stereo-cvf"; }
  Status Prepare(int width, int height) override;
  Status Run(const FrameView& frame, Executor& executor) override;
  const CvfOptions& options() const { return options_; }
  // What the last successful Run reported (zeros before the first).
  const CvfStats& stats() const { return stats_; }

 private:
  CvfOptions options_;
  CvfStats stats_;
  CvfWorkspace workspace_;
  Image<Rgb8> rgb_[2];  // grey input replicated
};

class PARVIS_API SsdKernel final : public DisparityKernel {
 public:
  explicit SsdKernel(SsdOptions options)
      : DisparityKernel(options.num_disparities), options_(options) {}
  const char* name() const override { return "stereo-ssd"; }
  Status Prepare(int width, int height) override;
  Status Run(const FrameView& frame, Executor& executor) override;
  const SsdOptions& options() const { return options_; }

 private:
  SsdOptions options_;
  SsdWorkspace workspace_;
  Image<uint8_t> grey_[2];  // RGB input converted
};

// Disparity as a grey PNG with `parvis stereo -o`'s default scale (S = max(1, floor(255 /
// (D-1))), 8 bits when S (D-1) <= 255, else 16; non-finite -> 0), written atomically.
PARVIS_API Status WriteScaledDisparityPng(const std::string& path,
                                          ImageView<const float> disparity, int num_disparities);

// The P-th percentile (0 <= P <= 100, nearest rank over the finite values) of a disparity view;
// nullopt when no value is finite. InvalidArgument for P outside [0, 100] or non-finite.
PARVIS_API Result<std::optional<double>> DisparityPercentile(ImageView<const float> disparity,
                                                             double percentile);

}  // namespace parvis
