#include "pipeline.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include "colormap.h"
#include "parvis/core/image_io.h"
#include "parvis/stereo/cvf.h"

namespace parvis::cli {
namespace {

// Same bound the stereo kernels and `parvis stereo --max-disp` use.
constexpr int kMaxDisparities = 1024;

}  // namespace

// Disparity as a grey PNG with `parvis stereo -o`'s default scale (docs/stereo-cli.md):
// S = max(1, floor(255 / (D-1))), 8 bits when S (D-1) <= 255, else 16 bits; non-finite -> 0.
Status WriteScaledDisparityPng(const std::string& path, ImageView<const float> d, int max_disp) {
  const int top = std::max(max_disp - 1, 1);
  const double scale = std::max(1, 255 / top);
  const bool wide = scale * top > 255.0;
  auto quantise = [&](auto* out) {
    using T = std::remove_reference_t<decltype((*out)(0, 0))>;
    constexpr double kMax = std::numeric_limits<T>::max();
    for (int y = 0; y < d.height(); ++y) {
      const float* row = d.Row(y);
      T* o = out->Row(y);
      for (int x = 0; x < d.width(); ++x) {
        // Clamped before rounding so the conversion cannot overflow.
        o[x] = static_cast<T>(
            std::lround(std::isfinite(row[x]) ? std::clamp(row[x] * scale, 0.0, kMax) : 0.0));
      }
    }
  };
  if (!wide) {
    auto img = Image<uint8_t>::Create(d.width(), d.height());
    if (!img.ok()) return img.status();
    quantise(&*img);
    return WritePng(path, img->cview());
  }
  auto img = Image<uint16_t>::Create(d.width(), d.height());
  if (!img.ok()) return img.status();
  quantise(&*img);
  return WritePng(path, img->cview());
}

namespace {

// stereo-cvf: cost-volume filtering (include/parvis/stereo/cvf.h) with its reusable workspace,
// so the frame loop does not allocate after the first frame.
class StereoCvfPipeline final : public DisparityPipeline {
 public:
  explicit StereoCvfPipeline(const PipelineConfig& c)
      : DisparityPipeline("stereo-cvf", c.max_disp), options_{.num_disparities = c.max_disp} {}

  Status Prepare(int width, int height) override {
    if (options_.num_disparities >= width) {
      return InvalidArgumentError("--max-disp must satisfy 1 <= N < image width (" +
                                  std::to_string(width) + ") and N <= " +
                                  std::to_string(kMaxDisparities) + ", got " +
                                  std::to_string(options_.num_disparities));
    }
    PARVIS_RETURN_IF_ERROR(CheckCvfOptions(options_, width, height));
    return PrepareDisparity(width, height);
  }

  Status Process(const Frame& frame, Executor& executor) override {
    PARVIS_RETURN_IF_ERROR(CheckStereoFrame(frame));
    PARVIS_RETURN_IF_ERROR(StereoCvf(frame.left.cview(), frame.right.cview(), options_, executor,
                                     disparity_.view(), workspace_));
    have_frame_ = true;
    return Status::Ok();
  }

