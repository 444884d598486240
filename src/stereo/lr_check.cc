// The left-right check and background fill of one row (contract in lr_check.h): the
// consistency test per vector of pixels (Highway, one gather each), then one fill per run of
// inconsistent pixels from the consistent pixels at its two ends. Testing and filling pixel
// by pixel, with scans for the nearest consistent neighbour in both directions, measured as
// slow as the matching itself (SSD with the check, D = 16 on AVX-512).
#include "stereo/lr_check.h"

#include <algorithm>
#include <cstring>

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "stereo/lr_check.cc"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace parvis::stereo_internal::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// ok[x] = (x - dl[x] >= 0 && dr[x - dl[x]] == dl[x]), filled[x] = dl[x]; returns the number of
// inconsistent pixels.
int64_t ConsistencyRow(const int32_t* dl, const int32_t* dr, int w, uint8_t* ok, int32_t* filled) {
  const hn::ScalableTag<int32_t> di;
  const hn::Rebind<uint8_t, decltype(di)> d8;
  const int N = static_cast<int>(hn::Lanes(di));
  int64_t good = 0;
  int x = 0;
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
    hn::StoreU(d, di, filled + x);
    good += static_cast<int64_t>(hn::CountTrue(di, consistent));
    xv = hn::Add(xv, step);
  }
  for (; x < w; ++x) {
    const int32_t d = dl[x], xr = x - d;
    const int32_t g = (xr >= 0) & (dr[std::max(xr, 0)] == d);
    ok[x] = static_cast<uint8_t>(g);
    filled[x] = d;
    good += g;
  }
  return w - good;
}

}  // namespace parvis::stereo_internal::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace parvis::stereo_internal {
HWY_EXPORT(ConsistencyRow);

int64_t LeftRightCheckRow(const int32_t* dl, const int32_t* dr, int w, uint8_t* ok,
                          int32_t* filled) {
  const int64_t bad = HWY_DYNAMIC_DISPATCH(ConsistencyRow)(dl, dr, w, ok, filled);
  if (bad == 0) return 0;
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
  return bad;
}

}  // namespace parvis::stereo_internal
#endif  // HWY_ONCE
