// HogKernel (hog_kernel.h).
#include "parvis/pipeline/hog_kernel.h"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "parvis/core/convert.h"
#include "parvis/core/file_write.h"
#include "parvis/io/image_io.h"
#include "parvis/pipeline/overlay.h"

namespace parvis {

Status HogKernel::Prepare(int width, int height) {
  PARVIS_RETURN_IF_ERROR(CheckHogDetectOptions(options_, width, height));
  auto img = Image<Rgb8>::Create(width, height);
  if (!img.ok()) return img.status();
  last_ = std::move(*img);
  width_ = width, height_ = height;
  have_frame_ = false;
  return Status::Ok();
}

Status HogKernel::Run(const FrameView& frame, Executor& executor) {
  PARVIS_RETURN_IF_ERROR(CheckFrameFits(frame, name(), false, width_, height_));
  const HogModel& model = model_ != nullptr ? *model_ : DefaultPeopleHogModel();
  if (frame.left.format == PixelFormat::kGrey8) {
    PARVIS_RETURN_IF_ERROR(
        HogDetect(frame.left.grey, model, options_, executor, detections_, workspace_));
    PARVIS_RETURN_IF_ERROR(GreyToRgb(frame.left.grey, last_.view()));
  } else {
    PARVIS_RETURN_IF_ERROR(
        HogDetect(frame.left.rgb, model, options_, executor, detections_, workspace_));
    for (int y = 0; y < height_; ++y) {
      std::copy(frame.left.rgb.Row(y), frame.left.rgb.Row(y) + width_, last_.Row(y));
    }
  }
  have_frame_ = true;
  return Status::Ok();
}

Result<std::vector<std::string>> HogKernel::WriteOutputs(const std::string& dir) const {
  if (!have_frame_) return InvalidArgumentError("hog: no frame processed yet, nothing to write");
  const std::filesystem::path base(dir);
  const std::string png = (base / "people.png").string();
  const std::string csv = (base / "people.csv").string();
  Image<Rgb8> rgb;
  PARVIS_RETURN_IF_ERROR(Render(rgb));
  std::ostringstream text;
  text << "x,y,w,h,score\n";
  text.precision(10);
  for (const HogDetection& d : detections_) {
    text << d.x << "," << d.y << "," << d.w << "," << d.h << "," << d.score << "\n";
  }
  PARVIS_RETURN_IF_ERROR(WritePng(png, rgb.cview()));
  PARVIS_RETURN_IF_ERROR(WriteFileAtomic(csv, text.str()));
  return std::vector<std::string>{png, csv};
}

// The frame with a green box around every detection.
Status HogKernel::Render(Image<Rgb8>& out) const {
  if (!have_frame_) return InvalidArgumentError("hog: no frame processed yet, nothing to draw");
  PARVIS_RETURN_IF_ERROR(FitRgb(out, last_.width(), last_.height()));
  for (int y = 0; y < last_.height(); ++y) {
    std::copy(last_.Row(y), last_.Row(y) + last_.width(), out.Row(y));
  }
  for (const HogDetection& d : detections_) {
    DrawRect(out.view(), static_cast<int>(std::lround(d.x)), static_cast<int>(std::lround(d.y)),
             static_cast<int>(std::lround(d.x + d.w)) - 1,
             static_cast<int>(std::lround(d.y + d.h)) - 1, {0, 255, 0});
  }
  return Status::Ok();
}

}  // namespace parvis
