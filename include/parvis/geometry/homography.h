// P-RANSAC homography estimation ("RANSAC", ../shared/papers/001, Table 5): hypotheses are
// generated and verified in stages of M (default 192) in parallel, instead of one at a time.
// Contract, termination formula, tolerances and figures: docs/homography.md.
//
//   parvis::PointCorrespondences m;                       // structure of arrays
//   m.Add(x1, y1, x2, y2);                                // ... once per correspondence
//   parvis::HomographyWorkspace ws;                       // reused call after call
//   parvis::HomographyEstimate est;
//   PARVIS_RETURN_IF_ERROR(parvis::EstimateHomography(m, {.threshold_px = 3}, executor, est, ws));
//   if (est.found) Use(est.H);  // else est.failure / est.failure_reason say why; H is all zero
//
// Contract:
//  - H (row-major) maps image-1 pixels to image 2, 0-based pixel coordinates:
//    (x2, y2) ~ H (x1, y1, 1).
//  - A correspondence i is an inlier of H when its forward transfer error
//    (x2 - u / w)^2 + (y2 - v / w)^2 < threshold_px^2, with (u, v, w) = H (x1, y1, 1),
//    evaluated in single precision with the operations in a fixed order (docs/homography.md),
//    so the SIMD scoring and ref:: agree bit for bit.
//  - Hypothesis k (0-based over all stages) draws its minimal sample of 4 from a random stream
//    seeded by (seed, k) only, so the result is identical for any worker count and SIMD target.
//  - Hypothesis samples are degenerate (no model) when a triple is collinear (sine of an angle
//    below 1e-3) or changes orientation between the images: ratios only, so the verdict does not
//    depend on the image scale.
//  - Model selection: the highest MSAC gain (truncated quadratic, homography_internal.h:
//    sum over inliers of kMsacLevels - trunc(e2 * kMsacLevels / t^2), an integer, so it is the
//    same for any summation order); ties go to the lower hypothesis index.
//  - With >= 512 distinct correspondences, a stage's hypotheses are first scored on the same
//    128 of them (drawn from a stream of seed); only those within 4 sqrt(b) inliers of the
//    best count b there (the stage's hypotheses' and the best model's so far) get the full score
//    (preemptive verification; the others are never selected). Decided after the whole stage,
//    so it does not depend on the worker count.
//  - After each stage whose best hypothesis beats the best so far, local optimisation
//    (LO-RANSAC, Lebeda et al. BMVC 2012), serial: iteratively re-weighted least squares and an
//    inner RANSAC of non-minimal samples of the inliers; kept when it raises the gain.
//  - After each stage: stages_needed = ceil(log(1 - confidence) / log(1 - w^4) / M), w = best
//    inliers / n; it stops when stages >= stages_needed or stages == max_stages (the hard cap:
//    stage_cap_hit says when it ended there without the confidence).
//  - Then least squares (normalised DLT) on all the inliers, and (refine, off by default: it
//    did not pay, docs/homography.md) a Levenberg-Marquardt refinement of the transfer error on
//    them; each kept when it raises the gain.
//  - A correspondence repeated exactly (same x1, y1, x2, y2 as an earlier one) is one
//    observation: scored, optimised and refined once; in the mask it is an inlier iff its first
//    occurrence is, and `inliers` counts it.
//  - found is true whenever some hypothesis had a non-degenerate sample and the best model has
//    at least min_inliers inliers (the default 4: any non-degenerate sample's model). Otherwise
//    found is false, H all zero, inliers 0, and failure / failure_reason say why: never a
//    garbage matrix.
//  - Valid input that cannot determine a homography (fewer than 4 correspondences, the points
//    of one image all identical, all points collinear) is no error either: found = false and
//    `failure` says why. Errors (InvalidArgument) are for invalid arguments only: options out
//    of range, arrays of different lengths, non-finite coordinates, more than 2^30 points.
//  - H is scaled so that H[8] = 1 (or the Frobenius norm is 1 when |H[8]| is tiny).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/core/export.h"
#include "parvis/core/status.h"

