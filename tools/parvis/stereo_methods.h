// The stereo methods the CLI can run, by name: `--method` of `parvis eval stereo` and
// `parvis stereo`, and the stereo pipelines of `parvis run` (stereo-cvf is "cvf", stereo-ssd is
// "ssd"): the one registry of stereo kernels. The fast methods are the pipeline module's kernel
// adapters (CvfKernel, SsdKernel); the references are one-shot calls.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "kernel_targets.h"
#include "parvis/core/executor.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"
#include "parvis/pipeline/kernel.h"

namespace parvis::cli {

// What the CLI lets a user choose for every method.
struct StereoParams {
  int num_disparities = 0;  // D: disparities 0..D-1
  bool subpixel = false;    // only for methods with supports_subpixel
  int window = 9;           // w x w matching window; only for methods with supports_window
  bool fill = true;         // fill inconsistent pixels (else NaN); only with supports_fill
};

// What a method reports about one call, beyond the disparity.
struct StereoRunInfo {
  int64_t peak_workspace_bytes = -1;  // CvfStats::peak_workspace_bytes; -1: not reported
};

// Left-view disparity in pixels (non-finite = invalid). info: null, or filled by the methods that
// report (the cvf kernel).
using StereoFn = std::function<Status(ImageView<const Rgb8> left, ImageView<const Rgb8> right,
                                      const StereoParams& params, Executor& ex,
                                      ImageView<float> disparity, StereoRunInfo* info)>;

struct StereoMethod {
  std::string name;
  std::string description;
  // One-shot call: any scratch is allocated and freed inside.
  StereoFn compute;
  // The method as a paced-loop kernel (parvis/pipeline/kernel.h) with the params applied; empty
  // for the scalar references. InvalidArgument for params out of range.
  std::function<Result<std::unique_ptr<::parvis::Kernel>>(const StereoParams&)> make_kernel;
  // For frame loops: returns a fresh callable that owns the method's reusable buffers (e.g. a
  // CvfWorkspace), so repeated calls on it do not allocate. Empty: the method has no such
  // state; use MakeRunner, which falls back to `compute`. One runner per concurrent caller.
  std::function<StereoFn()> make_runner;
  bool supports_subpixel = false;
  bool supports_window = false;  // uses StereoParams::window
  bool supports_fill = false;    // uses StereoParams::fill
  std::vector<Kernel> kernels;   // the SIMD kernels it runs (none for the scalar references)

  StereoFn MakeRunner() const { return make_runner ? make_runner() : compute; }
};

// All methods, best first: the first is the default of `--method`.
const std::vector<StereoMethod>& StereoMethods();

// The method called `name`; InvalidArgument listing the known names otherwise.
Result<const StereoMethod*> FindStereoMethod(const std::string& name);

}  // namespace parvis::cli
