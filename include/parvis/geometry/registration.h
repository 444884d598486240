// Image registration front end: oriented binary features (ORB-like: Harris corners on an image
// pyramid, intensity-centroid orientation, a rotated BRIEF test pattern), brute-force Hamming
// matching with a ratio and a mutual test, then P-RANSAC (parvis/geometry/homography.h).
// Contract and figures: docs/homography.md.
//
//   parvis::RegistrationWorkspace ws;          // reused pair after pair
//   parvis::RegistrationResult r;
//   PARVIS_RETURN_IF_ERROR(parvis::RegisterImages(grey1, grey2, {}, executor, r, ws));
//   if (r.estimate.found) Use(r.estimate.H);   // image 1 pixels -> image 2, 0-based
//
// The pieces on their own (frame-to-frame registration keeps the previous frame's features):
//   parvis::FeatureWorkspace fws;  parvis::MatchWorkspace mws;  parvis::HomographyWorkspace hws;
//   PARVIS_RETURN_IF_ERROR(parvis::DetectFeatures(grey, {}, executor, features, fws));
//   PARVIS_RETURN_IF_ERROR(parvis::MatchFeatures(prev, features, {}, executor, matches, mws));
//
// Contract:
//  - Pyramid: level 0 is the image; level l (l < levels) is level l-1 resampled bilinearly to
//    round(width / scale_factor^l) x round(height / scale_factor^l) (pixel centres aligned:
//    x_{l-1} = (x_l + 0.5) * w_{l-1} / w_l - 0.5); levels smaller than 2 * 16 + 1 are skipped.
//  - Corners: HarrisCorners with FeatureOptions::harris (default HCD_5x5, k 0.04, NMS radius 2,
//    relative threshold 1e-3, subpixel) per level,
//    the strongest ones at least 16 pixels from the level's border; level l gets a share
//    max_features (1 - q) q^l / (1 - q^levels), q = 1 / scale_factor (ORB's distribution).
//  - Orientation: the angle of the intensity centroid of the disc of radius 15 around the
//    corner (Rosin's moments), on the unsmoothed level.
//  - Descriptor: 256 tests I(p) < I(q) on the level smoothed by the binomial
//    [1 6 15 20 15 6 1] / 64 (rows, then columns; clamped borders), the point pairs (p, q) of a
//    fixed pattern rotated by the orientation and rounded. The pattern is drawn once from a
//    seeded Gaussian (BRIEF's G II: sigma = 31 / 5, points clipped to the disc of radius 13).
//  - Keypoint coordinates (the sub-pixel corner) are in level-0 pixels:
//    x_0 = (x_l + 0.5) * w_0 / w_l - 0.5; orientation and descriptor use the nearest pixel.
//  - Matching: for each feature of image 1 its nearest (Hamming) feature of image 2, kept when
//    nearest < ratio * second nearest and (if mutual) it is also the nearest of image 1 to that
//    feature. Ties: the lowest index.
//  - Verification (RegisterImages only; EstimateHomography on given correspondences keeps its
//    own rule): P-RANSAC's model is accepted only when (a) image 1's outline maps to a bounded,
//    convex quadrilateral of image 1's orientation (w > 0 at every corner, so on all of image 1),
//    (b) inliers > alpha + beta * n_overlap (Brown & Lowe 2007, alpha 8, beta 0.3; n_overlap:
//    the matches whose image-1 point H maps into image 2, inliers always counted), and (c) the
//    inliers of neither image lie within a strip narrower than threshold_px. Otherwise
//    found = false, and `rejection` / `rejected_reason` say which rule failed, with the numbers.
//  - Deterministic: identical for any worker count.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"
#include "parvis/features/harris.h"
#include "parvis/geometry/homography.h"

