#include "parvis/pipeline/frame.h"

#include <string>

#include "parvis/core/convert.h"
#include "parvis/pipeline/kernel.h"
#include "parvis/core/message_text.h"

namespace parvis {
namespace {

template <typename T>
Status Fit(Image<T>& scratch, int width, int height) {
  if (scratch.width() == width && scratch.height() == height) return Status::Ok();
  auto img = Image<T>::Create(width, height);
  if (!img.ok()) return img.status();
  scratch = std::move(*img);
  return Status::Ok();
}

}  // namespace

Result<ImageView<const uint8_t>> GreyOf(const PlaneView& p, Image<uint8_t>& scratch) {
  if (p.empty()) return InvalidArgumentError("GreyOf: the image is empty");
  if (p.format == PixelFormat::kGrey8) return p.grey;
  PARVIS_RETURN_IF_ERROR(Fit(scratch, p.width(), p.height()));
  PARVIS_RETURN_IF_ERROR(RgbToGrey(p.rgb, scratch.view()));
  return scratch.cview();
}

Result<ImageView<const Rgb8>> RgbOf(const PlaneView& p, Image<Rgb8>& scratch) {
  if (p.empty()) return InvalidArgumentError("RgbOf: the image is empty");
  if (p.format == PixelFormat::kRgb8) return p.rgb;
  PARVIS_RETURN_IF_ERROR(Fit(scratch, p.width(), p.height()));
  PARVIS_RETURN_IF_ERROR(GreyToRgb(p.grey, scratch.view()));
  return scratch.cview();
}

Status CheckFrameFits(const FrameView& f, const char* kernel, bool stereo, int width, int height) {
  const std::string who = std::string(kernel) + ": frame " +
                          (f.name.empty() ? std::to_string(f.index) : std::string(f.name));
  if (f.left.empty()) return InvalidArgumentError(who + " has no image");
  if (stereo && !f.stereo()) {
    return InvalidArgumentError(who + " has no right image; the kernel needs stereo input");
  }
  if (f.left.width() != width || f.left.height() != height) {
    return InvalidArgumentError(who + " is " + SizeText(f.left.width(), f.left.height()) +
                                ", not the size given to Prepare (" + SizeText(width, height) +
                                ")");
  }
  if (stereo && (f.right.width() != width || f.right.height() != height)) {
    return InvalidArgumentError(who + ": the right image is " +
                                SizeText(f.right.width(), f.right.height()) + ", the left " +
                                SizeText(width, height));
  }
  return Status::Ok();
}

}  // namespace parvis
