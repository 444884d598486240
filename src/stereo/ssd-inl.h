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

// dst[i] = src[n - 1 - i] for i in [0, n): the reversed right rows (ssd.cc). std::reverse_copy
// compiles to a byte loop, which measured 13 % of plain SSD's CPU time (640x480, D = 16,
// 2 workers, AVX3), all of it on the calling thread before the stripes start.
void ReverseBytes(const uint8_t* src, int n, uint8_t* dst) {
  int i = 0;
#if HWY_TARGET != HWY_SCALAR
  // Bytes reversed = u16 lanes reversed, then the two bytes of each lane swapped.
  const hn::ScalableTag<uint8_t> d8;
  const hn::Repartition<uint16_t, decltype(d8)> d16;
  const int N = static_cast<int>(hn::Lanes(d8));
  for (; i + N <= n; i += N) {
    const auto v = hn::BitCast(d16, hn::LoadU(d8, src + n - i - N));
    const auto r = hn::Reverse(d16, v);
    hn::StoreU(hn::BitCast(d8, hn::Or(hn::ShiftLeft<8>(r), hn::ShiftRight<8>(r))), d8, dst + i);
  }
#endif
  for (; i < n; ++i) dst[i] = src[n - 1 - i];
}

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

// ---- winners of packed keys, kBatch pixels at a time ----
// With packed keys a pixel's winner is the low bits of the lane-wise minimum's smallest lane.
// MinOfLanes per pixel is a chain of shuffles and minima (about as much work as one group of
// disparities at D = 16) whose latency also sits on the row's critical path. Instead the
// minima of kBatch = N pixels are stored and reduced together: log2 N levels of pairs, each
// pair of vectors giving one vector (two blends or block shuffles, one shuffle, one minimum),
// so N - 1 pair steps for N pixels instead of N reductions. SVE's sizeless vectors cannot be
// array elements, so scalable targets keep MinOfLanes (kBatch = 1, as on HWY_SCALAR).
#if !HWY_HAVE_SCALABLE && HWY_TARGET != HWY_SCALAR
inline constexpr int kBatch = static_cast<int>(hn::MaxLanes(DU()));
#else
inline constexpr int kBatch = 1;
#endif

#if !HWY_HAVE_SCALABLE && HWY_TARGET != HWY_SCALAR
// One reduction step at lane distance kS (a power of two below N): the result's lanes whose
// index has bit kS clear hold min(a[i], a[i ^ kS]), the others min(b[i], b[i ^ kS]).
template <int kS>
HWY_INLINE VU PairMin(VU a, VU b) {
  const DU du;
  VU x, y;
  if constexpr (2 * kS == kBatch) {
    x = hn::ConcatUpperLower(du, b, a);  // a's lower half, b's upper half
    y = hn::ConcatLowerUpper(du, b, a);  // a's upper half, b's lower half
  } else if constexpr (kS == 4) {
    // Only with 16 lanes (AVX-512): 128-bit blocks.
    x = hn::OddEvenBlocks(b, a);
    y = hn::SwapAdjacentBlocks(hn::OddEvenBlocks(a, b));
  } else if constexpr (kS == 2) {
    const hn::Repartition<uint64_t, DU> d64;
    x = hn::BitCast(du, hn::OddEven(hn::BitCast(d64, b), hn::BitCast(d64, a)));
    y = hn::Shuffle1032(hn::BitCast(du, hn::OddEven(hn::BitCast(d64, a), hn::BitCast(d64, b))));
  } else {
    static_assert(kS == 1);
    x = hn::OddEven(b, a);
    y = hn::Shuffle2301(hn::OddEven(a, b));
  }
  return hn::Min(x, y);
}

// Levels from distance kS down to 1 on v[0, kCount): pair (v[2i], v[2i + 1]) -> v[i].
template <int kS, int kCount>
HWY_INLINE void ReduceLevels(VU* v) {
  HWY_UNROLL(16)
  for (int i = 0; i < kCount / 2; ++i) v[i] = PairMin<kS>(v[2 * i], v[2 * i + 1]);
  if constexpr (kS > 1) ReduceLevels<kS / 2, kCount / 2>(v);
}

