// The left-right consistency check with background fill, shared by StereoCvf (cvf.cc) and
// StereoSsd (ssd.cc). The references (cvf_ref.cc, ssd_ref.cc) keep their own plain loops: they
// are the independent statement of the same rule that the fast paths are tested against.
#pragma once

#include <cstdint>

namespace parvis::stereo_internal {

// One row of w pixels, dl the left view's integer disparities, dr the right view's. Pixel x is
// consistent when x - dl[x] >= 0 and dr[x - dl[x]] == dl[x]: then ok[x] = 1 and
// filled[x] = dl[x]. Elsewhere ok[x] = 0 and filled[x] is the smaller of the nearest consistent
// disparities to its left and to its right in the row (the background: an occlusion lies
// behind its neighbours), the one that exists when only one does, 0 when none does.
// Returns the number of inconsistent pixels.
int64_t LeftRightCheckRow(const int32_t* dl, const int32_t* dr, int w, uint8_t* ok,
                          int32_t* filled);

}  // namespace parvis::stereo_internal
