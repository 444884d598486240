// P-RANSAC: the fast path against ref:: bit for bit (every SIMD target, 1, 2 and 4 workers),
// accuracy on synthetic correspondences, the termination rule, no consensus, degenerate input
// and every bad argument. Tolerance (docs/homography.md): identical models, masks and counts;
// mean corner error < 0.3 px for 0.5 px noise with 50 % outliers.
#include "parvis/geometry/homography.h"

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "geometry/homography_internal.h"
#include "parvis/geometry/matches_csv.h"
#include "test_util.h"

namespace parvis {
namespace {

std::unique_ptr<Executor> MakeEx(int n) { return std::move(*Executor::Create({.num_workers = n})); }

Homography TrueH() {
  // A rotation of 0.2 rad, scale 1.1, shift and a mild perspective, about a 640x480 image.
  const double c = std::cos(0.2) * 1.1, s = std::sin(0.2) * 1.1;
  Homography H = {c, -s, 40, s, c, -25, 2e-4, -1e-4, 1};
  return H;
}

void Apply(const Homography& H, double x, double y, double& u, double& v) {
  const double w = H[6] * x + H[7] * y + H[8];
  u = (H[0] * x + H[1] * y + H[2]) / w;
  v = (H[3] * x + H[4] * y + H[5]) / w;
}

PointCorrespondences Synthetic(int n, double outliers, double noise_px, uint32_t seed,
                               const Homography& H) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0, 640), uy(0, 480), coin(0, 1);
  std::normal_distribution<double> g(0, noise_px);
  PointCorrespondences m;
  for (int i = 0; i < n; ++i) {
    const double x = ux(rng), y = uy(rng);
    double u, v;
    if (coin(rng) < outliers) {
      u = ux(rng), v = uy(rng);
    } else {
      Apply(H, x, y, u, v);
      u += g(rng), v += g(rng);
    }
    m.Add(static_cast<float>(x), static_cast<float>(y), static_cast<float>(u),
          static_cast<float>(v));
  }
  return m;
}

void ExpectSame(const HomographyEstimate& a, const HomographyEstimate& b, const std::string& what) {
  EXPECT_EQ(a.found, b.found) << what;
  for (int i = 0; i < 9; ++i) EXPECT_EQ(a.H[i], b.H[i]) << what << " H[" << i << "]";
  EXPECT_EQ(a.inliers, b.inliers) << what;
  EXPECT_EQ(a.ransac_inliers, b.ransac_inliers) << what;
  EXPECT_EQ(a.stages, b.stages) << what;
  EXPECT_EQ(a.hypotheses, b.hypotheses) << what;
  EXPECT_EQ(a.degenerate, b.degenerate) << what;
  EXPECT_EQ(a.inlier_mask, b.inlier_mask) << what;
  EXPECT_EQ(a.failure, b.failure) << what;
  EXPECT_EQ(a.failure_reason, b.failure_reason) << what;
  EXPECT_EQ(a.local_optimisations, b.local_optimisations) << what;
  EXPECT_EQ(a.preempted, b.preempted) << what;
  EXPECT_EQ(a.stage_cap_hit, b.stage_cap_hit) << what;
}

TEST(Homography, FastPathEqualsReferenceForEveryTargetAndWorkerCount) {
  HomographyWorkspace ws;
  // 301 points: stages of 192 x 301 point tests run on the calling thread; 1500: 192 x 1500 is
  // above homography.cc's kSerialStageWork (2^18), so the stages go through the executor.
  for (int n : {301, 1500}) {
    const PointCorrespondences m = Synthetic(n, 0.6, 0.5, 7, TrueH());
    for (uint64_t seed : {0ull, 12345ull}) {
      const RansacOptions o{.seed = seed, .refine = seed != 0};
      HomographyEstimate want;
      ASSERT_TRUE(ref::EstimateHomography(m, o, want).ok());
      ASSERT_TRUE(want.found);
      for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
        hwy::SetSupportedTargetsForTest(target);
        for (int workers : {1, 2, 4}) {
          auto ex = MakeEx(workers);
          HomographyEstimate got;
          ASSERT_TRUE(EstimateHomography(m, o, *ex, got, ws).ok());
          ExpectSame(want, got,
                     std::string(hwy::TargetName(target)) + " workers " + std::to_string(workers) +
                         " seed " + std::to_string(seed) + " n " + std::to_string(n));
        }
      }
      hwy::SetSupportedTargetsForTest(0);
    }
  }
}

