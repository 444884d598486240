// Pieces the fast path (homography.cc) and the reference (homography_ref.cc) share: the random
// stream per hypothesis, the sample draw with its degeneracy checks, the 4-point solver, the
// termination rule and the refit/refinement after the stages. Scoring is not shared: the fast
// path scores in SIMD (homography-inl.h), ref:: with a plain loop.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "parvis/geometry/homography.h"

namespace parvis::homography_internal {

// splitmix64 (Steele, Lea, Flood, "Fast splittable pseudorandom number generators", 2014):
// one 64-bit state, so seeding from (seed, hypothesis index) is a couple of multiplies.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t state) : s_(state) {}
  uint64_t Next() {
    uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, n), n < 2^32 (multiply-shift; bias < n / 2^32).
  uint32_t Below(uint32_t n) { return static_cast<uint32_t>(((Next() >> 32) * n) >> 32); }

 private:
  uint64_t s_;
};

// The stream of hypothesis k: depends on (seed, k) only.
SplitMix64 HypothesisStream(uint64_t seed, int64_t k);

// Draws 4 distinct indices from hypothesis k's stream. False: the sample is degenerate (the
// hypothesis is counted and has no model; no redraw, so the confidence formula counts draws).
// Redrawing up to 16 times cost ~300 ns per hypothesis with 50 % outliers (most rejected draws
// are orientation-inconsistent outlier samples) and found the same models.
bool DrawSample(const PointCorrespondences& m, uint64_t seed, int64_t k, double min_height_px,
                std::array<int, 4>& idx);

// Degenerate: a collinear (or repeated) triple in either image, or a triple whose orientation
// differs between the images (a homography of a plane seen from its front side keeps it).
// Collinear: the sine of the angle at the first vertex below 1e-3 (the DLT is near-singular),
// or a triangle height (a vertex's distance from the line through the other two, over the
// longest side) below min_height_px: points closer to a line than the inlier threshold cannot
// tell a homography from its neighbours within the noise the threshold allows. That also
// rejects samples of near-coincident points (e.g. one corner found at two pyramid levels and
// matched twice), whose "homography" fits nothing but them.
bool DegenerateSample(const PointCorrespondences& m, const std::array<int, 4>& idx,
                      double min_height_px);

// The homography of 4 correspondences (exact; the basis-map construction, which is the 4-point
// DLT solved in closed form). False when the result is not finite or zero.
bool SolveMinimal(const PointCorrespondences& m, const std::array<int, 4>& idx, Homography& H);

// H scaled to H[8] = 1 (Frobenius norm 1 when |H[8]| is tiny); false if not finite or zero.
bool NormaliseH(Homography& H);

// The single-precision coefficients the scoring uses.
std::array<float, 9> ToFloatModel(const Homography& H);

// ceil(log(1 - confidence) / log(1 - w^4) / M) clamped to [1, max_stages], w = inliers / n.
int StagesNeeded(int64_t inliers, int64_t n, double confidence, int stage_hypotheses,
                 int max_stages);

// Scores H: inlier count, and the mask when mask != nullptr (resized to n).
using ScoreFn = std::function<int(const Homography& H, std::vector<uint8_t>* mask)>;

// After the stages: least-squares refit on the inliers of `best` (once more when the inlier set
// changed), optional Gauss-Newton refinement, final scoring; fills H, found,
// inliers, inlier_mask of `est` (failure kDegenerateRefit when the refit is refused).
void Finish(const PointCorrespondences& m, const RansacOptions& o, const Homography& best,
            const ScoreFn& score, HomographyEstimate& est);

// Valid input with no homography to find: fewer than 4 correspondences, or the points of one
// image all identical. True: `est` gets that failure and its reason (found stays false).
bool DegenerateInput(const PointCorrespondences& m, HomographyEstimate& est);

// Sets est.failure = kNoConsensus and its reason (best hypothesis below min_inliers).
void NoConsensus(const RansacOptions& o, int64_t n, HomographyEstimate& est);

}  // namespace parvis::homography_internal
