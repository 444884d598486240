// Highway body of the fused Harris stripe kernel, compiled once per SIMD target (harris.cc).
//
// One call handles a stripe of output rows [y0, y1): it walks the response rows the stripe's
// NMS needs (y0 - r .. y1 - 1 + r, clipped) once, top to bottom, keeping only line buffers:
//   image row (u8 -> i32, clamped pads; ring of 3)
//   -> vs = I(y-1) + 2 I(y) + I(y+1), vd = I(y+1) - I(y-1)
//   -> Sobel gx = vs(x+1) - vs(x-1), gy = vd(x-1) + 2 vd(x) + vd(x+1); products gx^2, gx gy,
//      gy^2 (i32, exact: |g| <= 1020)
//   -> horizontal binomial window (ring of `window` rows)
//   -> vertical binomial window (i32, exact, < 2^28) and the response in f64 (ring of 2r + 1)
//   -> NMS of row y - r against the ring (row maxima of the window precomputed per row).
// Halo rows are recomputed by each stripe; every value is exact or computed in a fixed order,
// so a pixel's result does not depend on the stripe it is computed in.

#if defined(PARVIS_FEATURES_HARRIS_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef PARVIS_FEATURES_HARRIS_INL_H_
#undef PARVIS_FEATURES_HARRIS_INL_H_
#else
#define PARVIS_FEATURES_HARRIS_INL_H_
#endif

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <hwy/highway.h>
#include <limits>

#include "features/harris_internal.h"

HWY_BEFORE_NAMESPACE();
namespace parvis::harris_internal::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using DI = hn::ScalableTag<int32_t>;
using DF = hn::ScalableTag<double>;
using DU8 = hn::Rebind<uint8_t, DI>;

// The target this copy of the bodies is compiled for; dispatching it names the target every
// other export of the file dispatches to.
int64_t CompiledTarget() { return HWY_TARGET; }

int LanesI32() { return static_cast<int>(hn::Lanes(DI())); }

namespace {

inline int Clamp(int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); }

// [1 2 1] or [1 4 6 4 1] over the taps load(0) .. load(kWindow - 1) with shifts and adds
// (exact in i32). The taps come from a callable, not an array: SVE vectors are sizeless and
// cannot be array elements.
template <int kWindow, class Load>
HWY_INLINE auto Binomial(Load load) {
  if constexpr (kWindow == 3) {
    return hn::Add(hn::Add(load(0), load(2)), hn::ShiftLeft<1>(load(1)));
  } else {
    const auto p2 = load(2);
    const auto bd = hn::Add(load(1), load(3));
    return hn::Add(hn::Add(hn::Add(load(0), load(4)), hn::ShiftLeft<2>(bd)),
                   hn::Add(hn::ShiftLeft<2>(p2), hn::ShiftLeft<1>(p2)));
  }
}

// The Harris response of one vector of pixels from its window sums, with the same operations
// in the same order as harris_internal::Response.
template <class DF, class V = hn::Vec<DF>>
HWY_INLINE V ResponseOf(DF df, V sxx, V sxy, V syy, double k, double scale) {
  const V det = hn::Sub(hn::Mul(sxx, syy), hn::Mul(sxy, sxy));
  const V tr = hn::Add(sxx, syy);
  return hn::Mul(hn::Sub(det, hn::Mul(hn::Set(df, k), hn::Mul(tr, tr))), hn::Set(df, scale));
}

class Stripe {
 public:
  Stripe(const StripeArgs& a, const LineBuffers& b) : a_(a), b_(b) {
    w_ = a.image.width(), h_ = a.image.height();
    for (int& t : img_tag_) t = -1;
    for (int& t : h_tag_) t = -1;
  }