TEST(Homography, PreemptiveSubsetAndVerdicts) {
  using namespace homography_internal;
  PointCorrespondences m = Synthetic(700, 0.5, 0.5, 3, TrueH());
  for (int i = 0; i < 200; ++i) m.Add(m.x1[i], m.y1[i], m.x2[i], m.y2[i]);  // 200 repeats
  std::vector<int> orig, pool, a, b, c;
  const int64_t distinct = FirstOccurrences(m, orig);
  ASSERT_EQ(distinct, 700);
  PreemptSubset(orig, distinct, 9, pool, a);
  PreemptSubset(orig, distinct, 9, pool, b);
  PreemptSubset(orig, distinct, 10, pool, c);
  ASSERT_EQ(a.size(), static_cast<size_t>(kPreemptPoints));
  EXPECT_EQ(a, b);  // a function of the seed
  EXPECT_NE(a, c);
  std::sort(a.begin(), a.end());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(orig[a[i]], a[i]) << "a repeat in the subset";
    if (i > 0) {
      EXPECT_LT(a[i - 1], a[i]) << "a duplicate";
    }
  }
  PreemptSubset(orig, kPreemptMinDistinct - 1, 9, pool, a);
  EXPECT_TRUE(a.empty());
  // 4 sqrt(b) below the stage's best: b = 64 keeps 32, drops 31; the best and above always pass.
  EXPECT_TRUE(PassPreempt(32, 64));
  EXPECT_FALSE(PassPreempt(31, 64));
  EXPECT_TRUE(PassPreempt(64, 64));
  EXPECT_TRUE(PassPreempt(0, 0));
  EXPECT_TRUE(PassPreempt(0, 16));
  EXPECT_FALSE(PassPreempt(0, 17));
}

// ref::EstimateHomography's result, after checking the fast path gives it for 1, 2, 4 workers.
HomographyEstimate RefMatchedByEveryWorkerCount(const PointCorrespondences& m,
                                                const RansacOptions& o, HomographyWorkspace& ws) {
  HomographyEstimate want;
  EXPECT_TRUE(ref::EstimateHomography(m, o, want).ok());
  for (int workers : {1, 2, 4}) {
    auto ex = MakeEx(workers);
    HomographyEstimate got;
    EXPECT_TRUE(EstimateHomography(m, o, *ex, got, ws).ok());
    ExpectSame(want, got, "workers " + std::to_string(workers));
  }
  return want;
}

TEST(Homography, PreemptedStagesStayIdentical) {
  HomographyWorkspace ws;
  // No outliers: most hypotheses pass the subset test (models from clustered samples
  // extrapolate badly and fail it), enough that the full scoring of the survivors (over 2^18 point
  // tests) goes through the executor too.
  const int n = 4000;
  const HomographyEstimate all = RefMatchedByEveryWorkerCount(
      Synthetic(n, 0.0, 0.5, 17, TrueH()), {.seed = 3}, ws);
  ASSERT_TRUE(all.found);
  ASSERT_GE((all.hypotheses - all.degenerate - all.preempted) * n, int64_t{1} << 18);
  EXPECT_LT(*MeanCornerErrorPx(all.H, TrueH(), 640, 480), 0.3);
  // 20 % inliers over 700 points: many stages, where the best model so far sets the cut.
  const HomographyEstimate few =
      RefMatchedByEveryWorkerCount(Synthetic(700, 0.8, 0.5, 23, TrueH()), {.seed = 8}, ws);
  ASSERT_TRUE(few.found);
  EXPECT_GE(few.stages, 5);
  // Most valid hypotheses of a stage without a good sample fall below the best model's cut.
  EXPECT_GT(few.preempted, (few.hypotheses - few.degenerate) / 2);
  EXPECT_LT(*MeanCornerErrorPx(few.H, TrueH(), 640, 480), 0.5);
}

