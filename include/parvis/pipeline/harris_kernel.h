// Harris corners (features/harris.h) as a paced-loop kernel (kernel.h), with its full options
// and its workspace.
//
//   parvis::HarrisKernel harris({.window = 3, .relative_threshold = 0.01});
//   PARVIS_RETURN_IF_ERROR(harris.Prepare(w, h));
//   PARVIS_RETURN_IF_ERROR(harris.Run(FrameView::Mono(grey), executor));
//   for (const parvis::HarrisCorner& c : harris.corners()) { ... }
//
// Input: grey as given, RGB converted (RgbToGrey) into a buffer sized in Prepare. Outputs
// (WriteOutputs): corners.png (red crosses on the frame) and corners.csv (x,y,response).
#pragma once

#include <string>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/features/harris.h"
#include "parvis/pipeline/kernel.h"

namespace parvis {

class PARVIS_API HarrisKernel final : public Kernel {
 public:
  explicit HarrisKernel(HarrisOptions options = {}) : options_(options) {}
  const char* name() const override { return "harris"; }
  bool stereo() const override { return false; }
  Status Prepare(int width, int height) override;
  Status Run(const FrameView& frame, Executor& executor) override;
  Result<std::vector<std::string>> WriteOutputs(const std::string& dir) const override;
  Status Render(Image<Rgb8>& out) const override;
  const std::vector<HarrisCorner>& corners() const { return corners_; }
  const HarrisOptions& options() const { return options_; }

 private:
  HarrisOptions options_;
  HarrisWorkspace workspace_;
  Image<uint8_t> grey_;  // the last frame, grey (WriteOutputs draws on it)
  std::vector<HarrisCorner> corners_;
  int width_ = 0, height_ = 0;
  bool have_frame_ = false;
};

}  // namespace parvis
