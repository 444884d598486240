// The left-right check and background fill of one row (contract in lr_check.h).
#include "stereo/lr_check.h"

#include <algorithm>

namespace parvis::stereo_internal {

int64_t LeftRightCheckRow(const int32_t* dl, const int32_t* dr, int w, uint8_t* ok,
                          int32_t* filled) {
  int64_t bad = 0;
  // Left to right: consistency, and for each inconsistent pixel the nearest consistent
  // disparity to its left (-1: none yet).
  int32_t last = -1;
  for (int x = 0; x < w; ++x) {
    const int32_t d = dl[x];
    ok[x] = x - d >= 0 && dr[x - d] == d;
    if (ok[x]) {
      last = d;
      filled[x] = d;
    } else {
      filled[x] = last;
      ++bad;
    }
  }
  // Right to left: the nearest consistent disparity to the right, and the smaller of the two.
  last = -1;
  for (int x = w - 1; x >= 0; --x) {
    if (ok[x]) {
      last = dl[x];
    } else {
      const int32_t left_d = filled[x];
      filled[x] = left_d < 0 ? (last < 0 ? 0 : last) : (last < 0 ? left_d : std::min(left_d, last));
    }
  }
  return bad;
}

}  // namespace parvis::stereo_internal