TEST(Homography, SeveralStagesAtALowInlierRatioStayIdentical) {
  HomographyWorkspace ws;
  // 25 % inliers: log(0.005) / log(1 - 0.25^4) = 1354 hypotheses, 8 stages of 192.
  const PointCorrespondences m = Synthetic(400, 0.75, 0.5, 21, TrueH());
  const HomographyEstimate want = RefMatchedByEveryWorkerCount(m, {.seed = 5}, ws);
  ASSERT_TRUE(want.found);
  EXPECT_GE(want.stages, 5);
  EXPECT_LE(want.stages, 12);
  EXPECT_LT(*MeanCornerErrorPx(want.H, TrueH(), 640, 480), 0.5);
  // A smaller stage: the same sampling streams, more checks.
  HomographyEstimate small;
  auto ex = MakeEx(2);
  ASSERT_TRUE(EstimateHomography(m, {.stage_hypotheses = 16, .seed = 5}, *ex, small, ws).ok());
  EXPECT_EQ(small.hypotheses, int64_t{small.stages} * 16);
  EXPECT_TRUE(small.found);
}

TEST(Homography, CountInliersRejectsBadArguments) {
  PointCorrespondences m = Synthetic(20, 0.0, 0.0, 1, TrueH());
  std::vector<uint8_t> mask = {7};
  auto c = ref::CountInliers(m, TrueH(), 1.0, &mask);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(*c, 20);
  EXPECT_EQ(mask.size(), 20u);
  auto bad = [&](double threshold_px, const std::string& part) {
    mask = {7};
    auto r = ref::CountInliers(m, TrueH(), threshold_px, &mask);
    ASSERT_FALSE(r.ok()) << part;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << part;
    EXPECT_NE(r.status().message().find(part), std::string::npos) << r.status().message();
    EXPECT_EQ(mask, std::vector<uint8_t>{7});  // untouched on error
  };
  bad(0.0, "threshold_px");
  bad(std::nan(""), "threshold_px");
  bad(1e5, "threshold_px");
  m.x2.pop_back();
  bad(1.0, "same length");
}

TEST(Homography, ReusedWorkspaceGivesTheResultOfAFreshOne) {
  // Growing, shrinking and growing again (the padded copy and the stage buffers are reused),
  // and a change of stage_hypotheses: every estimate equals the one with a fresh workspace.
  auto ex = MakeEx(2);
  HomographyWorkspace reused;
  int case_index = 0;
  for (int n : {300, 37, 500, 64, 300}) {
    for (int stage : {192, 40}) {
      const PointCorrespondences m = Synthetic(n, 0.4, 0.5, 11 + n, TrueH());
      const RansacOptions o{.stage_hypotheses = stage, .seed = 3};
      HomographyEstimate got, want;
      HomographyWorkspace fresh;
      ASSERT_TRUE(EstimateHomography(m, o, *ex, got, reused).ok());
      ASSERT_TRUE(EstimateHomography(m, o, *ex, want, fresh).ok());
      ExpectSame(want, got, "case " + std::to_string(case_index++) + " n " + std::to_string(n));
      EXPECT_TRUE(got.found);
      EXPECT_EQ(got.failure, HomographyFailure::kNone);
      EXPECT_TRUE(got.failure_reason.empty());
    }
  }
  // A moved-from workspace is usable again.
  HomographyWorkspace moved = std::move(reused);
  const PointCorrespondences m = Synthetic(80, 0.2, 0.5, 4, TrueH());
  HomographyEstimate a, b;
  ASSERT_TRUE(EstimateHomography(m, {}, *ex, a, reused).ok());  // NOLINT(bugprone-use-after-move)
  ASSERT_TRUE(EstimateHomography(m, {}, *ex, b, moved).ok());
  ExpectSame(a, b, "moved");
}

