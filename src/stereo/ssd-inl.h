// Highway body of SSD stereo, compiled once per SIMD target (see ssd.cc). One call matches a
// stripe of rows of one view with disparities in vector lanes: for every column u the vertical
// window sums of all D disparities (`col`, one u32 vector per group of N disparities) are
// kept up to date by adding the squared differences of the row entering the window and
// subtracting those of the row leaving it; the horizontal window sum of every disparity is a
// running sum along x (`hs`). So a pixel-disparity costs the same for any window size.
//
// Integer widths: a squared difference is <= 255^2 = 65025 < 2^16, a column sum <= 31 * 65025
// < 2^21, a window sum <= 961 * 65025 < 2^26, the 5-window cost <= 3 * 961 * 65025 < 2^28, so
// u32 lanes hold every value exactly; intermediate wrap-around of the unsigned updates
// (col + new - old) cancels modulo 2^32 because the result is in range. With packed keys
// (PassArgs::pack_bits) every sum is 64 times larger and still below 2^32 (ssd.cc decides).

#if defined(PARVIS_STEREO_SSD_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef PARVIS_STEREO_SSD_INL_H_
#undef PARVIS_STEREO_SSD_INL_H_
#else
#define PARVIS_STEREO_SSD_INL_H_
#endif

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <hwy/highway.h>

#include "stereo/ssd_internal.h"

HWY_BEFORE_NAMESPACE();
namespace parvis::ssd_internal::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using DU = hn::ScalableTag<uint32_t>;
using VU = hn::Vec<DU>;

// The target this copy of the bodies is compiled for; dispatching it names the target every
// other export of the file dispatches to.
int64_t CompiledTarget() { return HWY_TARGET; }

int LanesU32() { return static_cast<int>(hn::Lanes(DU())); }

namespace {

// One image row of the pass: l[c] = L(u) at column index c = u + pad; r[d - c] = R(u - d).
struct RowPair {
  const uint8_t* l;
  const uint8_t* r;
};

// What a column sum changes by when row `add` enters the window and row `sub` leaves it:
// e_add - e_sub = a^2 - s^2 = (a - s)(a + s) with a = L_add - R_add, s = L_sub - R_sub, so
// with the per-row differences and sums below one multiplication per lane gives the update
// (two squares and a subtraction otherwise). dl, sl: L_add -+ L_sub per column index;
// dr, sr: R_add -+ R_sub per reversed-row index, offset like RowPair::r. All fit 16 bits
// (|.| <= 510, sl and sr times 2^pack_bits <= 32640); the product needs 25.
struct Delta {
  int32_t* dl;
  int32_t* sl;
  int16_t* dr;
  int16_t* sr;
};

// The running window sums of PlainRow<kG> with kG > 0: an array of kG vectors the compiler
// keeps in registers once the loops over the groups are unrolled. SVE vectors are sizeless and
// cannot be array elements, so on SVE targets (HWY_HAVE_SCALABLE) only kG = 0 (sums in memory)
// is instantiated, and RegisterSums<0> is an empty stand-in on every target.
struct NoRegisterSums {};
template <int kG>
struct RegisterSumsOf;
template <>
struct RegisterSumsOf<0> {
  using type = NoRegisterSums;
};
#if !HWY_HAVE_SCALABLE
template <int kG>
struct RegisterSumsOf {
  using type = VU[kG];
};
inline constexpr int kMaxRegisterGroups = 8;
#else
inline constexpr int kMaxRegisterGroups = 0;
#endif
template <int kG>
using RegisterSums = typename RegisterSumsOf<kG>::type;

class Matcher {
 public:
  explicit Matcher(const PassArgs& a) : a_(a), N_(static_cast<int>(hn::Lanes(DU()))) {
    hn::Store(hn::Iota(DU(), 0), DU(), lane_);
    // j = w - 1 + pad - u + d0 = (w - 1 + 2 pad) - c + d0.
    j0_ = a.w - 1 + 2 * a.pad;
  }

  RowPair Row(int y) const {
    const size_t row = static_cast<size_t>(std::clamp(y, 0, a_.h - 1)) * a_.row_stride;
    return {a_.left_rows + row, a_.right_rev_rows + row + j0_};
  }

