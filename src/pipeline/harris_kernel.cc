// HarrisKernel (harris_kernel.h).
#include "parvis/pipeline/harris_kernel.h"

#include <filesystem>
#include <sstream>

#include "parvis/core/convert.h"
#include "parvis/core/file_write.h"
#include "parvis/io/image_io.h"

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
  auto rgb = Image<Rgb8>::Create(grey_.width(), grey_.height());
  if (!rgb.ok()) return rgb.status();
  PARVIS_RETURN_IF_ERROR(GreyToRgb(grey_.cview(), rgb->view()));
  std::ostringstream text;
  text << "x,y,response\n";
  text.precision(17);
  for (const HarrisCorner& c : corners_) {
    text << c.x << "," << c.y << "," << c.response << "\n";
    const int cx = static_cast<int>(c.x), cy = static_cast<int>(c.y);
    for (int d = -3; d <= 3; ++d) {
      if (cx + d >= 0 && cx + d < grey_.width()) (*rgb)(cx + d, cy) = {255, 0, 0};
      if (cy + d >= 0 && cy + d < grey_.height()) (*rgb)(cx, cy + d) = {255, 0, 0};
    }
  }
  PARVIS_RETURN_IF_ERROR(WritePng(png, rgb->cview()));
  PARVIS_RETURN_IF_ERROR(WriteFileAtomic(csv, text.str()));
  return std::vector<std::string>{png, csv};
}

}  // namespace parvis
