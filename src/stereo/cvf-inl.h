// Highway bodies of cost-volume filtering, compiled once per SIMD target (see cvf.cc).
// A group of disparity slices (one per vector lane) is filtered in a single top-to-bottom
// sweep, run band by band: cost rows enter a vertical running sum, the guided filter's a and b
// rows enter a second one, and the filtered row's winner over the group is written out; nothing
// larger than a few rows is written per slice.

#if defined(PARVIS_STEREO_CVF_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef PARVIS_STEREO_CVF_INL_H_
#undef PARVIS_STEREO_CVF_INL_H_
#else
#define PARVIS_STEREO_CVF_INL_H_
#endif

#include <algorithm>
#include <cmath>
#include <limits>
#include <hwy/contrib/math/math-inl.h>
#include <hwy/highway.h>

#include "stereo/cvf_internal.h"

HWY_BEFORE_NAMESPACE();
namespace parvis::cvf_internal::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// The target this copy of the bodies is compiled for; dispatching it names the target every
// other export of the file dispatches to.
int64_t CompiledTarget() { return HWY_TARGET; }

int LanesPerGroup() {
  const hn::ScalableTag<float> df;
  return static_cast<int>(hn::Lanes(df));
}

// Vectors of slices one task may sweep together (LaneArgs::vecs): 2 where the target has 32
// vector registers (AVX-512, NEON, SVE), which hold both vectors' running sums; 1 elsewhere.
int MaxVectorsPerTask() {
#if HWY_ARCH_X86 && HWY_TARGET >= HWY_AVX2
  return 1;
#else
  return 2;
#endif
}