TEST(Homography, DegenerateInputIsFoundFalseWithAReasonNotAnError) {
  HomographyWorkspace ws;
  auto ex = MakeEx(1);
  const PointCorrespondences good = Synthetic(20, 0.0, 0.0, 1, TrueH());
  auto expect_degenerate = [&](const PointCorrespondences& m, HomographyFailure failure,
                               const std::string& part) {
    HomographyEstimate est;
    est.inliers = 77;
    ASSERT_TRUE(EstimateHomography(m, {}, *ex, est, ws).ok()) << part;
    HomographyEstimate r;
    ASSERT_TRUE(ref::EstimateHomography(m, {}, r).ok()) << part;
    for (const HomographyEstimate* e : {&est, &r}) {
      EXPECT_FALSE(e->found) << part;
      EXPECT_EQ(e->failure, failure) << part;
      EXPECT_NE(e->failure_reason.find(part), std::string::npos) << e->failure_reason;
      EXPECT_EQ(e->inliers, 0);
      EXPECT_EQ(e->stages, 0);  // no stage run
      EXPECT_EQ(e->hypotheses, 0);
      EXPECT_TRUE(e->inlier_mask.empty());
      for (double v : e->H) EXPECT_EQ(v, 0.0);
    }
  };
  PointCorrespondences three;
  for (int i = 0; i < 3; ++i) three.Add(good.x1[i], good.y1[i], good.x2[i], good.y2[i]);
  expect_degenerate(three, HomographyFailure::kTooFewCorrespondences,
                    "at least 4 correspondences are needed, got 3");
  expect_degenerate(PointCorrespondences{}, HomographyFailure::kTooFewCorrespondences, "got 0");
  PointCorrespondences same;
  for (int i = 0; i < 10; ++i) same.Add(3, 4, static_cast<float>(i), static_cast<float>(i * i));
  expect_degenerate(same, HomographyFailure::kIdenticalPoints, "image 1 are all identical (3, 4)");
  PointCorrespondences same2;
  for (int i = 0; i < 10; ++i) same2.Add(static_cast<float>(i), static_cast<float>(i * i), 7, 7);
  expect_degenerate(same2, HomographyFailure::kIdenticalPoints, "image 2 are all identical");
  EXPECT_STREQ(HomographyFailureName(HomographyFailure::kTooFewCorrespondences),
               "too_few_correspondences");
  EXPECT_STREQ(HomographyFailureName(HomographyFailure::kIdenticalPoints), "identical_points");
  EXPECT_STREQ(HomographyFailureName(HomographyFailure::kNone), "none");
  // The degenerate rules do not hide an invalid argument: a NaN among 3 points is an error.
  PointCorrespondences nan3 = three;
  nan3.x1[1] = std::numeric_limits<float>::quiet_NaN();
  HomographyEstimate est;
  EXPECT_EQ(EstimateHomography(nan3, {}, *ex, est, ws).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(CheckHomographyInput(three, {}).ok());
  EXPECT_FALSE(CheckRansacOptions({.min_inliers = 3}).ok());
  EXPECT_TRUE(CheckRansacOptions({.min_inliers = 4}).ok());
  EXPECT_TRUE(CheckRansacOptions({}).ok());
}

TEST(Homography, SimdScoringEqualsReferenceOverTails) {
  HomographyWorkspace ws;
  // Odd sizes around the vector lengths, models from noisy data: the per-target counts and
  // masks equal ref::CountInliers (inlier counts of the final refit go through the SIMD scorer).
  for (int n : {4, 5, 7, 8, 9, 15, 16, 17, 31, 33, 63, 65, 100}) {
    const PointCorrespondences m = Synthetic(n, 0.3, 1.5, 100 + n, TrueH());
    const RansacOptions o{.threshold_px = 2.0, .min_inliers = 5};
    HomographyEstimate want;
    ASSERT_TRUE(ref::EstimateHomography(m, o, want).ok());
    for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
      hwy::SetSupportedTargetsForTest(target);
      auto ex = MakeEx(2);
      HomographyEstimate got;
      ASSERT_TRUE(EstimateHomography(m, o, *ex, got, ws).ok());
      ExpectSame(want, got, std::string(hwy::TargetName(target)) + " n " + std::to_string(n));
    }
    hwy::SetSupportedTargetsForTest(0);
  }
}

