// The kernels `parvis run` can stream frames through, by name (`parvis run PIPELINE`): the CLI's
// table of the pipeline module's kernel adapters (parvis/pipeline/*_kernel.h) with the options
// the CLI sets. The loop itself is the library's PacedLoop (parvis/pipeline/paced_loop.h).
//
//   auto info = parvis::cli::FindPipeline("stereo-cvf");          // Result<const PipelineInfo*>
//   auto k = (*info)->make({.max_disp = 60});            // Result<unique_ptr<parvis::Kernel>>
//
// Adding a kernel: an adapter in src/pipeline/ and one PipelineInfo entry in pipeline.cc; any
// option the CLI sets goes into PipelineConfig.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "kernel_targets.h"
#include "parvis/core/calibration.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"
#include "parvis/pipeline/frame.h"
#include "parvis/pipeline/kernel.h"

namespace parvis::cli {

// One decoded input frame (FrameReader). Stereo inputs fill both images (same size); mono
// inputs leave `right` empty. Grey files are replicated to RGB when read.
struct Frame {
  int64_t index = 0;     // position in the stream, 0-based (counts loop repeats)
  std::string name;      // the file (left file for stereo), for messages and the trace
  Image<Rgb8> left;      // or the only image of a mono frame
  Image<Rgb8> right;     // empty for mono frames
  bool stereo() const { return !right.empty(); }
  FrameView view() const;  // valid while the frame lives
};

enum class PipelineInput { kStereo, kMono };

// Parameters a user can set on the command line; each pipeline reads the ones it needs.
struct PipelineConfig {
  int max_disp = 0;  // stereo: number of disparities D (0..D-1 searched); 1 <= D < width, <= 1024
  // stereo: rectify every frame in the kernel (--calib); `calibration_source` names the files.
  std::optional<StereoCalibration> calibration;
  std::string calibration_source;
};

struct PipelineInfo {
  std::string name;
  std::string description;
  PipelineInput input = PipelineInput::kStereo;
  // Fails (InvalidArgument) on parameters out of range, naming the option.
  std::function<Result<std::unique_ptr<::parvis::Kernel>>(const PipelineConfig&)> make;
  std::vector<Kernel> kernels;  // the SIMD kernels a frame runs (kernel_targets.h)
};

// Every pipeline, in the order `--help` lists them.
const std::vector<PipelineInfo>& Pipelines();

// The pipeline called `name`; InvalidArgument listing the known names otherwise.
Result<const PipelineInfo*> FindPipeline(const std::string& name);

}  // namespace parvis::cli
