// Frame-to-frame registration (geometry/registration.h: features, matching, P-RANSAC homography,
// verification) as a paced-loop kernel (kernel.h): each frame is registered to the one before.
//
//   parvis::RegistrationKernel reg({});                 // RegistrationOptions
//   PARVIS_RETURN_IF_ERROR(reg.Prepare(w, h));
//   PARVIS_RETURN_IF_ERROR(reg.Run(FrameView::Mono(grey), executor));
//   if (reg.estimate().found) { const Homography& H = reg.estimate().H; }   // previous -> this
//
// The first frame has no previous one: found = false, 0 matches. A model the verification
// refuses (docs/homography.md, "Verification") is no homography: found = false, its inliers in
// model_inliers() and the reason in rejected_reason(). Input: grey as given, RGB converted into
// a buffer sized in Prepare. Output (WriteOutputs): homography.json. Render: the frame in grey with
// the previous frame's outline mapped by the homography (green) when one was found.
#pragma once

#include <string>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/geometry/registration.h"
#include "parvis/pipeline/kernel.h"

namespace parvis {

class PARVIS_API RegistrationKernel final : public Kernel {
 public:
  explicit RegistrationKernel(RegistrationOptions options = {}) : options_(options) {}
  const char* name() const override { return "homography"; }
  bool stereo() const override { return false; }
  Status Prepare(int width, int height) override;
  Status Run(const FrameView& frame, Executor& executor) override;
  Result<std::vector<std::string>> WriteOutputs(const std::string& dir) const override;
  Status Render(Image<Rgb8>& out) const override;

  const HomographyEstimate& estimate() const { return estimate_; }
  int matches() const { return matches_; }
  int model_inliers() const { return model_inliers_; }
  const std::string& rejected_reason() const { return rejected_reason_; }

 private:
  RegistrationOptions options_;
  Image<uint8_t> grey_;
  Features prev_, cur_;
  std::vector<FeatureMatch> m_;
  PointCorrespondences pc_;
  FeatureWorkspace features_ws_;
  MatchWorkspace match_ws_;
  HomographyWorkspace homography_ws_;
  HomographyEstimate estimate_;
  int matches_ = 0;
  int model_inliers_ = 0;        // inliers of a model the verification refused
  std::string rejected_reason_;  // why, or empty
  bool have_frame_ = false, have_prev_ = false;
  std::string frame_name_;
  int64_t frame_index_ = 0;
};

}  // namespace parvis