// Steps [t_begin, t_end) of the top-to-bottom sweep over the slices d0 .. d0 + V lanes - 1 of
// one view, slices in vector lanes (see LaneScratch); the sweep's state stays in the scratch
// between calls, so a frame may be run in any split of its steps with the same result.
// Stage 1: box sums of p and I p; stage 2: the guided filter's a and b; stage 3: box sums of
// a and b, the filtered cost q = mean(a) . I + mean(b), and the winner-takes-all over the lanes.
// With V = 2 the two vectors share every per-pixel scalar (guide, colours, counts) and one
// reduction for the winner; each lane's arithmetic is the same as with V = 1, so the winners
// are the same bits whatever V.
template <int V>
void FilterSliceVectors(const LaneArgs& a) {
  static_assert(V == 1 || V == 2);
  const hn::ScalableTag<float> df;
  const int N = static_cast<int>(hn::Lanes(df));
  const int L = V * N;  // floats per x in every scratch row
  const ViewPlanes& R = *a.ref;
  const ViewPlanes& O = *a.other;
  const GuideRows& G = *a.guide;
  LaneScratch& s = *a.scratch;
  const CostParams& p = *a.cost;
  const int w = R.w, h = R.h, stride = R.stride, r = a.radius, ring = 2 * r + 2;
  const size_t row_floats = static_cast<size_t>(w) * L;     // one LI row of one channel
  const size_t vline = static_cast<size_t>(w + 2 * r) * L;  // one padded v channel
  if (a.t_begin == 0) {
    for (size_t i = 0; i < 4 * vline; i += N) {
      hn::Store(hn::Zero(df), df, s.v1 + i);
      hn::Store(hn::Zero(df), df, s.v2 + i);
    }
  }
  const auto lane = hn::Iota(df, 0.0f);
  const auto valid0 = hn::Lt(lane, hn::Set(df, static_cast<float>(a.count)));
  const auto valid1 = hn::Lt(lane, hn::Set(df, static_cast<float>(a.count - N)));
  const auto v_colour_w = hn::Set(df, 1.0f - p.alpha), v_grad_w = hn::Set(df, p.alpha);
  const auto v_tc = hn::Set(df, p.tc), v_tg = hn::Set(df, p.tg);
  const auto v_scale = hn::Set(df, p.color_scale);
  // The truncated maximum, evaluated with the very expression of the cost below so that a
  // saturated match and an out-of-image match cost exactly the same (no FMA/rounding skew).
  const auto v_max = hn::MulAdd(v_colour_w, v_tc, hn::Mul(v_grad_w, v_tg));
  const auto v_inf = hn::Set(df, std::numeric_limits<float>::infinity());
  // The guided filter is run on p - c0 with the guide I - 1/2 (ViewPlanes stores colours and
  // means shifted): covariances do not change, q only shifts by -c0 for every slice (the argmin
  // and sub-pixel parabola are unaffected), and the float sums of I p and the differences
  // mean(Ip) - mean(I) mean(p) lose far less to cancellation (on low-contrast images the
  // latter is 1e-4 of the former). Measured on Middlebury: 3-4 pixels per scene differed from
  // the double reference without the shifts, none with them.
  const auto v_c0 = hn::Mul(v_max, hn::Set(df, 0.5f));

  // Cost of a ref pixel x of colours (pc0, pc1, pc2) and gradient pg, lane k of vector v
  // comparing it with other x + sign (d0 + vN + k); oc: the other view's row.
  using VF = hn::Vec<decltype(df)>;
  auto cost_at = [&](const float* const* oc, int x, int v, VF pc0, VF pc1, VF pc2, VF pg) {
    const int dv = a.d0 + v * N;
    // Left view: matches x - dv - k, k = 0..N-1, descend: load ascending and reverse.
    // Right view: matches x + dv + k ascend.
    const int base = a.sign < 0 ? x - dv - (N - 1) : x + dv;
    auto load = [&](int c) {
      const auto m = hn::LoadU(df, oc[c] + base);
      return a.sign < 0 ? hn::Reverse(df, m) : m;
    };
    auto m = hn::Abs(hn::Sub(pc0, load(0)));
    m = hn::Add(m, hn::Abs(hn::Sub(pc1, load(1))));
    m = hn::Add(m, hn::Abs(hn::Sub(pc2, load(2))));
    m = hn::Mul(m, v_scale);
    const auto g = hn::Abs(hn::Sub(pg, load(3)));
    auto c = hn::MulAdd(v_colour_w, hn::Min(v_tc, m), hn::Mul(v_grad_w, hn::Min(v_tg, g)));
    if (p.truncated_border) {
      // Lanes whose match lies outside the other image: k > x - dv (left), k > w-1-x-dv (right).
      const int limit = a.sign < 0 ? x - dv : w - 1 - x - dv;
      c = hn::IfThenElse(hn::Gt(lane, hn::Set(df, static_cast<float>(limit))), v_max, c);
    }
    return hn::Sub(c, v_c0);
  };

  // One vector's vertical running-sum update of pass 1 at column i: + cost row y_add (computed,
  // and kept in the ring; its pixel's colours pa0..pa2 and gradient pg), - cost row y_sub (from
  // the ring; its colours ps0..ps2).
  auto update_v1 = [&](float* v, float* ca, const float* cs, const float* const* oc, int i, int vi,
                       VF pa0, VF pa1, VF pa2, VF pg, VF ps0, VF ps1, VF ps2) {
    auto t0 = hn::Load(df, v), t1 = hn::Load(df, v + vline);
    auto t2 = hn::Load(df, v + 2 * vline), t3 = hn::Load(df, v + 3 * vline);
    const size_t xi = static_cast<size_t>(i) * L + static_cast<size_t>(vi) * N;
    if (ca != nullptr) {
      const auto c = cost_at(oc, i, vi, pa0, pa1, pa2, pg);
      hn::Store(c, df, ca + xi);
      t0 = hn::Add(t0, c);
      t1 = hn::MulAdd(c, pa0, t1);
      t2 = hn::MulAdd(c, pa1, t2);
      t3 = hn::MulAdd(c, pa2, t3);
    }
    if (cs != nullptr) {
      const auto c = hn::Load(df, cs + xi);
      t0 = hn::Sub(t0, c);
      t1 = hn::NegMulAdd(c, ps0, t1);
      t2 = hn::NegMulAdd(c, ps1, t2);
      t3 = hn::NegMulAdd(c, ps2, t3);
    }
    hn::Store(t0, df, v);
    hn::Store(t1, df, v + vline);
    hn::Store(t2, df, v + 2 * vline);
    hn::Store(t3, df, v + 3 * vline);
  };

  // Each step is two passes along x, each fusing a vertical running-sum update of column i
  // with the horizontal running sum of the output column x = i - r, whose window's last column
  // i has just been updated: the sums stay in registers and the running-sum columns are re-read
  // from L1. Per element the operations and their order are those of separate full-row passes
  // (horizontal: the first window summed left to right, then + (in[x + 2r] - in[x - 1])).
  // The horizontal sums of vector 0 are h0..h3, of vector 1 k0..k3 (SVE vectors cannot live in
  // arrays).
#define PARVIS_CVF_HSUM(in, s0, s1, s2, s3)                                                  \
  do {                                                                                       \
    if (x == 0) {                                                                            \
      s0 = hn::Load(df, in), s1 = hn::Load(df, in + vline);                                  \
      s2 = hn::Load(df, in + 2 * vline), s3 = hn::Load(df, in + 3 * vline);                  \
      for (int k = 1; k <= 2 * r; ++k) {                                                     \
        const float* col = in + static_cast<size_t>(k) * L;                                  \
        s0 = hn::Add(s0, hn::Load(df, col));                                                 \
        s1 = hn::Add(s1, hn::Load(df, col + vline));                                         \
        s2 = hn::Add(s2, hn::Load(df, col + 2 * vline));                                     \
        s3 = hn::Add(s3, hn::Load(df, col + 3 * vline));                                     \
      }                                                                                      \
    } else {                                                                                 \
      const float* hi = in + static_cast<size_t>(2 * r) * L;                                 \
      const float* lo = in - L;                                                              \
      s0 = hn::Add(s0, hn::Sub(hn::Load(df, hi), hn::Load(df, lo)));                         \
      s1 = hn::Add(s1, hn::Sub(hn::Load(df, hi + vline), hn::Load(df, lo + vline)));         \
      s2 = hn::Add(s2, hn::Sub(hn::Load(df, hi + 2 * vline), hn::Load(df, lo + 2 * vline))); \
      s3 = hn::Add(s3, hn::Sub(hn::Load(df, hi + 3 * vline), hn::Load(df, lo + 3 * vline))); \
    }                                                                                        \
  } while (0)

  for (int t = a.t_begin; t < a.t_end; ++t) {
    // Pass 1: cost row t into the ring and v1 (+ row t, - row t - 2r - 1), then for the
    // output row yo = t - r the box means and the guided filter's a and b.
    const int y_add = t < h ? t : -1;
    const int y_sub = t - 2 * r - 1 >= 0 && t - 2 * r - 1 < h ? t - 2 * r - 1 : -1;
    const int yo = t - r;
    const bool do_ab = yo >= 0 && yo < h;
    {
      float* ca =
          y_add >= 0 ? s.cost_ring + static_cast<size_t>(y_add % ring) * row_floats : nullptr;
      const float* cs =
          y_sub >= 0 ? s.cost_ring + static_cast<size_t>(y_sub % ring) * row_floats : nullptr;
      const size_t ra = static_cast<size_t>(y_add) * stride,
                   rs = static_cast<size_t>(y_sub) * stride;
      const float* oc[4] = {};
      if (y_add >= 0) {
        for (int c = 0; c < 3; ++c) oc[c] = O.c[c] + static_cast<size_t>(y_add) * O.stride;
        oc[3] = O.grad + static_cast<size_t>(y_add) * O.stride;
      }
      const size_t grow = do_ab ? static_cast<size_t>(yo % G.rows) * G.stride : 0;
      const float icy = do_ab ? a.inv_count_y[yo] : 0.0f;
      float* ab = do_ab ? s.ab_ring + static_cast<size_t>(yo % ring) * 4 * row_floats : nullptr;
      auto h0 = hn::Zero(df), h1 = hn::Zero(df), h2 = hn::Zero(df), h3 = hn::Zero(df);
      auto k0 = hn::Zero(df), k1 = hn::Zero(df), k2 = hn::Zero(df), k3 = hn::Zero(df);
      const int iend = do_ab ? w + r : w;
      for (int i = 0; i < iend; ++i) {
        if (i < w) {
          float* v = s.v1 + static_cast<size_t>(i + r) * L;
          // The pixels' scalars, loaded once for both vectors (0 for a row not in the sums).
          const auto z = hn::Zero(df);
          const auto pa0 = ca != nullptr ? hn::Set(df, R.c[0][ra + i]) : z;
          const auto pa1 = ca != nullptr ? hn::Set(df, R.c[1][ra + i]) : z;
          const auto pa2 = ca != nullptr ? hn::Set(df, R.c[2][ra + i]) : z;
          const auto pg = ca != nullptr ? hn::Set(df, R.grad[ra + i]) : z;
          const auto ps0 = cs != nullptr ? hn::Set(df, R.c[0][rs + i]) : z;
          const auto ps1 = cs != nullptr ? hn::Set(df, R.c[1][rs + i]) : z;
          const auto ps2 = cs != nullptr ? hn::Set(df, R.c[2][rs + i]) : z;
          update_v1(v, ca, cs, oc, i, 0, pa0, pa1, pa2, pg, ps0, ps1, ps2);
          if constexpr (V == 2)
            update_v1(v + N, ca, cs, oc, i, 1, pa0, pa1, pa2, pg, ps0, ps1, ps2);
        }
        if (!do_ab || i < r) continue;
        const int x = i - r;
        const float* in = s.v1 + static_cast<size_t>(x) * L;  // padded column x: image x - r
        PARVIS_CVF_HSUM(in, h0, h1, h2, h3);
        if constexpr (V == 2) PARVIS_CVF_HSUM(in + N, k0, k1, k2, k3);
        const auto ic = hn::Set(df, a.inv_count_x[x] * icy);
        const auto m0 = hn::Set(df, G.mean[0][grow + x]);
        const auto m1 = hn::Set(df, G.mean[1][grow + x]);
        const auto m2 = hn::Set(df, G.mean[2][grow + x]);
        const auto i0 = hn::Set(df, G.inv[0][grow + x]), i1 = hn::Set(df, G.inv[1][grow + x]);
        const auto i2 = hn::Set(df, G.inv[2][grow + x]), i3 = hn::Set(df, G.inv[3][grow + x]);
        const auto i4 = hn::Set(df, G.inv[4][grow + x]), i5 = hn::Set(df, G.inv[5][grow + x]);
        auto guided = [&](decltype(h0) s0, decltype(h0) s1, decltype(h0) s2, decltype(h0) s3,
                          float* out) {
          const auto mp = hn::Mul(s0, ic);
          const auto cov0 = hn::NegMulAdd(m0, mp, hn::Mul(s1, ic));
          const auto cov1 = hn::NegMulAdd(m1, mp, hn::Mul(s2, ic));
          const auto cov2 = hn::NegMulAdd(m2, mp, hn::Mul(s3, ic));
          const auto a0 = hn::MulAdd(i0, cov0, hn::MulAdd(i1, cov1, hn::Mul(i2, cov2)));
          const auto a1 = hn::MulAdd(i1, cov0, hn::MulAdd(i3, cov1, hn::Mul(i4, cov2)));
          const auto a2 = hn::MulAdd(i2, cov0, hn::MulAdd(i4, cov1, hn::Mul(i5, cov2)));
          const auto b = hn::NegMulAdd(a0, m0, hn::NegMulAdd(a1, m1, hn::NegMulAdd(a2, m2, mp)));
          hn::Store(a0, df, out);
          hn::Store(a1, df, out + row_floats);
          hn::Store(a2, df, out + 2 * row_floats);
          hn::Store(b, df, out + 3 * row_floats);
        };
        const size_t xi = static_cast<size_t>(x) * L;
        guided(h0, h1, h2, h3, ab + xi);
        if constexpr (V == 2) guided(k0, k1, k2, k3, ab + xi + N);
      }
    }
    if (yo < 0) continue;
    // Pass 2: v2 (+ a, b of row yo, - those of row yo - 2r - 1), then for the output row
    // yq = t - 2r the filtered cost q = mean(a) . I + mean(b) and the winner over the lanes.
    const int yq = t - 2 * r;
    const bool do_q = yq >= 0 && yq < h;
    {
      const int ab_add = yo < h ? yo : -1;
      const int ab_sub = yo - 2 * r - 1 >= 0 && yo - 2 * r - 1 < h ? yo - 2 * r - 1 : -1;
      const float* aa =
          ab_add >= 0 ? s.ab_ring + static_cast<size_t>(ab_add % ring) * 4 * row_floats : nullptr;
      const float* as =
          ab_sub >= 0 ? s.ab_ring + static_cast<size_t>(ab_sub % ring) * 4 * row_floats : nullptr;
      const size_t row = static_cast<size_t>(do_q ? yq : 0) * stride;
      const size_t vrow = static_cast<size_t>(do_q ? yq : 0) * a.volume_stride;
      const float icy = do_q ? a.inv_count_y[yq] : 0.0f;
      float* wta_cost = do_q ? s.wta_cost + static_cast<size_t>(yq - a.wta_row0) * w : nullptr;
      int32_t* wta_d = do_q ? s.wta_d + static_cast<size_t>(yq - a.wta_row0) * w : nullptr;
      auto h0 = hn::Zero(df), h1 = hn::Zero(df), h2 = hn::Zero(df), h3 = hn::Zero(df);
      auto k0 = hn::Zero(df), k1 = hn::Zero(df), k2 = hn::Zero(df), k3 = hn::Zero(df);
      const int iend = do_q ? w + r : w;
      for (int i = 0; i < iend; ++i) {
        if (i < w) {
          const size_t xi = static_cast<size_t>(i) * L;
          float* v = s.v2 + static_cast<size_t>(i + r) * L;
          for (int c = 0; c < 4; ++c) {
            for (int vi = 0; vi < V; ++vi) {
              const size_t o = static_cast<size_t>(vi) * N;
              auto t2 = hn::Load(df, v + c * vline + o);
              if (aa != nullptr) t2 = hn::Add(t2, hn::Load(df, aa + c * row_floats + xi + o));
              if (as != nullptr) t2 = hn::Sub(t2, hn::Load(df, as + c * row_floats + xi + o));
              hn::Store(t2, df, v + c * vline + o);
            }
          }
        }
        if (!do_q || i < r) continue;
        const int x = i - r;
        const float* in = s.v2 + static_cast<size_t>(x) * L;
        PARVIS_CVF_HSUM(in, h0, h1, h2, h3);
        if constexpr (V == 2) PARVIS_CVF_HSUM(in + N, k0, k1, k2, k3);
        const auto c0 = hn::Set(df, R.c[0][row + x]), c1 = hn::Set(df, R.c[1][row + x]);
        const auto c2 = hn::Set(df, R.c[2][row + x]);
        const auto ic = hn::Set(df, a.inv_count_x[x] * icy);
        auto filtered = [&](decltype(h0) s0, decltype(h0) s1, decltype(h0) s2, decltype(h0) s3) {
          auto q = hn::MulAdd(s0, c0, s3);
          q = hn::MulAdd(s1, c1, q);
          q = hn::MulAdd(s2, c2, q);
          return hn::Mul(q, ic);
        };
        const auto q0 = hn::IfThenElse(valid0, filtered(h0, h1, h2, h3), v_inf);
        if constexpr (V == 1) {
          const auto lowest = hn::MinOfLanes(df, q0);
          wta_cost[x] = hn::GetLane(lowest);
          wta_d[x] = a.d0 + static_cast<int32_t>(hn::FindFirstTrue(df, hn::Eq(q0, lowest)));
          if (a.volume != nullptr) hn::Store(q0, df, s.q);
        } else {
          const auto q1 = hn::IfThenElse(valid1, filtered(k0, k1, k2, k3), v_inf);
          const auto lowest = hn::MinOfLanes(df, hn::Min(q0, q1));
          wta_cost[x] = hn::GetLane(lowest);
          // Ties go to the smaller disparity: vector 0's lanes first.
          const intptr_t first0 = hn::FindFirstTrue(df, hn::Eq(q0, lowest));
          wta_d[x] =
              a.d0 + static_cast<int32_t>(
                         first0 >= 0 ? first0 : N + hn::FindFirstTrue(df, hn::Eq(q1, lowest)));
          if (a.volume != nullptr) {
            hn::Store(q0, df, s.q);
            hn::Store(q1, df, s.q + N);
          }
        }
        if (a.volume != nullptr) {
          for (int kk = 0; kk < a.count; ++kk) {
            a.volume[a.volume_plane * (a.d0 + kk) + vrow + x] = s.q[kk];
          }
        }
      }
    }
  }
#undef PARVIS_CVF_HSUM
}

