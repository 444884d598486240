// Image registration front end: oriented binary features (ORB-like: Harris corners on an image
// pyramid, intensity-centroid orientation, a rotated BRIEF test pattern), brute-force Hamming
// matching with a ratio and a mutual test, then P-RANSAC (parvis/geometry/homography.h).
// Contract and figures: docs/homography.md.
//
//   parvis::RegistrationResult r;
//   PARVIS_RETURN_IF_ERROR(parvis::RegisterImages(grey1, grey2, {}, executor, r));
//   if (r.estimate.found) Use(r.estimate.H);   // image 1 pixels -> image 2, 0-based
//
// Contract:
//  - Pyramid: level 0 is the image; level l (l < levels) is level l-1 resampled bilinearly to
//    round(width / scale_factor^l) x round(height / scale_factor^l) (pixel centres aligned:
//    x_{l-1} = (x_l + 0.5) * w_{l-1} / w_l - 0.5); levels smaller than 2 * 16 + 1 are skipped.
//  - Corners: HarrisCorners (HCD_5x5, k 0.04, NMS radius 2, relative threshold 1e-3, subpixel)
//    per level,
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
//  - Deterministic: identical for any worker count.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"
#include "parvis/geometry/homography.h"

namespace parvis {

struct FeatureOptions {
  int max_features = 2000;     // total over the levels, [1, 100000]
  int levels = 8;              // pyramid levels, [1, 16]
  double scale_factor = 1.2;   // ratio of consecutive level sizes, (1, 2]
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

// image: grey, at least 33 x 33. `features` is replaced. InvalidArgument on bad options.
PARVIS_API Status DetectFeatures(ImageView<const uint8_t> image, const FeatureOptions& options,
                                 Executor& executor, Features& features);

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

// `matches` is replaced, sorted by index1.
PARVIS_API Status MatchFeatures(const Features& features1, const Features& features2,
                                const MatchOptions& options, Executor& executor,
                                std::vector<FeatureMatch>& matches);

struct RegistrationOptions {
  FeatureOptions features;
  MatchOptions matching;
  RansacOptions ransac;
};

struct RegistrationResult {
  HomographyEstimate estimate;  // estimate.found false: no consensus
  int features1 = 0, features2 = 0, matches = 0;
  double detect_ms = 0, match_ms = 0, ransac_ms = 0;
};

// Features of both images, matching, P-RANSAC on the matches. Fewer than 4 matches is not an
// error: the result says found = false.
PARVIS_API Status RegisterImages(ImageView<const uint8_t> image1, ImageView<const uint8_t> image2,
                                 const RegistrationOptions& options, Executor& executor,
                                 RegistrationResult& result);

}  // namespace parvis
