// RegistrationKernel (registration_kernel.h): per frame DetectFeatures, MatchFeatures against the
// previous frame's features, EstimateHomography and VerifyRegistration; the features are kept
// for the next frame.
#include "parvis/pipeline/registration_kernel.h"

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "parvis/core/convert.h"
#include "parvis/core/file_write.h"
#include "parvis/geometry/registration.h"
#include "parvis/pipeline/overlay.h"

namespace parvis {

Status RegistrationKernel::Prepare(int width, int height) {
  if (width < 33 || height < 33) {
    return InvalidArgumentError("homography: frames must be at least 33x33, got " +
                                std::to_string(width) + "x" + std::to_string(height));
  }
  auto g = Image<uint8_t>::Create(width, height);
  if (!g.ok()) return g.status();
  grey_ = std::move(*g);
  have_frame_ = have_prev_ = false;
  return Status::Ok();
}

Status RegistrationKernel::Run(const FrameView& frame, Executor& executor) {
  PARVIS_RETURN_IF_ERROR(CheckFrameFits(frame, name(), false, grey_.width(), grey_.height()));
  auto grey = GreyOf(frame.left, grey_);
  if (!grey.ok()) return grey.status();
  // A grey frame is used where it lies; Render needs it after Run.
  if (grey->data() != grey_.cview().data()) {
    for (int y = 0; y < grey_.height(); ++y) {
      std::copy(grey->Row(y), grey->Row(y) + grey_.width(), grey_.Row(y));
    }
  }
  PARVIS_RETURN_IF_ERROR(DetectFeatures(*grey, options_.features, executor, cur_, features_ws_));
  estimate_ = HomographyEstimate{};
  matches_ = 0;
  model_inliers_ = 0;
  rejected_reason_.clear();
  if (have_prev_) {
    PARVIS_RETURN_IF_ERROR(
        MatchFeatures(prev_, cur_, options_.matching, executor, m_, match_ws_));
    matches_ = static_cast<int>(m_.size());
    PointCorrespondences& pc = pc_;
    for (auto* v : {&pc.x1, &pc.y1, &pc.x2, &pc.y2}) v->clear();
    for (const FeatureMatch& fm : m_) {
      const Keypoint& a = prev_.keypoints[fm.index1];
      const Keypoint& b = cur_.keypoints[fm.index2];
      pc.Add(a.x, a.y, b.x, b.y);
    }
    // Fewer than 4 matches or all at one point: found = false, not an error of the stream.
    PARVIS_RETURN_IF_ERROR(
        EstimateHomography(pc, options_.ransac, executor, estimate_, homography_ws_));
    if (estimate_.found) {
      // The same acceptance as RegisterImages (docs/homography.md, "Verification"): a chance
      // consensus between unrelated frames is no homography.
      RegistrationRejection why = RegistrationRejection::kNone;
      std::string reason;
      PARVIS_RETURN_IF_ERROR(VerifyRegistration(
          pc, estimate_, grey_.width(), grey_.height(), grey_.width(), grey_.height(),
          options_.ransac.threshold_px, options_.verification, why, reason));
      if (why != RegistrationRejection::kNone) {
        model_inliers_ = estimate_.inliers;
        estimate_ = HomographyEstimate{};
        rejected_reason_ = reason;
      }
    }
  }
  std::swap(prev_, cur_);
  have_prev_ = true;
  frame_name_ = std::string(frame.name);
  frame_index_ = frame.index;
  have_frame_ = true;
  return Status::Ok();
}

Result<std::vector<std::string>> RegistrationKernel::WriteOutputs(const std::string& dir) const {
  if (!have_frame_) {
    return InvalidArgumentError("homography: no frame processed yet, nothing to write");
  }
  nlohmann::ordered_json h;  // null without a homography, never zeros
  if (estimate_.found) {
    h = nlohmann::ordered_json::array();
    for (double v : estimate_.H) h.push_back(v);
  }
  const nlohmann::ordered_json j = {{"frame", frame_name_},
                                    {"index", frame_index_},
                                    {"found", estimate_.found},
                                    {"H", h},
                                    {"matches", matches_},
                                    {"inliers", estimate_.inliers},
                                    {"stages", estimate_.stages},
                                    {"hypotheses", estimate_.hypotheses},
                                    {"model_inliers", model_inliers_},
                                    {"rejected_reason", rejected_reason_.empty()
                                                            ? nlohmann::ordered_json()
                                                            : nlohmann::ordered_json(
                                                                  rejected_reason_)}};
  const std::string path = (std::filesystem::path(dir) / "homography.json").string();
  PARVIS_RETURN_IF_ERROR(WriteFileAtomic(path, j.dump(2) + "\n"));
  return std::vector<std::string>{path};
}

Status RegistrationKernel::Render(Image<Rgb8>& out) const {
  if (!have_frame_) {
    return InvalidArgumentError("homography: no frame processed yet, nothing to draw");
  }
  const int w = grey_.width(), h = grey_.height();
  PARVIS_RETURN_IF_ERROR(FitRgb(out, w, h));
  PARVIS_RETURN_IF_ERROR(GreyToRgb(grey_.cview(), out.view()));
  if (!estimate_.found) return Status::Ok();
  // The previous frame's border where the homography puts it in this frame.
  const Homography& H = estimate_.H;
  const double cx[4] = {0, w - 1.0, w - 1.0, 0}, cy[4] = {0, 0, h - 1.0, h - 1.0};
  double px[4], py[4];
  for (int i = 0; i < 4; ++i) {
    const double z = H[6] * cx[i] + H[7] * cy[i] + H[8];
    px[i] = (H[0] * cx[i] + H[1] * cy[i] + H[2]) / z;
    py[i] = (H[3] * cx[i] + H[4] * cy[i] + H[5]) / z;
  }
  for (int i = 0; i < 4; ++i) {
    DrawLine(out.view(), px[i], py[i], px[(i + 1) % 4], py[(i + 1) % 4], {0, 255, 0});
  }
  return Status::Ok();
}

}  // namespace parvis