  // (L(u) - R(u - d))^2 for d = d0 .. d0 + N - 1, column index c, with lv = Set(L(u)); in u32
  // the wrapped difference squares to the exact value modulo 2^32 (and the value is < 2^16).
  HWY_INLINE VU E(const RowPair& p, VU lv, int c, int d0) const {
    const hn::Rebind<uint8_t, DU> d8;
    const VU rv = hn::PromoteTo(DU(), hn::LoadU(d8, p.r - c + d0));
    const VU diff = hn::Sub(lv, rv);
    return hn::Mul(diff, diff);
  }
  HWY_INLINE VU L(const RowPair& p, int c) const { return hn::Set(DU(), p.l[c]); }

  // Fills `out` (storage for `columns` column indices and the reversed rows) for the rows
  // add and sub; returns it with dr/sr offset like RowPair::r.
  Delta PrepareDelta(const RowPair& add, const RowPair& sub, const Delta& out) const {
    const int columns = a_.w + 2 * a_.pad, len = a_.w + 2 * a_.pad + a_.d_pad;
    // With packing, the sums carry the factor 2^pack_bits (|sr| 2^6 <= 32640 fits int16).
    const int b = a_.pack_bits;
    for (int c = 0; c < columns; ++c) {
      out.dl[c] = int32_t{add.l[c]} - int32_t{sub.l[c]};
      out.sl[c] = (int32_t{add.l[c]} + int32_t{sub.l[c]}) << b;
    }
    const uint8_t* ra = add.r - j0_;
    const uint8_t* rs = sub.r - j0_;
    for (int j = 0; j < len; ++j) {
      out.dr[j] = static_cast<int16_t>(int{ra[j]} - int{rs[j]});
      out.sr[j] = static_cast<int16_t>((int{ra[j]} + int{rs[j]}) << b);
    }
    return {out.dl, out.sl, out.dr + j0_, out.sr + j0_};
  }

  // e_add - e_sub for the N disparities from d0 at column index c, as u32 modulo 2^32.
  HWY_INLINE VU Change(const Delta& t, hn::Vec<hn::RebindToSigned<DU>> dl,
                       hn::Vec<hn::RebindToSigned<DU>> sl, int c, int d0) const {
    const hn::RebindToSigned<DU> di;
    const hn::Rebind<int16_t, decltype(di)> d16;
    const auto dr = hn::PromoteTo(di, hn::LoadU(d16, t.dr - c + d0));
    const auto sr = hn::PromoteTo(di, hn::LoadU(d16, t.sr - c + d0));
    return hn::BitCast(DU(), hn::Mul(hn::Sub(dl, dr), hn::Sub(sl, sr)));
  }

  // col[c] = sum of E over the rows y_first .. y_last (clamped) for c in [0, columns), times
  // 2^pack_bits. The rows are summed in a register and each column sum stored once (summing
  // row by row into `col` measured 17 % of the plain kernel's time on Teddy, D = 64, window 9,
  // stripes of 32 rows, AVX3).
  void InitColumns(uint32_t* col, int columns, int y_first, int y_last) const {
    const DU du;
    RowPair rows[64];  // window <= 31 rows
    const int n = y_last - y_first + 1;
    for (int k = 0; k < n; ++k) rows[k] = Row(y_first + k);
    for (int c = 0; c < columns; ++c) {
      uint32_t* cc = col + static_cast<size_t>(c) * a_.d_pad;
      for (int d0 = 0; d0 < a_.d_pad; d0 += N_) {
        VU acc = hn::Zero(du);
        for (int k = 0; k < n; ++k) acc = hn::Add(acc, E(rows[k], L(rows[k], c), c, d0));
        hn::Store(hn::ShiftLeftSame(acc, a_.pack_bits), du, cc + d0);
      }
    }
  }

  // col[c] += e_add - e_sub.
  HWY_INLINE void UpdateColumn(uint32_t* cc, const Delta& t, int c) const {
    const DU du;
    const hn::RebindToSigned<DU> di;
    const auto dl = hn::Set(di, t.dl[c]), sl = hn::Set(di, t.sl[c]);
    for (int d0 = 0; d0 < a_.d_pad; d0 += N_) {
      hn::Store(hn::Add(hn::Load(du, cc + d0), Change(t, dl, sl, c, d0)), du, cc + d0);
    }
  }