void FilterSliceLanes(const LaneArgs& a) {
  if (a.vecs == 2) {
    FilterSliceVectors<2>(a);
  } else {
    FilterSliceVectors<1>(a);
  }
}

// The guide statistics (GuideStream in cvf.cc) in double, whole vectors and then a scalar tail,
// each expression in the order of ref::'s. A compiler may still contract a multiply and an add
// into an FMA where the target has one (GCC does, for vector code too): a statistic then moves
// by an ulp of a double, far below what changes a winner (CvfVsReference holds on every target).

// col[x] += sign * a[x] (b null) or sign * a[x] b[x], x in [0, w).
void AccumulateColumns(double* HWY_RESTRICT col, const double* HWY_RESTRICT a,
                       const double* HWY_RESTRICT b, int w, int sign) {
  int x = 0;
#if HWY_HAVE_FLOAT64
  const hn::ScalableTag<double> dd;
  const int N = static_cast<int>(hn::Lanes(dd));
  for (; x + N <= w; x += N) {
    auto v = hn::LoadU(dd, a + x);
    if (b != nullptr) v = hn::Mul(v, hn::LoadU(dd, b + x));
    const auto c = hn::LoadU(dd, col + x);
    hn::StoreU(sign > 0 ? hn::Add(c, v) : hn::Sub(c, v), dd, col + x);
  }
#endif
  for (; x < w; ++x) {
    const double v = b != nullptr ? a[x] * b[x] : a[x];
    col[x] = sign > 0 ? col[x] + v : col[x] - v;
  }
}