  void Run(int y0, int y1, StripeOut& out) {
    const int r = a_.corners ? a_.r : 0;
    const int ys = std::max(0, y0 - r), ye = std::min(h_, y1 + r);
    max_ = -std::numeric_limits<double>::infinity();
    seen_max_ = 0.0;
    int next = y0;
    for (int yy = ys; yy < ye; ++yy) {
      if (a_.window == 3) {
        ResponseRow<3>(yy);
      } else {
        ResponseRow<5>(yy);
      }
      if (!a_.response.empty() && yy >= y0 && yy < y1) {
        const double* src = Resp(yy);
        std::copy(src, src + w_, a_.response.Row(yy));
      }
      if (!a_.corners) continue;
      while (next < y1 && std::min(next + r, h_ - 1) <= yy) NmsRow(next++, out);
    }
    out.max_response = max_;
  }

 private:
  double* Resp(int y) const { return b_.resp[y % (2 * a_.r + 1)]; }
  double* Hmax(int y) const { return b_.hmax[y % (2 * a_.r + 1)]; }

  // Image row y as int32 with clamped pads, in ring slot y % 3.
  const int32_t* ImageRow(int y) {
    int32_t* dst = b_.img[y % 3];
    if (img_tag_[y % 3] == y) return dst;
    img_tag_[y % 3] = y;
    DI di;
    DU8 du8;
    const int n = static_cast<int>(hn::Lanes(di));
    const uint8_t* src = a_.image.Row(y);
    int x = 0;
    for (; x + n <= w_; x += n) hn::StoreU(hn::PromoteTo(di, hn::LoadU(du8, src + x)), di, dst + x);
    for (; x < w_; ++x) dst[x] = src[x];
    const int32_t first = src[0], last = src[w_ - 1];
    for (int i = 1; i <= b_.pad_i; ++i) dst[-i] = first;
    for (int i = w_; i < a_.wv + b_.pad_i; ++i) dst[i] = last;
    return dst;
  }

  // Horizontally filtered products of row p, in ring slot p % window.
  template <int kWindow>
  void ProductRow(int p) {
    constexpr int rw = kWindow / 2;
    DI di;
    const int n = static_cast<int>(hn::Lanes(di));
    const int32_t* A = ImageRow(Clamp(p - 1, 0, h_ - 1));
    const int32_t* B = ImageRow(p);
    const int32_t* C = ImageRow(Clamp(p + 1, 0, h_ - 1));
    // vs, vd over [-n, wv + n): the Sobel reads columns -1 .. wv.
    const int wv = a_.wv;
    for (int x = -n; x < wv + n; x += n) {
      const auto va = hn::LoadU(di, A + x), vb = hn::LoadU(di, B + x), vc = hn::LoadU(di, C + x);
      hn::StoreU(hn::Add(hn::Add(va, vc), hn::ShiftLeft<1>(vb)), di, b_.vs + x);
      hn::StoreU(hn::Sub(vc, va), di, b_.vd + x);
    }
    int32_t* pxx = b_.prod[0];
    int32_t* pxy = b_.prod[1];
    int32_t* pyy = b_.prod[2];
    for (int x = 0; x < wv; x += n) {
      const auto gx = hn::Sub(hn::LoadU(di, b_.vs + x + 1), hn::LoadU(di, b_.vs + x - 1));
      const auto gy = hn::Add(hn::Add(hn::LoadU(di, b_.vd + x - 1), hn::LoadU(di, b_.vd + x + 1)),
                              hn::ShiftLeft<1>(hn::LoadU(di, b_.vd + x)));
      hn::StoreU(hn::Mul(gx, gx), di, pxx + x);
      hn::StoreU(hn::Mul(gx, gy), di, pxy + x);
      hn::StoreU(hn::Mul(gy, gy), di, pyy + x);
    }
    // Clamped product columns for the window.
    for (int c = 0; c < 3; ++c) {
      int32_t* q = b_.prod[c];
      for (int i = 1; i <= rw; ++i) q[-i] = q[0], q[w_ - 1 + i] = q[w_ - 1];
    }
    const int slot = p % kWindow;
    h_tag_[slot] = p;
    for (int c = 0; c < 3; ++c) {
      const int32_t* q = b_.prod[c];
      int32_t* dst = b_.hsum[slot][c];
      for (int x = 0; x < wv; x += n) {
        const auto sum = Binomial<kWindow>([&](int i) { return hn::LoadU(di, q + x + i - rw); });
        hn::Store(sum, di, dst + x);
      }
    }
  }

