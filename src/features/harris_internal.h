// Pieces shared by the Harris fast path (harris.cc, harris-inl.h) and the reference.
#pragma once

#include <cstddef>
#include <cstdint>

namespace parvis::harris_internal {

// Binomial window weights and their sum (the Gaussian windows of docs/harris.md).
inline constexpr int32_t kWeights3[3] = {1, 2, 1};
inline constexpr int32_t kWeights5[5] = {1, 4, 6, 4, 1};
inline const int32_t* Weights(int window) { return window == 5 ? kWeights5 : kWeights3; }
inline int32_t WeightSum(int window) { return window == 5 ? 16 : 4; }

// R = (Sxx Syy - Sxy^2 - k (Sxx + Syy)^2) * scale with the exact integer window sums S and
// scale = 1 / (weight_sum^2 * (8 * 255)^4), i.e. in units of (grey / 255 per pixel)^4. The
// fast path and the reference both evaluate exactly these operations in this order.
inline double ResponseScale(int window) {
  const double ws = WeightSum(window) * WeightSum(window);
  const double g = 8.0 * 255.0;
  return 1.0 / (ws * ws * g * g * g * g);
}
inline double Response(double sxx, double sxy, double syy, double k, double scale) {
  const double det = sxx * syy - sxy * sxy;
  const double tr = sxx + syy;
  return (det - k * (tr * tr)) * scale;
}

// Parabola vertex through (-1, l), (0, c), (1, r), clamped to [-0.5, 0.5]; 0 when flat.
inline double SubpixelOffset(double l, double c, double r) {
  const double denom = l - 2.0 * c + r;
  if (!(denom < 0.0)) return 0.0;
  double d = 0.5 * (l - r) / denom;
  if (d > 0.5) d = 0.5;
  if (d < -0.5) d = -0.5;
  return d;
}

}  // namespace parvis::harris_internal

#include <algorithm>
#include <vector>

#include "parvis/core/image.h"
#include "parvis/features/harris.h"

namespace parvis::harris_internal {

// Every int32 row buffer has PadI(lanes) elements before column 0 and at least as many after the
// last vector-rounded column, for vectors of `lanes` int32 (LanesI32() of the dispatched
// target): at least one vector (the Sobel's vertical sums run over [-lanes, wv + lanes)) and at
// least 16, which covers the window radii and keeps the x86 layouts target-independent. SVE's
// length is known only at run time (up to 64 int32 lanes).
inline int PadI(int lanes) { return std::max(16, lanes); }
inline constexpr int kMaxNmsRadius = 32;

// Per-worker line buffers of the fused stripe kernel (harris-inl.h). Pointers point at
// column 0; sizes in harris.cc (HarrisWorkspace::Impl::Prepare).
struct LineBuffers {
  int pad_i;              // PadI(lanes): int32 elements before column 0 and after wv
  int32_t* img[3];        // image rows as int32, clamped pads; slot = row % 3
  int32_t* vs;            // vertical [1 2 1] of the 3 image rows
  int32_t* vd;            // vertical [-1 0 1]
  int32_t* prod[3];       // Sobel products xx, xy, yy of one row, clamped pads of window/2
  int32_t* hsum[5][3];    // horizontally filtered products; slot = row % window
  double* resp[2 * kMaxNmsRadius + 1];  // response rows, -inf pads; slot = row % (2r + 1)
  double* hmax[2 * kMaxNmsRadius + 1];  // max of resp over [x - r, x + r]
};

struct StripeArgs {
  ImageView<const uint8_t> image;
  int window = 3, r = 1, wv = 0;  // wv: width rounded up to the int32 lanes
  double k = 0.04, scale = 0, threshold = 0, relative_threshold = 0;
  bool subpixel = false;
  bool corners = true;               // NMS and candidates
  ImageView<double> response;        // optional: rows [y0, y1) of R
};

struct StripeOut {
  // local maxima with R > max(threshold, relative_threshold * the maximum R the stripe saw),
  // raster order: a superset of the corners above tau in the stripe's rows
  std::vector<HarrisCorner>* candidates;
  double max_response;
};

// Response descending, then y, then x ascending (a total order on distinct pixels, so
// std::sort gives one answer); keeps the first max_corners (0 = all).
inline bool CornerBefore(const HarrisCorner& a, const HarrisCorner& b) {
  if (a.response != b.response) return a.response > b.response;
  if (a.y != b.y) return a.y < b.y;
  return a.x < b.x;
}
// As a function object: std::sort inlines it (through a function pointer it made every
// comparison an indirect call).
struct CornerOrder {
  bool operator()(const HarrisCorner& a, const HarrisCorner& b) const {
    return CornerBefore(a, b);
  }
};
inline void SortCorners(std::vector<HarrisCorner>& c, int max_corners) {
  const CornerOrder before;
  if (max_corners > 0 && c.size() > size_t(max_corners)) {
    std::partial_sort(c.begin(), c.begin() + max_corners, c.end(), before);
    c.resize(max_corners);
  } else {
    std::sort(c.begin(), c.end(), before);
  }
}

}  // namespace parvis::harris_internal
