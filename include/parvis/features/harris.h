// Harris corner detector (HCD_3x3 and HCD_5x5 of "Harris Corner Detector", ../shared/papers/001,
// Tables 1 and 2): Sobel gradients, the products Ix^2, IxIy, Iy^2 smoothed by a 3x3 or 5x5
// binomial (Gaussian) window, the response det(G) - k trace(G)^2, a threshold and
// non-maximum suppression; corners sorted by response. Contract and figures: docs/harris.md.
//
//   parvis::HarrisOptions opt{.window = 5, .max_corners = 1000};
//   parvis::HarrisWorkspace ws;                 // reused frame after frame
//   std::vector<parvis::HarrisCorner> corners;
//   PARVIS_RETURN_IF_ERROR(parvis::HarrisCorners(grey, opt, executor, corners, ws));
//
// Contract (I = grey level / 255, pixel (x, y), column x, row y):
//  - Borders: the image is extended by its nearest border pixel (coordinates clamped) for the
//    gradients, and the product images are extended the same way (clamped) for the window, so
//    the response is defined at every pixel. NMS windows are clipped to the image.
//  - Ix = Sobel_x(I) / 8, Iy = Sobel_y(I) / 8 (Sobel 3x3: [1 2 1]^T [-1 0 1] and its
//    transpose), i.e. a derivative per pixel.
//  - G = sum over the window of w(i) w(j) [Ix^2 IxIy; IxIy Iy^2] at (x + i, y + j), with the
//    binomial weights w = [1 2 1] / 4 (window 3) or [1 4 6 4 1] / 16 (window 5).
//  - response R = det(G) - k trace(G)^2.
//  - threshold tau = max(threshold, relative_threshold * max over the image of R); tau >= 0.
//  - (x, y) is a corner iff R(x, y) > tau and R(x, y) beats every other pixel q of the
//    (2 nms_radius + 1)^2 window (clipped to the image): R(x, y) > R(q) for q before (x, y) in
//    raster order (rows top to bottom, left to right), R(x, y) >= R(q) for q after it. So a
//    plateau of equal maxima gives its first pixel in raster order.
//  - corners sorted by response descending, ties by the reported y then x ascending; the first
//    max_corners of that order are kept (0 = all).
//  - subpixel: per axis, the vertex of the parabola through R at -1, 0, +1 (offset
//    (R(-1) - R(+1)) / (2 (R(-1) - 2 R(0) + R(+1))), clamped to [-0.5, 0.5]); 0 on an axis where
//    a neighbour is outside the image or the curvature is 0.
//  - arithmetic: Sobel values, products and window sums are exact integers (window sums
//    < 2^28); the response is computed from them in double precision in a fixed order, so the
//    fast path and ref:: agree bit for bit, for any SIMD target and worker count.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis {

struct HarrisOptions {
  int window = 3;                    // Gaussian (binomial) window: 3 (HCD_3x3) or 5 (HCD_5x5)
  double k = 0.04;                   // Harris constant, in [0, 0.25)
  double threshold = 0.0;            // absolute threshold on R, >= 0
  double relative_threshold = 0.01;  // fraction of the image's maximum R, in [0, 1]
  int nms_radius = 1;                // r: NMS window (2r + 1)^2, r in [1, 32]
  int max_corners = 0;               // 0 = all corners, else at most this many (>= 0)
  bool subpixel = false;             // parabola fit of R per axis
};

struct HarrisCorner {
  float x = 0, y = 0;     // pixel coordinates (integers unless subpixel)
  double response = 0;    // R at the integer pixel
};

struct HarrisStats {
  double max_response = 0;       // maximum R over the image
  double threshold = 0;          // tau actually applied
  int64_t above_threshold = 0;   // corners above tau (before max_corners)
};

// Per-worker line buffers and per-stripe candidate lists, reused from frame to frame.
// Move-only; one per concurrent caller.
class PARVIS_API HarrisWorkspace {
 public:
  HarrisWorkspace();
  ~HarrisWorkspace();
  HarrisWorkspace(HarrisWorkspace&&) noexcept;
  HarrisWorkspace& operator=(HarrisWorkspace&&) noexcept;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  friend Impl& WorkspaceImpl(HarrisWorkspace&);
};

// Fast path: one fused pass over fixed stripes of rows (Highway SIMD; gradients, products,
// window, response and NMS in per-worker line buffers, no full-image temporaries), parallel
// with the executor. image: grey, at least window x window. corners: replaced by the result.
// Identical to ref::HarrisCorners for any worker count and SIMD target.
// Not thread-safe for concurrent calls on one Executor or one workspace.
PARVIS_API Status HarrisCorners(ImageView<const uint8_t> image, const HarrisOptions& options,
                                Executor& executor, std::vector<HarrisCorner>& corners,
                                HarrisWorkspace& workspace, HarrisStats* stats = nullptr);
// The same with a temporary workspace.
PARVIS_API Status HarrisCorners(ImageView<const uint8_t> image, const HarrisOptions& options,
                                Executor& executor, std::vector<HarrisCorner>& corners,
                                HarrisStats* stats = nullptr);

// The response map R (same size as image) by the fast path; only window and k are used.
PARVIS_API Status HarrisResponse(ImageView<const uint8_t> image, const HarrisOptions& options,
                                 Executor& executor, ImageView<double> response);

// The checks HarrisCorners makes on options for an image of width x height.
PARVIS_API Status CheckHarrisOptions(const HarrisOptions& options, int width, int height);

namespace ref {
// Plain double-precision reference, single-threaded, written from the contract above.
PARVIS_API Status HarrisResponse(ImageView<const uint8_t> image, const HarrisOptions& options,
                                 ImageView<double> response);
PARVIS_API Status HarrisCorners(ImageView<const uint8_t> image, const HarrisOptions& options,
                                std::vector<HarrisCorner>& corners, HarrisStats* stats = nullptr);
}  // namespace ref

// Name of the Highway target HarrisCorners and HarrisResponse dispatch to on this CPU ("AVX3", "SVE2", "NEON", ...),
// as the run-time dispatch itself reports it: the best target that is both compiled into the
// kernel and supported by the CPU. Thread-safe.
PARVIS_API const char* HarrisSimdTarget();

}  // namespace parvis
