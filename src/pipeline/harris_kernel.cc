// HarrisKernel (harris_kernel.h).
#include "parvis/pipeline/harris_kernel.h"

#include <filesystem>
#include <sstream>

#include "parvis/core/convert.h"
#include "parvis/core/file_write.h"
#include "parvis/io/image_io.h"
#include "parvis/pipeline/overlay.h"

namespace parvis {

Status HarrisKernel::Prepare(int width, int height) {
  PARVIS_RETURN_IF_ERROR(CheckHarrisOptions(options_, width, height));
  auto g = Image<uint8_t>::Create(width, height);
  if (!g.ok()) return g.status();
  grey_ = std::move(*g);
  width_ = width, height_ = height;
  have_frame_ = false;
  return Status::Ok();
}

Status HarrisKernel::Run(const FrameView& frame, Executor& executor) {
  PARVIS_RETURN_IF_ERROR(CheckFrameFits(frame, name(), false, width_, height_));
  ImageView<const uint8_t> grey;
  if (frame.left.format == PixelFormat::kGrey8) {
    grey = frame.left.grey;
  } else {
    PARVIS_RETURN_IF_ERROR(RgbToGrey(frame.left.rgb, grey_.view()));
    grey = grey_.cview();
  }
  PARVIS_RETURN_IF_ERROR(HarrisCorners(grey, options_, executor, corners_, workspace_));
  // WriteOutputs draws on the frame: a grey camera's buffer is the caller's, so keep a copy
  // (into the buffer sized in Prepare; none is needed for RGB, converted there already).
  if (frame.left.format == PixelFormat::kGrey8) {
    for (int y = 0; y < height_; ++y) {
      std::copy(grey.Row(y), grey.Row(y) + width_, grey_.Row(y));
    }
  }
  have_frame_ = true;
  return Status::Ok();
}

Result<std::vector<std::string>> HarrisKernel::WriteOutputs(const std::string& dir) const {
  if (!have_frame_) return InvalidArgumentError("harris: no frame processed yet, nothing to write");
  const std::filesystem::path base(dir);
  const std::string png = (base / "corners.png").string();
  const std::string csv = (base / "corners.csv").string();
  Image<Rgb8> rgb;
  PARVIS_RETURN_IF_ERROR(Render(rgb));
  std::ostringstream text;
  text << "x,y,response\n";
  text.precision(17);
  for (const HarrisCorner& c : corners_) text << c.x << "," << c.y << "," << c.response << "\n";
  PARVIS_RETURN_IF_ERROR(WritePng(png, rgb.cview()));
  PARVIS_RETURN_IF_ERROR(WriteFileAtomic(csv, text.str()));
  return std::vector<std::string>{png, csv};
}

// The frame in grey with a red 7x7 cross on every corner.
Status HarrisKernel::Render(Image<Rgb8>& out) const {
  if (!have_frame_) return InvalidArgumentError("harris: no frame processed yet, nothing to draw");
  PARVIS_RETURN_IF_ERROR(FitRgb(out, grey_.width(), grey_.height()));
  PARVIS_RETURN_IF_ERROR(GreyToRgb(grey_.cview(), out.view()));
  for (const HarrisCorner& c : corners_) {
    DrawCross(out.view(), static_cast<int>(c.x), static_cast<int>(c.y), 3, {255, 0, 0});
  }
  return Status::Ok();
}

}  // namespace parvis