TEST(Homography, AccurateWithHalfOutliers) {
  HomographyWorkspace ws;
  const Homography H = TrueH();
  const PointCorrespondences m = Synthetic(1024, 0.5, 0.5, 3, H);
  auto ex = MakeEx(2);
  HomographyEstimate est;
  ASSERT_TRUE(EstimateHomography(m, {}, *ex, est, ws).ok());
  ASSERT_TRUE(est.found);
  auto err = MeanCornerErrorPx(est.H, H, 640, 480);
  ASSERT_TRUE(err.ok());
  EXPECT_LT(*err, 0.3);
  EXPECT_GT(est.inliers, 450);
  EXPECT_LT(est.inliers, 560);
  EXPECT_EQ(est.H[8], 1.0);
  EXPECT_EQ(est.hypotheses, int64_t{est.stages} * 192);
  EXPECT_EQ(est.inlier_mask.size(), m.size());
  // The stage rule: ~50 % inliers need log(0.005) / log(1 - 0.5^4) = 82 hypotheses: 1 stage.
  EXPECT_EQ(est.stages, 1);
  EXPECT_GT(est.generation_ms, 0.0);  // 192 hypotheses on 1024 points are never free
  EXPECT_GT(est.verification_ms, 0.0);
}

TEST(Homography, StagesNeededFollowsTheConfidenceFormula) {
  using homography_internal::StagesNeeded;
  // w = 0.5: 82.03 hypotheses -> 1 stage of 192, 9 stages of 10.
  EXPECT_EQ(StagesNeeded(500, 1000, 0.995, 192, 100), 1);
  EXPECT_EQ(StagesNeeded(500, 1000, 0.995, 10, 100), 9);
  // w = 0.2: log(0.005) / log(1 - 0.0016) = 3309 hypotheses -> 18 stages of 192.
  EXPECT_EQ(StagesNeeded(200, 1000, 0.995, 192, 100), 18);
  EXPECT_EQ(StagesNeeded(200, 1000, 0.995, 192, 5), 5);   // capped
  EXPECT_EQ(StagesNeeded(0, 1000, 0.995, 192, 7), 7);     // nothing found yet
  EXPECT_EQ(StagesNeeded(1000, 1000, 0.995, 192, 100), 1);
}

TEST(Homography, NoConsensusSaysSoAndReturnsNoMatrix) {
  HomographyWorkspace ws;
  // Independent random points: no homography explains more than a handful.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0, 1000);
  PointCorrespondences m;
  for (int i = 0; i < 200; ++i) m.Add(u(rng), u(rng), u(rng), u(rng));
  auto ex = MakeEx(2);
  HomographyEstimate est;
  ASSERT_TRUE(EstimateHomography(m, {.threshold_px = 1.0, .max_stages = 3, .min_inliers = 20},
                                 *ex, est, ws)
                  .ok());
  EXPECT_FALSE(est.found);
  EXPECT_EQ(est.failure, HomographyFailure::kNoConsensus);
  EXPECT_NE(est.failure_reason.find("fewer than min_inliers = 20"), std::string::npos)
      << est.failure_reason;
  EXPECT_EQ(est.inliers, 0);
  EXPECT_TRUE(est.inlier_mask.empty());
  for (double v : est.H) EXPECT_EQ(v, 0.0);
  EXPECT_EQ(est.stages, 3);  // never confident: ran to max_stages
}

TEST(Homography, CollinearPointsAreDegenerateNotGarbage) {
  HomographyWorkspace ws;
  PointCorrespondences m;
  for (int i = 0; i < 50; ++i) m.Add(i * 3.0f, i * 2.0f + 1, i * 1.5f, i * 4.0f);
  auto ex = MakeEx(1);
  HomographyEstimate est;
  ASSERT_TRUE(EstimateHomography(m, {.max_stages = 2}, *ex, est, ws).ok());
  EXPECT_FALSE(est.found);
  EXPECT_EQ(est.failure, HomographyFailure::kDegenerateSamples);
  EXPECT_STREQ(HomographyFailureName(est.failure), "degenerate_samples");
  EXPECT_NE(est.failure_reason.find("degenerate sample"), std::string::npos) << est.failure_reason;
  EXPECT_EQ(est.degenerate, est.hypotheses);
  EXPECT_TRUE(est.stage_cap_hit);
  for (double v : est.H) EXPECT_EQ(v, 0.0);
}

