// SSD block-matching stereo: the fast, lower-accuracy stereo family of "SSD-Based Stereo
// Vision" (../shared/papers/001, Tables 3 and 4): plain SSD, SSD with 5 windows (Hirschmueller,
// Innocent, Garibaldi, "Real-time correlation-based stereo vision with reduced border errors",
// IJCV 2002) and SSD with a left-right check. Pick it for the highest frame rate; pick
// StereoCvf (cvf.h) for accuracy.
//
//   parvis::SsdOptions opt{.num_disparities = 64, .window = 9, .multi_window = true};
//   parvis::SsdWorkspace ws;                                    // reused frame after frame
//   auto disp = parvis::Image<float>::Create(left.width(), left.height());
//   PARVIS_RETURN_IF_ERROR(parvis::StereoSsd(left, right, opt, executor, disp->view(), ws));
//
// Contract (grey levels 0..255; left view is the reference, a left pixel x matches the right
// pixel x - d; r = (window - 1) / 2):
//  - S(x, y, d) = sum over dy, dx in [-r, r] of (L(x + dx, y + dy) - R(x + dx - d, y + dy))^2,
//    where a window pixel outside an image takes the nearest border pixel of that image
//    (coordinates clamped separately in each image), as in ref::BlockMatch. S is also defined
//    for window centres outside the image (the multi-window corners use it).
//  - candidates d = 0 .. min(num_disparities - 1, x): a right pixel x - d outside the image is
//    never a candidate, so near the left border the search shrinks.
//  - cost C = S (plain) or, with multi_window, C = S(x, y) + the two smallest of the four
//    corner windows S(x - r, y - r), S(x + r, y - r), S(x - r, y + r), S(x + r, y + r): each
//    corner window is displaced diagonally by r in x and y, so it overlaps the centre window in
//    one (r + 1) x (r + 1) quadrant and has the pixel (x, y) at its inner corner.
//  - winner-takes-all; ties go to the smaller d. Disparities are integers, stored as float.
//  - lr_check: the right view's disparity d_R(x_r) = argmin over d = 0 .. min(D - 1,
//    w - 1 - x_r) of the same cost with the roles of the images swapped (which equals the left
//    cost at x_r + d, since clamping is per image); left x is consistent iff
//    d_R(x - d_L(x)) == d_L(x). An inconsistent pixel gets, with fill, the background
//    disparity: the lower of the nearest consistent disparities to its left and right on its
//    row (the one that exists if only one does; 0 if none); without fill it is NaN.
//  - arithmetic: 32-bit unsigned integers; exact for every valid window (docs/stereo-ssd.md).
// Bit-identical to ref::StereoSsd for every option, SIMD target and worker count.
#pragma once

#include <cstdint>
#include <memory>

#include "parvis/core/executor.h"
#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis {

struct SsdOptions {
  int num_disparities = 64;   // D: disparities 0..D-1; 1 <= D < width, D <= 1024
  int window = 9;             // w: odd, 3..31, w <= width and w <= height
  bool multi_window = false;  // SSD_MW5: centre window + the best two of four corner windows
  bool lr_check = false;      // SSD_LR: left-right consistency check of both views' maps
  bool fill = true;           // with lr_check: background fill (true) or NaN (false)
};

struct SsdStats {
  int64_t inconsistent_pixels = 0;  // left pixels that failed the left-right check (lr_check)
};

// Buffers reused from frame to frame (padded rows, per-worker running sums, disparity
// planes), so a frame loop does not allocate once the image size, D and window are fixed.
// Move-only; one per concurrent caller.
class PARVIS_API SsdWorkspace {
 public:
  SsdWorkspace();
  ~SsdWorkspace();
  SsdWorkspace(SsdWorkspace&&) noexcept;
  SsdWorkspace& operator=(SsdWorkspace&&) noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  friend Status StereoSsd(ImageView<const uint8_t>, ImageView<const uint8_t>, const SsdOptions&,
                          Executor&, ImageView<float>, SsdWorkspace&, SsdStats*,
                          ImageView<float>);
};

// Fast path: Highway SIMD (disparities in vector lanes), parallel over fixed stripes of rows
// with the executor; per pixel-disparity cost independent of the window size (running sums).
// left, right: grey, same size, at least window x window. disparity: same size; every pixel is
// written (NaN only for inconsistent pixels with lr_check and !fill). right_disparity: optional
// (empty view = not wanted); with lr_check and the same size, receives the right view's raw
// winner-takes-all map (integers as float). Results are identical for any worker count.
// Not thread-safe for concurrent calls on one Executor or one workspace.
PARVIS_API Status StereoSsd(ImageView<const uint8_t> left, ImageView<const uint8_t> right,
                            const SsdOptions& options, Executor& executor,
                            ImageView<float> disparity, SsdWorkspace& workspace,
                            SsdStats* stats = nullptr,
                            ImageView<float> right_disparity = ImageView<float>());
// The same with a temporary workspace (allocates every call).
PARVIS_API Status StereoSsd(ImageView<const uint8_t> left, ImageView<const uint8_t> right,
                            const SsdOptions& options, Executor& executor,
                            ImageView<float> disparity, SsdStats* stats = nullptr);

// Checks options against an image of width x height; the same checks StereoSsd makes.
PARVIS_API Status CheckSsdOptions(const SsdOptions& options, int width, int height);

namespace ref {
// Plain scalar reference: every window summed directly (O(W H D w^2)), 64-bit sums,
// single-threaded; the oracle StereoSsd is tested against bit for bit. Same arguments and
// checks as parvis::StereoSsd.
PARVIS_API Status StereoSsd(ImageView<const uint8_t> left, ImageView<const uint8_t> right,
                            const SsdOptions& options, ImageView<float> disparity,
                            SsdStats* stats = nullptr,
                            ImageView<float> right_disparity = ImageView<float>());
}  // namespace ref

// Name of the Highway target StereoSsd dispatch to on this CPU ("AVX3", "SVE2", "NEON", ...),
// as the run-time dispatch itself reports it: the best target that is both compiled into the
// kernel and supported by the CPU. Thread-safe.
PARVIS_API const char* SsdSimdTarget();

}  // namespace parvis