// out[x] = (prefix[x1 + 1] - prefix[x0]) / ((x1 - x0 + 1) ny), [x0, x1] = [x - r, x + r] clipped
// to [0, w - 1]: the box means of one statistic's row from its prefix sums.
void BoxMeanRow(const double* HWY_RESTRICT prefix, double* HWY_RESTRICT out, int w, int r, int ny) {
  auto clipped = [&](int x) {
    const int x0 = std::max(0, x - r), x1 = std::min(w - 1, x + r);
    out[x] = (prefix[x1 + 1] - prefix[x0]) / ((x1 - x0 + 1) * ny);
  };
  // Inside [r, w - 1 - r] the window is whole.
  const int in0 = std::min(r, w), in1 = std::max(in0, w - r);
  const double whole = (2 * r + 1) * ny;
  for (int x = 0; x < in0; ++x) clipped(x);
  int x = in0;
#if HWY_HAVE_FLOAT64
  const hn::ScalableTag<double> dd;
  const int N = static_cast<int>(hn::Lanes(dd));
  const auto vw = hn::Set(dd, whole);
  for (; x + N <= in1; x += N) {
    const auto s = hn::Sub(hn::LoadU(dd, prefix + x + r + 1), hn::LoadU(dd, prefix + x - r));
    hn::StoreU(hn::Div(s, vw), dd, out + x);
  }
#endif
  for (; x < in1; ++x) out[x] = (prefix[x + r + 1] - prefix[x - r]) / whole;
  for (x = in1; x < w; ++x) clipped(x);
}

