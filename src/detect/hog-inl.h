// Highway body of the HOG kernels, compiled once per SIMD target (hog.cc):
//  - ResizedPlanarRow: one pyramid level row, resized from the source, gamma-corrected and
//    split into planes;
//  - GradientRow: [-1 0 1] gradients of the gamma-corrected planar rows, the strongest channel,
//    magnitude and unsigned orientation split between the two nearest of 9 bins;
//  - VoteRow: a pixel row's votes into the half-block cell histograms;
//  - WeightedRows16: the vertical cell weighting of a row of blocks;
//  - L2HysRow: the block normalisation of a row of blocks;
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
#if HWY_TARGET != HWY_SCALAR
  // RGB: the six samples R0 G0 B0 R1 G1 B1 of a pixel's two taps are contiguous in sums
  // (MakeResizeTables gives x1 = x0 + 1, or x1 = x0 with weight 0 at the right edge, where the
  // three samples past the row are read and multiplied by 0), so three 64-bit gathers fetch
  // what six 32-bit ones did.
  const hn::Repartition<int64_t, DI> d64;
  const hn::Half<DI> dh;
  const int64_t* words = reinterpret_cast<const int64_t*>(sums);
  const auto v_twelve = hn::Set(d32, 12);
  const auto rgb_columns = [&](int x) {
    const auto off = hn::Mul(hn::LoadU(d32, x0 + x), v_twelve);  // byte offset of R0
    const auto off_lo = hn::PromoteTo(d64, hn::LowerHalf(dh, off));
    const auto off_hi = hn::PromoteTo(d64, hn::UpperHalf(dh, off));
    const auto w1 = hn::LoadU(d32, xw + x);
    const auto w0 = hn::Sub(v_one, w1);
    // Word k of a pixel (byte offset + 8 k) holds samples 2k and 2k + 1 of R0 G0 B0 R1 G1 B1.
    const auto word = [&](int k, auto& even, auto& odd) {
      const auto step = hn::Set(d64, 8 * k);
      const auto lo = hn::BitCast(d32, hn::GatherOffset(d64, words, hn::Add(off_lo, step)));
      const auto hi = hn::BitCast(d32, hn::GatherOffset(d64, words, hn::Add(off_hi, step)));
      even = hn::ConcatEven(d32, hi, lo);
      odd = hn::ConcatOdd(d32, hi, lo);
    };
    auto r0 = hn::Zero(d32), g0 = r0, b0 = r0, r1 = r0, g1 = r0, b1 = r0;
    word(0, r0, g0);
    word(1, b0, r1);
    word(2, g1, b1);
    const auto out = [&](const decltype(r0)& t0, const decltype(r0)& t1, float* plane) {
      const auto v =
          hn::ShiftRight<kResizeShift>(hn::Add(hn::Add(hn::Mul(t0, w0), hn::Mul(t1, w1)), v_round));
      hn::StoreU(hn::Sqrt(hn::ConvertTo(df, v)), df, plane + x);
    };
    out(r0, r1, planes[0]);
    out(g0, g1, planes[1]);
    out(b0, b1, planes[2]);
  };
  if (channels == 3 && dst_width >= n) {
    int x = 0;
    for (; x + n <= dst_width; x += n) rgb_columns(x);
    if (x < dst_width) rgb_columns(dst_width - n);
    return;
  }
#endif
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

