// The kernels `parvis run` can stream frames through, by name (`parvis run PIPELINE`).
//
//   auto info = parvis::cli::FindPipeline("stereo-cvf");          // Result<const PipelineInfo*>
//   auto p = (*info)->make({.max_disp = 60});                     // Result<unique_ptr<Pipeline>>
//   PARVIS_RETURN_IF_ERROR((*p)->Process(frame, executor));       // one frame, buffers reused
//   auto files = (*p)->WriteOutputs("out/");                      // the last frame's results
//
// A pipeline is the kernel side of the run-time manager's rtm::Workload ("run one frame with
// these knobs"): the run loop (tools/parvis/run/) applies the knobs to the Executor and the
// cpufreq knob, then calls Process; the manager never sees the kernel. Adding a kernel (stereo-cvf,
// stereo-ssd, harris, homography and hog are in) is one Pipeline subclass and one PipelineInfo entry in
// pipeline.cc; any parameter it needs goes into PipelineConfig.
//
// Thread-safety: one Pipeline per frame loop; Process is not reentrant (it owns its scratch).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"
#include "kernel_targets.h"

namespace parvis::cli {

// One input frame. Stereo inputs fill both images (same size); mono inputs leave `right`
// empty. Grey files are replicated to RGB when read, so every pipeline gets Rgb8.
struct Frame {
  int64_t index = 0;     // position in the stream, 0-based (counts loop repeats)
  std::string name;      // the file (left file for stereo), for messages and the trace
  Image<Rgb8> left;      // or the only image of a mono frame
  Image<Rgb8> right;     // empty for mono frames
  bool stereo() const { return !right.empty(); }
};

enum class PipelineInput { kStereo, kMono };

// Parameters a user can set on the command line; each pipeline reads the ones it needs.
struct PipelineConfig {
  int max_disp = 0;  // stereo: number of disparities D (0..D-1 searched); 1 <= D < width, <= 1024
};

class Pipeline {
 public:
  virtual ~Pipeline() = default;
  // Checks the stream's frame size against the parameters (called with the first frame, before
  // any timing); InvalidArgument naming the parameter, the rule and the value.
  virtual Status Prepare(int width, int height) = 0;
  // Runs the kernel on one frame with the executor's current active workers. Frames have the
  // size given to Prepare.
  virtual Status Process(const Frame& frame, Executor& executor) = 0;
  // Content-driven targets (`--target-from-depth`): the `percentile` (0..100) of the last
  // frame's disparities in pixels, i.e. how near the nearest objects are; nullopt for pipelines
  // that measure no depth or before the first frame.
  virtual std::optional<double> NearDisparityPx(double percentile) const {
    (void)percentile;
    return std::nullopt;
  }
  // The largest value NearDisparityPx can return (stereo: D - 1); 0 where there is none.
  virtual double MaxDisparityPx() const { return 0; }
  // Writes the last frame's results into the existing folder `dir` (atomic writes) and returns
  // the paths written; InvalidArgument before the first frame (nothing to write yet).
  virtual Result<std::vector<std::string>> WriteOutputs(const std::string& dir) const = 0;
};

struct PipelineInfo {
  std::string name;
  std::string description;
  PipelineInput input = PipelineInput::kStereo;
  // Fails (InvalidArgument) on parameters out of range, naming the option.
  std::function<Result<std::unique_ptr<Pipeline>>(const PipelineConfig&)> make;
  std::vector<Kernel> kernels;  // the SIMD kernels a frame runs
};

// Every pipeline, in the order `--help` lists them.
const std::vector<PipelineInfo>& Pipelines();

// The part the stereo pipelines share: the last frame's disparity (D levels), its near
// percentile for `--target-from-depth`, and its outputs (disparity.png at the `parvis stereo -o`
// scale, disparity-color.png). Subclasses fill disparity_ in Process and set have_frame_.
class DisparityPipeline : public Pipeline {
 public:
  std::optional<double> NearDisparityPx(double percentile) const override;
  double MaxDisparityPx() const override { return num_disparities_ - 1; }
  Result<std::vector<std::string>> WriteOutputs(const std::string& dir) const override;

 protected:
  DisparityPipeline(std::string name, int num_disparities)
      : name_(std::move(name)), num_disparities_(num_disparities) {}
  // Allocates disparity_ for width x height and forgets the last frame.
  Status PrepareDisparity(int width, int height);
  // InvalidArgument unless `frame` is stereo and of the prepared size (messages name the
  // pipeline and the frame).
  Status CheckStereoFrame(const Frame& frame) const;

  std::string name_;
  int num_disparities_ = 0;
  Image<float> disparity_;
  bool have_frame_ = false;
};

// Disparity as a grey PNG with `parvis stereo -o`'s default scale (S = max(1, floor(255 /
// (D-1))), 8 bits when S (D-1) <= 255, else 16; non-finite -> 0), written atomically.
Status WriteScaledDisparityPng(const std::string& path, ImageView<const float> disparity,
                               int max_disp);

// The pipeline called `name`; InvalidArgument listing the known names otherwise.
Result<const PipelineInfo*> FindPipeline(const std::string& name);

// The P-th percentile (0 <= P <= 100, nearest rank over the finite values) of a disparity view;
// nullopt when no value is finite. InvalidArgument for P outside [0, 100] or non-finite.
Result<std::optional<double>> DisparityPercentile(ImageView<const float> disparity,
                                                  double percentile);

}  // namespace parvis::cli