void GuideInverseRow(const GuideInverseArgs& g) {
  const double* const* mean = g.mean;
  const double eps = g.eps;
  int x = 0;
#if HWY_HAVE_FLOAT64
  const hn::ScalableTag<double> dd;
  const hn::Rebind<float, decltype(dd)> df;
  const int N = static_cast<int>(hn::Lanes(dd));
  const auto veps = hn::Set(dd, eps), vshift = hn::Set(dd, double{kColourShift});
  const auto one = hn::Set(dd, 1.0);
  for (; x + N <= g.w; x += N) {
    auto ld = [&](int k) { return hn::LoadU(dd, mean[k] + x); };
    const auto m0 = ld(0), m1 = ld(1), m2 = ld(2);
    const auto a = hn::Add(hn::Sub(ld(3), hn::Mul(m0, m0)), veps);
    const auto bb = hn::Sub(ld(4), hn::Mul(m0, m1));
    const auto c = hn::Sub(ld(5), hn::Mul(m0, m2));
    const auto d = hn::Add(hn::Sub(ld(6), hn::Mul(m1, m1)), veps);
    const auto e = hn::Sub(ld(7), hn::Mul(m1, m2));
    const auto f = hn::Add(hn::Sub(ld(8), hn::Mul(m2, m2)), veps);
    const auto i00 = hn::Sub(hn::Mul(d, f), hn::Mul(e, e));
    const auto i01 = hn::Sub(hn::Mul(c, e), hn::Mul(bb, f));
    const auto i02 = hn::Sub(hn::Mul(bb, e), hn::Mul(c, d));
    const auto i11 = hn::Sub(hn::Mul(a, f), hn::Mul(c, c));
    const auto i12 = hn::Sub(hn::Mul(bb, c), hn::Mul(a, e));
    const auto i22 = hn::Sub(hn::Mul(a, d), hn::Mul(bb, bb));
    const auto det = hn::Add(hn::Add(hn::Mul(a, i00), hn::Mul(bb, i01)), hn::Mul(c, i02));
    const auto inv_det = hn::Div(one, det);
    auto st = [&](decltype(m0) v, float* out) { hn::StoreU(hn::DemoteTo(df, v), df, out + x); };
    st(hn::Sub(m0, vshift), g.out_mean[0]);
    st(hn::Sub(m1, vshift), g.out_mean[1]);
    st(hn::Sub(m2, vshift), g.out_mean[2]);
    st(hn::Mul(i00, inv_det), g.out_inv[0]);
    st(hn::Mul(i01, inv_det), g.out_inv[1]);
    st(hn::Mul(i02, inv_det), g.out_inv[2]);
    st(hn::Mul(i11, inv_det), g.out_inv[3]);
    st(hn::Mul(i12, inv_det), g.out_inv[4]);
    st(hn::Mul(i22, inv_det), g.out_inv[5]);
  }
#endif
  for (; x < g.w; ++x) {
    const double m0 = mean[0][x], m1 = mean[1][x], m2 = mean[2][x];
    const double a = mean[3][x] - m0 * m0 + eps, bb = mean[4][x] - m0 * m1,
                 c = mean[5][x] - m0 * m2, d = mean[6][x] - m1 * m1 + eps, e = mean[7][x] - m1 * m2,
                 f = mean[8][x] - m2 * m2 + eps;
    const double i00 = d * f - e * e, i01 = c * e - bb * f, i02 = bb * e - c * d;
    const double i11 = a * f - c * c, i12 = bb * c - a * e, i22 = a * d - bb * bb;
    const double inv_det = 1.0 / (a * i00 + bb * i01 + c * i02);
    g.out_mean[0][x] = static_cast<float>(m0 - kColourShift);
    g.out_mean[1][x] = static_cast<float>(m1 - kColourShift);
    g.out_mean[2][x] = static_cast<float>(m2 - kColourShift);
    g.out_inv[0][x] = static_cast<float>(i00 * inv_det);
    g.out_inv[1][x] = static_cast<float>(i01 * inv_det);
    g.out_inv[2][x] = static_cast<float>(i02 * inv_det);
    g.out_inv[3][x] = static_cast<float>(i11 * inv_det);
    g.out_inv[4][x] = static_cast<float>(i12 * inv_det);
    g.out_inv[5][x] = static_cast<float>(i22 * inv_det);
  }
}

