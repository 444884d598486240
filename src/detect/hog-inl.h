// Highway body of the HOG kernels, compiled once per SIMD target (hog.cc):
//  - ResizedPlanarRow: one pyramid level row, resized from the source, gamma-corrected and
//    split into planes;
//  - GradientRow: [-1 0 1] gradients of the gamma-corrected planar rows, the strongest channel,
//    magnitude and unsigned orientation split between the two nearest of 9 bins;
//  - VoteRow: those votes into the cell rows of the blocks;
//  - ScoreWindowRow: the linear SVM over one row of windows, 7 contiguous dot products of
//    15 x 36 = 540 floats per window (the block array is column-major, see hog.cc).
// Every output value is computed by the same operations in the same order whichever stripe or
// worker computes it, so results do not depend on the worker count.

#if defined(PARVIS_DETECT_HOG_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef PARVIS_DETECT_HOG_INL_H_
#undef PARVIS_DETECT_HOG_INL_H_
#else
#define PARVIS_DETECT_HOG_INL_H_
#endif

#include <hwy/contrib/math/math-inl.h>
#include <hwy/highway.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "parvis/core/resize.h"

HWY_BEFORE_NAMESPACE();
namespace parvis::hog_internal::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;

// The target this copy of the bodies is compiled for; dispatching it names the target every
// other export of the file dispatches to.
int64_t CompiledTarget() { return HWY_TARGET; }

int LanesF32() { return static_cast<int>(hn::Lanes(DF())); }

// rows[r][c]: row r in {0 = y-1, 1 = y, 2 = y+1} of channel c, pointing at column 0, with
// columns -1 and width valid (reflected) and readable up to RoundUp(width, lanes) + 1.
// Writes bin (first of the two bins, 0..8), w0 (vote into bin) and w1 (vote into bin + 1 mod 9)
// for columns [0, RoundUp(width, lanes)); columns >= width are garbage the caller ignores.
void GradientRow(const float* const* rows, int channels, int width, int32_t* bin, float* w0,
                 float* w1) {
  const DF d;
  const DI di;
  const int n = static_cast<int>(hn::Lanes(d));
  const auto kZero = hn::Zero(d);
  const auto kOne = hn::Set(d, 1.0f);
  const auto kHalfPi = hn::Set(d, 1.57079632679489662f);
  const auto kPi = hn::Set(d, 3.14159265358979324f);
  const auto kBinsPerRad = hn::Set(d, 9.0f / 3.14159265358979324f);
  const auto kHalf = hn::Set(d, 0.5f);
  const auto kNine = hn::Set(di, 9);
  for (int x = 0; x < width; x += n) {
    auto gx = hn::Sub(hn::LoadU(d, rows[3 * 0 + 1] + x + 1), hn::LoadU(d, rows[3 * 0 + 1] + x - 1));
    auto gy = hn::Sub(hn::LoadU(d, rows[3 * 0 + 2] + x), hn::LoadU(d, rows[3 * 0 + 0] + x));
    auto best = hn::MulAdd(gx, gx, hn::Mul(gy, gy));
    for (int c = 1; c < channels; ++c) {
      const auto cx =
          hn::Sub(hn::LoadU(d, rows[3 * c + 1] + x + 1), hn::LoadU(d, rows[3 * c + 1] + x - 1));
      const auto cy = hn::Sub(hn::LoadU(d, rows[3 * c + 2] + x), hn::LoadU(d, rows[3 * c + 0] + x));
      const auto m2 = hn::MulAdd(cx, cx, hn::Mul(cy, cy));
      const auto take = hn::Gt(m2, best);  // strictly larger: ties keep the earlier channel
      gx = hn::IfThenElse(take, cx, gx);
      gy = hn::IfThenElse(take, cy, gy);
      best = hn::IfThenElse(take, m2, best);
    }
    const auto mag = hn::Sqrt(best);
    // Unsigned orientation in [0, pi]: flip the vector into the upper half plane.
    const auto flip = hn::Lt(gy, kZero);
    gx = hn::IfThenElse(flip, hn::Neg(gx), gx);
    gy = hn::Abs(gy);
    const auto ax = hn::Abs(gx);
    const auto hi = hn::Max(ax, gy);
    const auto lo = hn::Min(ax, gy);
    const auto safe = hn::Gt(hi, kZero);
    const auto ratio = hn::IfThenElseZero(safe, hn::Div(lo, hn::IfThenElse(safe, hi, kOne)));
    auto a = hn::Atan(d, ratio);                                 // [0, pi/4]
    a = hn::IfThenElse(hn::Gt(gy, ax), hn::Sub(kHalfPi, a), a);  // [0, pi/2]
    a = hn::IfThenElse(hn::Lt(gx, kZero), hn::Sub(kPi, a), a);   // [0, pi]
    const auto t = hn::Sub(hn::Mul(a, kBinsPerRad), kHalf);      // [-0.5, 8.5]
    const auto fl = hn::Floor(t);
    const auto frac = hn::Sub(t, fl);
    auto b = hn::ConvertTo(di, fl);
    b = hn::IfThenElse(hn::Lt(b, hn::Zero(di)), hn::Add(b, kNine), b);
    hn::StoreU(b, di, bin + x);
    hn::StoreU(hn::Mul(mag, hn::Sub(kOne, frac)), d, w0 + x);
    hn::StoreU(hn::Mul(mag, frac), d, w1 + x);
  }
}