// Repeated points (4 distinct positions, each many times): every sample of 4 distinct indices
// repeats a position or is a valid square; with 2 distinct positions nothing is valid.
TEST(Homography, RepeatedPointsAreFoundFalseWithAReason) {
  HomographyWorkspace ws;
  PointCorrespondences m;
  for (int i = 0; i < 40; ++i) m.Add(i % 2 ? 5.0f : 1.0f, i % 2 ? 7.0f : 2.0f, 3, i % 2 ? 9.0f : 4);
  auto ex = MakeEx(2);
  HomographyEstimate est;
  ASSERT_TRUE(EstimateHomography(m, {.max_stages = 2}, *ex, est, ws).ok());
  EXPECT_FALSE(est.found);
  EXPECT_EQ(est.failure, HomographyFailure::kDegenerateSamples);
  EXPECT_FALSE(est.failure_reason.empty());
}

// The degeneracy test and the whole estimate do not depend on the image scale: both point sets
// scaled by 0.1 or 10 give the same inliers (threshold scaled alike).
TEST(Homography, ScaleInvariantDegeneracyAndInliers) {
  HomographyWorkspace ws;
  const PointCorrespondences m = Synthetic(120, 0.6, 0.5, 21, TrueH());
  auto ex = MakeEx(2);
  HomographyEstimate base;
  ASSERT_TRUE(EstimateHomography(m, {.threshold_px = 3.0, .seed = 4}, *ex, base, ws).ok());
  ASSERT_TRUE(base.found);
  for (float f : {0.1f, 10.0f}) {
    PointCorrespondences s = m;
    for (auto* v : {&s.x1, &s.y1, &s.x2, &s.y2})
      for (float& c : *v) c *= f;
    HomographyEstimate est;
    ASSERT_TRUE(EstimateHomography(s, {.threshold_px = 3.0 * f, .seed = 4}, *ex, est, ws).ok());
    ASSERT_TRUE(est.found) << f;
    EXPECT_EQ(est.degenerate, base.degenerate) << f;
    // Float rounding of the scaled coordinates may move a point that sits on the threshold.
    int differ = 0;
    for (size_t i = 0; i < m.size(); ++i) differ += est.inlier_mask[i] != base.inlier_mask[i];
    EXPECT_LE(differ, 1) << f;
  }
}

// A model is returned whenever a non-degenerate sample exists: 4 exact correspondences plus
// random outliers at a 27 % inlier ratio on a small footprint (the issue-21 failure mode).
TEST(Homography, SmallFootprintModelIsNeverLost) {
  HomographyWorkspace ws;
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> u(0, 60), o(0, 600);
  const Homography H = {2.5, 0.1, 200, -0.05, 2.4, 150, 1e-4, 2e-4, 1};
  PointCorrespondences m;
  for (int i = 0; i < 51; ++i) {
    const float x = u(rng), y = u(rng);
    if (i % 51 < 14) {
      const double w = H[6] * x + H[7] * y + H[8];
      m.Add(x, y, float((H[0] * x + H[1] * y + H[2]) / w), float((H[3] * x + H[4] * y + H[5]) / w));
    } else {
      m.Add(x, y, o(rng), o(rng));
    }
  }
  auto ex = MakeEx(2);
  for (uint64_t seed = 0; seed < 8; ++seed) {
    HomographyEstimate est;
    ASSERT_TRUE(EstimateHomography(m, {.threshold_px = 3.0, .seed = seed}, *ex, est, ws).ok());
    ASSERT_TRUE(est.found) << seed << " " << est.failure_reason;
    EXPECT_GE(est.inliers, 14) << seed;
  }
}

