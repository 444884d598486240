// RectifyingKernel (rectifying_kernel.h): StereoRectifier in front of a stereo kernel.
#include "parvis/pipeline/rectifying_kernel.h"

namespace parvis {

Status RectifyingKernel::Prepare(int width, int height) {
  auto r = StereoRectifier::Create(calibration_, width, height);
  if (!r.ok()) {
    // The rectifier names its input "calibration"; name the files instead.
    const std::string& m = r.status().message();
    const std::string kPrefix = "calibration";
    return Status(r.status().code(), m.rfind(kPrefix, 0) == 0
                                         ? source_ + m.substr(kPrefix.size())
                                         : source_ + ": " + m);
  }
  rectifier_ = std::move(*r);
  for (int k = 0; k < 2; ++k) {
    auto g = Image<uint8_t>::Create(width, height);
    if (!g.ok()) return g.status();
    grey_[k] = std::move(*g);
    auto c = Image<Rgb8>::Create(width, height);
    if (!c.ok()) return c.status();
    rgb_[k] = std::move(*c);
  }
  return inner_->Prepare(width, height);
}

Status RectifyingKernel::Run(const FrameView& frame, Executor& executor) {
  PARVIS_RETURN_IF_ERROR(
      CheckFrameFits(frame, name(), true, rectifier_.width(), rectifier_.height()));
  FrameView rectified = frame;
  if (frame.left.format == PixelFormat::kGrey8 && frame.right.format == PixelFormat::kGrey8) {
    PARVIS_RETURN_IF_ERROR(rectifier_.Rectify(frame.left.grey, frame.right.grey, executor,
                                              grey_[0].view(), grey_[1].view()));
    rectified.left = PlaneView::Grey(grey_[0].cview());
    rectified.right = PlaneView::Grey(grey_[1].cview());
  } else if (frame.left.format == PixelFormat::kRgb8 &&
             frame.right.format == PixelFormat::kRgb8) {
    PARVIS_RETURN_IF_ERROR(rectifier_.Rectify(frame.left.rgb, frame.right.rgb, executor,
                                              rgb_[0].view(), rgb_[1].view()));
    rectified.left = PlaneView::Rgb(rgb_[0].cview());
    rectified.right = PlaneView::Rgb(rgb_[1].cview());
  } else {
    // A camera delivers one format for both eyes; a mixed pair is a caller's bug.
    return InvalidArgumentError(std::string(name()) +
                                ": rectification needs both images of a frame in one format");
  }
  return inner_->Run(rectified, executor);
}

}  // namespace parvis