// Level row from source rows r0, r1 (interleaved, `channels` 8-bit samples per pixel,
// src_width pixels) with vertical weights yw0 + yw1 = kResizeWeightOne and the level's column
// tables x0, x1, xw (include/parvis/core/resize.h), gamma-corrected (square root) into
// planes[c][0, dst_width) for c < channels. The vertical pass comes first here, the opposite of
// resize.h's order: the four products and their sum are exact in 32 bits (at most
// 255 * 2^22 + 2^21 < 2^31), so the order does not change the value rounded once at the end,
// and the vertical pass is contiguous while the horizontal one gathers. sums holds
// src_width * channels values. Sqrt is IEEE-correctly rounded on every target built, as is
// std::sqrt in the reference's table.
void ResizedPlanarRow(const uint8_t* r0, const uint8_t* r1, int32_t yw0, int32_t yw1, int src_width,
                      int channels, const int32_t* x0, const int32_t* x1, const int32_t* xw,
                      int dst_width, int32_t* sums, float* const* planes) {
  const DF df;
  const DI d32;
  const hn::Rebind<uint8_t, DI> d8;
  const int n = static_cast<int>(hn::Lanes(d32));
  const int total = src_width * channels;
  const auto v_w0 = hn::Set(d32, yw0), v_w1 = hn::Set(d32, yw1);
  int i = 0;
  for (; i + n <= total; i += n) {
    const auto a = hn::PromoteTo(d32, hn::LoadU(d8, r0 + i));
    const auto b = hn::PromoteTo(d32, hn::LoadU(d8, r1 + i));
    hn::StoreU(hn::Add(hn::Mul(a, v_w0), hn::Mul(b, v_w1)), d32, sums + i);
  }
  for (; i < total; ++i) sums[i] = r0[i] * yw0 + r1[i] * yw1;
  const auto v_one = hn::Set(d32, kResizeWeightOne), v_round = hn::Set(d32, kResizeRound);
  const auto v_channels = hn::Set(d32, channels);
  const auto columns = [&](int x) {
    const auto i0 = hn::Mul(hn::LoadU(d32, x0 + x), v_channels);
    const auto i1 = hn::Mul(hn::LoadU(d32, x1 + x), v_channels);
    const auto w1 = hn::LoadU(d32, xw + x);
    const auto w0 = hn::Sub(v_one, w1);
    for (int c = 0; c < channels; ++c) {
      const auto g0 = hn::GatherIndex(d32, sums + c, i0);
      const auto g1 = hn::GatherIndex(d32, sums + c, i1);
      const auto v =
          hn::ShiftRight<kResizeShift>(hn::Add(hn::Add(hn::Mul(g0, w0), hn::Mul(g1, w1)), v_round));
      hn::StoreU(hn::Sqrt(hn::ConvertTo(df, v)), df, planes[c] + x);
    }
  };
  if (dst_width < n) {
    for (int x = 0; x < dst_width; ++x) {
      for (int c = 0; c < channels; ++c) {
        const int32_t v = (sums[channels * x0[x] + c] * (kResizeWeightOne - xw[x]) +
                           sums[channels * x1[x] + c] * xw[x] + kResizeRound) >>
                          kResizeShift;
        planes[c][x] = std::sqrt(static_cast<float>(v));
      }
    }
    return;
  }
  int x = 0;
  for (; x + n <= dst_width; x += n) columns(x);
  // The last columns again as one whole vector ending at dst_width: same values, no reads or
  // writes past the tables.
  if (x < dst_width) columns(dst_width - n);
}