  // The winner of the costs in `cost` (d_pad values) over d = 0 .. min(D - 1, x): the
  // smallest cost, ties to the smaller d. `best` is the lane-wise minimum over the valid
  // lanes, already computed by the caller.
  HWY_INLINE int32_t Winner(const uint32_t* cost, VU best) const {
    const DU du;
    const VU m = hn::MinOfLanes(du, best);
    // The valid lanes (d <= limit) come before every invalid one in d order, and at least one
    // valid lane equals m, so the first match in d order is valid. Scanned downwards with
    // selects, not an early exit: the winner's group is random and a branch mispredicts.
    int32_t d = 0;
    for (int d0 = a_.d_pad - N_; d0 >= 0; d0 -= N_) {
      const intptr_t k = hn::FindFirstTrue(du, hn::Eq(hn::Load(du, cost + d0), m));
      d = k >= 0 ? static_cast<int32_t>(d0 + k) : d;
    }
    return d;
  }

  // 0, 1, .., N - 1 (see lane_).
  HWY_INLINE VU LaneIndex() const { return hn::Load(DU(), lane_); }

  // Lane-wise minimum update over the valid disparities d <= limit; lane: LaneIndex().
  HWY_INLINE VU MinValid(VU best, VU v, int d0, int limit, VU lane) const {
    const DU du;
    if (d0 + N_ - 1 <= limit) return hn::Min(best, v);
    // Signed compare: Highway 1.0.3 has no unsigned <= on x86; d < 2^31 anyway.
    const hn::RebindToSigned<DU> di;
    const auto valid =
        hn::Lt(hn::BitCast(di, hn::Add(lane, hn::Set(du, d0))), hn::Set(di, limit + 1));
    return hn::Min(best, hn::IfThenElse(hn::RebindMask(du, valid), v, hn::Set(du, ~0u)));
  }

  // ---- plain SSD ----
  // One output row. kG > 0: d_pad = kG N and the running window sums stay in registers;
  // kG = 0: any d_pad, the sums live in `hs_mem`.
  template <bool kUpdate, int kG, bool kPacked>
  void PlainRow(uint32_t* col, uint32_t* hs_mem, const Delta& t, int32_t* out) const {
    const DU du;
    const hn::RebindToSigned<DU> di;
    // Locals, not members: the stores through uint32_t* below would make the compiler
    // reload every member each time.
    const int w = a_.w, r = a_.r, D = a_.D, dp = a_.d_pad, N = N_;
    const int G = kG > 0 ? kG : dp / N;
    const int32_t* t_dl = t.dl;
    const int32_t* t_sl = t.sl;
    const VU lane = LaneIndex();
    // Lanes d >= D of the last group must never win: OR-ing all ones into them costs one op
    // on that group only.
    const VU tail_poison = hn::IfThenElseZero(
        hn::RebindMask(du, hn::Gt(hn::BitCast(di, hn::Add(lane, hn::Set(du, (G - 1) * N))),
                                  hn::Set(di, D - 1))),
        hn::Set(du, ~0u));
    const bool has_tail = dp != D;
    // kG > 0: the running sums stay in registers (fully unrolled loops over g, no lambdas,
    // no pointers to the array).
    RegisterSums<kG> hs_reg;
    if (kUpdate) {
      for (int c = 0; c <= 2 * r; ++c) UpdateColumn(col + static_cast<size_t>(c) * dp, t, c);
    }
    int x = 0;
    VU best = hn::Set(du, ~0u);
    // x = 0: columns u in [-r, r] are column indices [0, 2r].
    HWY_UNROLL(8)
    for (int g = 0; g < G; ++g) {
      VU sum = hn::Zero(du);
      for (int c = 0; c <= 2 * r; ++c) {
        sum = hn::Add(sum, hn::Load(du, col + static_cast<size_t>(c) * dp + g * N));
      }
      if constexpr (kG > 0) {
        hs_reg[g] = sum;
      } else {
        hn::Store(sum, du, hs_mem + g * N);
      }
      best = MinValid(best, kPacked ? hn::Or(sum, hn::Add(lane, hn::Set(du, g * N))) : sum,
                      g * N, 0, lane);
    }
    for (;;) {
      // Winner: the smallest d whose sum equals the minimum, without a data-dependent branch
      // (the winner's group is random; a branch per group mispredicts).
      if constexpr (kPacked) {
        out[x] = static_cast<int32_t>(hn::GetLane(hn::MinOfLanes(du, best)) & 63u);
        if (++x == w) break;
      }
      const VU m = hn::MinOfLanes(du, best);
      // Descending, so the last assignment is the first group holding the minimum; the
      // selects compile to conditional moves.
      int32_t d = 0;
      HWY_UNROLL(8)
      for (int g = G - 1; g >= 0 && !kPacked; --g) {
        VU v;
        if constexpr (kG > 0) {
          v = hs_reg[g];
        } else {
          v = hn::Load(du, hs_mem + g * N);
        }
        const intptr_t k = hn::FindFirstTrue(du, hn::Eq(v, m));
        d = k >= 0 ? static_cast<int32_t>(g * N + k) : d;
      }
      if constexpr (!kPacked) {
        out[x] = d;
        if (++x == w) break;
      }
      const int cn = x + 2 * r, co = x - 1;  // u = x + r enters, u = x - r - 1 leaves
      uint32_t* cnp = col + static_cast<size_t>(cn) * dp;
      const uint32_t* cop = col + static_cast<size_t>(co) * dp;
      const auto dl = hn::Set(di, t_dl[cn]), sl = hn::Set(di, t_sl[cn]);
      // Near the left border (x < d_pad) some lanes have d > x: masked; elsewhere only the
      // lanes past D of the last group are.
      const bool border = x < dp;
      best = hn::Set(du, ~0u);
      HWY_UNROLL(8)
      for (int g = 0; g < G; ++g) {
        const int d0 = g * N;
        VU cv = hn::Load(du, cnp + d0);
        if (kUpdate) {
          cv = hn::Add(cv, Change(t, dl, sl, cn, d0));
          hn::Store(cv, du, cnp + d0);
        }
        VU prev;
        if constexpr (kG > 0) {
          prev = hs_reg[g];
        } else {
          prev = hn::Load(du, hs_mem + d0);
        }
        const VU sum = hn::Sub(hn::Add(prev, cv), hn::Load(du, cop + d0));
        if constexpr (kG > 0) {
          hs_reg[g] = sum;
        } else {
          hn::Store(sum, du, hs_mem + d0);
        }
        const VU key = kPacked ? hn::Or(sum, hn::Add(lane, hn::Set(du, d0))) : sum;
        if (HWY_UNLIKELY(border)) {
          best = MinValid(best, key, d0, std::min(x, D - 1), lane);
        } else if (g == G - 1 && has_tail) {
          best = hn::Min(best, hn::Or(key, tail_poison));
        } else {
          best = hn::Min(best, key);
        }
      }
    }
  }