TEST(Homography, DegeneracyChecksRejectCollinearAndFlippedSamples) {
  using homography_internal::DegenerateSample;
  PointCorrespondences m;
  m.Add(0, 0, 0, 0), m.Add(10, 0, 10, 0), m.Add(10, 10, 10, 10), m.Add(0, 10, 0, 10);
  m.Add(5, 0, 5, 0);                         // on the edge 0-1
  m.Add(0, 0, 10, 10);                       // image 2 order flipped below
  EXPECT_FALSE(DegenerateSample(m, {0, 1, 2, 3}));
  EXPECT_TRUE(DegenerateSample(m, {0, 1, 4, 2}));
  PointCorrespondences mirror;  // x -> -x: orientation reversed
  for (int i = 0; i < 4; ++i) mirror.Add(m.x1[i], m.y1[i], -m.x2[i], m.y2[i]);
  EXPECT_TRUE(DegenerateSample(mirror, {0, 1, 2, 3}));
  // A 2 px square is a valid sample at any scale (the verdict is a ratio of lengths), and a
  // repeated point is degenerate.
  for (float f : {0.1f, 1.0f, 10.0f}) {
    PointCorrespondences tiny;
    tiny.Add(0, 0, 0, 0), tiny.Add(2 * f, 0, 2 * f, 0), tiny.Add(2 * f, 2 * f, 2 * f, 2 * f),
        tiny.Add(0, 2 * f, 0, 2 * f), tiny.Add(0, 0, 0, 0);
    EXPECT_FALSE(DegenerateSample(tiny, {0, 1, 2, 3})) << f;
    EXPECT_TRUE(DegenerateSample(tiny, {0, 1, 2, 4})) << f;
  }
}

TEST(Homography, FitIsExactOnNoiselessPoints) {
  const Homography H = TrueH();
  const PointCorrespondences m = Synthetic(50, 0.0, 0.0, 9, H);
  auto fit = FitHomography(m);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  auto err = MeanCornerErrorPx(*fit, H, 640, 480);
  ASSERT_TRUE(err.ok());
  EXPECT_LT(*err, 1e-2);
  EXPECT_FALSE(FitHomography(m, std::vector<uint8_t>(3, 1)).ok());  // wrong mask length
  std::vector<uint8_t> three(50, 0);
  three[0] = three[1] = three[2] = 1;
  EXPECT_FALSE(FitHomography(m, three).ok());  // fewer than 4 selected
  PointCorrespondences bad = m;
  bad.y1[4] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(FitHomography(bad).status().message().find("finite"), std::string::npos);
  bad = m;
  bad.x1.pop_back();
  EXPECT_NE(FitHomography(bad).status().message().find("same length"), std::string::npos);
  PointCorrespondences line;  // collinear in image 1: no homography
  for (int i = 0; i < 10; ++i) line.Add(float(i), float(2 * i), float(i * i), float(i));
  EXPECT_NE(FitHomography(line).status().message().find("degenerate"), std::string::npos);
}

TEST(Homography, MeanCornerError) {
  const Homography I = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const Homography T = {1, 0, 3, 0, 1, 4, 0, 0, 1};
  EXPECT_DOUBLE_EQ(*MeanCornerErrorPx(I, T, 100, 50), 5.0);
  EXPECT_DOUBLE_EQ(*MeanCornerErrorPx(T, T, 100, 50), 0.0);
  EXPECT_TRUE(std::isinf(*MeanCornerErrorPx(I, Homography{}, 10, 10)));
  EXPECT_FALSE(MeanCornerErrorPx(I, T, 0, 10).ok());
  EXPECT_FALSE(MeanCornerErrorPx(I, T, 10, -1).ok());
}

TEST(Homography, BadArgumentsNameTheParameter) {
  HomographyWorkspace ws;
  const PointCorrespondences good = Synthetic(20, 0.0, 0.0, 1, TrueH());
  auto ex = MakeEx(1);
  auto expect_bad = [&](const PointCorrespondences& m, const RansacOptions& o,
                        const std::string& part) {
    HomographyEstimate est;
    est.inliers = 77;
    const Status st = EstimateHomography(m, o, *ex, est, ws);
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << part;
    EXPECT_NE(st.message().find(part), std::string::npos) << st.message();
    HomographyEstimate r;
    EXPECT_EQ(ref::EstimateHomography(m, o, r).code(), StatusCode::kInvalidArgument) << part;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  expect_bad(good, {.threshold_px = 0}, "threshold_px");
  expect_bad(good, {.threshold_px = -1}, "threshold_px");
  expect_bad(good, {.threshold_px = nan}, "threshold_px");
  expect_bad(good, {.confidence = 1}, "confidence");
  expect_bad(good, {.confidence = 0}, "confidence");
  expect_bad(good, {.stage_hypotheses = 0}, "stage_hypotheses");
  expect_bad(good, {.stage_hypotheses = 70000}, "stage_hypotheses");
  expect_bad(good, {.max_stages = 0}, "max_stages");
  expect_bad(good, {.min_inliers = 3}, "min_inliers");
  PointCorrespondences ragged = good;
  ragged.y2.pop_back();
  expect_bad(ragged, {}, "same length");
  for (int which = 0; which < 4; ++which) {
    for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
      PointCorrespondences m = good;
      (which == 0 ? m.x1 : which == 1 ? m.y1 : which == 2 ? m.x2 : m.y2)[5] = bad;
      expect_bad(m, {}, "finite, correspondence 5");
    }
  }
  // Too few or identical points are no error: DegenerateInputIsFoundFalseWithAReasonNotAnError.
}

