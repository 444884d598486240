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

// The state of the local optimisation's stream after stage `stage`: depends on (seed, stage).
uint64_t LoStream(uint64_t seed, int stage);

// Draws 4 distinct indices from hypothesis k's stream. False: the sample is degenerate (the
// hypothesis is counted and has no model; no redraw, so the confidence formula counts draws).
// Redrawing up to 16 times cost ~300 ns per hypothesis with 50 % outliers (most rejected draws
// are orientation-inconsistent outlier samples) and found the same models.
bool DrawSample(const PointCorrespondences& m, uint64_t seed, int64_t k, std::array<int, 4>& idx);

// Degenerate: a collinear (or repeated) triple in either image, or a triple whose orientation
// differs between the images (a homography of a plane seen from its front side keeps it).
// Collinear: the sine of the angle at the first vertex below 1e-3 (the DLT is near-singular).
// Both tests are ratios of lengths, so they do not depend on the image scale: scaling both
// point sets by any factor keeps every sample's verdict. (A triangle-height test in pixels,
// "lower than the inlier threshold", used to stand here: on small-footprint or zoomed views it
// rejected most all-inlier samples and, on a 51-match pair with 14 inliers, left the best
// consensus to a wrong model whose refit was then refused: the lost models of issue 21.)
bool DegenerateSample(const PointCorrespondences& m, const std::array<int, 4>& idx);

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

// Model quality: MSAC (Torr & Zisserman, "MLESAC", CVIU 2000: the truncated quadratic cost
// sum min(e2, t2)), so that the model selection does not hinge on the 0/1 cut of one threshold:
// of two models with the same inliers, the one closer to them wins. As an integer, so that its
// sum does not depend on the order of the additions (SIMD lanes, targets): every inlier
// (e2 < t2, the contract's test) gains kMsacLevels - trunc(e2 * MsacScale(t2)), in single
// precision; outliers gain 0. Maximising the gain minimises the MSAC cost up to t2 / kMsacLevels.
// A lane accumulates at most kMsacFlushVectors vectors between flushes into 64 bits
// (2^14 * 2^16 = 2^30 < 2^31). (A sigma-consensus score as MAGSAC++'s, CVPR 2020, was tried and
// dropped: commit message of the change.)
inline constexpr int kMsacLevels = 1 << 16;
inline constexpr int kMsacFlushVectors = 1 << 14;
inline float MsacScale(float threshold2) { return static_cast<float>(kMsacLevels) / threshold2; }

struct ModelScore {
  int inliers = 0;
  int64_t gain = 0;  // MSAC gain (above); the model selection compares it
};

// Scores H at the squared threshold t2 (the contract's test) over the first occurrences
// (FirstOccurrences): inliers and gain, and the mask when mask != nullptr (resized to n; 1 where
// e2 < mask_t2, 0 for a repeated correspondence; mask_t2 = t2 gives the inliers). One pass gives
// the gain at t2 and the inliers at another threshold: the local optimisation's least-squares
// step scores its fit and selects the next step's points (at a wider threshold) at once. The fast
// path scores in SIMD, ref:: in a loop; both give the same numbers bit for bit.
using ScoreFn = std::function<ModelScore(const Homography& H, float t2, std::vector<uint8_t>* mask,
                                         float mask_t2)>;

// Preemptive verification (Nistér, "Preemptive RANSAC for live structure and motion
// estimation", ICCV 2003, in its breadth-first form): with at least kPreemptMinDistinct distinct
// correspondences, every hypothesis of a stage is first scored on the same kPreemptPoints of them
// (PreemptSubset), and only those that PassPreempt against the best count there (of the stage's
// hypotheses and of the best model so far) go on to the full scoring; the others cannot become
// the best. Decided after the whole stage's subset
// scores, so the result does not depend on the worker count. The full scoring of the ~1/16 of
// hypotheses that survive with 50 % outliers is what a stage of 1024 points then costs.
inline constexpr int kPreemptPoints = 128;
inline constexpr int64_t kPreemptMinDistinct = 4 * kPreemptPoints;

