#include "parvis/core/simd.h"

#include <hwy/highway.h>
#include <hwy/targets.h>

namespace parvis {

const char* SimdTargetName() {
  // Highway 1.0.3: every hwy::SupportedTargets() call first sets the dispatch mask to the
  // targets it detects and only then adds the vector-length-specific ones (SVE2_128 at 128-bit
  // SVE2, SVE_256 at 256-bit SVE) to what it returns, not to the mask. Called after the first
  // dispatch (or through SupportedAndGeneratedTargets), it moved every kernel from SVE2_128 to
  // SVE2 while this name said SVE2_128 (seen under qemu at 128 bits). So: one call, then the
  // mask set to its full answer, so that dispatch and this name agree.
  const int64_t supported = hwy::SupportedTargets();
  hwy::GetChosenTarget().Update(supported);
  // Lower bits are better targets: the lowest one compiled in and supported is what
  // HWY_DYNAMIC_DISPATCH chooses.
  const int64_t usable = supported & HWY_TARGETS;
  return usable == 0 ? "none" : hwy::TargetName(usable & -usable);
}

}  // namespace parvis