namespace parvis {

struct FeatureOptions {
  int max_features = 2000;     // total over the levels, [1, 100000]
  int levels = 8;              // pyramid levels, [1, 16]
  double scale_factor = 1.2;   // ratio of consecutive level sizes, (1, 2]
  // The corner detector run on every level (CheckHarrisOptions for a 33 x 33 level). Its
  // max_corners caps the corners before the border and per-level share rules: keep 0 (all).
  HarrisOptions harris{.window = 5, .k = 0.04, .threshold = 0, .relative_threshold = 1e-3,
                       .nms_radius = 2, .max_corners = 0, .subpixel = true};
};

struct Keypoint {
  float x = 0, y = 0;      // level-0 pixels
  float angle_rad = 0;     // orientation, (-pi, pi]
  double response = 0;     // Harris response on its level
  int level = 0;
};

using BinaryDescriptor = std::array<uint64_t, 4>;  // 256 bits

struct Features {
  std::vector<Keypoint> keypoints;
  std::vector<BinaryDescriptor> descriptors;  // one per keypoint
};

struct FeatureStats {
  int levels = 0;          // pyramid levels used (levels under 33 x 33 are skipped)
  int64_t corners = 0;     // Harris corners found over the levels, before the per-level share
  int keypoints = 0;       // features kept (= features.keypoints.size())
};

// The pyramid levels, the smoothed level and its row sums, the Harris workspace and the corner
// lists, reused from call to call: no allocation once the image size stops growing (a
// smaller image uses sub-views of the buffers). Move-only; one per concurrent caller.
class PARVIS_API FeatureWorkspace {
 public:
  FeatureWorkspace();
  ~FeatureWorkspace();
  FeatureWorkspace(FeatureWorkspace&&) noexcept;
  FeatureWorkspace& operator=(FeatureWorkspace&&) noexcept;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  friend Impl& WorkspaceImpl(FeatureWorkspace&);
};

// The checks DetectFeatures makes on options (InvalidArgument naming the option).
PARVIS_API Status CheckFeatureOptions(const FeatureOptions& options);

// image: grey, at least 33 x 33. `features` is replaced. InvalidArgument on bad options or a
// smaller image. Identical for any worker count and for a fresh or a reused workspace. Not
// thread-safe for concurrent calls on one Executor or one workspace.
PARVIS_API Status DetectFeatures(ImageView<const uint8_t> image, const FeatureOptions& options,
                                 Executor& executor, Features& features,
                                 FeatureWorkspace& workspace, FeatureStats* stats = nullptr);

struct MatchOptions {
  double ratio = 0.8;   // Lowe's ratio test, in (0, 1]; 1 = off
  // Keep only mutual nearest neighbours. Off by default: the ratio test alone is the rule of
  // the OpenCV baseline (ORB + ratio 0.8), and on the Oxford pairs it keeps ~25 % more
  // matches, most of them inliers (docs/homography.md).
  bool mutual = false;
};

struct FeatureMatch {
  int index1 = 0, index2 = 0;  // into features1 / features2
  int distance = 0;            // Hamming, bits
};

struct MatchStats {
  int queries = 0;          // features of image 1 looked up
  int ratio_rejected = 0;   // dropped by the ratio test
  int mutual_rejected = 0;  // dropped by the mutual test (after the ratio test)
};

// The nearest-neighbour tables of both directions, reused from call to call (no allocation
// once the feature counts stop growing). Move-only; one per concurrent caller.
class PARVIS_API MatchWorkspace {
 public:
  MatchWorkspace();
  ~MatchWorkspace();
  MatchWorkspace(MatchWorkspace&&) noexcept;
  MatchWorkspace& operator=(MatchWorkspace&&) noexcept;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  friend Impl& WorkspaceImpl(MatchWorkspace&);
};

// The checks MatchFeatures makes on options (InvalidArgument naming the option).
PARVIS_API Status CheckMatchOptions(const MatchOptions& options);

// `matches` is replaced, sorted by index1. InvalidArgument on bad options or features whose
// keypoint and descriptor counts differ. Identical for any worker count. Not thread-safe for
// concurrent calls on one Executor or one workspace.
PARVIS_API Status MatchFeatures(const Features& features1, const Features& features2,
                                const MatchOptions& options, Executor& executor,
                                std::vector<FeatureMatch>& matches, MatchWorkspace& workspace,
                                MatchStats* stats = nullptr);

// When a registration's model is believed (docs/homography.md, "Verification"). Why a rule
// beyond min_inliers: a pyramid finds one corner at several levels, and those copies often match
// one feature of the other image, so P-RANSAC's minimal sample of 4 distinct points plus their
// copies scored 8-10 "inliers" of ~55 matches on unrelated images, with a matrix that sends half
// of image 1 through infinity. A fixed inlier count cannot tell that from a real small overlap;
// the count relative to the matches, and the geometry of the answer, can.
struct VerificationOptions {
  // Brown & Lowe, "Automatic Panoramic Image Stitching using Invariant Features", IJCV 74(1),
  // 2007, section 3.2 (image match verification): accept iff n_i > alpha + beta * n_f, with n_i
  // the inliers and n_f "the total number of features in the area of overlap"; the Bayes
  // decision between binomial inlier counts with p = 0.6 for a correct image match and 0.1 for
  // a false one, prior 1e-6, p_min 0.999 (alpha = 20.72 / 2.603 = 7.96, beta = 0.811 / 2.603 =
  // 0.31, rounded by them to 8 and 0.3). n_f here: the matches whose image-1 point H maps into
  // image 2 (w > 0, inside [0, w2 - 1] x [0, h2 - 1]), plus any inlier outside. Matches outside
  // the overlap cannot be inliers of any H, so counting them (OpenCV's stitching,
  // BestOf2NearestMatcher, counts every match) would refuse true pairs of small overlap.
  double alpha = 8.0;  // >= 0, finite
  double beta = 0.3;   // [0, 1]
  // The outline and inlier-spread checks ((a) and (c) of the contract at the top).
  bool check_geometry = true;
};

struct RegistrationOptions {
  FeatureOptions features;
  MatchOptions matching;
  // min_inliers 8: a pyramid's duplicate corners give small garbage consensus (see above).
  RansacOptions ransac{.min_inliers = 8};
  VerificationOptions verification;
};

// Why RegisterImages answered found = false (kNone when it found a homography).
enum class RegistrationRejection : uint8_t {
  kNone = 0,
  kTooFewMatches,   // fewer than 4 matches, or the matches of one image all at one point
                    // (HomographyFailure kTooFewCorrespondences, kIdenticalPoints)
  kNoConsensus,     // EstimateHomography found no model (kNoConsensus, kDegenerateSamples)
  kInlierCount,     // inliers <= alpha + beta * matches in the overlap (Brown & Lowe)
  kOutline,         // image 1's outline maps through infinity, folded, or mirrored
  kInliersOnALine,  // the inliers of one image lie within a strip narrower than threshold_px
};

// "none", "too_few_matches", "no_consensus", "inlier_count", "outline", "inliers_on_a_line".
PARVIS_API const char* RegistrationRejectionName(RegistrationRejection rejection);

struct RegistrationResult {
  // estimate.found false: no homography (see rejection; estimate.failure is kNone when the
  // verification refused P-RANSAC's model).
  HomographyEstimate estimate;
  int features1 = 0, features2 = 0, matches = 0;
  // Inliers of P-RANSAC's model before verification (0 when it found none); estimate.inliers
  // is 0 when the model was rejected.
  int model_inliers = 0;
  int overlap_matches = 0;  // n_f of the count rule (0 when there was no model)
  RegistrationRejection rejection = RegistrationRejection::kNone;
  std::string rejected_reason;  // empty iff estimate.found; else the rule and the numbers
  double detect_ms = 0, match_ms = 0, ransac_ms = 0;
};

// Everything RegisterImages needs from call to call: a FeatureWorkspace (shared by both
// images), the features of both images, a MatchWorkspace, the matches and correspondences and a
// HomographyWorkspace. No allocation once the image sizes and feature counts stop growing
// (the result's strings and mask aside). Move-only; one per concurrent caller.
class PARVIS_API RegistrationWorkspace {
 public:
  RegistrationWorkspace();
  ~RegistrationWorkspace();
  RegistrationWorkspace(RegistrationWorkspace&&) noexcept;
  RegistrationWorkspace& operator=(RegistrationWorkspace&&) noexcept;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  friend Impl& WorkspaceImpl(RegistrationWorkspace&);
};

// The checks RegisterImages makes on options: CheckFeatureOptions, the matching ratio,
// CheckRansacOptions and the verification options (InvalidArgument naming the option).
PARVIS_API Status CheckRegistrationOptions(const RegistrationOptions& options);

// Features of both images, matching, P-RANSAC on the matches, verification. Valid images with
// no believable homography (fewer than 4 matches, no consensus, a model the verification
// refuses) are not an error: the result says found = false and why. InvalidArgument on bad
// options (naming the option) or images under 33 x 33. `result` is the stats struct too
// (counts and times). Identical for any worker count and for a fresh or a reused workspace.
PARVIS_API Status RegisterImages(ImageView<const uint8_t> image1, ImageView<const uint8_t> image2,
                                 const RegistrationOptions& options, Executor& executor,
                                 RegistrationResult& result, RegistrationWorkspace& workspace);

// The verification step of RegisterImages on its own, for callers that match features
// themselves (frame-to-frame registration): `estimate` from EstimateHomography on `matches`
// (estimate.found true, inlier_mask of matches.size()), image 1 of width1 x height1 and image 2
// of width2 x height2 (each >= 2), threshold_px the RANSAC threshold used. `rejection` gets
// kNone or the first failed rule of (a) outline, (b) count, (c) spread; `reason` the
// explanation (empty for kNone); `overlap_matches` (if not null) n_f of rule (b).
// InvalidArgument on bad options or arguments; the estimate is not modified.
PARVIS_API Status VerifyRegistration(const PointCorrespondences& matches,
                                     const HomographyEstimate& estimate, int width1, int height1,
                                     int width2, int height2, double threshold_px,
                                     const VerificationOptions& options,
                                     RegistrationRejection& rejection, std::string& reason,
                                     int* overlap_matches = nullptr);

}  // namespace parvis