  template <bool kUpdate, bool kPacked>
  void PlainRowDispatch(uint32_t* col, uint32_t* hs, const Delta& t, int32_t* out) const {
    // Register-resident running sums up to 8 vectors (D <= 128 on AVX-512, <= 64 on AVX2);
    // none on SVE (kMaxRegisterGroups = 0).
    if constexpr (kMaxRegisterGroups >= 8) {
      switch (a_.d_pad / N_) {
        case 1: return PlainRow<kUpdate, 1, kPacked>(col, hs, t, out);
        case 2: return PlainRow<kUpdate, 2, kPacked>(col, hs, t, out);
        case 3: return PlainRow<kUpdate, 3, kPacked>(col, hs, t, out);
        case 4: return PlainRow<kUpdate, 4, kPacked>(col, hs, t, out);
        case 5: return PlainRow<kUpdate, 5, kPacked>(col, hs, t, out);
        case 6: return PlainRow<kUpdate, 6, kPacked>(col, hs, t, out);
        case 7: return PlainRow<kUpdate, 7, kPacked>(col, hs, t, out);
        case 8: return PlainRow<kUpdate, 8, kPacked>(col, hs, t, out);
        default: break;
      }
    }
    return PlainRow<kUpdate, 0, kPacked>(col, hs, t, out);
  }

  template <bool kUpdate>
  void PlainRowDispatch(uint32_t* col, uint32_t* hs, const Delta& t, int32_t* out) const {
    if (a_.pack_bits > 0) {
      PlainRowDispatch<kUpdate, true>(col, hs, t, out);
    } else {
      PlainRowDispatch<kUpdate, false>(col, hs, t, out);
    }
  }

  size_t DeltaWords() const { return DeltaScratchWords(a_); }
  // Scratch for the delta rows of one engine, after `words`.
  Delta DeltaStorage(uint32_t* words) const {
    const int columns = a_.w + 2 * a_.pad, len = a_.w + 2 * a_.pad + a_.d_pad;
    Delta t;
    t.dl = reinterpret_cast<int32_t*>(words);
    t.sl = t.dl + columns;
    t.dr = reinterpret_cast<int16_t*>(t.sl + columns);
    t.sr = t.dr + len;
    return t;
  }

