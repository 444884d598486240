// Repeatability of corners under a known homography (Schmid, Mohr, Bauckhage, "Evaluation of
// interest point detectors", IJCV 2000; the Oxford "Affine Covariant Regions" protocol of
// Mikolajczyk et al. 2005), and the reader of the Oxford homography files.
//
//   auto H = parvis::ReadHomography("../shared/data/oxford/boat/H1to3p");   // img1 -> img3
//   auto rep = parvis::CornerRepeatability(c1, w1, h1, c3, w3, h3, *H);
//   std::printf("%.3f\n", rep->repeatability);
#pragma once

#include <array>
#include <string>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/features/harris.h"

namespace parvis {

// Row-major 3x3 matrix mapping pixel coordinates of image 1 to image N: x_N ~ H x_1
// (0-based pixel coordinates, docs/harris.md).
using Homography = std::array<double, 9>;

// Reads 9 numbers (whitespace separated) from a text file (ReadFileBounded, at most 64 KiB).
// NotFound; InvalidArgument when the path is not a regular file or too large; DataLoss naming
// the path when there are not exactly 9 finite numbers (a bad token is quoted, cut at 64 bytes)
// or H[8] is 0.
PARVIS_API Result<Homography> ReadHomography(const std::string& path);

struct Repeatability {
  int visible = 0;           // corners of image 1 whose projection H x lies inside image N
  int repeated = 0;          // of those, the ones within tolerance_px of a corner of image N
  double repeatability = 0;  // repeated / visible (0 when visible == 0)
};

// Share of the corners of image 1 (size w1 x h1; w1, h1 used only to check the inputs) that land
// within tolerance_px (Euclidean) of a corner of image N (wn x hn) under H, among those whose
// projection is inside image N ([0, wn - 1] x [0, hn - 1]). tolerance_px > 0; sizes >= 1.
PARVIS_API Result<Repeatability> CornerRepeatability(const std::vector<HarrisCorner>& corners1,
                                                     int w1, int h1,
                                                     const std::vector<HarrisCorner>& corners_n,
                                                     int wn, int hn, const Homography& h,
                                                     double tolerance_px = 1.5);

}  // namespace parvis
