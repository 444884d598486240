// The SIMD-dispatched kernels of the library and the Highway target each one runs on, for
// `parvis info` and the "kernel_targets" member of every kernel command's --json output.
//
//   KernelTargetsJson({Kernel::kCvf})          // {"cvf": "AVX3"}
//   KernelTargetsText(AllKernels())            // "cvf AVX3, ssd AVX3, harris AVX3, ..."
//
// Each target is what that kernel's own dispatch reports (CvfSimdTarget() and so on), so a
// kernel compiled for fewer targets than the others would show here, not hide behind
// SimdTargetName(). Thread-safe.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace parvis::cli {

enum class Kernel { kCvf, kSsd, kHarris, kHomography, kHog };

// Every kernel, in the order `parvis info` lists them.
const std::vector<Kernel>& AllKernels();

// "cvf", "ssd", "harris", "homography", "hog".
const char* KernelName(Kernel kernel);

// The Highway target the kernel dispatches to on this CPU.
const char* KernelSimdTarget(Kernel kernel);

// {name: target} for `kernels`, in their order; {} for none (the scalar references).
nlohmann::ordered_json KernelTargetsJson(const std::vector<Kernel>& kernels);

// "name target, name target"; "none (scalar reference)" for no kernel.
std::string KernelTargetsText(const std::vector<Kernel>& kernels);

}  // namespace parvis::cli