  void PlainStripe(const StripeScratch& sc, int y0, int y1, int32_t* out,
                   size_t out_stride) const {
    const int r = a_.r, columns = a_.w + 2 * a_.pad;
    uint32_t* col = sc.words;
    uint32_t* hs = col + static_cast<size_t>(columns) * a_.d_pad;
    const Delta storage = DeltaStorage(hs + a_.d_pad);
    InitColumns(col, columns, y0 - r, y0 + r);
    for (int y = y0; y < y1; ++y) {
      int32_t* o = out + static_cast<size_t>(y - y0) * out_stride;
      const int y_add = std::clamp(y + r, 0, a_.h - 1), y_sub = std::clamp(y - r - 1, 0, a_.h - 1);
      if (y == y0 || y_add == y_sub) {
        PlainRowDispatch<false>(col, hs, storage, o);
      } else {
        PlainRowDispatch<true>(col, hs, PrepareDelta(Row(y_add), Row(y_sub), storage), o);
      }
    }
  }

  // ---- SSD with 5 windows ----
  // One column-sum engine, as plain SSD, computes each row of window sums S(x', y') once, for
  // x' in [-r, w - 1 + r] and y' = y0 - r .. y1 - 1 + r, into a ring of 2r + 1 rows; output
  // row y then combines rows y - r, y and y + r. (Three engines for rows y - r, y, y + r with
  // no ring need 3 column arrays instead of 2r + 1 rows, but measured 6.4 ms instead of
  // 3.3 ms on Teddy, D = 64, window 9, 1 worker, AVX3.)

  // Row y' of window sums: srow[(x' + r) * d_pad + d] = S(x', y', d) (times 2^pack_bits).
  template <bool kUpdate>
  void SumRow(uint32_t* col, uint32_t* hs, const Delta& t, uint32_t* srow) const {
    const DU du;
    const hn::RebindToSigned<DU> di;
    const int r = a_.r, dp = a_.d_pad, N = N_, span = a_.w + 2 * r;
    // x' = -r: window columns u in [-2r, 0] are column indices [0, 2r].
    if (kUpdate) {
      for (int c = 0; c <= 2 * r; ++c) UpdateColumn(col + static_cast<size_t>(c) * dp, t, c);
    }
    for (int d0 = 0; d0 < dp; d0 += N) {
      VU sum = hn::Zero(du);
      for (int c = 0; c <= 2 * r; ++c) {
        sum = hn::Add(sum, hn::Load(du, col + static_cast<size_t>(c) * dp + d0));
      }
      hn::Store(sum, du, hs + d0);
      hn::Store(sum, du, srow + d0);
    }
    const int32_t* t_dl = t.dl;
    const int32_t* t_sl = t.sl;
    for (int i = 1; i < span; ++i) {
      const int cn = i + 2 * r, co = i - 1;  // x' = i - r: u = x' + r enters, x' - r - 1 leaves
      uint32_t* cnp = col + static_cast<size_t>(cn) * dp;
      const uint32_t* cop = col + static_cast<size_t>(co) * dp;
      uint32_t* out = srow + static_cast<size_t>(i) * dp;
      const auto dl = hn::Set(di, t_dl[cn]), sl = hn::Set(di, t_sl[cn]);
      for (int d0 = 0; d0 < dp; d0 += N) {
        VU cv = hn::Load(du, cnp + d0);
        if (kUpdate) {
          cv = hn::Add(cv, Change(t, dl, sl, cn, d0));
          hn::Store(cv, du, cnp + d0);
        }
        const VU sum = hn::Sub(hn::Add(hn::Load(du, hs + d0), cv), hn::Load(du, cop + d0));
        hn::Store(sum, du, hs + d0);
        hn::Store(sum, du, out + d0);
      }
    }
  }