// The slot whose pixel ends in lane i: level k pairs slots by bit k of their index and puts
// the odd one in the lanes with bit N / 2^(k + 1) set, so lane i holds slot bitreverse(i).
constexpr int BitReverseSlot(int i) {
  int r = 0;
  for (int b = 1, t = kBatch / 2; b < kBatch; b *= 2, t /= 2) r |= (i & b) ? t : 0;
  return r;
}
#endif

#if !HWY_HAVE_SCALABLE && HWY_TARGET != HWY_SCALAR
// out[i] = (min over the lanes of minima[i * kBatch ..]) & mask for i in [0, n), n <= kBatch.
HWY_INLINE void BatchWinners(const uint32_t* minima, int n, uint32_t mask, int32_t* out) {
  const DU du;
  VU v[kBatch];
  HWY_UNROLL(16)
  for (int i = 0; i < kBatch; ++i) {
    v[i] = hn::Load(du, minima + static_cast<size_t>(BitReverseSlot(i)) * kBatch);
  }
  ReduceLevels<kBatch / 2, kBatch>(v);
  const VU winners = hn::And(v[0], hn::Set(du, mask));
  if (HWY_LIKELY(n == kBatch)) {
    hn::StoreU(winners, du, reinterpret_cast<uint32_t*>(out));
  } else {
    HWY_ALIGN uint32_t tmp[kBatch];
    hn::Store(winners, du, tmp);
    for (int i = 0; i < n; ++i) out[i] = static_cast<int32_t>(tmp[i]);
  }
}
#else
// Not called (kBatch = 1 takes MinOfLanes per pixel), but named in discarded branches.
HWY_INLINE void BatchWinners(const uint32_t*, int, uint32_t, int32_t*) {}
#endif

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
  // Only column indices [c_begin, c_end) (and the reversed-row entries they read) are filled.
  Delta PrepareDelta(const RowPair& add, const RowPair& sub, const Delta& out, int c_begin = 0,
                     int c_end = -1) const {
    if (c_end < 0) c_end = a_.w + 2 * a_.pad;
    // With packing, the sums carry the factor 2^pack_bits (|sr| 2^6 <= 32640 fits int16).
    const int b = a_.pack_bits;
    for (int c = c_begin; c < c_end; ++c) {
      out.dl[c] = int32_t{add.l[c]} - int32_t{sub.l[c]};
      out.sl[c] = (int32_t{add.l[c]} + int32_t{sub.l[c]}) << b;
    }
    const uint8_t* ra = add.r - j0_;
    const uint8_t* rs = sub.r - j0_;
    // Column c reads j0 - c + d for d in [0, d_pad).
    for (int j = j0_ - (c_end - 1); j < j0_ - c_begin + a_.d_pad; ++j) {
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
  // col[c - c_begin] for c in [c_begin, c_begin + columns).
  void InitColumns(uint32_t* col, int columns, int y_first, int y_last, int c_begin = 0) const {
    const DU du;
    RowPair rows[64];  // window <= 31 rows
    const int n = y_last - y_first + 1;
    for (int k = 0; k < n; ++k) rows[k] = Row(y_first + k);
    for (int c = c_begin; c < c_begin + columns; ++c) {
      uint32_t* cc = col + static_cast<size_t>(c - c_begin) * a_.d_pad;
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

  // v with the lanes of invalid disparities d > limit set to all ones; lane: LaneIndex().
  HWY_INLINE VU Masked(VU v, int d0, int limit, VU lane) const {
    const DU du;
    if (d0 + N_ - 1 <= limit) return v;
    // Signed compare: Highway 1.0.3 has no unsigned <= on x86; d < 2^31 anyway.
    const hn::RebindToSigned<DU> di;
    const auto valid =
        hn::Lt(hn::BitCast(di, hn::Add(lane, hn::Set(du, d0))), hn::Set(di, limit + 1));
    return hn::IfThenElse(hn::RebindMask(du, valid), v, hn::Set(du, ~0u));
  }

  // Lane-wise minimum update over the valid disparities d <= limit; lane: LaneIndex().
  HWY_INLINE VU MinValid(VU best, VU v, int d0, int limit, VU lane) const {
    return hn::Min(best, Masked(v, d0, limit, lane));
  }

  // ---- the right view from the left view's keys (PassArgs::right) ----
  // Lane d of the packed keys at left column x is the cost of right pixel x_r = x - d
  // (cost_R(x_r, d) = cost_L(x_r + d, d), ssd.h), and the key's low bits hold d. A running
  // minimum over disparity lanes whose contents move up one lane per column therefore keeps
  // right pixel x - d in lane d at column x: after the d_pad columns x_r .. x_r + d_pad - 1
  // it has seen every candidate (ties to the smaller d, as keys), and one more vector (`exit`)
  // catches the finished lanes as they leave the last group. Keys of d > x (x_r < 0) only ever
  // reach lanes that are discarded; keys of d >= D are all ones like in the left view.

  // Lane 0 = prev's last lane, lane k = cur's lane k - 1: the disparity lanes of consecutive
  // groups moved up by one. rot: lane k = k - 1 mod N (RotateIndices).
  template <class Idx>
  HWY_INLINE VU ShiftUp(VU prev, VU cur, const Idx& rot, hn::Mask<DU> first) const {
#if HWY_ARCH_X86 && HWY_TARGET <= HWY_AVX3
    (void)rot, (void)first;
    return VU{_mm512_alignr_epi32(cur.raw, prev.raw, 15)};
#elif HWY_ARCH_X86 && HWY_TARGET == HWY_AVX2
    (void)rot, (void)first;
    return VU{_mm256_alignr_epi8(cur.raw, _mm256_permute2x128_si256(prev.raw, cur.raw, 0x21), 12)};
#else
    return hn::IfThenElse(first, hn::TableLookupLanes(prev, rot), hn::TableLookupLanes(cur, rot));
#endif
  }
  HWY_INLINE auto RotateIndices(VU lane) const {
    const DU du;
    const VU down = hn::IfThenElse(hn::Eq(lane, hn::Zero(du)), hn::Set(du, N_ - 1),
                                   hn::Sub(lane, hn::Set(du, 1)));
    return hn::IndicesFromVec(du, down);
  }
  HWY_INLINE hn::Mask<DU> FirstLane(VU lane) const { return hn::Eq(lane, hn::Zero(DU())); }

  // rrev[w - 1 - x_r] holds right pixel x_r's best key once the row is done; its winner is the
  // key's low bits.
  void RightWinners(const uint32_t* rrev, int32_t* out_right) const {
    const int w = a_.w;
    const uint32_t mask = (1u << a_.pack_bits) - 1;
    for (int x = 0; x < w; ++x) out_right[x] = static_cast<int32_t>(rrev[w - 1 - x] & mask);
  }

  // ---- plain SSD ----
  // One output row. kG > 0: d_pad = kG N and the running window sums stay in registers;
  // kG = 0: any d_pad, the sums live in `hs_mem`. kRight (packed keys only): also the right
  // view's winners of the row, into out_right, with the running minima in registers (kG > 0)
  // or `right_mem` (G vectors) and the finished keys in `rrev` (w + 2 d_pad words).
  // t: the column sums' change for this row (all zero for the first row of a stripe).
  template <int kG, bool kPacked, bool kRight>
  void PlainRow(uint32_t* col, uint32_t* hs_mem, const Delta& t_ref, int32_t* out,
                uint32_t* right_mem, uint32_t* rrev, int32_t* out_right) const {
    // A local copy: the vector stores below (may_alias) would otherwise make the compiler reload
    // the delta pointers through t_ref for every column.
    const Delta t = t_ref;
    static_assert(kPacked || !kRight, "the right view needs packed keys");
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
    RegisterSums<kRight ? kG : 0> right_reg;
    const auto rot = RotateIndices(lane);
    const auto lane0 = FirstLane(lane);
    VU exit = hn::Set(du, ~0u);
    // The lane-wise minima of the last pixels whose winners are not out yet (BatchWinners);
    // zeroed so that a partial batch reads no indeterminate values.
    HWY_ALIGN uint32_t batch[kBatch * kBatch] = {};
    for (int c = 0; c <= 2 * r; ++c) UpdateColumn(col + static_cast<size_t>(c) * dp, t, c);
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
      const VU key =
          Masked(kPacked ? hn::Or(sum, hn::Add(lane, hn::Set(du, g * N))) : sum, g * N, 0, lane);
      best = hn::Min(best, key);
      if constexpr (kRight && kG > 0) {
        right_reg[g] = key;
      } else if constexpr (kRight) {
        hn::Store(key, du, right_mem + g * N);
      }
    }
    for (;;) {
      // Winner: the smallest d whose sum equals the minimum, without a data-dependent branch
      // (the winner's group is random; a branch per group mispredicts).
      if constexpr (kPacked) {
        if constexpr (kBatch == 1) {
          out[x] = static_cast<int32_t>(hn::GetLane(hn::MinOfLanes(du, best)) & 63u);
        } else {
          const int slot = x & (kBatch - 1);
          hn::Store(best, du, batch + slot * kBatch);
          if (slot == kBatch - 1) BatchWinners(batch, kBatch, 63u, out + x - slot);
        }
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
      VU carry = hn::Set(du, ~0u);  // the lane moving into lane 0: right pixel x, no key yet
      HWY_UNROLL(8)
      for (int g = 0; g < G; ++g) {
        const int d0 = g * N;
        VU cv = hn::Add(hn::Load(du, cnp + d0), Change(t, dl, sl, cn, d0));
        hn::Store(cv, du, cnp + d0);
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
        VU key = kPacked ? hn::Or(sum, hn::Add(lane, hn::Set(du, d0))) : sum;
        if (HWY_UNLIKELY(border)) {
          key = Masked(key, d0, std::min(x, D - 1), lane);
        } else if (g == G - 1 && has_tail) {
          key = hn::Or(key, tail_poison);
        }
        best = hn::Min(best, key);
        if constexpr (kRight) {
          VU old;
          if constexpr (kG > 0) {
            old = right_reg[g];
            right_reg[g] = hn::Min(ShiftUp(carry, old, rot, lane0), key);
          } else {
            old = hn::Load(du, right_mem + d0);
            hn::Store(hn::Min(ShiftUp(carry, old, rot, lane0), key), du, right_mem + d0);
          }
          carry = old;
        }
      }
      if constexpr (kRight) {
        // exit lane k: right pixel x - d_pad - k, final. Stored every N columns: the N right
        // pixels x - d_pad - N + 1 .. x - d_pad, so the stores meet without gaps (d_pad is a
        // multiple of N) and the row's last ones are stored after the loop. (Storing it every
        // column, overlapping and unaligned, measured up to 6 % (640x480, D = 16) and 15 %
        // (D = 32) slower for ssd-lr, 2 workers, AVX3; no difference at D = 64 or 1280x720.)
        exit = ShiftUp(carry, exit, rot, lane0);
        if ((x & (N - 1)) == 0) hn::StoreU(exit, du, rrev + (w - 1 - x + dp));
      }
    }
    if constexpr (kPacked && kBatch > 1) {
      if (const int n = w & (kBatch - 1); n > 0) BatchWinners(batch, n, 63u, out + w - n);
    }
    if constexpr (kRight) {
      // Lane d of the minima (and exit after them) holds right pixel w - 1 - d: rrev[d].
      for (int g = 0; g < G; ++g) {
        if constexpr (kG > 0) {
          hn::StoreU(right_reg[g], du, rrev + g * N);
        } else {
          hn::StoreU(hn::Load(du, right_mem + g * N), du, rrev + g * N);
        }
      }
      hn::StoreU(exit, du, rrev + dp);
      RightWinners(rrev, out_right);
    }
  }

  template <bool kPacked, bool kRight>
  void PlainRowDispatch(uint32_t* col, uint32_t* hs, const Delta& t, int32_t* out,
                        uint32_t* right_mem, uint32_t* rrev, int32_t* out_right) const {
    // Register-resident running sums up to 8 vectors (D <= 128 on AVX-512, <= 64 on AVX2);
    // none on SVE (kMaxRegisterGroups = 0).
    if constexpr (kMaxRegisterGroups >= 8) {
#define PARVIS_SSD_ROW(g) \
  case g:                 \
    return PlainRow<g, kPacked, kRight>(col, hs, t, out, right_mem, rrev, out_right)
      switch (a_.d_pad / N_) {
        PARVIS_SSD_ROW(1);
        PARVIS_SSD_ROW(2);
        PARVIS_SSD_ROW(3);
        PARVIS_SSD_ROW(4);
        PARVIS_SSD_ROW(5);
        PARVIS_SSD_ROW(6);
        PARVIS_SSD_ROW(7);
        PARVIS_SSD_ROW(8);
        default: break;
      }
#undef PARVIS_SSD_ROW
    }
    return PlainRow<0, kPacked, kRight>(col, hs, t, out, right_mem, rrev, out_right);
  }

  void PlainRowDispatch(uint32_t* col, uint32_t* hs, const Delta& t, int32_t* out,
                        uint32_t* right_mem, uint32_t* rrev, int32_t* out_right) const {
    if (a_.right) {
      PlainRowDispatch<true, true>(col, hs, t, out, right_mem, rrev, out_right);
    } else if (a_.pack_bits > 0) {
      PlainRowDispatch<true, false>(col, hs, t, out, right_mem, rrev, out_right);
    } else {
      PlainRowDispatch<false, false>(col, hs, t, out, right_mem, rrev, out_right);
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

  // The right view's scratch after the delta rows (RightScratchWords): G vectors of running
  // minima, then the reversed row of finished keys.
  uint32_t* RightMinima(uint32_t* delta_words) const { return delta_words + DeltaWords(); }
  uint32_t* RightKeys(uint32_t* delta_words) const {
    return RightMinima(delta_words) + (a_.d_pad + 15) / 16 * 16;
  }

  void PlainStripe(const StripeScratch& sc, int y0, int y1, int32_t* out, int32_t* out_right,
                   size_t out_stride) const {
    const int r = a_.r, columns = a_.w + 2 * a_.pad;
    uint32_t* col = sc.words;
    uint32_t* hs = col + static_cast<size_t>(columns) * a_.d_pad;
    uint32_t* delta_words = hs + a_.d_pad;
    const Delta storage = DeltaStorage(delta_words);
    uint32_t* right_mem = RightMinima(delta_words);
    uint32_t* rrev = RightKeys(delta_words);
    InitColumns(col, columns, y0 - r, y0 + r);
    for (int y = y0; y < y1; ++y) {
      const size_t row = static_cast<size_t>(y - y0) * out_stride;
      int32_t* o_right = a_.right ? out_right + row : nullptr;
      int y_add = std::clamp(y + r, 0, a_.h - 1), y_sub = std::clamp(y - r - 1, 0, a_.h - 1);
      // The stripe's first row has its column sums already: a change of zero (add = sub).
      if (y == y0) y_sub = y_add;
      PlainRowDispatch(col, hs, PrepareDelta(Row(y_add), Row(y_sub), storage), out + row, right_mem,
                       rrev, o_right);
    }
  }

  // ---- SSD with 5 windows ----
  // One column-sum engine, as plain SSD, computes each row of window sums S(x', y') once, for
  // x' in [-r, w - 1 + r] and y' = y0 - r .. y1 - 1 + r, into a ring of 2r + 1 rows; output
  // row y then combines rows y - r, y and y + r. (Three engines for rows y - r, y, y + r with
  // no ring need 3 column arrays instead of 2r + 1 rows, but measured 6.4 ms instead of
  // 3.3 ms on Teddy, D = 64, window 9, 1 worker, AVX3.)

  // Row y' of window sums: srow[(x' + r) * d_pad + d] = S(x', y', d) (times 2^pack_bits).
  // One group of N disparities at a time, so that the running sum stays in a register: kept
  // in memory for all groups, its store-to-load latency per column bounds the loop when there
  // are few groups (D = 16 on AVX-512: one).
  // For the tile of output columns [x0, x1): x' in [x0 - r, x1 - 1 + r] at
  // srow[(x' - x0 + r) * d_pad], column index x0 + c's column sums at col[c * d_pad].
  void SumRow(uint32_t* col, const Delta& t_image, uint32_t* srow, int x0, int x1) const {
    const DU du;
    const hn::RebindToSigned<DU> di;
    const int r = a_.r, dp = a_.d_pad, N = N_, span = x1 - x0 + 2 * r;
    // The delta rows are indexed by the image's column index; here by the tile's.
    const Delta t{t_image.dl + x0, t_image.sl + x0, t_image.dr - x0, t_image.sr - x0};
    const int32_t* t_dl = t.dl;
    const int32_t* t_sl = t.sl;
    for (int d0 = 0; d0 < dp; d0 += N) {
      // x' = -r: window columns u in [-2r, 0] are column indices [0, 2r].
      VU sum = hn::Zero(du);
      for (int c = 0; c <= 2 * r; ++c) {
        uint32_t* cc = col + static_cast<size_t>(c) * dp + d0;
        const VU cv =
            hn::Add(hn::Load(du, cc), Change(t, hn::Set(di, t_dl[c]), hn::Set(di, t_sl[c]), c, d0));
        hn::Store(cv, du, cc);
        sum = hn::Add(sum, cv);
      }
      hn::Store(sum, du, srow + d0);
      for (int i = 1; i < span; ++i) {
        const int cn = i + 2 * r, co = i - 1;  // x' = i - r: u = x' + r enters, x' - r - 1 leaves
        uint32_t* cnp = col + static_cast<size_t>(cn) * dp + d0;
        const VU cv = hn::Add(hn::Load(du, cnp),
                              Change(t, hn::Set(di, t_dl[cn]), hn::Set(di, t_sl[cn]), cn, d0));
        hn::Store(cv, du, cnp);
        sum = hn::Sub(hn::Add(sum, cv), hn::Load(du, col + static_cast<size_t>(co) * dp + d0));
        hn::Store(sum, du, srow + static_cast<size_t>(i) * dp + d0);
      }
    }
  }

  // Output row y from the sum rows of y - r (top), y (centre) and y + r (bottom). kRight
  // (packed keys only): also the right view's row, as in PlainRow, minima in right_mem.
  template <bool kRight>
  // Columns [x0, x1) (a tile; the whole row with kRight); the sum rows are the tile's.
  void Combine5(const uint32_t* top, const uint32_t* centre, const uint32_t* bottom, uint32_t* cost,
                int32_t* out, uint32_t* right_mem, uint32_t* rrev, int32_t* out_right, int x0,
                int x1) const {
    const DU du;
    const int w = a_.w, r = a_.r, D = a_.D, dp = a_.d_pad;
    const bool packed = kRight || a_.pack_bits > 0;
    const VU lane = LaneIndex();
    const auto rot = RotateIndices(lane);
    const auto lane0 = FirstLane(lane);
    VU exit = hn::Set(du, ~0u);
    if constexpr (kRight) {
      for (int d0 = 0; d0 < dp; d0 += N_) hn::Store(exit, du, right_mem + d0);
    }
    // Packed keys do not use `cost`: it holds the disparity of each lane, the low bits of the
    // keys, one load instead of a broadcast and an add per group.
    if (packed) {
      for (int d0 = 0; d0 < dp; d0 += N_) hn::Store(hn::Add(lane, hn::Set(du, d0)), du, cost + d0);
    }
    for (int x = x0; x < x1; ++x) {
      // Row index of x' is x' - x0 + r: x - r -> x - x0, x -> x - x0 + r, x + r -> x - x0 + 2r.
      const size_t i = static_cast<size_t>(x - x0);
      const uint32_t* c0 = centre + (i + r) * dp;
      const uint32_t* tl = top + i * dp;
      const uint32_t* tr = top + (i + 2 * r) * dp;
      const uint32_t* bl = bottom + i * dp;
      const uint32_t* br = bottom + (i + 2 * r) * dp;
      const int limit = std::min(x, D - 1);
      VU best = hn::Set(du, ~0u);
      VU carry = hn::Set(du, ~0u);
      for (int d0 = 0; d0 < dp; d0 += N_) {
        const VU a0 = hn::Load(du, tl + d0), a1 = hn::Load(du, tr + d0);
        const VU b0 = hn::Load(du, bl + d0), b1 = hn::Load(du, br + d0);
        // The sum of the two smallest of four is the smallest sum of a pair: both top, both
        // bottom, or the smaller top plus the smaller bottom (7 operations; sorting the pairs
        // takes 9). Exact: a pair sum is at most 2/3 of the largest cost, which fits.
        const VU two = hn::Min(hn::Min(hn::Add(a0, a1), hn::Add(b0, b1)),
                               hn::Add(hn::Min(a0, a1), hn::Min(b0, b1)));
        const VU sum = hn::Add(hn::Load(du, c0 + d0), two);
        if (packed) {
          const VU key = Masked(hn::Or(sum, hn::Load(du, cost + d0)), d0, limit, lane);
          best = hn::Min(best, key);
          if constexpr (kRight) {
            const VU old = hn::Load(du, right_mem + d0);
            hn::Store(hn::Min(ShiftUp(carry, old, rot, lane0), key), du, right_mem + d0);
            carry = old;
          }
        } else {
          hn::Store(sum, du, cost + d0);
          best = MinValid(best, sum, d0, limit, lane);
        }
      }
      if constexpr (kRight) {
        exit = ShiftUp(carry, exit, rot, lane0);  // stored every N columns, as in PlainRow
        if ((x & (N_ - 1)) == 0) hn::StoreU(exit, du, rrev + (w - 1 - x + dp));
      }
      // Per pixel, not batched as in PlainRow: batching measured slower here.
      out[x] = packed ? static_cast<int32_t>(hn::GetLane(hn::MinOfLanes(du, best)) & 63u)
                      : Winner(cost, best);
    }
    if constexpr (kRight) {
      for (int d0 = 0; d0 < dp; d0 += N_) {
        hn::StoreU(hn::Load(du, right_mem + d0), du, rrev + d0);
      }
      hn::StoreU(exit, du, rrev + dp);
      RightWinners(rrev, out_right);
    }
  }

  // Output columns per tile of the 5-window stripe. The ring of 2r + 1 sum rows is read back
  // up to 2r rows after it is written, so it should stay in the per-core cache (at 1280
  // columns and D = 64 a whole row's ring is 3 MB); but each tile adds 4r column sums and 2r
  // window sums per row, so tiles are at least 32r wide (<= 12.5 % more column sums). With
  // the right view (one running minimum along the whole row) there is one tile.
  // Measured (1280x720, w = 9, 2 workers, CPU time of the main thread, load 3-5): D = 64
  // 9.6 -> 7.7 ms, D = 32 4.3 -> 3.8 ms; 640x480 unchanged; a 640 KB ring instead of 384 KB
  // made no difference.
  int Mw5TileColumns() const {
    const int w = a_.w, r = a_.r;
    if (a_.right) return w;
    constexpr size_t kRingBytes = size_t{384} << 10;
    const size_t per_column = static_cast<size_t>(2 * r + 1) * a_.d_pad * sizeof(uint32_t);
    const int widest = std::max(32 * r, static_cast<int>(kRingBytes / per_column) - 2 * r);
    const int tiles = (w + widest - 1) / widest;
    return (w + tiles - 1) / tiles;  // equal tiles
  }

  void Mw5Stripe(const StripeScratch& sc, int y0, int y1, int32_t* out, int32_t* out_right,
                 size_t out_stride) const {
    const int r = a_.r, columns = a_.w + 2 * a_.pad, dp = a_.d_pad, K = 2 * r + 1;
    // Layout as ScratchWords (sized for one tile of the whole width): column sums, running
    // sums (not used here: SumRow keeps them in registers), ring, cost, delta rows, the right
    // view's.
    uint32_t* col = sc.words;
    uint32_t* ring = col + static_cast<size_t>(columns) * dp + dp;
    uint32_t* cost = ring + K * static_cast<size_t>(a_.w + 2 * r) * dp;
    uint32_t* delta_words = cost + dp;
    const Delta storage = DeltaStorage(delta_words);
    uint32_t* right_mem = RightMinima(delta_words);
    uint32_t* rrev = RightKeys(delta_words);
    const int tile = Mw5TileColumns();
    for (int x0 = 0; x0 < a_.w; x0 += tile) {
      const int x1 = std::min(a_.w, x0 + tile);
      // Column indices x0 .. x1 - 1 + 4r (pad = 2r) feed the tile's window sums.
      const int tile_columns = x1 - x0 + 4 * r;
      const size_t row_words = static_cast<size_t>(x1 - x0 + 2 * r) * dp;
      // Sum row y' = y0 - r + i goes to ring slot i % K.
      InitColumns(col, tile_columns, y0 - 2 * r, y0, x0);
      for (int i = 0; y0 - r + i < y1 + r; ++i) {
        const int yp = y0 - r + i;
        uint32_t* srow = ring + static_cast<size_t>(i % K) * row_words;
        int y_add = std::clamp(yp + r, 0, a_.h - 1), y_sub = std::clamp(yp - r - 1, 0, a_.h - 1);
        // The first sum row has its column sums already: a change of zero (add = sub).
        if (i == 0) y_sub = y_add;
        SumRow(col, PrepareDelta(Row(y_add), Row(y_sub), storage, x0, x0 + tile_columns), srow, x0,
               x1);
        if (i < 2 * r) continue;  // output row y = yp - r needs sum rows y - r .. y + r
        const int y = yp - r;
        const uint32_t* top = ring + static_cast<size_t>((i - 2 * r) % K) * row_words;
        const uint32_t* centre = ring + static_cast<size_t>((i - r) % K) * row_words;
        const size_t row = static_cast<size_t>(y - y0) * out_stride;
        if (a_.right) {
          Combine5<true>(top, centre, srow, cost, out + row, right_mem, rrev, out_right + row, x0,
                         x1);
        } else {
          Combine5<false>(top, centre, srow, cost, out + row, nullptr, nullptr, nullptr, x0, x1);
        }
      }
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

// Winners of rows [y0, y1) of one pass (see PassArgs), with a.right also the right view's
// into out_right (same stride); scratch holds ScratchWords(a) words.
void MatchStripe(const PassArgs& a, const StripeScratch& scratch, int y0, int y1, int32_t* out,
                 int32_t* out_right, size_t out_stride) {
  const Matcher m(a);
  if (a.mw5) {
    m.Mw5Stripe(scratch, y0, y1, out, out_right, out_stride);
  } else {
    m.PlainStripe(scratch, y0, y1, out, out_right, out_stride);
  }
}

}  // namespace parvis::ssd_internal::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // include guard