  template <int kWindow>
  void ResponseRow(int yy) {
    constexpr int rw = kWindow / 2;
    const int32_t* rows[kWindow][3];
    for (int j = 0; j < kWindow; ++j) {
      const int p = Clamp(yy + j - rw, 0, h_ - 1);
      if (h_tag_[p % kWindow] != p) ProductRow<kWindow>(p);
      for (int c = 0; c < 3; ++c) rows[j][c] = b_.hsum[p % kWindow][c];
    }
    DF df;
    const int n = static_cast<int>(hn::Lanes(df));
    auto row_max = hn::Set(df, -std::numeric_limits<double>::infinity());
    double* out = Resp(yy);
    const int wv = a_.wv;
    // Vertical window in full int32 vectors, then both halves promoted to double (one int32
    // lane per double on HWY_SCALAR, which has no halves).
#if HWY_TARGET == HWY_SCALAR
    using DIs = hn::Rebind<int32_t, DF>;
    const DIs dis;
    constexpr int kHalves = 1;
#else
    using DIs = DI;
    const DIs dis;
    const hn::Half<DI> dh;
    constexpr int kHalves = 2;
#endif
    const int step = static_cast<int>(hn::Lanes(dis));
    const double k = a_.k, scale = a_.scale;
    for (int x = 0; x < wv; x += step) {
      auto vertical = [&](int c) {
        return Binomial<kWindow>([&](int j) { return hn::Load(dis, rows[j][c] + x); });
      };
      const auto sxx = vertical(0), sxy = vertical(1), syy = vertical(2);
      for (int half = 0; half < kHalves; ++half) {
#if HWY_TARGET == HWY_SCALAR
        auto promote = [&](hn::Vec<DIs> v) { return hn::PromoteTo(df, v); };
#else
        auto promote = [&](hn::Vec<DIs> v) {
          return half == 0 ? hn::PromoteTo(df, hn::LowerHalf(dh, v))
                           : hn::PromoteTo(df, hn::UpperHalf(dh, v));
        };
#endif
        const auto resp = ResponseOf(df, promote(sxx), promote(sxy), promote(syy), k, scale);
        const int xh = x + half * n;
        if (xh + n <= w_) row_max = hn::Max(row_max, resp);  // lanes past the width: not pixels
        hn::Store(resp, df, out + xh);
      }
    }
    if (!a_.corners) return;
    const double ninf = -std::numeric_limits<double>::infinity();
    const int r = a_.r;
    for (int i = 1; i <= r; ++i) out[-i] = ninf;
    for (int x = w_; x < wv + r; ++x) out[x] = ninf;
    for (int x = w_ / n * n; x < wv; x += n) row_max = hn::Max(row_max, hn::Load(df, out + x));
    seen_max_ = std::max(seen_max_, hn::GetLane(hn::MaxOfLanes(df, row_max)));
    // Row maxima for the rows above and below in NMS; radius 1 reads its 3 x 3 directly.
    if (r > 1) {
      double* hm = Hmax(yy);
      for (int x = 0; x < wv; x += n) {
        auto m = hn::LoadU(df, out + x - r);
        for (int i = -r + 1; i <= r; ++i) m = hn::Max(m, hn::LoadU(df, out + x + i));
        hn::Store(m, df, hm + x);
      }
    }
  }

  void NmsRow(int y, StripeOut& out) {
    if (a_.r == 1) {
      NmsRowT<1>(y, out);
    } else {
      NmsRowT<0>(y, out);
    }
  }

