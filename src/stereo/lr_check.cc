// The left-right check and background fill of one row (contract in lr_check.h).
#include "stereo/lr_check.h"

#include <algorithm>

namespace parvis::stereo_internal {

int64_t LeftRightCheckRow(const int32_t* dl, const int32_t* dr, int w, uint8_t* ok,
                          int32_t* filled) {
  // Consistency first, in a loop with no dependency from pixel to pixel; then each run of
  // inconsistent pixels is filled at once from the consistent pixels at its two ends. Per
  // pixel this is a few instructions and branches only at run ends; scanning for the nearest
  // consistent neighbours pixel by pixel in both directions measured as slow as the matching
  // itself (SSD, D = 16 on AVX-512).
  int64_t bad = 0;
  for (int x = 0; x < w; ++x) {
    const int32_t d = dl[x], xr = x - d;
    const int32_t good = (xr >= 0) & (dr[std::max(xr, 0)] == d);
    ok[x] = static_cast<uint8_t>(good);
    filled[x] = d;
    bad += 1 - good;
  }
  if (bad == 0) return 0;
  for (int x = 0; x < w;) {
    while (x < w && ok[x]) ++x;
    if (x == w) break;
    const int first = x;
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
