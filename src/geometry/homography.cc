// P-RANSAC fast path: argument checks, the staged generation + verification over fixed chunks
// of hypotheses with the executor (one parallel loop per stage), SIMD scoring (homography-inl.h)
// over a NaN-padded, aligned copy of the points, and the shared refit (homography_solver.cc).
#include "parvis/geometry/homography.h"

#include <hwy/aligned_allocator.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "core/checked_alloc.h"
#include "geometry/homography_internal.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "geometry/homography-inl.h"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "geometry/homography-inl.h"

#if HWY_ONCE
namespace parvis {
namespace homography_internal {
HWY_EXPORT(ScoreModel);
HWY_EXPORT(CountModelInliers);
HWY_EXPORT(CompiledTarget);
}  // namespace homography_internal

namespace {

using namespace homography_internal;
using Clock = std::chrono::steady_clock;

// Hypotheses per executor task, for generation and verification alike. A 4-point solve is
// ~1 us and scoring 1024 points ~0.5 us (AVX2), so 8 per task keeps the task counter out of
// the profile while a 192-hypothesis stage still gives 24 tasks to balance over the workers.
constexpr int kChunk = 8;
// A stage of fewer point tests than this (hypotheses x distinct correspondences) runs on the
// calling thread alone. The executor's caller waits until every woken worker has checked in,
// even when the caller has already run all the tasks (core/executor.cc, Dispatch), so a worker
// that the OS schedules late costs its whole wake-up latency: on the 2-vCPU test VM under load
// (3-6) the 2-worker estimate of the 1024-point case (one stage of 192 x 1024 tests, ~0.04 ms of
// work) took longer than the 1-worker one (issue 21's measurements: 0.53-1.36 x USAC at 2
// threads vs 0.47-0.84 at 1). 2^18 tests are ~0.05 ms at the ~0.2 ns per test of AVX2 scoring,
// the order of one futex wake-up under that load. The result does not depend on it: tasks
// write only their own slots, whichever thread runs them.
constexpr int64_t kSerialStageWork = int64_t{1} << 18;
// Padding of the SoA copy: a multiple of every Highway vector length (AVX-512: 16 floats).
constexpr size_t kPad = 64;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

struct Padded {
  size_t n = 0, padded = 0, capacity = 0;
  hwy::AlignedFreeUniquePtr<float[]> x1, y1, x2, y2;

  // The SoA copy of `m`, padded with NaN (never an inlier); the arrays are reallocated only
  // when they must grow. Internal when memory runs out (the copy is then empty).
  // Repeated correspondences (orig[i] != i) get x1 = NaN: never scored (FirstOccurrences).
  Status Init(const PointCorrespondences& m, const std::vector<int>& orig) {
    n = m.size();
    padded = (n + kPad - 1) / kPad * kPad;
    if (padded > capacity) {
      capacity = 0;
      for (auto* p : {&x1, &y1, &x2, &y2}) {
        PARVIS_RETURN_IF_ERROR(
            internal::AllocateAlignedChecked(padded, "EstimateHomography: point coordinates", p));
      }
      capacity = padded;
    }
    const float nan = std::numeric_limits<float>::quiet_NaN();
    auto copy = [&](const std::vector<float>& v, hwy::AlignedFreeUniquePtr<float[]>* p) {
      std::copy(v.begin(), v.end(), p->get());
      std::fill(p->get() + n, p->get() + padded, nan);
    };
    copy(m.x1, &x1);
    copy(m.y1, &y1);
    copy(m.x2, &x2);
    copy(m.y2, &y2);
    for (size_t i = 0; i < n; ++i) {
      if (orig[i] != static_cast<int>(i)) x1[i] = nan;
    }
    return Status::Ok();
  }

  int CountInliers(const Homography& H, float threshold2) const {
    const std::array<float, 9> h = ToFloatModel(H);
    return HWY_DYNAMIC_DISPATCH(CountModelInliers)(h.data(), x1.get(), y1.get(), x2.get(), y2.get(),
                                                   padded, threshold2);
  }

