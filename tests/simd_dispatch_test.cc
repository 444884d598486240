// Every SIMD kernel is compiled for every Highway target of the build and dispatches to the one
// selected: a kernel built for fewer targets (a per-file restriction, a missing HWY_EXPORT)
// would run another target than SimdTargetName() reports, and this test names it.
#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <string>
#include <utility>
#include <vector>

#include "parvis/core/simd.h"
#include "parvis/detect/hog.h"
#include "parvis/features/harris.h"
#include "parvis/geometry/homography.h"
#include "parvis/stereo/cvf.h"
#include "parvis/stereo/ssd.h"

namespace parvis {
namespace {

const std::vector<std::pair<std::string, const char* (*)()>>& Kernels() {
  static const std::vector<std::pair<std::string, const char* (*)()>> kernels = {
      {"cvf", CvfSimdTarget},       {"ssd", SsdSimdTarget}, {"harris", HarrisSimdTarget},
      {"homography", HomographySimdTarget}, {"hog", HogSimdTarget}};
  return kernels;
}

TEST(SimdDispatch, EveryKernelRunsTheBestTargetByDefault) {
  for (const auto& [name, target] : Kernels()) {
    EXPECT_STREQ(target(), SimdTargetName()) << name;
  }
}

// Highway 1.0.3 resets its dispatch mask on every SupportedTargets() call without the
// vector-length-specific targets (SVE2_128, SVE_256); SimdTargetName() after a dispatch must not
// move the kernels off the target it names.
TEST(SimdDispatch, AskingForTheTargetNameAfterADispatchKeepsTheKernelsOnIt) {
  const std::string before = CvfSimdTarget();
  const std::string name = SimdTargetName();
  EXPECT_EQ(before, name);
  for (const auto& [kernel, target] : Kernels()) {
    EXPECT_STREQ(target(), name.c_str()) << kernel;
  }
  EXPECT_EQ(SimdTargetName(), name);
}

TEST(SimdDispatch, EveryKernelRunsEachTargetWhenOnlyThatOneIsAllowed) {
  const std::vector<int64_t> targets = hwy::SupportedAndGeneratedTargets();
  ASSERT_FALSE(targets.empty());
  for (int64_t t : targets) {
    hwy::SetSupportedTargetsForTest(t);
    for (const auto& [name, target] : Kernels()) {
      EXPECT_STREQ(target(), hwy::TargetName(t)) << name;
    }
  }
  hwy::SetSupportedTargetsForTest(0);
}

}  // namespace
}  // namespace parvis