  // kR: the NMS radius known at compile time, or 0 for a_.r.
  template <int kR>
  HWY_INLINE void NmsRowT(int y, StripeOut& out) {
    DF df;
    const int n = static_cast<int>(hn::Lanes(df));
    const int r = kR > 0 ? kR : a_.r;
    const int wv = a_.wv;
    const double* c_row = Resp(y);
    // Only pixels above the final tau can become corners, and tau >= relative * (any R seen),
    // so the running maximum of the rows computed so far already rules most pixels out.
    const auto thr = hn::Set(df, std::max(a_.threshold, a_.relative_threshold * seen_max_));
    const int up = std::min(r, y), down = std::min(r, h_ - 1 - y);
    uint8_t bits[8] = {0};
    auto row_max = hn::Set(df, -std::numeric_limits<double>::infinity());
    const double* up1 = Resp(std::max(y - 1, 0));
    const double* down1 = Resp(std::min(y + 1, h_ - 1));
    for (int x = 0; x < wv; x += n) {
      const auto c = hn::Load(df, c_row + x);
      row_max = hn::Max(row_max, c);
      auto m = hn::Gt(c, thr);
      if (hn::AllFalse(df, m)) continue;
      for (int i = 1; i <= r; ++i) {
        m = hn::And(m, hn::Gt(c, hn::LoadU(df, c_row + x - i)));
        m = hn::And(m, hn::Ge(c, hn::LoadU(df, c_row + x + i)));
      }
      if (kR == 1) {
        if (up) {
          const auto u = hn::Max(hn::Max(hn::LoadU(df, up1 + x - 1), hn::Load(df, up1 + x)),
                                 hn::LoadU(df, up1 + x + 1));
          m = hn::And(m, hn::Gt(c, u));
        }
        if (down) {
          const auto d = hn::Max(hn::Max(hn::LoadU(df, down1 + x - 1), hn::Load(df, down1 + x)),
                                 hn::LoadU(df, down1 + x + 1));
          m = hn::And(m, hn::Ge(c, d));
        }
      } else {
        for (int j = 1; j <= up; ++j) m = hn::And(m, hn::Gt(c, hn::Load(df, Hmax(y - j) + x)));
        for (int j = 1; j <= down; ++j) {
          m = hn::And(m, hn::Ge(c, hn::Load(df, Hmax(y + j) + x)));
        }
      }
      if (hn::AllFalse(df, m)) continue;
      hn::StoreMaskBits(df, m, bits);
      uint64_t set = 0;
      std::memcpy(&set, bits, sizeof(bits));
      for (; set != 0; set &= set - 1) {
        const int xx = x + __builtin_ctzll(set);  // < width: the -inf pads never pass the threshold
        const double v = c_row[xx];
        HarrisCorner k{static_cast<float>(xx), static_cast<float>(y), v};
        if (a_.subpixel) {
          if (xx > 0 && xx < w_ - 1) {
            k.x = static_cast<float>(xx + SubpixelOffset(c_row[xx - 1], v, c_row[xx + 1]));
          }
          if (y > 0 && y < h_ - 1) {
            k.y = static_cast<float>(y + SubpixelOffset(Resp(y - 1)[xx], v, Resp(y + 1)[xx]));
          }
        }
        out.candidates->push_back(k);
      }
    }
    max_ = std::max(max_, hn::GetLane(hn::MaxOfLanes(df, row_max)));
  }

  const StripeArgs& a_;
  const LineBuffers& b_;
  int w_ = 0, h_ = 0;
  int img_tag_[3];
  int h_tag_[5];
  double max_ = 0;
  double seen_max_ = 0;  // max of R over the rows computed so far (and 0)
};

}  // namespace

void RunStripe(const StripeArgs& a, const LineBuffers& b, int y0, int y1, StripeOut& out) {
  Stripe s(a, b);
  s.Run(y0, y1, out);
}

}  // namespace parvis::harris_internal::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // include guard