// The cell votes of one pixel row, from GradientRow's bin, w0 and w1 of columns [0, wu), wu a
// multiple of 8, into `cells`: slot s (18 floats: the 9 bins of a block's left cell, then of its
// right cell) of block s - 1, slots 0 .. wu / 8 (slot 0 and the last catch the edge votes);
// cells is overwritten (no need to clear it) and must be writable 16 floats past the last slot.
// axis: the horizontal interpolation weights, axis[c * 16 + t] for cell column c and offset t in
// the block (AxisWeight). Pixel j of quadrant q (x = 8 q + j) votes into the left half of block q
// (slot q + 1) with weights axis[j], axis[16 + j] and into the right half of block q - 1 (slot q)
// with axis[8 + j], axis[24 + j]; each of those weights is 0 for half of the pixels.
// A pixel's two votes become one vector over the bins, v0 E[bin] + v1 E[bin + 1 mod 9] with unit
// vectors E, so a quadrant's four half-block sums stay in registers instead of six scattered
// read-modify-writes per pixel (each waiting on the last one's store when neighbours share a bin).
// Where one vector holds the 9 bins, slot q + 1 is first reached by quadrant q's left-half sums,
// which are stored, not added (their lanes past bin 8 are 0 and land on bins the next store or
// quadrant writes); elsewhere the row is cleared first and every sum added.
void VoteRow(const int32_t* HWY_RESTRICT bin, const float* HWY_RESTRICT w0,
             const float* HWY_RESTRICT w1, int wu, const float* HWY_RESTRICT axis,
             float* HWY_RESTRICT cells) {
  const hn::CappedTag<float, 16> d;
  const int N = static_cast<int>(hn::Lanes(d));
  // unit[k][i] = (i == k), unit[9 + k][i] = (i == (k + 1) % 9), 16 columns past the bins.
  struct UnitTable {
    alignas(64) float v[18][32];
  };
  static const UnitTable kUnit = [] {
    UnitTable t{};
    for (int k = 0; k < 9; ++k) t.v[k][k] = 1.0f, t.v[9 + k][(k + 1) % 9] = 1.0f;
    return t;
  }();
  const bool one_vector = N >= 9;
  if (!one_vector) std::fill(cells, cells + (wu / 8 + 1) * 18 + 16, 0.0f);
  for (int c0 = 0; c0 < 9; c0 += N) {  // bins [c0, c0 + N): one chunk, one vector
    for (int q = 0; 8 * q < wu; ++q) {
      auto a0 = hn::Zero(d), a1 = hn::Zero(d), b0 = hn::Zero(d), b1 = hn::Zero(d);
      for (int j = 0; j < 8; ++j) {
        const int x = 8 * q + j;
        const auto e = hn::MulAdd(hn::Set(d, w1[x]), hn::LoadU(d, kUnit.v[9 + bin[x]] + c0),
                                  hn::Mul(hn::Set(d, w0[x]), hn::LoadU(d, kUnit.v[bin[x]] + c0)));
        a0 = hn::MulAdd(e, hn::Set(d, axis[j]), a0);
        if (j >= 4) a1 = hn::MulAdd(e, hn::Set(d, axis[16 + j]), a1);
        if (j < 4) b0 = hn::MulAdd(e, hn::Set(d, axis[8 + j]), b0);
        b1 = hn::MulAdd(e, hn::Set(d, axis[24 + j]), b1);
      }
      // Lanes past bin 8 hold 0 and land on the next cell's bins or past the slot: + 0.
      float* a = cells + (q + 1) * 18 + c0;
      float* b = cells + q * 18 + c0;
      if (one_vector) {
        if (q == 0) {  // slot 0: no quadrant before it; stored before slot 1, which b1 overlaps
          hn::StoreU(b0, d, b);
          hn::StoreU(b1, d, b + 9);
        }
        hn::StoreU(a0, d, a);
        hn::StoreU(a1, d, a + 9);
        if (q > 0) {
          hn::StoreU(hn::Add(hn::LoadU(d, b), b0), d, b);
          hn::StoreU(hn::Add(hn::LoadU(d, b + 9), b1), d, b + 9);
        }
      } else {
        hn::StoreU(hn::Add(hn::LoadU(d, a), a0), d, a);
        hn::StoreU(hn::Add(hn::LoadU(d, a + 9), a1), d, a + 9);
        hn::StoreU(hn::Add(hn::LoadU(d, b), b0), d, b);
        hn::StoreU(hn::Add(hn::LoadU(d, b + 9), b1), d, b + 9);
      }
    }
  }
}