// kPreemptPoints distinct first occurrences (orig[i] == i), uniformly drawn from a stream of
// `seed`, in draw order; empty when n_distinct < kPreemptMinDistinct. `pool` is scratch
// (reused from call to call by the fast path's workspace).
void PreemptSubset(const std::vector<int>& orig, int64_t n_distinct, uint64_t seed,
                   std::vector<int>& pool, std::vector<int>& subset);

// A hypothesis with `inliers` on the subset is fully scored when it is within 4 sqrt(best) of the
// best subset count `best` (the stage's and the best model's so far): sqrt(best) bounds the
// binomial standard deviation sqrt(P e (1 - e)) of a model with inlier ratio e ~ best / P, so a
// model as good as the best is dropped only by a 4-sigma fluctuation (integer test: the same
// verdict everywhere).
inline bool PassPreempt(int inliers, int best) {
  const int64_t gap = static_cast<int64_t>(best) - inliers;
  return gap <= 0 || gap * gap <= 16 * static_cast<int64_t>(best);
}

// Local optimisation of a new best-so-far model (LO-RANSAC: Chum, Matas, Kittler, DAGM 2003;
// the fixed version LO+ of Lebeda, Matas, Chum, BMVC 2012), run serially between stages, so its
// result does not depend on the worker count: iterative least squares from `H` (the inliers
// re-selected at a shrinking threshold, i.e. 0/1 re-weighting, at most 7 m of them per fit),
// then an inner RANSAC of kLoInnerIterations non-minimal samples of its inliers, and the same
// iteration from the best of them. Repeated correspondences are left out by `score`'s masks.
// `rng_state` seeds the inner samples (a function of the seed and the stage). Replaces H and s when
// a model with a higher gain is found.
void LocalOptimise(const PointCorrespondences& m, double threshold_px, uint64_t rng_state,
                   const ScoreFn& score, Homography& H, ModelScore& s);

// orig[i] = the first correspondence with exactly the coordinates (x1, y1, x2, y2) of i (i itself
// when it is the first). A correspondence listed twice (a detector's keypoint at two
// orientations or pyramid levels, matched twice: SIFT assigns several orientations to one
// location, Lowe IJCV 2004 section 5) is one observation: the scoring, the local optimisation and
// the refinement count it once; the final mask marks it as its first occurrence. Returns the
// number of distinct correspondences.
int64_t FirstOccurrences(const PointCorrespondences& m, std::vector<int>& orig);

// After the stages: least squares on all inliers of `best`, optional Levenberg-Marquardt
// refinement on them (each kept only if it raises the gain), then fills H, found, inliers,
// inlier_mask of `est`. `best` has passed the sample tests, so a model is always returned when
// s.inliers >= min_inliers.
void Finish(const PointCorrespondences& m, const std::vector<int>& orig, const RansacOptions& o,
            const Homography& best, const ScoreFn& score, HomographyEstimate& est);

// Normalised DLT (Hartley normalisation; h33 = 1 in normalised coordinates) on the
// correspondences sel (at least 4). False when degenerate.
bool Dlt(const PointCorrespondences& m, const std::vector<int>& sel, Homography& H);

// Valid input with no homography to find: fewer than 4 correspondences, or the points of one
// image all identical. True: `est` gets that failure and its reason (found stays false).
bool DegenerateInput(const PointCorrespondences& m, HomographyEstimate& est);

// Sets est.failure = kNoConsensus (best hypothesis below min_inliers) or kDegenerateSamples
// (no hypothesis had a non-degenerate sample) and its reason.
void NoConsensus(const RansacOptions& o, int64_t n, HomographyEstimate& est);

// True when the stages stopped at max_stages before the confidence was reached.
bool HitStageCap(int64_t inliers, int64_t n, const RansacOptions& o, int stages);

}  // namespace parvis::homography_internal