  // Output row y from the sum rows of y - r (top), y (centre) and y + r (bottom).
  void Combine5(const uint32_t* top, const uint32_t* centre, const uint32_t* bottom,
                uint32_t* cost, int32_t* out) const {
    const DU du;
    const int w = a_.w, r = a_.r, D = a_.D, dp = a_.d_pad;
    const bool packed = a_.pack_bits > 0;
    const VU lane = LaneIndex();
    for (int x = 0; x < w; ++x) {
      // Row index of x' is x' + r: x - r -> x, x -> x + r, x + r -> x + 2r.
      const uint32_t* c0 = centre + static_cast<size_t>(x + r) * dp;
      const uint32_t* tl = top + static_cast<size_t>(x) * dp;
      const uint32_t* tr = top + static_cast<size_t>(x + 2 * r) * dp;
      const uint32_t* bl = bottom + static_cast<size_t>(x) * dp;
      const uint32_t* br = bottom + static_cast<size_t>(x + 2 * r) * dp;
      const int limit = std::min(x, D - 1);
      VU best = hn::Set(du, ~0u);
      for (int d0 = 0; d0 < dp; d0 += N_) {
        const VU a0 = hn::Load(du, tl + d0), a1 = hn::Load(du, tr + d0);
        const VU b0 = hn::Load(du, bl + d0), b1 = hn::Load(du, br + d0);
        const VU amin = hn::Min(a0, a1), amax = hn::Max(a0, a1);
        const VU bmin = hn::Min(b0, b1), bmax = hn::Max(b0, b1);
        // The two smallest of four, given sorted pairs: min of the minima, then the smaller
        // of the larger minimum and the smaller maximum.
        const VU first = hn::Min(amin, bmin);
        const VU second = hn::Min(hn::Max(amin, bmin), hn::Min(amax, bmax));
        const VU sum = hn::Add(hn::Load(du, c0 + d0), hn::Add(first, second));
        if (packed) {
          best = MinValid(best, hn::Or(sum, hn::Add(lane, hn::Set(du, d0))), d0, limit, lane);
        } else {
          hn::Store(sum, du, cost + d0);
          best = MinValid(best, sum, d0, limit, lane);
        }
      }
      out[x] = packed ? static_cast<int32_t>(hn::GetLane(hn::MinOfLanes(du, best)) & 63u)
                      : Winner(cost, best);
    }
  }

  void Mw5Stripe(const StripeScratch& sc, int y0, int y1, int32_t* out,
                 size_t out_stride) const {
    const int r = a_.r, columns = a_.w + 2 * a_.pad, dp = a_.d_pad, K = 2 * r + 1;
    const size_t row_words = static_cast<size_t>(a_.w + 2 * r) * dp;
    // Layout as ScratchWords: column sums, running sums, ring, cost, delta rows.
    uint32_t* col = sc.words;
    uint32_t* hs = col + static_cast<size_t>(columns) * dp;
    uint32_t* ring = hs + dp;
    uint32_t* cost = ring + K * row_words;
    const Delta storage = DeltaStorage(cost + dp);
    // Sum row y' = y0 - r + i goes to ring slot i % K.
    InitColumns(col, columns, y0 - 2 * r, y0);
    for (int i = 0; y0 - r + i < y1 + r; ++i) {
      const int yp = y0 - r + i;
      uint32_t* srow = ring + static_cast<size_t>(i % K) * row_words;
      const int y_add = std::clamp(yp + r, 0, a_.h - 1), y_sub = std::clamp(yp - r - 1, 0, a_.h - 1);
      if (i == 0 || y_add == y_sub) {
        SumRow<false>(col, hs, storage, srow);
      } else {
        SumRow<true>(col, hs, PrepareDelta(Row(y_add), Row(y_sub), storage), srow);
      }
      if (i < 2 * r) continue;  // output row y = yp - r needs sum rows y - r .. y + r
      const int y = yp - r;
      const uint32_t* top = ring + static_cast<size_t>((i - 2 * r) % K) * row_words;
      const uint32_t* centre = ring + static_cast<size_t>((i - r) % K) * row_words;
      Combine5(top, centre, srow, cost, out + static_cast<size_t>(y - y0) * out_stride);
    }
  }

 private:
  const PassArgs& a_;
  const int N_;
  // 0, 1, .., N - 1, built once per stripe: Highway 1.0.3 builds Iota through memory lane by
  // lane, which stalls the loop it is in (store forwarding fails). Kept in memory, not as a
  // vector member (SVE vectors are sizeless and cannot be members); each row loads it once
  // into a local (LaneIndex) rather than per use, since the stores through uint32_t* in the
  // loops may alias it. HWY_LANES: the most lanes any vector of this target can have.
  HWY_ALIGN uint32_t lane_[HWY_LANES(uint32_t)];
  int j0_ = 0;
};

}  // namespace

// Winners of rows [y0, y1) of one pass (see PassArgs); scratch holds ScratchWords(a) words.
void MatchStripe(const PassArgs& a, const StripeScratch& scratch, int y0, int y1, int32_t* out,
                 size_t out_stride) {
  const Matcher m(a);
  if (a.mw5) {
    m.Mw5Stripe(scratch, y0, y1, out, out_stride);
  } else {
    m.PlainStripe(scratch, y0, y1, out, out_stride);
  }
}

}  // namespace parvis::ssd_internal::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // include guard
