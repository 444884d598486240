// Image registration end to end (parvis/geometry/registration.h): features of both images,
// matching, P-RANSAC, verification, with the time of each stage.
#include "parvis/geometry/registration.h"

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "geometry/registration_internal.h"
#include "parvis/core/message_text.h"

namespace parvis {
namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace

struct RegistrationWorkspace::Impl {
  FeatureWorkspace features;
  Features features1, features2;
  MatchWorkspace matching;
  std::vector<FeatureMatch> matches;
  PointCorrespondences correspondences;
  HomographyWorkspace ransac;
};

RegistrationWorkspace::RegistrationWorkspace() : impl_(std::make_unique<Impl>()) {}
RegistrationWorkspace::~RegistrationWorkspace() = default;
RegistrationWorkspace::RegistrationWorkspace(RegistrationWorkspace&&) noexcept = default;
RegistrationWorkspace& RegistrationWorkspace::operator=(RegistrationWorkspace&&) noexcept = default;
RegistrationWorkspace::Impl& WorkspaceImpl(RegistrationWorkspace& w) {
  if (!w.impl_) w.impl_ = std::make_unique<RegistrationWorkspace::Impl>();
  return *w.impl_;
}

Status CheckRegistrationOptions(const RegistrationOptions& o) {
  PARVIS_RETURN_IF_ERROR(CheckFeatureOptions(o.features));
  if (!(o.matching.ratio > 0 && o.matching.ratio <= 1)) {
    return InvalidArgumentError("RegisterImages: matching.ratio must be in (0, 1], got " +
                                NumText(o.matching.ratio));
  }
  PARVIS_RETURN_IF_ERROR(CheckVerificationOptions(o.verification, "RegisterImages: "));
  return CheckRansacOptions(o.ransac);
}

Status RegisterImages(ImageView<const uint8_t> image1, ImageView<const uint8_t> image2,
                      const RegistrationOptions& o, Executor& ex, RegistrationResult& r,
                      RegistrationWorkspace& workspace) {
  PARVIS_RETURN_IF_ERROR(CheckRegistrationOptions(o));
  RegistrationWorkspace::Impl& W = WorkspaceImpl(workspace);
  r = RegistrationResult{};
  const auto t0 = Clock::now();
  Features &f1 = W.features1, &f2 = W.features2;
  PARVIS_RETURN_IF_ERROR(
      DetectFeatures(image1, o.features, ex, f1, W.features).WithContext("image1"));
  PARVIS_RETURN_IF_ERROR(
      DetectFeatures(image2, o.features, ex, f2, W.features).WithContext("image2"));
  const auto t1 = Clock::now();
  std::vector<FeatureMatch>& m = W.matches;
  PARVIS_RETURN_IF_ERROR(MatchFeatures(f1, f2, o.matching, ex, m, W.matching));
  const auto t2 = Clock::now();
  r.features1 = static_cast<int>(f1.keypoints.size());
  r.features2 = static_cast<int>(f2.keypoints.size());
  r.matches = static_cast<int>(m.size());
  r.detect_ms = Ms(t0, t1);
  r.match_ms = Ms(t1, t2);
  PointCorrespondences& pc = W.correspondences;
  for (auto* v : {&pc.x1, &pc.y1, &pc.x2, &pc.y2}) v->clear();
  for (const FeatureMatch& fm : m) {
    const Keypoint& a = f1.keypoints[fm.index1];
    const Keypoint& b = f2.keypoints[fm.index2];
    pc.Add(a.x, a.y, b.x, b.y);
  }
  PARVIS_RETURN_IF_ERROR(EstimateHomography(pc, o.ransac, ex, r.estimate, W.ransac));
  r.ransac_ms = Ms(t2, Clock::now());
  switch (r.estimate.failure) {
    case HomographyFailure::kNone:
      break;
    case HomographyFailure::kTooFewCorrespondences:
      r.rejection = RegistrationRejection::kTooFewMatches;
      r.rejected_reason =
          std::to_string(pc.size()) + " matches, fewer than the 4 a homography needs";
      return Status::Ok();
    case HomographyFailure::kIdenticalPoints:
      r.rejection = RegistrationRejection::kTooFewMatches;
      r.rejected_reason = "the matches do not determine a homography: EstimateHomography: " +
                          r.estimate.failure_reason;
      return Status::Ok();
    case HomographyFailure::kNoConsensus:
    case HomographyFailure::kDegenerateSamples:
      r.rejection = RegistrationRejection::kNoConsensus;
      r.rejected_reason =
          "no consensus: the best hypothesis has " + std::to_string(r.estimate.ransac_inliers) +
          " inliers of " + std::to_string(pc.size()) + " matches" +
          (r.estimate.ransac_inliers < o.ransac.min_inliers
               ? ", fewer than min_inliers = " + std::to_string(o.ransac.min_inliers)
               : ", but its least-squares refit kept fewer than min_inliers = " +
                     std::to_string(o.ransac.min_inliers) + " or was degenerate");
      return Status::Ok();
  }
  r.model_inliers = r.estimate.inliers;
  PARVIS_RETURN_IF_ERROR(VerifyRegistration(
      pc, r.estimate, image1.width(), image1.height(), image2.width(), image2.height(),
      o.ransac.threshold_px, o.verification, r.rejection, r.rejected_reason, &r.overlap_matches));
  if (r.rejection != RegistrationRejection::kNone) {
    // The HomographyEstimate contract for found = false; the counts and times stay.
    r.estimate.found = false;
    r.estimate.H = Homography{};
    r.estimate.inliers = 0;
    r.estimate.inlier_mask.clear();
  }
  return Status::Ok();
}

}  // namespace parvis