  // The mask is written in place (padded length, then cut to n): no copy.
  ModelScore Score(const Homography& H, float threshold2, std::vector<uint8_t>* mask,
                   float mask_threshold2) const {
    const std::array<float, 9> h = ToFloatModel(H);
    uint8_t* out = nullptr;
    if (mask) {
      mask->resize(padded);
      out = mask->data();
    }
    ModelScore s;
    s.inliers = HWY_DYNAMIC_DISPATCH(ScoreModel)(h.data(), x1.get(), y1.get(), x2.get(), y2.get(),
                                                 padded, threshold2, MsacScale(threshold2), out,
                                                 mask_threshold2, &s.gain);
    if (mask) mask->resize(n);
    return s;
  }
};

}  // namespace

// Grown, never shrunk: resize() within the capacity does not allocate.
struct HomographyWorkspace::Impl {
  Padded pts;
  std::vector<Homography> models;
  std::vector<uint8_t> valid;
  std::vector<ModelScore> scores;
  std::vector<double> gen_s, ver_s;  // per task, seconds
  std::vector<int> orig;             // FirstOccurrences
  // Preemptive verification (homography_internal.h): the subset, its padded copy, the
  // hypotheses that pass it.
  std::vector<int> subset, subset_pool, subset_orig, candidates;
  PointCorrespondences subset_points;
  Padded sub;
  std::vector<uint8_t> kept;
};

HomographyWorkspace::HomographyWorkspace() : impl_(std::make_unique<Impl>()) {}
HomographyWorkspace::~HomographyWorkspace() = default;
HomographyWorkspace::HomographyWorkspace(HomographyWorkspace&&) noexcept = default;
HomographyWorkspace& HomographyWorkspace::operator=(HomographyWorkspace&&) noexcept = default;
HomographyWorkspace::Impl& WorkspaceImpl(HomographyWorkspace& w) {
  if (!w.impl_) w.impl_ = std::make_unique<HomographyWorkspace::Impl>();  // a moved-from one
  return *w.impl_;
}

Status EstimateHomography(const PointCorrespondences& matches, const RansacOptions& o,
                          Executor& executor, HomographyEstimate& est,
                          HomographyWorkspace& workspace) {
  PARVIS_RETURN_IF_ERROR(CheckHomographyInput(matches, o));
  est = HomographyEstimate{};
  if (DegenerateInput(matches, est)) return Status::Ok();
  HomographyWorkspace::Impl& W = WorkspaceImpl(workspace);
  Padded& pts = W.pts;
  const int64_t n = FirstOccurrences(matches, W.orig);  // distinct correspondences
  PARVIS_RETURN_IF_ERROR(pts.Init(matches, W.orig));
  PreemptSubset(W.orig, n, o.seed, W.subset_pool, W.subset);
  const bool preempt = !W.subset.empty();
  if (preempt) {
    PointCorrespondences& c = W.subset_points;
    for (auto* v : {&c.x1, &c.y1, &c.x2, &c.y2}) v->clear();
    for (int i : W.subset) c.Add(matches.x1[i], matches.y1[i], matches.x2[i], matches.y2[i]);
    W.subset_orig.resize(W.subset.size());
    for (size_t i = 0; i < W.subset.size(); ++i) W.subset_orig[i] = static_cast<int>(i);
    PARVIS_RETURN_IF_ERROR(W.sub.Init(c, W.subset_orig));
  }
  const float threshold2 = static_cast<float>(o.threshold_px * o.threshold_px);
  const int M = o.stage_hypotheses;
  const int64_t tasks = (M + kChunk - 1) / kChunk;
  std::vector<Homography>& models = W.models;
  std::vector<uint8_t>& valid = W.valid;
  std::vector<ModelScore>& scores = W.scores;
  std::vector<double>&gen_s = W.gen_s, &ver_s = W.ver_s;
  std::vector<uint8_t>& kept = W.kept;
  std::vector<int>& candidates = W.candidates;
  kept.resize(M);
  models.resize(M);
  valid.resize(M);
  scores.resize(M);
  gen_s.resize(tasks);
  ver_s.resize(tasks);

  Homography best{};
  ModelScore best_score;
  bool have_model = false;
  const ScoreFn score = [&](const Homography& H, float t2, std::vector<uint8_t>* mask,
                            float mask_t2) { return pts.Score(H, t2, mask, mask_t2); };
  int stages_needed = o.max_stages;
  int best_sub_inliers = 0;
  while (est.stages < stages_needed) {
    const int64_t k0 = est.hypotheses;
    const auto t0 = Clock::now();
    // One parallel loop per stage: each task generates its chunk of hypotheses, then verifies
    // it. Two loops (all generation, then all verification) cost a second wake-up of the
    // workers per stage: on the 2-vCPU test machine under load that doubled the 2-worker time
    // (0.24 ms vs 0.13 ms for 1024 points, one stage).
    auto generate = [&](int j) {
      std::array<int, 4> idx;
      valid[j] = DrawSample(matches, o.seed, k0 + j, idx) && SolveMinimal(matches, idx, models[j]);
    };
    // With preemption, the stage's loop counts the inliers on the subset only (in
    // scores[j].inliers), and the survivors get their full score below.
    auto verify = [&](int j) {
      if (!valid[j]) {
        scores[j] = ModelScore{};
      } else if (preempt) {
        scores[j] = ModelScore{W.sub.CountInliers(models[j], threshold2), 0};
      } else {
        scores[j] = pts.Score(models[j], threshold2, nullptr, 0);
      }
    };
    if (static_cast<int64_t>(M) * n < kSerialStageWork) {
      // On the calling thread: all generation, then all verification (3 clock reads a stage
      // instead of 3 a task).
      const auto a = Clock::now();
      for (int j = 0; j < M; ++j) generate(j);
      const auto b = Clock::now();
      for (int j = 0; j < M; ++j) verify(j);
      std::fill(gen_s.begin(), gen_s.end(), 0.0);
      std::fill(ver_s.begin(), ver_s.end(), 0.0);
      gen_s[0] = std::chrono::duration<double>(b - a).count();
      ver_s[0] = std::chrono::duration<double>(Clock::now() - b).count();
    } else {
      executor.ParallelFor(0, tasks, [&](int64_t t, int) {
        const int begin = static_cast<int>(t) * kChunk;
        const int end = std::min<int>(M, begin + kChunk);
        const auto a = Clock::now();
        for (int j = begin; j < end; ++j) generate(j);
        const auto b = Clock::now();
        for (int j = begin; j < end; ++j) verify(j);
        gen_s[t] = std::chrono::duration<double>(b - a).count();
        ver_s[t] = std::chrono::duration<double>(Clock::now() - b).count();
      });
    }
    // The stage's wall time, split in proportion to the time the workers spent in each phase.
    const double wall_ms = Ms(t0, Clock::now());
    double g = 0, v = 0;
    for (int64_t t = 0; t < tasks; ++t) g += gen_s[t], v += ver_s[t];
    const double share = g + v > 0 ? g / (g + v) : 0.5;
    est.generation_ms += wall_ms * share;
    est.verification_ms += wall_ms * (1 - share);
    if (preempt) {
      const auto p0 = Clock::now();
      int sub_best = best_sub_inliers;  // the best so far, on the subset (0 before any model)
      for (int j = 0; j < M; ++j) {
        if (valid[j]) sub_best = std::max(sub_best, scores[j].inliers);
      }
      candidates.clear();
      for (int j = 0; j < M; ++j) {
        kept[j] = valid[j] && PassPreempt(scores[j].inliers, sub_best);
        if (kept[j]) candidates.push_back(j);
      }
      const int64_t c = static_cast<int64_t>(candidates.size());
      auto full = [&](int64_t t) {
        const int j = candidates[t];
        scores[j] = pts.Score(models[j], threshold2, nullptr, 0);
      };
      if (c * n < kSerialStageWork) {
        for (int64_t t = 0; t < c; ++t) full(t);
      } else {
        executor.ParallelFor(0, c, [&](int64_t t, int) { full(t); });
      }
      est.verification_ms += Ms(p0, Clock::now());
    }
    bool improved = false;
    for (int j = 0; j < M; ++j) {  // ties: the lower hypothesis index wins
      if (!valid[j]) {
        ++est.degenerate;
        continue;
      }
      if (preempt && !kept[j]) {
        ++est.preempted;
        continue;
      }
      if (!have_model || scores[j].gain > best_score.gain) {
        best_score = scores[j], best = models[j], have_model = improved = true;
      }
    }
    if (improved && o.local_optimisation) {
      const auto l0 = Clock::now();
      LocalOptimise(matches, o.threshold_px, LoStream(o.seed, est.stages), score, best, best_score);
      ++est.local_optimisations;
      est.refinement_ms += Ms(l0, Clock::now());
    }
    if (preempt && improved) best_sub_inliers = W.sub.CountInliers(best, threshold2);
    est.hypotheses += M;
    ++est.stages;
    stages_needed = StagesNeeded(best_score.inliers, n, o.confidence, M, o.max_stages);
  }
  est.ransac_inliers = best_score.inliers;
  est.stage_cap_hit = HitStageCap(best_score.inliers, n, o, est.stages);
  const auto t3 = Clock::now();
  if (have_model) {
    Finish(matches, W.orig, o, best, score, est);
  } else {
    NoConsensus(o, static_cast<int64_t>(matches.size()), est);
  }
  est.refinement_ms += Ms(t3, Clock::now());
  return Status::Ok();
}

const char* HomographySimdTarget() {
  return hwy::TargetName(HWY_DYNAMIC_DISPATCH(homography_internal::CompiledTarget)());
}

}  // namespace parvis
#endif  // HWY_ONCE