// The orientation votes of one gradient row into the cell rows of its blocks, in exactly the
// order of the scalar loop they replace (hog_blocks.cc, BlockStripe): quadrant q (pixels
// [8q, 8q + 8)) votes into the left half of block slot q + 1 ("a") and the right half of slot
// q ("b"), each parity of the pixel column into its own accumulator, every accumulator entry
// receiving its votes in increasing column order. Lanes run over quadrants, so lane q of an
// accumulator vector is a different slot: one pass adds every "a" vote of a vector of
// quadrants, the next every "b" vote (a slot's "a" votes come before its "b" votes). Entries a
// pixel does not vote into get + 0, which leaves the non-negative sums unchanged.
// axis: AxisWeight(c, t) at axis[16 c + t]; acc: 60 * acc_stride floats, acc_stride >=
// RoundUp(quadrants, lanes) + lanes; cells: the sum of the two parities, entry e (bins of cell
// 0, then of cell 1) of slot s at e (quadrants + 1) + s.
void VoteRow(const int32_t* bin, const float* w0, const float* w1, int quadrants, const float* axis,
             float* acc, int acc_stride, float* cells) {
  const DF d;
  const int n = static_cast<int>(hn::Lanes(d));
  const size_t S = static_cast<size_t>(acc_stride);
  // Entry (parity p, half h, bin k, slot s) at (18 p + 9 h + k) S + s; then the row's bins and
  // weights transposed to [j][q] (pixel 8 q + j), zero past the last quadrant, so that a
  // vector of quadrants is one load (gathers are slow on some targets).
  std::fill(acc, acc + 36 * S, 0.0f);
  float* t_bin = acc + 36 * S;
  float* t_w0 = t_bin + 8 * S;
  float* t_w1 = t_w0 + 8 * S;
  const int padded = (quadrants + n - 1) / n * n;
  for (int q = 0; q < quadrants; ++q) {
    for (int j = 0; j < 8; ++j) {
      t_bin[j * S + q] = static_cast<float>(bin[8 * q + j]);
      t_w0[j * S + q] = w0[8 * q + j];
      t_w1[j * S + q] = w1[8 * q + j];
    }
  }
  for (int j = 0; j < 8; ++j) {
    for (int q = quadrants; q < padded; ++q)
      t_bin[j * S + q] = t_w0[j * S + q] = t_w1[j * S + q] = 0;
  }
  const auto kLast = hn::Set(d, 8.0f);
  for (int q0 = 0; q0 < quadrants; q0 += n) {
    for (int pass = 0; pass < 2; ++pass) {
      for (int j = 0; j < 8; ++j) {
        const auto k0 = hn::LoadU(d, t_bin + j * S + q0);
        const auto k1 =
            hn::IfThenElse(hn::Eq(k0, kLast), hn::Zero(d), hn::Add(k0, hn::Set(d, 1.0f)));
        const auto v0 = hn::LoadU(d, t_w0 + j * S + q0);
        const auto v1 = hn::LoadU(d, t_w1 + j * S + q0);
        float* base = acc + static_cast<size_t>(18 * (j & 1)) * S + q0 + (pass == 0 ? 1 : 0);
        // Pass 0 ("a"): weights of cells 0 and 1 at offset j, cell 1 only for j >= 4; pass 1
        // ("b"): at offset j + 8, cell 0 only for j < 4 (the skipped weights are 0).
        const bool has0 = pass == 0 || j < 4, has1 = pass == 1 || j >= 4;
        // The products are rounded before the select, as the scalar votes round them: with the
        // select in between, the compiler cannot contract product and sum into an FMA (GCC
        // contracts by default in C++ even with -std=c++20).
        const auto c0 = hn::Set(d, axis[j + 8 * pass]);
        const auto c1 = hn::Set(d, axis[16 + j + 8 * pass]);
        const auto p00 = hn::Mul(v0, c0), p10 = hn::Mul(v1, c0);
        const auto p01 = hn::Mul(v0, c1), p11 = hn::Mul(v1, c1);
        for (int k = 0; k < 9; ++k) {
          const auto m0 = hn::Eq(k0, hn::Set(d, static_cast<float>(k)));
          const auto m1 = hn::Eq(k1, hn::Set(d, static_cast<float>(k)));
          if (has0) {
            float* a = base + k * S;
            const auto vote = hn::IfThenElse(m0, p00, hn::IfThenElseZero(m1, p10));
            hn::StoreU(hn::Add(hn::LoadU(d, a), vote), d, a);
          }
          if (has1) {
            float* b = base + (9 + k) * S;
            const auto vote = hn::IfThenElse(m0, p01, hn::IfThenElseZero(m1, p11));
            hn::StoreU(hn::Add(hn::LoadU(d, b), vote), d, b);
          }
        }
      }
    }
  }
  const int slots = quadrants + 1;
  for (int e = 0; e < 18; ++e) {
    const float* even = acc + e * S;
    const float* odd = acc + (18 + e) * S;
    float* out = cells + static_cast<size_t>(e) * slots;
    int s = 0;
    for (; s + n <= slots; s += n) {
      hn::StoreU(hn::Add(hn::LoadU(d, even + s), hn::LoadU(d, odd + s)), d, out + s);
    }
    for (; s < slots; ++s) out[s] = even[s] + odd[s];
  }
}