namespace parvis {

// Row-major 3x3 matrix mapping pixel coordinates of image 1 to image N: x_N ~ H x_1
// (0-based pixel coordinates, docs/harris.md).
using Homography = std::array<double, 9>;

// Correspondences (x1[i], y1[i]) in image 1 <-> (x2[i], y2[i]) in image 2, pixels, as a
// structure of arrays (the four vectors have the same length).
struct PointCorrespondences {
  std::vector<float> x1, y1, x2, y2;
  size_t size() const { return x1.size(); }
  void Add(float ax, float ay, float bx, float by) {
    x1.push_back(ax), y1.push_back(ay), x2.push_back(bx), y2.push_back(by);
  }
};

struct RansacOptions {
  double threshold_px = 3.0;   // inlier transfer-error threshold, pixels, in (0, 1e4]
  double confidence = 0.995;   // probability of drawing one all-inlier sample, in (0, 1)
  int stage_hypotheses = 192;  // M: hypotheses generated and verified per stage, [1, 65536]
  int max_stages = 100;        // cap on the number of stages, [1, 100000]
  uint64_t seed = 0;           // random stream of hypothesis k is a function of (seed, k)
  int min_inliers = 4;         // fewer inliers = no consensus (found = false), >= 4
  bool local_optimisation = true;  // LO-RANSAC on each new best model (the contract)
  bool refine = false;             // final Levenberg-Marquardt refinement on the inliers
};

// Why EstimateHomography answered found = false (kNone when it found a homography).
enum class HomographyFailure : uint8_t {
  kNone = 0,
  kTooFewCorrespondences,  // fewer than the 4 a homography needs (no stage run)
  kIdenticalPoints,        // the points of image 1 or of image 2 all identical (no stage run)
  kNoConsensus,            // the best hypothesis has fewer than min_inliers inliers
  kDegenerateSamples,      // every hypothesis' sample was degenerate (e.g. collinear points)
};

// "none", "too_few_correspondences", "identical_points", "no_consensus", "degenerate_samples".
PARVIS_API const char* HomographyFailureName(HomographyFailure failure);

// The result and the statistics of one estimation (the stats struct of the kernel).
struct HomographyEstimate {
  bool found = false;             // false: no homography (see failure); H all zero, inliers 0
  Homography H{};                 // image 1 -> image 2 (see the contract)
  int inliers = 0;                // inliers of the final H
  int stages = 0;                 // stages run
  int64_t hypotheses = 0;         // hypotheses generated (stages * M)
  int64_t degenerate = 0;         // hypotheses whose sample was degenerate (no model)
  int ransac_inliers = 0;         // inliers of the best model of the stages (after LO)
  int local_optimisations = 0;    // LO runs (one per stage that improved the best)
  int64_t preempted = 0;          // valid hypotheses dropped by the subset test (not fully scored)
  bool stage_cap_hit = false;     // stopped at max_stages before reaching the confidence
  // Wall-clock time of the stages, split between the phases in proportion to the time the
  // workers spent in each (they run in one parallel loop per stage).
  double generation_ms = 0;       // sampling + degeneracy checks + minimal solves
  double verification_ms = 0;     // scoring of the hypotheses
  double refinement_ms = 0;       // refit, refinement and the final scoring
  std::vector<uint8_t> inlier_mask;  // 1 per correspondence of the final H (empty if !found)
  // kNone iff EstimateHomography found a homography (RegisterImages' verification may still
  // refuse it: RegistrationResult::rejection).
  HomographyFailure failure = HomographyFailure::kNone;
  std::string failure_reason;  // empty when failure is kNone; else the rule and the numbers
};

// The padded structure-of-arrays copy of the points and the per-stage hypothesis buffers,
// reused from call to call: no allocation once the number of correspondences and
// stage_hypotheses stop growing (the refit and the output mask still allocate). Move-only; one
// per concurrent caller.
class PARVIS_API HomographyWorkspace {
 public:
  HomographyWorkspace();
  ~HomographyWorkspace();
  HomographyWorkspace(HomographyWorkspace&&) noexcept;
  HomographyWorkspace& operator=(HomographyWorkspace&&) noexcept;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  friend Impl& WorkspaceImpl(HomographyWorkspace&);
};

// The checks EstimateHomography makes on options (InvalidArgument naming the option, the rule
// and the value).
PARVIS_API Status CheckRansacOptions(const RansacOptions& options);

// All the checks EstimateHomography makes: CheckRansacOptions, equal array lengths, at most
// 2^30 correspondences, every coordinate finite. Too few or identical points pass (they give
// found = false, not an error).
PARVIS_API Status CheckHomographyInput(const PointCorrespondences& matches,
                                       const RansacOptions& options);

// Fast path: stages of M hypotheses, each stage one parallel loop over fixed chunks of 8
// hypotheses (generate the chunk, then verify it) with the executor; scoring in SIMD (Highway) over
// a padded copy of the points (in the workspace). `estimate` is replaced. Identical to
// ref::EstimateHomography for any worker count and SIMD target and for a fresh or a reused
// workspace (the time fields aside). Not thread-safe for concurrent calls on one Executor or one
// workspace.
PARVIS_API Status EstimateHomography(const PointCorrespondences& matches,
                                     const RansacOptions& options, Executor& executor,
                                     HomographyEstimate& estimate, HomographyWorkspace& workspace);

// Least-squares normalised DLT (Hartley; h33 = 1 in normalised coordinates) on the correspondences with mask[i] != 0 (mask empty:
// all), at least 4 of them. InvalidArgument on bad input; InvalidArgument "degenerate" when the
// points do not determine a homography.
PARVIS_API Result<Homography> FitHomography(const PointCorrespondences& matches,
                                            const std::vector<uint8_t>& mask = {});

// Mean distance, pixels, between the four corners (0,0), (w-1,0), (w-1,h-1), (0,h-1) of a
// width x height image 1 mapped by `estimate` and by `truth`. InvalidArgument for sizes < 1;
// +inf when a corner maps to infinity under either matrix.
PARVIS_API Result<double> MeanCornerErrorPx(const Homography& estimate, const Homography& truth,
                                            int width, int height);

// Mean forward transfer distance, pixels, |H(x1, y1) - (x2, y2)| over the points of `points`
// (e.g. hand-annotated validation points of a pair). InvalidArgument for arrays of different
// lengths or no points; +inf when a point maps to infinity.
PARVIS_API Result<double> MeanTransferErrorPx(const Homography& H,
                                              const PointCorrespondences& points);

namespace ref {
// Plain scalar reference: the same stages, samples, solver and termination, serial, with
// scalar scoring. Written from the contract above.
PARVIS_API Status EstimateHomography(const PointCorrespondences& matches,
                                     const RansacOptions& options, HomographyEstimate& estimate);
// Inliers of H (the contract's test, scalar); mask (if not null) gets 1 per inlier.
// InvalidArgument (and mask untouched) when x1, y1, x2, y2 differ in length or threshold_px is
// not in (0, 10000].
PARVIS_API Result<int> CountInliers(const PointCorrespondences& matches, const Homography& H,
                                    double threshold_px, std::vector<uint8_t>* mask = nullptr);
}  // namespace ref

// Name of the Highway target the model scoring of EstimateHomography and CountInliers dispatch to on this CPU ("AVX3", "SVE2", "NEON", ...),
// as the run-time dispatch itself reports it: the best target that is both compiled into the
// kernel and supported by the CPU. Thread-safe.
PARVIS_API const char* HomographySimdTarget();

}  // namespace parvis
