// HOG pedestrian detection (detect/hog.h) as a paced-loop kernel (kernel.h), with its full
// options, its model and its workspace.
//
//   parvis::HogKernel hog({.scale_step = 1.05});                  // the built-in people model
//   PARVIS_RETURN_IF_ERROR(hog.Prepare(w, h));
//   PARVIS_RETURN_IF_ERROR(hog.Run(FrameView::Mono(rgb), executor));
//   for (const parvis::HogDetection& d : hog.detections()) { ... }
//
// Input: grey or RGB as given (HogDetect takes both). Run also copies the frame into a buffer
// allocated in Prepare, for WriteOutputs to draw on: no allocation inside the timed Run, one
// pass at copy speed against the detector's many. Outputs: people.png (green boxes), people.csv.
#pragma once

#include <string>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/detect/hog.h"
#include "parvis/pipeline/kernel.h"

namespace parvis {

class PARVIS_API HogKernel final : public Kernel {
 public:
  // `model` must outlive the kernel; null: DefaultPeopleHogModel().
  explicit HogKernel(HogDetectOptions options = {}, const HogModel* model = nullptr)
      : options_(options), model_(model) {}
  const char* name() const override { return "hog"; }
  bool stereo() const override { return false; }
  Status Prepare(int width, int height) override;
  Status Run(const FrameView& frame, Executor& executor) override;
  Result<std::vector<std::string>> WriteOutputs(const std::string& dir) const override;
  Status Render(Image<Rgb8>& out) const override;
  const std::vector<HogDetection>& detections() const { return detections_; }
  const HogDetectOptions& options() const { return options_; }

 private:
  HogDetectOptions options_;
  const HogModel* model_;
  HogWorkspace workspace_;
  std::vector<HogDetection> detections_;
  Image<Rgb8> last_;  // the last frame, for WriteOutputs (allocated in Prepare)
  int width_ = 0, height_ = 0;
  bool have_frame_ = false;
};

}  // namespace parvis