// A correspondence listed twice is one observation: scored once, an inlier with its first
// occurrence; the fast path and ref:: agree on it.
TEST(Homography, RepeatedCorrespondencesCountOnceAndShareTheMask) {
  using homography_internal::FirstOccurrences;
  PointCorrespondences m = Synthetic(80, 0.4, 0.5, 31, TrueH());
  for (int i : {3, 10, 3, 50}) m.Add(m.x1[i], m.y1[i], m.x2[i], m.y2[i]);
  std::vector<int> orig;
  EXPECT_EQ(FirstOccurrences(m, orig), 80);
  EXPECT_EQ(orig[80], 3);
  EXPECT_EQ(orig[81], 10);
  EXPECT_EQ(orig[82], 3);
  EXPECT_EQ(orig[83], 50);
  EXPECT_EQ(orig[3], 3);
  HomographyWorkspace ws;
  HomographyEstimate want, got;
  ASSERT_TRUE(ref::EstimateHomography(m, {.seed = 2}, want).ok());
  auto ex = MakeEx(2);
  ASSERT_TRUE(EstimateHomography(m, {.seed = 2}, *ex, got, ws).ok());
  ExpectSame(want, got, "repeats");
  ASSERT_TRUE(got.found);
  for (int k = 80; k < 84; ++k) EXPECT_EQ(got.inlier_mask[k], got.inlier_mask[orig[k]]) << k;
  int count = 0;
  for (uint8_t v : got.inlier_mask) count += v;
  EXPECT_EQ(count, got.inliers);
}

// The CMP homogr pairs (../shared/data/homogr): a model on every pair for seed 0 (the seeds
// 0-99 distribution is `parvis eval homography ../shared/data/homogr --seeds 100`).
TEST(Homography, HomogrPairsNeverLoseTheModel) {
  PARVIS_REQUIRE_SHARED_DATA();
  const std::string root = parvis::testing::SharedDataDir() + "/homogr/";
  auto ex = MakeEx(2);
  HomographyWorkspace ws;
  for (const char* pair :
       {"bostonlib", "bruggesquare", "brussels", "capitalregion", "city", "whiteboard"}) {
    auto data = ReadHomogrMatches(root + pair + "/matches.txt");
    ASSERT_TRUE(data.ok()) << data.status().message();
    HomographyEstimate est;
    ASSERT_TRUE(EstimateHomography(data->tentative, {.threshold_px = 3.0}, *ex, est, ws).ok());
    ASSERT_TRUE(est.found) << pair << ": " << est.failure_reason;
    EXPECT_FALSE(est.stage_cap_hit) << pair;
    auto err = MeanTransferErrorPx(est.H, data->validation);
    ASSERT_TRUE(err.ok());
    EXPECT_TRUE(std::isfinite(*err)) << pair;
  }
}

TEST(Homography, MeanTransferError) {
  PointCorrespondences p;
  p.Add(0, 0, 3, 4), p.Add(10, 10, 10, 10);
  const Homography I = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  EXPECT_DOUBLE_EQ(*MeanTransferErrorPx(I, p), 2.5);
  EXPECT_FALSE(MeanTransferErrorPx(I, PointCorrespondences{}).ok());
  EXPECT_TRUE(std::isinf(*MeanTransferErrorPx(Homography{}, p)));
}

}  // namespace
}  // namespace parvis