// out[x] = sum over i in [0, 16) of weights[i] rows[i stride + x], for x in [0, len), the terms
// added in the order of i: the block histograms' vertical cell weighting over a whole row of
// blocks at once. rows and out are readable (out writable) a vector past len.
void WeightedRows16(const float* HWY_RESTRICT rows, size_t stride,
                    const float* HWY_RESTRICT weights, int len, float* HWY_RESTRICT out) {
  const DF d;
  const int N = static_cast<int>(hn::Lanes(d));
  for (int x = 0; x < len; x += N) {
    auto acc = hn::Mul(hn::Set(d, weights[0]), hn::LoadU(d, rows + x));
    for (int i = 1; i < 16; ++i) {
      acc = hn::MulAdd(hn::Set(d, weights[i]), hn::LoadU(d, rows + i * stride + x), acc);
    }
    hn::StoreU(acc, d, out + x);
  }
}

// L2-Hys (OpenCV's normalizeBlockHistogram) of the blocks bx in [0, nbx) of one block row,
// block bx's histogram being [t0 + 18 bx, 9 bins of cell (0, 0)], [t1 + 18 bx, (0, 1)],
// [t0 + 18 bx + 9, (1, 0)], [t1 + 18 bx + 9, (1, 1)]: v / (|v| + eps1), clipped at clip, then
// / (|v| + eps2); block bx's 36 values to out + bx out_step.
void L2HysRow(const float* HWY_RESTRICT t0, const float* HWY_RESTRICT t1, int nbx, float eps1,
              float clip, float eps2, float* HWY_RESTRICT out, size_t out_step) {
  const hn::CappedTag<float, 16> d;
  const int N = static_cast<int>(hn::Lanes(d));
  const auto vclip = hn::Set(d, clip);
#if HWY_ARCH_X86 && HWY_TARGET <= HWY_AVX3
  // 16 lanes: the histogram's three vectors straight from t0 and t1 by blends of overlapping
  // loads (no round trip through a buffer, where the nine-float copies would stall the vector
  // loads that read them back).
  {
    const hn::RebindToSigned<decltype(d)> di;
    const auto lane = hn::Iota(di, 0);
    const auto first9 = hn::RebindMask(d, hn::Lt(lane, hn::Set(di, 9)));
    const auto first2 = hn::RebindMask(d, hn::Lt(lane, hn::Set(di, 2)));
    const auto first11 = hn::RebindMask(d, hn::Lt(lane, hn::Set(di, 11)));
    const auto first4 = hn::RebindMask(d, hn::Lt(lane, hn::Set(di, 4)));
    for (int bx = 0; bx < nbx; ++bx) {
      const float* a = t0 + 18 * bx;
      const float* b = t1 + 18 * bx;
      // hist[0, 16) = a[0..8] b[0..6]; [16, 32) = b[7..8] a[9..17] b[9..13]; [32, 36) = b[14..17].
      auto h0 = hn::IfThenElse(first9, hn::LoadU(d, a), hn::LoadU(d, b - 9));
      auto h1 = hn::IfThenElse(first2, hn::LoadU(d, b + 7),
                               hn::IfThenElse(first11, hn::LoadU(d, a + 7), hn::LoadU(d, b - 2)));
      auto h2 = hn::IfThenElseZero(first4, hn::LoadU(d, b + 14));
      auto acc = hn::MulAdd(h2, h2, hn::MulAdd(h1, h1, hn::Mul(h0, h0)));
      const auto vs = hn::Set(d, 1.0f / (std::sqrt(hn::GetLane(hn::SumOfLanes(d, acc))) + eps1));
      h0 = hn::Min(hn::Mul(h0, vs), vclip);
      h1 = hn::Min(hn::Mul(h1, vs), vclip);
      h2 = hn::Min(hn::Mul(h2, vs), vclip);
      acc = hn::MulAdd(h2, h2, hn::MulAdd(h1, h1, hn::Mul(h0, h0)));
      const auto vs2 = hn::Set(d, 1.0f / (std::sqrt(hn::GetLane(hn::SumOfLanes(d, acc))) + eps2));
      float* o = out + static_cast<size_t>(bx) * out_step;
      hn::StoreU(hn::Mul(h0, vs2), d, o);
      hn::StoreU(hn::Mul(h1, vs2), d, o + 16);
      const hn::Full128<float> d4;  // the last 4 values, and nothing past the block's 36
      hn::StoreU(hn::LowerHalf(hn::LowerHalf(hn::Mul(h2, vs2))), d4, o + 32);
    }
    return;
  }
#endif
  alignas(64) float hist[48] = {};  // 36 values, zero past them up to 3 vectors of 16
  for (int bx = 0; bx < nbx; ++bx) {
    const float* a = t0 + 18 * bx;
    const float* b = t1 + 18 * bx;
    std::copy(a, a + 9, hist);
    std::copy(b, b + 9, hist + 9);
    std::copy(a + 9, a + 18, hist + 18);
    std::copy(b + 9, b + 18, hist + 27);
    auto acc = hn::Zero(d);
    for (int i = 0; i < 36; i += N) {
      const auto v = hn::Load(d, hist + i);
      acc = hn::MulAdd(v, v, acc);
    }
    const float scale = 1.0f / (std::sqrt(hn::GetLane(hn::SumOfLanes(d, acc))) + eps1);
    const auto vs = hn::Set(d, scale);
    acc = hn::Zero(d);
    for (int i = 0; i < 36; i += N) {
      const auto v = hn::Min(hn::Mul(hn::Load(d, hist + i), vs), vclip);
      hn::Store(v, d, hist + i);
      acc = hn::MulAdd(v, v, acc);
    }
    const auto vs2 = hn::Set(d, 1.0f / (std::sqrt(hn::GetLane(hn::SumOfLanes(d, acc))) + eps2));
    for (int i = 0; i < 36; i += N) hn::Store(hn::Mul(hn::Load(d, hist + i), vs2), d, hist + i);
    std::copy(hist, hist + 36, out + static_cast<size_t>(bx) * out_step);
  }
}