 private:
  CvfOptions options_;
  CvfWorkspace workspace_;
};

Status CheckMaxDisp(const PipelineConfig& c) {
  if (c.max_disp < 1 || c.max_disp > kMaxDisparities) {
    return InvalidArgumentError("--max-disp must satisfy 1 <= N < image width and N <= " +
                                std::to_string(kMaxDisparities) + ", got " +
                                std::to_string(c.max_disp));
  }
  return Status::Ok();
}

}  // namespace

// harris_pipeline.cc, ssd_pipeline.cc
Result<std::unique_ptr<Pipeline>> MakeHarrisPipeline(const PipelineConfig& c);
Result<std::unique_ptr<Pipeline>> MakeStereoSsdPipeline(const PipelineConfig& c);
// homography_pipeline.cc
Result<std::unique_ptr<Pipeline>> MakeHomographyPipeline(const PipelineConfig& c);
// hog_pipeline.cc
Result<std::unique_ptr<Pipeline>> MakeHogPipeline(const PipelineConfig& c);

const std::vector<PipelineInfo>& Pipelines() {
  static const std::vector<PipelineInfo> pipelines = {
      {"stereo-cvf",
       "stereo depth by cost-volume filtering (guided filter, left-right check, weighted "
       "median); writes disparity.png and disparity-color.png",
       PipelineInput::kStereo,
       [](const PipelineConfig& c) -> Result<std::unique_ptr<Pipeline>> {
         PARVIS_RETURN_IF_ERROR(CheckMaxDisp(c));
         return std::unique_ptr<Pipeline>(std::make_unique<StereoCvfPipeline>(c));
       },
       {Kernel::kCvf}},
      {"stereo-ssd",
       "stereo depth by SSD block matching (window 9, winner-takes-all; the fastest stereo); "
       "writes disparity.png and disparity-color.png",
       PipelineInput::kStereo,
       [](const PipelineConfig& c) -> Result<std::unique_ptr<Pipeline>> {
         PARVIS_RETURN_IF_ERROR(CheckMaxDisp(c));
         return MakeStereoSsdPipeline(c);
       },
       {Kernel::kSsd}},
      {"harris",
       "Harris corners (HCD_3x3, relative threshold 0.01, 3x3 NMS); writes corners.png and "
       "corners.csv",
       PipelineInput::kMono, MakeHarrisPipeline, {Kernel::kHarris}},
      {"homography",
       "frame-to-frame registration (ORB-like features, ratio-test matching, P-RANSAC "
       "3 px); writes homography.json (previous frame -> last frame)",
       PipelineInput::kMono, MakeHomographyPipeline, {Kernel::kHarris, Kernel::kHomography}},
      {"hog",
       "HOG pedestrian detection (people SVM, scale step 1.05, BFDH schedule); writes "
       "people.png and people.csv",
       PipelineInput::kMono, MakeHogPipeline, {Kernel::kHog}},
  };
  return pipelines;
}

Status DisparityPipeline::PrepareDisparity(int width, int height) {
  auto d = Image<float>::Create(width, height);
  if (!d.ok()) return d.status();
  disparity_ = std::move(*d);
  have_frame_ = false;
  return Status::Ok();
}

Status DisparityPipeline::CheckStereoFrame(const Frame& frame) const {
  if (!frame.stereo()) {
    return InvalidArgumentError(name_ + ": frame " + frame.name +
                                " has no right image; the pipeline needs stereo input");
  }
  if (disparity_.empty() || frame.left.width() != disparity_.width() ||
      frame.left.height() != disparity_.height()) {
    return InvalidArgumentError(name_ + ": frame " + frame.name + " is " +
                                std::to_string(frame.left.width()) + "x" +
                                std::to_string(frame.left.height()) +
                                ", not the size given to Prepare");
  }
  return Status::Ok();
}

std::optional<double> DisparityPipeline::NearDisparityPx(double percentile) const {
  if (!have_frame_) return std::nullopt;
  auto p = DisparityPercentile(disparity_.cview(), percentile);
  return p.ok() ? *p : std::nullopt;
}

Result<std::vector<std::string>> DisparityPipeline::WriteOutputs(const std::string& dir) const {
  if (!have_frame_) return InvalidArgumentError(name_ + ": no frame processed yet, nothing to write");
  const std::filesystem::path base(dir);
  const std::string grey = (base / "disparity.png").string();
  const std::string color = (base / "disparity-color.png").string();
  PARVIS_RETURN_IF_ERROR(WriteScaledDisparityPng(grey, disparity_.cview(), num_disparities_));
  auto rgb = ColorizeDisparity(disparity_.cview(),
                               static_cast<float>(std::max(num_disparities_ - 1, 1)));
  if (!rgb.ok()) return rgb.status();
  PARVIS_RETURN_IF_ERROR(WritePng(color, rgb->cview()));
  return std::vector<std::string>{grey, color};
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

Result<std::optional<double>> DisparityPercentile(ImageView<const float> disparity,
                                                  double percentile) {
  if (!std::isfinite(percentile) || percentile < 0 || percentile > 100) {
    return InvalidArgumentError("disparity percentile must be in [0, 100], got " +
                                std::to_string(percentile));
  }
  std::vector<float> v;
  v.reserve(static_cast<size_t>(disparity.width()) * std::max(disparity.height(), 0));
  for (int y = 0; y < disparity.height(); ++y) {
    const float* row = disparity.Row(y);
    for (int x = 0; x < disparity.width(); ++x) {
      if (std::isfinite(row[x])) v.push_back(row[x]);
    }
  }
  if (v.empty()) return std::optional<double>();
  // Nearest rank: the smallest value with at least P % of the values at or below it.
  const size_t n = v.size();
  size_t rank = static_cast<size_t>(std::ceil(percentile / 100.0 * static_cast<double>(n)));
  rank = std::clamp<size_t>(rank, 1, n);
  std::nth_element(v.begin(), v.begin() + static_cast<ptrdiff_t>(rank - 1), v.end());
  return std::optional<double>(v[rank - 1]);
}

}  // namespace parvis::cli
