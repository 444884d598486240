// Data shared by ssd.cc (checks, threading), ssd-inl.h (the SIMD stripe
// kernel) and ssd_ref.cc (the scalar reference).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "parvis/core/image.h"
#include "parvis/core/status.h"
#include "parvis/stereo/ssd.h"

namespace parvis::ssd_internal {

// The argument checks of StereoSsd and ref::StereoSsd; `fn` prefixes every message.
Status CheckArguments(const std::string& fn, ImageView<const uint8_t> left,
                     ImageView<const uint8_t> right, const SsdOptions& options,
                     ImageView<float> disparity, ImageView<float> right_disparity);

// One pass of the matcher over rows [y0, y1) of one view: `left_rows` and `right_rev_rows`
// are prepared rows (ssd.cc, the padded rows); the winners go to `out` (y1 - y0 rows of w
// int32, row stride out_stride elements), with `right` also the right view's to `out_right`.
struct PassArgs {
  int w = 0, h = 0;
  int r = 0;         // window radius
  int pad = 0;       // columns of padding on each side of a left row: r, or 2r with mw5
  int D = 0;         // disparities 0..D-1
  int d_pad = 0;     // D rounded up to the lane count
  // Plain SSD with d_pad <= 64: every column and window sum is kept multiplied by 2^6, so the
  // low 6 bits are free for d and one unsigned minimum over (sum | d) finds the lowest cost
  // and, among equal costs, the lowest d. Fits: 961 * 65025 * 64 + 63 < 2^32. 0 = off.
  int pack_bits = 0;
  bool mw5 = false;  // multiple windows
  // Also the right view's winners, from this pass's own keys (ssd-inl.h, "the right view");
  // needs pack_bits > 0. Otherwise the right view is a second, mirrored pass (ssd.cc).
  bool right = false;
  // Row y of the left image of this pass: left_rows + y * row_stride, column u in
  // [-pad, w + pad) at index u + pad, holding L(clamp(u)).
  const uint8_t* left_rows = nullptr;
  // Row y of the right image, reversed: index j holds R(clamp(w - 1 + pad - j)), j in
  // [0, w + 2 pad + d_pad), so R(u - d) for lanes d0..d0+N-1 is one ascending load at
  // j = w - 1 + pad - u + d0.
  const uint8_t* right_rev_rows = nullptr;
  size_t row_stride = 0;
};

// Per-worker scratch of the stripe kernel, sized by ssd.cc (SsdScratchWords).
struct StripeScratch {
  uint32_t* words = nullptr;
  size_t size = 0;
};

// u32 words of one column-sum engine's delta rows: 2 int32 per column index, 2 int16 per
// reversed-row index (ssd-inl.h, Delta), rounded up to 16 words (one AVX-512 vector).
inline size_t DeltaScratchWords(const PassArgs& a) {
  const size_t columns = a.w + 2 * a.pad, len = a.w + 2 * a.pad + a.d_pad;
  return (2 * columns + len + 15) / 16 * 16;
}

// u32 words of the right view's scratch (PassArgs::right): d_pad running minima and a
// reversed row of w + 2 d_pad finished keys, each rounded up to 16 words.
inline size_t RightScratchWords(const PassArgs& a) {
  if (!a.right) return 0;
  return (a.d_pad + 15) / 16 * 16 + (a.w + 2 * a.d_pad + 15) / 16 * 16;
}

// u32 words of scratch the kernel needs for a pass (column sums, running sums, rings, delta
// rows, the right view's), in the order the kernel lays them out.
inline size_t ScratchWords(const PassArgs& a) {
  const size_t cols = static_cast<size_t>(a.w + 2 * a.pad) * a.d_pad;
  // With mw5: a ring of 2r + 1 rows of window sums, each (w + 2r) x d_pad.
  const size_t ring =
      a.mw5 ? static_cast<size_t>(2 * a.r + 1) * (a.w + 2 * a.r) * a.d_pad : 0;
  return cols + a.d_pad + ring + a.d_pad + DeltaScratchWords(a) + RightScratchWords(a);
}

}  // namespace parvis::ssd_internal