namespace {
HWY_INLINE float Dot(const float* HWY_RESTRICT a, const float* HWY_RESTRICT b, int len) {
  const DF d;
  const int n = static_cast<int>(hn::Lanes(d));
  auto s0 = hn::Zero(d), s1 = hn::Zero(d);
  int i = 0;
  for (; i + 2 * n <= len; i += 2 * n) {
    s0 = hn::MulAdd(hn::LoadU(d, a + i), hn::LoadU(d, b + i), s0);
    s1 = hn::MulAdd(hn::LoadU(d, a + i + n), hn::LoadU(d, b + i + n), s1);
  }
  for (; i + n <= len; i += n) s0 = hn::MulAdd(hn::LoadU(d, a + i), hn::LoadU(d, b + i), s0);
  float s = hn::GetLane(hn::SumOfLanes(d, hn::Add(s0, s1)));
  for (; i < len; ++i) s += a[i] * b[i];
  return s;
}
}  // namespace

// Scores of windows wx in [0, nwx) of window row wy: blocks is the column-major block array of
// the level (block (bx, by) at 36 (bx * nby + by)), weights the 3780 model weights.
void ScoreWindowRow(const float* blocks, int nby, const float* weights, float bias, int wy, int nwx,
                    float* scores) {
  constexpr int kColumn = 15 * 36;  // one block column of a window, contiguous in both arrays
  for (int wx = 0; wx < nwx; ++wx) {
    float s = 0.0f;
    for (int bx = 0; bx < 7; ++bx) {
      s += Dot(blocks + (static_cast<size_t>(wx + bx) * nby + wy) * 36, weights + bx * kColumn,
               kColumn);
    }
    scores[wx] = s + bias;
  }
}

}  // namespace parvis::hog_internal::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // include guard
