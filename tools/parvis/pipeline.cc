#include "pipeline.h"

#include <string>
#include <utility>

#include "parvis/pipeline/harris_kernel.h"
#include "parvis/pipeline/hog_kernel.h"
#include "parvis/pipeline/rectifying_kernel.h"
#include "parvis/pipeline/registration_kernel.h"
#include "stereo_methods.h"

namespace parvis::cli {
namespace {

using KernelPtr = std::unique_ptr<::parvis::Kernel>;

// Same bound the stereo kernels and `parvis stereo --max-disp` use.
constexpr int kMaxDisparities = 1024;

Status CheckMaxDisp(const PipelineConfig& c) {
  if (c.max_disp < 1 || c.max_disp > kMaxDisparities) {
    return InvalidArgumentError("--max-disp must satisfy 1 <= N < image width and N <= " +
                                std::to_string(kMaxDisparities) + ", got " +
                                std::to_string(c.max_disp));
  }
  return Status::Ok();
}

// A stereo kernel whose frame-size rule is stated in the CLI's terms (--max-disp) before the
// library checks its options.
class MaxDispChecked final : public ::parvis::Kernel {
 public:
  MaxDispChecked(KernelPtr inner, int max_disp) : inner_(std::move(inner)), max_disp_(max_disp) {}
  const char* name() const override { return inner_->name(); }
  bool stereo() const override { return inner_->stereo(); }
  Status Prepare(int width, int height) override {
    if (max_disp_ >= width) {
      return InvalidArgumentError("--max-disp must satisfy 1 <= N < image width (" +
                                  std::to_string(width) + ") and N <= " +
                                  std::to_string(kMaxDisparities) + ", got " +
                                  std::to_string(max_disp_));
    }
    return inner_->Prepare(width, height);
  }
  Status Run(const FrameView& frame, Executor& executor) override {
    return inner_->Run(frame, executor);
  }
  std::optional<double> NearDisparityPx(double percentile) const override {
    return inner_->NearDisparityPx(percentile);
  }
  double MaxDisparityPx() const override { return inner_->MaxDisparityPx(); }
  Result<std::vector<std::string>> WriteOutputs(const std::string& dir) const override {
    return inner_->WriteOutputs(dir);
  }
  Status Render(Image<Rgb8>& out) const override { return inner_->Render(out); }

 private:
  KernelPtr inner_;
  int max_disp_;
};

// A stereo pipeline is a method of the one stereo registry (stereo_methods.h) at its defaults,
// with --max-disp disparities.
Result<KernelPtr> StereoPipeline(const std::string& method, const PipelineConfig& c) {
  PARVIS_RETURN_IF_ERROR(CheckMaxDisp(c));
  auto m = FindStereoMethod(method);
  if (!m.ok()) return m.status();
  auto kernel = (*m)->make_kernel({.num_disparities = c.max_disp});
  if (!kernel.ok()) return kernel.status();
  KernelPtr k = std::move(*kernel);
  if (c.calibration) {
    k = std::make_unique<RectifyingKernel>(std::move(k), *c.calibration, c.calibration_source);
  }
  return KernelPtr(std::make_unique<MaxDispChecked>(std::move(k), c.max_disp));
}

}  // namespace

FrameView Frame::view() const {
  FrameView v = stereo() ? FrameView::Stereo(left.cview(), right.cview())
                         : FrameView::Mono(left.cview());
  v.index = index;
  v.name = name;
  return v;
}

const std::vector<PipelineInfo>& Pipelines() {
  static const std::vector<PipelineInfo> pipelines = {
      {"stereo-cvf",  // --method cvf
       "stereo depth by cost-volume filtering (guided filter, left-right check, weighted "
       "median); writes disparity.png and disparity-color.png",
       PipelineInput::kStereo,
       [](const PipelineConfig& c) { return StereoPipeline("cvf", c); },
       {Kernel::kCvf}},
      {"stereo-ssd",  // --method ssd
       "stereo depth by SSD block matching (window 9, winner-takes-all; the fastest stereo); "
       "writes disparity.png and disparity-color.png",
       PipelineInput::kStereo,
       [](const PipelineConfig& c) { return StereoPipeline("ssd", c); },
       {Kernel::kSsd}},
      {"harris",
       "Harris corners (HCD_3x3, relative threshold 0.01, 3x3 NMS); writes corners.png and "
       "corners.csv",
       PipelineInput::kMono,
       [](const PipelineConfig&) -> Result<KernelPtr> {
         return KernelPtr(std::make_unique<HarrisKernel>());
       },
       {Kernel::kHarris}},
      {"homography",
       "frame-to-frame registration (ORB-like features, ratio-test matching, P-RANSAC "
       "3 px); writes homography.json (previous frame -> last frame)",
       PipelineInput::kMono,
       [](const PipelineConfig&) -> Result<KernelPtr> {
         return KernelPtr(std::make_unique<RegistrationKernel>());
       },
       {Kernel::kHarris, Kernel::kHomography}},
      {"hog",
       "HOG pedestrian detection (people SVM, scale step 1.05, BFDH schedule); writes "
       "people.png and people.csv",
       PipelineInput::kMono,
       [](const PipelineConfig&) -> Result<KernelPtr> {
         return KernelPtr(std::make_unique<HogKernel>());
       },
       {Kernel::kHog}},
  };
  return pipelines;
}

Result<const PipelineInfo*> FindPipeline(const std::string& name) {
  std::string known;
  for (const PipelineInfo& p : Pipelines()) {
    if (p.name == name) return &p;
    known += (known.empty() ? "" : ", ") + p.name;
  }
  return InvalidArgumentError("PIPELINE: unknown pipeline \"" + name + "\" (known: " + known +
                              ")");
}

}  // namespace parvis::cli