// Weighted median of the filled disparities in the window around (x, y): weights
// exp(spatial - |I(q) - I(p)|^2 / sigma_c^2); the lowest disparity d of the window's range at
// which the weights of the pixels with disparity <= d reach half the total.
// col_min / col_max: per column, the lowest / highest filled disparity over the window's rows
// (MedianColumnRange for row y). wbuf: MedianWeightFloats(radius, Lanes) floats of scratch,
// dbuf: as many int32s.
int WeightedMedian(const MedianArgs& m, int x, int y, const int* HWY_RESTRICT col_min,
                   const int* HWY_RESTRICT col_max, float* HWY_RESTRICT wbuf,
                   int32_t* HWY_RESTRICT dbuf) {
  const hn::ScalableTag<float> df;
  const hn::RebindToSigned<decltype(df)> di;
  const int N = static_cast<int>(hn::Lanes(df));
  const ViewPlanes& L = *m.left;
  const int w = L.w, h = L.h, mr = m.radius, D = m.num_disparities;
  const int qx0 = std::max(0, x - mr), qx1 = std::min(w - 1, x + mr);
  const int n = qx1 - qx0 + 1;
  const int qy0 = std::max(0, y - mr), qy1 = std::min(h - 1, y + mr);
  // The window's disparity range bounds the work; a window holding a single
  // disparity (common inside occlusions, where the fill copies one value) is its own median.
  int dmin = D, dmax = -1;
  for (int i = qx0; i <= qx1; ++i)
    dmin = std::min(dmin, col_min[i]), dmax = std::max(dmax, col_max[i]);
  if (dmin == dmax) return dmin;
  const size_t pi = static_cast<size_t>(y) * L.stride + x;
  const auto pr = hn::Set(df, L.c[0][pi]), pg = hn::Set(df, L.c[1][pi]);
  const auto pb = hn::Set(df, L.c[2][pi]);
  const auto vic = hn::Set(df, m.inv_c2);
  // The exponents and the disparities, window row k at k n of wbuf and dbuf: a window row
  // (2 radius + 1 = 19 by default) fills whole vectors badly, so everything after runs over the
  // rows packed end to end. A whole-vector store runs past n into the next row's place, which
  // that row then overwrites.
  for (int qy = qy0; qy <= qy1; ++qy) {
    // Rows of the planes and of the spatial table are padded (see cvf.cc), so whole-vector
    // loads past n stay inside the allocation; the filled map is not, so its row is copied.
    const size_t q = static_cast<size_t>(qy) * L.stride + qx0;
    const float* sw =
        m.spatial + static_cast<size_t>(qy - y + mr) * m.spatial_stride + (qx0 - x + mr);
    const size_t k = static_cast<size_t>(qy - qy0) * n;
    for (int i = 0; i < n; i += N) {
      const auto dr = hn::Sub(hn::LoadU(df, L.c[0] + q + i), pr);
      const auto dg = hn::Sub(hn::LoadU(df, L.c[1] + q + i), pg);
      const auto db = hn::Sub(hn::LoadU(df, L.c[2] + q + i), pb);
      const auto c2 = hn::MulAdd(dr, dr, hn::MulAdd(dg, dg, hn::Mul(db, db)));
      hn::StoreU(hn::NegMulAdd(c2, vic, hn::LoadU(df, sw + i)), df, wbuf + k + i);
    }
    const int* frow = m.filled + static_cast<size_t>(qy) * w + qx0;
    std::copy(frow, frow + n, dbuf + k);
  }
  // Exp is lane-wise, so each weight is the one it would be in its row's own vector. Past the
  // last weight: weight 0 and a disparity no pixel has, up to the next whole vector.
  const int packed = (qy1 - qy0 + 1) * n;
  const int padded = (packed + N - 1) / N * N;
  for (int j = 0; j < padded; j += N)
    hn::StoreU(hn::Exp(df, hn::LoadU(df, wbuf + j)), df, wbuf + j);
  for (int j = packed; j < padded; ++j) wbuf[j] = 0.0f, dbuf[j] = -1;
  auto total = hn::Zero(df);
  for (int j = 0; j < padded; j += N) total = hn::Add(total, hn::LoadU(df, wbuf + j));
  const float half = 0.5f * hn::GetLane(hn::SumOfLanes(df, total));
  // The weight of disparity d, d ascending from dmin, until the running sum reaches half:
  // compares and masked adds over the packed window, no scatter into a histogram (one bin
  // updated by consecutive pixels chains every add on the previous one's store).
  auto cum = hn::Zero(df);
  for (int d = dmin; d < dmax; ++d) {
    const auto vd = hn::Set(di, d);
    for (int j = 0; j < padded; j += N) {
      const auto same = hn::RebindMask(df, hn::Eq(hn::LoadU(di, dbuf + j), vd));
      cum = hn::Add(cum, hn::IfThenElseZero(same, hn::LoadU(df, wbuf + j)));
    }
    if (hn::GetLane(hn::SumOfLanes(df, cum)) >= half) return d;
  }
  return dmax;
}

}  // namespace parvis::cvf_internal::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // PARVIS_STEREO_CVF_INL_H_ toggle
