// Repeatability of corners under a known homography (Schmid, Mohr, Bauckhage, "Evaluation of
// interest point detectors", IJCV 2000; the Oxford "Affine Covariant Regions" protocol of
// Mikolajczyk et al. 2005), and the reader of the Oxford homography files. In geometry (not
// features) because it needs parvis::Homography; features stays free of geometry.
//
//   auto H = parvis::ReadHomography("../shared/data/oxford/boat/H1to3p");   // img1 -> img3
//   auto rep = parvis::CornerRepeatability({.corners = c1, .width = w1, .height = h1},
//                                          {.corners = c3, .width = w3, .height = h3}, *H,
//                                          {.tolerance_px = 1.5});
//   std::printf("%.3f\n", rep->repeatability);
#pragma once

#include <span>
#include <string>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/features/harris.h"
#include "parvis/geometry/homography.h"  // parvis::Homography

namespace parvis {

// Reads 9 numbers (whitespace separated) from a text file (ReadFileBounded, at most 64 KiB).
// NotFound; InvalidArgument when the path is not a regular file or too large; DataLoss naming
// the path when there are not exactly 9 finite numbers (a bad token is quoted, cut at 64 bytes)
// or H[8] is 0.
PARVIS_API Result<Homography> ReadHomography(const std::string& path);

// The corners of one image and its size (width, height >= 1). A non-owning view: the corners
// must outlive the call.
struct CornerImage {
  std::span<const HarrisCorner> corners;
  int width = 0, height = 0;
};

struct RepeatabilityOptions {
  double tolerance_px = 1.5;  // match radius (Euclidean), pixels, finite and > 0
};

struct Repeatability {
  int visible = 0;           // corners of image 1 whose projection H x lies inside image N
  int repeated = 0;          // of those, the ones within tolerance_px of a corner of image N
  double repeatability = 0;  // repeated / visible (0 when visible == 0)
};

// The checks CornerRepeatability makes on options (InvalidArgument naming the option).
PARVIS_API Status CheckRepeatabilityOptions(const RepeatabilityOptions& options);

// Share of the corners of image 1 (image1.width/height used only to check the inputs) that land
// within tolerance_px of a corner of image N under H, among those whose projection is inside
// image N ([0, width - 1] x [0, height - 1]). InvalidArgument for sizes < 1 or bad options.
// Thread-safe (reentrant).
PARVIS_API Result<Repeatability> CornerRepeatability(const CornerImage& image1,
                                                     const CornerImage& image_n,
                                                     const Homography& h,
                                                     const RepeatabilityOptions& options = {});

}  // namespace parvis
