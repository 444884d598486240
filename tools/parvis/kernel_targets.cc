#include "kernel_targets.h"

#include "parvis/detect/hog.h"
#include "parvis/features/harris.h"
#include "parvis/geometry/homography.h"
#include "parvis/stereo/cvf.h"
#include "parvis/stereo/ssd.h"

namespace parvis::cli {

const std::vector<Kernel>& AllKernels() {
  static const std::vector<Kernel> all = {Kernel::kCvf, Kernel::kSsd, Kernel::kHarris,
                                          Kernel::kHomography, Kernel::kHog};
  return all;
}

const char* KernelName(Kernel kernel) {
  switch (kernel) {
    case Kernel::kCvf: return "cvf";
    case Kernel::kSsd: return "ssd";
    case Kernel::kHarris: return "harris";
    case Kernel::kHomography: return "homography";
    case Kernel::kHog: return "hog";
  }
  return "unknown";
}

const char* KernelSimdTarget(Kernel kernel) {
  switch (kernel) {
    case Kernel::kCvf: return CvfSimdTarget();
    case Kernel::kSsd: return SsdSimdTarget();
    case Kernel::kHarris: return HarrisSimdTarget();
    case Kernel::kHomography: return HomographySimdTarget();
    case Kernel::kHog: return HogSimdTarget();
  }
  return "unknown";
}

nlohmann::ordered_json KernelTargetsJson(const std::vector<Kernel>& kernels) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (Kernel k : kernels) j[KernelName(k)] = KernelSimdTarget(k);
  return j;
}

std::string KernelTargetsText(const std::vector<Kernel>& kernels) {
  if (kernels.empty()) return "none (scalar reference)";
  std::string text;
  for (Kernel k : kernels) {
    if (!text.empty()) text += ", ";
    text.append(KernelName(k)).append(" ").append(KernelSimdTarget(k));
  }
  return text;
}

}  // namespace parvis::cli
