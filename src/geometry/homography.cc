// P-RANSAC fast path: argument checks, the staged generation + verification over fixed chunks
// of hypotheses with the executor (one parallel loop per stage), SIMD scoring (homography-inl.h) over a NaN-padded, aligned copy
// of the points, and the shared refit (homography_solver.cc).
#include "parvis/geometry/homography.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "core/checked_alloc.h"
#include "geometry/homography_internal.h"

#include <hwy/aligned_allocator.h>

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "geometry/homography-inl.h"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "geometry/homography-inl.h"

#if HWY_ONCE
namespace parvis {
namespace homography_internal {
HWY_EXPORT(ScoreModel);
HWY_EXPORT(CompiledTarget);
}  // namespace homography_internal

namespace {

using namespace homography_internal;
using Clock = std::chrono::steady_clock;

// Hypotheses per executor task, for generation and verification alike. A 4-point solve is
// ~1 us and scoring 1024 points ~0.5 us (AVX2), so 8 per task keeps the task counter out of
// the profile while a 192-hypothesis stage still gives 24 tasks to balance over the workers.
constexpr int kChunk = 8;
// Padding of the SoA copy: a multiple of every Highway vector length (AVX-512: 16 floats).
constexpr size_t kPad = 64;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

struct Padded {
  size_t n = 0, padded = 0;
  hwy::AlignedFreeUniquePtr<float[]> x1, y1, x2, y2;

  // The SoA copy of `m`, padded with NaN (never an inlier); Internal when memory runs out.
  Status Init(const PointCorrespondences& m) {
    n = m.size();
    padded = (n + kPad - 1) / kPad * kPad;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    auto copy = [&](const std::vector<float>& v, hwy::AlignedFreeUniquePtr<float[]>* p) {
      PARVIS_RETURN_IF_ERROR(
          internal::AllocateAlignedChecked(padded, "EstimateHomography: point coordinates", p));
      std::copy(v.begin(), v.end(), p->get());
      std::fill(p->get() + n, p->get() + padded, nan);
      return Status::Ok();
    };
    PARVIS_RETURN_IF_ERROR(copy(m.x1, &x1));
    PARVIS_RETURN_IF_ERROR(copy(m.y1, &y1));
    PARVIS_RETURN_IF_ERROR(copy(m.x2, &x2));
    return copy(m.y2, &y2);
  }

  int Score(const Homography& H, float threshold2, std::vector<uint8_t>* mask,
            std::vector<uint8_t>& scratch) const {
    const std::array<float, 9> h = ToFloatModel(H);
    uint8_t* out = nullptr;
    if (mask) {
      scratch.resize(padded);
      out = scratch.data();
    }
    const int c = HWY_DYNAMIC_DISPATCH(ScoreModel)(h.data(), x1.get(), y1.get(), x2.get(),
                                                   y2.get(), padded, threshold2, out);
    if (mask) mask->assign(scratch.begin(), scratch.begin() + static_cast<ptrdiff_t>(n));
    return c;
  }
};

}  // namespace

Status EstimateHomography(const PointCorrespondences& matches, const RansacOptions& o,
                          Executor& executor, HomographyEstimate& est) {
  PARVIS_RETURN_IF_ERROR(CheckHomographyInput(matches, o));
  est = HomographyEstimate{};
  Padded pts;
  PARVIS_RETURN_IF_ERROR(pts.Init(matches));
  const int64_t n = static_cast<int64_t>(matches.size());
  const float threshold2 = static_cast<float>(o.threshold_px * o.threshold_px);
  const int M = o.stage_hypotheses;
  const int64_t tasks = (M + kChunk - 1) / kChunk;
  std::vector<Homography> models(M);
  std::vector<uint8_t> valid(M);
  std::vector<int> counts(M);
  std::vector<double> gen_s(tasks), ver_s(tasks);  // per task, seconds

  Homography best{};
  int best_count = -1;
  int stages_needed = o.max_stages;
  while (est.stages < stages_needed) {
    const int64_t k0 = est.hypotheses;
    const auto t0 = Clock::now();
    // One parallel loop per stage: each task generates its chunk of hypotheses, then verifies
    // it. Two loops (all generation, then all verification) cost a second wake-up of the
    // workers per stage: on the 2-vCPU test machine under load that doubled the 2-worker time
    // (0.24 ms vs 0.13 ms for 1024 points, one stage).
    executor.ParallelFor(0, tasks, [&](int64_t t, int) {
      const int begin = static_cast<int>(t) * kChunk;
      const int end = std::min<int>(M, begin + kChunk);
      const auto a = Clock::now();
      for (int j = begin; j < end; ++j) {
        std::array<int, 4> idx;
        valid[j] = DrawSample(matches, o.seed, k0 + j, o.threshold_px, idx) && SolveMinimal(matches, idx, models[j]);
      }
      const auto b = Clock::now();
      std::vector<uint8_t> unused;
      for (int j = begin; j < end; ++j) {
        counts[j] = valid[j] ? pts.Score(models[j], threshold2, nullptr, unused) : -1;
      }
      gen_s[t] = std::chrono::duration<double>(b - a).count();
      ver_s[t] = std::chrono::duration<double>(Clock::now() - b).count();
    });
    // The stage's wall time, split in proportion to the time the workers spent in each phase.
    const double wall_ms = Ms(t0, Clock::now());
    double g = 0, v = 0;
    for (int64_t t = 0; t < tasks; ++t) g += gen_s[t], v += ver_s[t];
    const double share = g + v > 0 ? g / (g + v) : 0.5;
    est.generation_ms += wall_ms * share;
    est.verification_ms += wall_ms * (1 - share);
    for (int j = 0; j < M; ++j) {  // ties: the lower hypothesis index wins
      if (!valid[j]) ++est.degenerate;
      if (counts[j] > best_count) best_count = counts[j], best = models[j];
    }
    est.hypotheses += M;
    ++est.stages;
    stages_needed = StagesNeeded(std::max(best_count, 0), n, o.confidence, M, o.max_stages);
  }
  est.ransac_inliers = std::max(best_count, 0);
  const auto t3 = Clock::now();
  if (best_count >= o.min_inliers) {
    std::vector<uint8_t> scratch;
    Finish(matches, o, best,
           [&](const Homography& H, std::vector<uint8_t>* mask) {
             return pts.Score(H, threshold2, mask, scratch);
           },
           est);
  }
  est.refinement_ms = Ms(t3, Clock::now());
  return Status::Ok();
}

const char* HomographySimdTarget() {
  return hwy::TargetName(HWY_DYNAMIC_DISPATCH(homography_internal::CompiledTarget)());
}

}  // namespace parvis
#endif  // HWY_ONCE
