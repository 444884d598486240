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

// The contract's inlier test on checked arguments.
int Count(const PointCorrespondences& m, const Homography& H, double threshold_px,
          std::vector<uint8_t>* mask) {
  const std::array<float, 9> h = homography_internal::ToFloatModel(H);
  const float t2 = static_cast<float>(threshold_px * threshold_px);
  if (mask) mask->assign(m.size(), 0);
  int count = 0;
  for (size_t i = 0; i < m.size(); ++i) {
    const float x = m.x1[i], y = m.y1[i];
    const float u = h[0] * x + h[1] * y + h[2];
    const float v = h[3] * x + h[4] * y + h[5];
    const float w = h[6] * x + h[7] * y + h[8];
    const float ex = u / w - m.x2[i];
    const float ey = v / w - m.y2[i];
    const bool in = ex * ex + ey * ey < t2;
    count += in;
    if (mask) (*mask)[i] = in;
  }
  return count;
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
  return Count(m, H, threshold_px, mask);
}

Status EstimateHomography(const PointCorrespondences& m, const RansacOptions& o,
                          HomographyEstimate& est) {
  using namespace homography_internal;
  PARVIS_RETURN_IF_ERROR(CheckHomographyInput(m, o));
  est = HomographyEstimate{};
  if (DegenerateInput(m, est)) return Status::Ok();
  Homography best{};
  int best_count = -1;
  int stages_needed = o.max_stages;
  while (est.stages < stages_needed) {
    for (int j = 0; j < o.stage_hypotheses; ++j) {
      std::array<int, 4> idx;
      Homography H;
      if (!DrawSample(m, o.seed, est.hypotheses + j, o.threshold_px, idx) || !SolveMinimal(m, idx, H)) {
        ++est.degenerate;
        continue;
      }
      const int c = Count(m, H, o.threshold_px, nullptr);
      if (c > best_count) best_count = c, best = H;
    }
    est.hypotheses += o.stage_hypotheses;
    ++est.stages;
    stages_needed = StagesNeeded(std::max(best_count, 0), static_cast<int64_t>(m.size()),
                                 o.confidence, o.stage_hypotheses, o.max_stages);
  }
  est.ransac_inliers = std::max(best_count, 0);
  if (best_count >= o.min_inliers) {
    Finish(m, o, best,
           [&](const Homography& H, std::vector<uint8_t>* mask) {
             return Count(m, H, o.threshold_px, mask);
           },
           est);
  } else {
    NoConsensus(o, static_cast<int64_t>(m.size()), est);
  }
  return Status::Ok();
}

}  // namespace parvis::ref
