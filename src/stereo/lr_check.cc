// The left-right check and background fill of one row (contract in lr_check.h): the
// consistency test per vector of pixels (Highway, one gather each), then the fill. Testing and
// filling pixel by pixel, with scans for the nearest consistent neighbour in both directions,
// measured as slow as the matching itself (SSD with the check, D = 16 on AVX-512).
//
// The fill on fixed-width targets is two scans a vector at a time: a consistent pixel x gets the
// key (x << shift) | d (2^shift >= w > x >= d, so a key is below 2^30), an inconsistent one -1
// (forward) or INT32_MAX (backward). The running maximum of the keys from the left is the
// nearest consistent pixel to the left, the running minimum from the right the nearest to the
// right, and the low bits of each are its disparity: log2 N levels of one lane permutation and
// one maximum (minimum) per vector, no branch per run. Filling each run of inconsistent pixels at
// once after a memchr for its start (the code before) measured 23 % of ssd-lr's time at
// 1280x720, D = 16, 2 workers, AVX3 (Teddy tiled: many short runs). Scalable targets (SVE),
// HWY_SCALAR and rows wider than 2^15 keep that run fill.
#include "stereo/lr_check.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <limits>

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "stereo/lr_check.cc"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace parvis::stereo_internal::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

namespace {

#if !HWY_HAVE_SCALABLE && HWY_TARGET != HWY_SCALAR
inline constexpr bool kScanFill = true;
#else
inline constexpr bool kScanFill = false;
#endif

// The widest row the key scans take: x << shift | d must stay below 2^31 with 2^shift >= w.
constexpr int kMaxScanWidth = 1 << 15;

// The smallest shift with 2^shift >= w (w <= kMaxScanWidth).
int KeyShift(int w) {
  int s = 0;
  while ((1 << s) < w) ++s;
  return s;
}

using DI = hn::ScalableTag<int32_t>;
using VI = hn::Vec<DI>;

#if !HWY_HAVE_SCALABLE && HWY_TARGET != HWY_SCALAR
inline constexpr int kLanes = static_cast<int>(hn::MaxLanes(DI()));
inline constexpr int kLevels = kLanes >= 16 ? 4 : kLanes >= 8 ? 3 : kLanes >= 4 ? 2 : 1;
using Idx = decltype(hn::IndicesFromVec(DI(), hn::Zero(DI())));

// The lane permutations of the scans: up[k] lane i reads lane i - 2^k (itself below 2^k),
// down[k] lane i reads i + 2^k (itself from N - 2^k on); last and first broadcast a lane.
struct ScanIndices {
  Idx up[kLevels], down[kLevels], last, first;
  ScanIndices() {
    const DI di;
    const VI lane = hn::Iota(di, 0);
    for (int k = 0; k < kLevels; ++k) {
      const VI s = hn::Set(di, 1 << k);
      up[k] = hn::IndicesFromVec(di, hn::IfThenElse(hn::Lt(lane, s), lane, hn::Sub(lane, s)));
      const VI n_s = hn::Set(di, kLanes - (1 << k));
      down[k] = hn::IndicesFromVec(di, hn::IfThenElse(hn::Lt(lane, n_s), hn::Add(lane, s), lane));
    }
    last = hn::IndicesFromVec(di, hn::Set(di, kLanes - 1));
    first = hn::IndicesFromVec(di, hn::Zero(di));
  }
};

// Lane i = the maximum of lanes 0..i (inclusive prefix).
HWY_INLINE VI PrefixMax(VI v, const ScanIndices& ix) {
  HWY_UNROLL(4)
  for (int k = 0; k < kLevels; ++k) v = hn::Max(v, hn::TableLookupLanes(v, ix.up[k]));
  return v;
}
// Lane i = the minimum of lanes i..N-1 (inclusive suffix).
HWY_INLINE VI SuffixMin(VI v, const ScanIndices& ix) {
  HWY_UNROLL(4)
  for (int k = 0; k < kLevels; ++k) v = hn::Min(v, hn::TableLookupLanes(v, ix.down[k]));
  return v;
}
#endif

// The fill of an inconsistent pixel from the keys of its nearest consistent neighbours: left
// (-1: none) and right (INT32_MAX: none).
inline int32_t FillOf(int32_t left, int32_t right, int32_t mask) {
  constexpr int32_t kNone = std::numeric_limits<int32_t>::max();
  const int32_t ld = left < 0 ? kNone : left & mask;
  const int32_t rd = right == kNone ? kNone : right & mask;
  const int32_t f = std::min(ld, rd);
  return f == kNone ? 0 : f;
}

// ok[x] = (x - dl[x] >= 0 && dr[x - dl[x]] == dl[x]); with shift < 0 filled[x] = dl[x], else
// filled[x] = the running maximum from the left of the keys (see the top of the file). Returns
// the number of inconsistent pixels.
int64_t ConsistencyRow(const int32_t* dl, const int32_t* dr, int w, int shift, uint8_t* ok,
                       int32_t* filled) {
  const DI di;
  const hn::Rebind<uint8_t, DI> d8;
  const int N = static_cast<int>(hn::Lanes(di));
  int64_t good = 0;
  int x = 0;
  int32_t carry_s = -1;
#if !HWY_HAVE_SCALABLE && HWY_TARGET != HWY_SCALAR
  const ScanIndices ix;
  VI carry = hn::Set(di, -1);
#endif
  // Iota once, outside the loop (Highway 1.0.3 builds it through memory).
  auto xv = hn::Iota(di, 0);
  const auto step = hn::Set(di, N), minus_one = hn::Set(di, -1), one = hn::Set(di, 1);
  for (; x + N <= w; x += N) {
    const auto d = hn::LoadU(di, dl + x);
    const auto xr = hn::Sub(xv, d);
    const auto inside = hn::Gt(xr, minus_one);
    const auto match = hn::GatherIndex(di, dr, hn::IfThenElseZero(inside, xr));
    const auto consistent = hn::And(inside, hn::Eq(match, d));
    hn::StoreU(hn::DemoteTo(d8, hn::IfThenElseZero(consistent, one)), d8, ok + x);
#if !HWY_HAVE_SCALABLE && HWY_TARGET != HWY_SCALAR
    if (shift >= 0) {
      const VI key = hn::IfThenElse(consistent, hn::Or(hn::ShiftLeftSame(xv, shift), d), minus_one);
      const VI left = hn::Max(PrefixMax(key, ix), carry);
      carry = hn::TableLookupLanes(left, ix.last);
      hn::StoreU(left, di, filled + x);
    } else {
      hn::StoreU(d, di, filled + x);
    }
#else
    hn::StoreU(d, di, filled + x);
#endif
    good += static_cast<int64_t>(hn::CountTrue(di, consistent));
    xv = hn::Add(xv, step);
  }
#if !HWY_HAVE_SCALABLE && HWY_TARGET != HWY_SCALAR
  if (shift >= 0) carry_s = hn::GetLane(carry);
#endif
  for (; x < w; ++x) {
    const int32_t d = dl[x], xr = x - d;
    const int32_t g = (xr >= 0) & (dr[std::max(xr, 0)] == d);
    ok[x] = static_cast<uint8_t>(g);
    if (shift >= 0) {
      carry_s = std::max(carry_s, g ? (x << shift) | d : -1);
      filled[x] = carry_s;
    } else {
      filled[x] = d;
    }
    good += g;
  }
  return w - good;
}

// After ConsistencyRow with shift >= 0 (filled = the keys from the left): filled[x] = dl[x] where
// ok[x], else the fill; the nearest consistent pixel to the right from a running minimum of the
// keys, right to left.
void ScanFill(const int32_t* dl, const uint8_t* ok, int w, int shift, int32_t* filled) {
  constexpr int32_t kNone = std::numeric_limits<int32_t>::max();
  const int32_t mask = (int32_t{1} << shift) - 1;
  const DI di;
  const int N = static_cast<int>(hn::Lanes(di));
  // ConsistencyRow's vector part is [0, nv); its scalar tail [nv, w) goes first here.
  const int nv = w / N * N;
  int32_t carry_s = kNone;
  for (int x = w - 1; x >= nv; --x) {
    const int32_t d = dl[x];
    if (ok[x]) {
      carry_s = (x << shift) | d;
      filled[x] = d;
    } else {
      filled[x] = FillOf(filled[x], carry_s, mask);
    }
  }
#if !HWY_HAVE_SCALABLE && HWY_TARGET != HWY_SCALAR
  const hn::Rebind<uint8_t, DI> d8;
  const ScanIndices ix;
  const VI none = hn::Set(di, kNone), vmask = hn::Set(di, mask), zero = hn::Zero(di);
  VI carry = hn::Set(di, carry_s);  // the scalar tail's nearest consistent pixel
  VI xv = hn::Add(hn::Iota(di, 0), hn::Set(di, nv - N));
  const VI step = hn::Set(di, N);
  for (int x = nv - N; x >= 0; x -= N) {
    const auto consistent = hn::Ne(hn::PromoteTo(di, hn::LoadU(d8, ok + x)), zero);
    const VI d = hn::LoadU(di, dl + x);
    const VI key = hn::IfThenElse(consistent, hn::Or(hn::ShiftLeftSame(xv, shift), d), none);
    const VI right = hn::Min(SuffixMin(key, ix), carry);
    carry = hn::TableLookupLanes(right, ix.first);
    const VI left = hn::LoadU(di, filled + x);
    const VI ld = hn::IfThenElse(hn::Lt(left, zero), none, hn::And(left, vmask));
    const VI rd = hn::IfThenElse(hn::Eq(right, none), none, hn::And(right, vmask));
    const VI f = hn::Min(ld, rd);
    const VI fill = hn::IfThenElse(hn::Eq(f, none), zero, f);
    hn::StoreU(hn::IfThenElse(consistent, d, fill), di, filled + x);
    xv = hn::Sub(xv, step);
  }
#endif
}

// Each run of inconsistent pixels filled at once (filled = dl on entry).
void RunFill(const int32_t* dl, const uint8_t* ok, int w, int32_t* filled) {
  for (int x = 0; x < w;) {
    // The next inconsistent pixel: memchr skips long consistent runs a vector at a time.
    const void* z = std::memchr(ok + x, 0, static_cast<size_t>(w - x));
    if (z == nullptr) break;
    const int first = static_cast<int>(static_cast<const uint8_t*>(z) - ok);
    x = first;
    while (x < w && !ok[x]) ++x;
    // The run [first, x): its neighbours, where they exist, are consistent.
    const int32_t left_d = first > 0 ? dl[first - 1] : -1, right_d = x < w ? dl[x] : -1;
    const int32_t fill = left_d < 0    ? (right_d < 0 ? 0 : right_d)
                         : right_d < 0 ? left_d
                                       : std::min(left_d, right_d);
    for (int k = first; k < x; ++k) filled[k] = fill;
  }
}

}  // namespace

int64_t CheckRow(const int32_t* dl, const int32_t* dr, int w, uint8_t* ok, int32_t* filled) {
  const int shift = kScanFill && w <= kMaxScanWidth ? KeyShift(w) : -1;
  const int64_t bad = ConsistencyRow(dl, dr, w, shift, ok, filled);
  if (shift < 0) {
    if (bad > 0) RunFill(dl, ok, w, filled);
  } else if (bad == 0) {
    std::memcpy(filled, dl, static_cast<size_t>(w) * sizeof(int32_t));
  } else {
    ScanFill(dl, ok, w, shift, filled);
  }
  return bad;
}

}  // namespace parvis::stereo_internal::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace parvis::stereo_internal {
HWY_EXPORT(CheckRow);

int64_t LeftRightCheckRow(const int32_t* dl, const int32_t* dr, int w, uint8_t* ok,
                          int32_t* filled) {
  return HWY_DYNAMIC_DISPATCH(CheckRow)(dl, dr, w, ok, filled);
}

}  // namespace parvis::stereo_internal
#endif  // HWY_ONCE
