// ref::EstimateHomography and ref::CountInliers: the P-RANSAC contract of
// parvis/geometry/homography.h as a plain serial loop with scalar scoring. Compiled with
// -ffp-contract=off (CMakeLists.txt) so `a * b + c` is never fused into an FMA: the scoring then
// rounds exactly like the SIMD Mul/Add sequence of homography-inl.h.
#include <algorithm>
#include <string>
#include <vector>

#include "geometry/homography_internal.h"
#include "parvis/geometry/homography.h"

namespace parvis::ref {

namespace {

// The contract's inlier test and the MSAC gain on checked arguments.
// orig: FirstOccurrences (null: every correspondence counts).
homography_internal::ModelScore Count(const PointCorrespondences& m, const std::vector<int>* orig,
                                      const Homography& H, float t2, std::vector<uint8_t>* mask,
                                      float mask_t2) {
  const std::array<float, 9> h = homography_internal::ToFloatModel(H);
  const float scale = homography_internal::MsacScale(t2);
  if (mask) mask->assign(m.size(), 0);
  homography_internal::ModelScore s;
  for (size_t i = 0; i < m.size(); ++i) {
    if (orig && (*orig)[i] != static_cast<int>(i)) continue;
    const float x = m.x1[i], y = m.y1[i];
    const float u = h[0] * x + h[1] * y + h[2];
    const float v = h[3] * x + h[4] * y + h[5];
    const float w = h[6] * x + h[7] * y + h[8];
    const float ex = u / w - m.x2[i];
    const float ey = v / w - m.y2[i];
    const float e2 = ex * ex + ey * ey;
    const bool in = e2 < t2;
    s.inliers += in;
    if (in) s.gain += homography_internal::kMsacLevels - static_cast<int32_t>(e2 * scale);
    if (mask) (*mask)[i] = e2 < mask_t2;
  }
  return s;
}

}  // namespace

Result<int> CountInliers(const PointCorrespondences& m, const Homography& H, double threshold_px,
                         std::vector<uint8_t>* mask) {
  const size_t n = m.x1.size();
  if (m.y1.size() != n || m.x2.size() != n || m.y2.size() != n) {
    return InvalidArgumentError("CountInliers: x1, y1, x2, y2 must have the same length, got " +
                                std::to_string(n) + ", " + std::to_string(m.y1.size()) + ", " +
                                std::to_string(m.x2.size()) + ", " + std::to_string(m.y2.size()));
  }
  if (!(threshold_px > 0 && threshold_px <= 1e4)) {
    return InvalidArgumentError("CountInliers: threshold_px must be in (0, 10000], got " +
                                std::to_string(threshold_px));
  }
  return Count(m, nullptr, H, static_cast<float>(threshold_px * threshold_px), mask,
               static_cast<float>(threshold_px * threshold_px))
      .inliers;
}

Status EstimateHomography(const PointCorrespondences& m, const RansacOptions& o,
                          HomographyEstimate& est) {
  using namespace homography_internal;
  PARVIS_RETURN_IF_ERROR(CheckHomographyInput(m, o));
  est = HomographyEstimate{};
  if (DegenerateInput(m, est)) return Status::Ok();
  Homography best{};
  ModelScore best_score;
  bool have_model = false;
  std::vector<int> orig;
  const int64_t n = FirstOccurrences(m, orig);  // distinct correspondences
  const ScoreFn score = [&](const Homography& H, float t2, std::vector<uint8_t>* mask,
                            float mask_t2) { return Count(m, &orig, H, t2, mask, mask_t2); };
  const float t2 = static_cast<float>(o.threshold_px * o.threshold_px);
  int stages_needed = o.max_stages;
  std::vector<int> pool, subset;
  PreemptSubset(orig, n, o.seed, pool, subset);
  const PointCorrespondences sub = [&] {
    PointCorrespondences c;
    for (int i : subset) c.Add(m.x1[i], m.y1[i], m.x2[i], m.y2[i]);
    return c;
  }();
  int best_sub_inliers = 0;
  while (est.stages < stages_needed) {
    std::vector<Homography> models(o.stage_hypotheses);
    std::vector<uint8_t> valid(o.stage_hypotheses);
    std::vector<int> sub_inliers(o.stage_hypotheses, 0);
    int sub_best = best_sub_inliers;
    for (int j = 0; j < o.stage_hypotheses; ++j) {
      std::array<int, 4> idx;
      valid[j] = DrawSample(m, o.seed, est.hypotheses + j, idx) && SolveMinimal(m, idx, models[j]);
      if (!valid[j]) {
        ++est.degenerate;
      } else if (!subset.empty()) {
        sub_inliers[j] = Count(sub, nullptr, models[j], t2, nullptr, 0).inliers;
        sub_best = std::max(sub_best, sub_inliers[j]);
      }
    }
    bool improved = false;
    for (int j = 0; j < o.stage_hypotheses; ++j) {
      if (!valid[j]) continue;
      if (!subset.empty() && !PassPreempt(sub_inliers[j], sub_best)) {
        ++est.preempted;
        continue;
      }
      const ModelScore c = Count(m, &orig, models[j], t2, nullptr, 0);
      if (!have_model || c.gain > best_score.gain) {
        best_score = c, best = models[j], have_model = improved = true;
      }
    }
    if (improved && o.local_optimisation) {
      LocalOptimise(m, o.threshold_px, LoStream(o.seed, est.stages), score, best, best_score);
      ++est.local_optimisations;
    }
    if (!subset.empty() && improved)
      best_sub_inliers = Count(sub, nullptr, best, t2, nullptr, 0).inliers;
    est.hypotheses += o.stage_hypotheses;
    ++est.stages;
    stages_needed =
        StagesNeeded(best_score.inliers, n, o.confidence, o.stage_hypotheses, o.max_stages);
  }
  est.ransac_inliers = best_score.inliers;
  est.stage_cap_hit = HitStageCap(best_score.inliers, n, o, est.stages);
  if (have_model) {
    Finish(m, orig, o, best, score, est);
  } else {
    NoConsensus(o, static_cast<int64_t>(m.size()), est);
  }
  return Status::Ok();
}

}  // namespace parvis::ref