// Scores of windows wx in [0, nwx) of window row wy: blocks is the column-major block array of
// the level (block (bx, by) at 36 (bx * nby + by)), weights the 3780 model weights. A window is
// 7 contiguous block columns of 15 x 36 = 540 floats, summed into two vector accumulators and
// reduced once; a column's last partial vector is loaded ending at its last float, with the
// weights of the lanes the previous vector already took set to zero (no read past a column).
void ScoreWindowRow(const float* blocks, int nby, const float* weights, float bias, int wy, int nwx,
                    float* scores) {
  constexpr int kColumn = 15 * 36;  // one block column of a window, contiguous in both arrays
  const DF d;
  const DI di;
  const int n = static_cast<int>(hn::Lanes(d));
  const int full = kColumn / n * n;  // floats in whole vectors
  const int rest = kColumn - full;
  const auto fresh = hn::RebindMask(d, hn::Gt(hn::Iota(di, 0), hn::Set(di, n - rest - 1)));
  for (int wx = 0; wx < nwx; ++wx) {
    auto s0 = hn::Zero(d), s1 = hn::Zero(d);
    for (int bx = 0; bx < 7; ++bx) {
      const float* HWY_RESTRICT a = blocks + (static_cast<size_t>(wx + bx) * nby + wy) * 36;
      const float* HWY_RESTRICT b = weights + bx * kColumn;
      int i = 0;
      for (; i + 2 * n <= full; i += 2 * n) {
        s0 = hn::MulAdd(hn::LoadU(d, a + i), hn::LoadU(d, b + i), s0);
        s1 = hn::MulAdd(hn::LoadU(d, a + i + n), hn::LoadU(d, b + i + n), s1);
      }
      for (; i < full; i += n) s0 = hn::MulAdd(hn::LoadU(d, a + i), hn::LoadU(d, b + i), s0);
      if (rest > 0) {
        const int last = kColumn - n;
        s1 = hn::MulAdd(hn::LoadU(d, a + last), hn::IfThenElseZero(fresh, hn::LoadU(d, b + last)),
                        s1);
      }
    }
    scores[wx] = hn::GetLane(hn::SumOfLanes(d, hn::Add(s0, s1))) + bias;
  }
}

}  // namespace parvis::hog_internal::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // include guard
