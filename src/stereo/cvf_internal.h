// Data shared by cvf.cc (checks, threading, post-processing) and cvf-inl.h (SIMD bodies).
#pragma once

#include <hwy/aligned_allocator.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>

namespace parvis::cvf_internal {

// Row padding, in floats, for vectors of `lanes` floats (LanesPerGroup() of the dispatched
// target): at least 16 (one AVX-512 vector, so the x86 layouts are the same for every target)
// and at least one vector. SVE's length is known only at run time (up to 64 floats), so no
// compile-time constant can bound it. Padding lanes are kept at zero wherever a box sum reads them.
inline int RowPadFloats(int lanes) { return std::max(16, lanes); }
// Widest weighted-median window row (median_radius <= 64).
inline constexpr int kMaxWindow = 129;
// Floats (and int32s) of WeightedMedian's scratch: the window's rows packed, plus a vector's
// overrun.
inline size_t MedianWeightFloats(int radius, int lanes) {
  const size_t side = static_cast<size_t>(2 * radius + 1);
  return side * side + static_cast<size_t>(RowPadFloats(lanes));
}
inline constexpr float kColourShift = 0.5f;
inline int PaddedWidth(int w, int lanes) {
  const int pad = RowPadFloats(lanes);
  return (w + pad - 1) / pad * pad;
}

// Per-frame colour planes of one view. r, g, b in [0, 1] minus kColourShift and the x-gradient
// of grey, each row with `margin` columns on both sides holding the edge values, so a vector
// of matches x + sign * (d0 .. d0 + lanes - 1) can be loaded without a bounds check, and a
// vector loaded anywhere in [0, w) stays inside the plane. Every use is shift-invariant
// (absolute differences, covariances) except the guided filter's sums, which it keeps small.
struct ViewPlanes {
  int w = 0, h = 0;
  int margin = 0, stride = 0;  // row y of plane c starts at c[.] + y * stride (column 0)
  hwy::AlignedFreeUniquePtr<float[]> storage;
  float* c[3] = {};
  float* grad = nullptr;
};

// Guide means minus kColourShift and the inverse of cov + eps I (rr, rg, rb, gg, gb, bb) of
// the reference view, for a band of `rows` rows: image row y lives in ring row y % rows.
struct GuideRows {
  int rows = 0, stride = 0;
  float* mean[3] = {};
  float* inv[6] = {};
};

struct CostParams {
  float alpha, tc, tg;
  float color_scale;  // 1/3 for the mean of the channels, 1 for the sum
  bool truncated_border;
};

// State of one group of slices across the bands of a frame: every row holds, for each x, one
// vector of the group's slices (lane k = disparity d0 + k), so the horizontal box sum is a
// running sum along x (2 vector ops per pixel for all slices) instead of log2(2r+1) passes per
// slice.
struct LaneScratch {
  int lanes = 0, w = 0, r = 0, band = 0;
  hwy::AlignedFreeUniquePtr<float[]> storage;
  float* cost_ring = nullptr;  // (2r + 2) rows x w x lanes
  float* ab_ring = nullptr;    // (2r + 2) rows x 4 channels x w x lanes
  float* v1 = nullptr;         // 4 channels x (w + 2r) x lanes, zero outside [r, r + w)
  float* v2 = nullptr;         // 4 channels x (w + 2r) x lanes, zero outside [r, r + w)
  float* q = nullptr;          // lanes: one filtered pixel, for the volume
  float* wta_cost = nullptr;   // band rows x w: the group's lowest filtered cost
  hwy::AlignedFreeUniquePtr<int32_t[]> d_storage;
  int32_t* wta_d = nullptr;  // band rows x w: its disparity
};

struct LaneArgs {
  const ViewPlanes* ref;
  const ViewPlanes* other;
  const GuideRows* guide;  // of ref, holding rows t - r for every step t of [t_begin, t_end)
  int d0;     // first disparity of the group
  int vecs;   // vectors of slices swept together, 1 or 2 (<= MaxVectorsPerTask())
  int count;  // valid lanes (disparities d0 .. d0 + count - 1), in (vecs - 1) N + 1 .. vecs N
  int sign;   // the matching pixel of ref x is other x + sign * d
  int radius;
  const CostParams* cost;
  const float* inv_count_x;  // w
  const float* inv_count_y;  // h
  LaneScratch* scratch;
  // Sweep steps [t_begin, t_end) of 0 .. h + 2r - 1: step t brings cost row t in and puts out
  // filtered row t - 2r, into scratch->wta_* row t - 2r - wta_row0. t_begin = 0 starts a frame.
  int t_begin, t_end;
  int wta_row0;
  float* volume;        // D planes of h x volume_stride, or null: filtered slices, for sub-pixel
  size_t volume_plane;  // floats per volume plane
  int volume_stride;    // floats per volume row
};

// One row of the guide's inverse (GuideStream::Inverse in cvf.cc): from the nine box means of
// I_c (3) and I_i I_j (rr, rg, rb, gg, gb, bb), in double, the means minus kColourShift and the
// inverse of cov + eps I, as float.
struct GuideInverseArgs {
  const double* mean[9];
  int w;
  double eps;
  float* out_mean[3];
  float* out_inv[6];
};

struct MedianArgs {
  const ViewPlanes* left;
  const int* filled;  // h x w disparities after the fill
  int num_disparities;
  int radius;
  const float* spatial;  // (2 radius + 1) rows of -(dx^2 + dy^2) / sigma_s^2
  int spatial_stride;    // floats per spatial row, >= 2 radius + 1 + RowPadFloats(lanes)
  float inv_c2;          // 1 / sigma_c^2
};

}  // namespace parvis::cvf_internal
