// CvfKernel (stereo_kernels.h): StereoCvf with its reusable workspace.
#include "parvis/pipeline/stereo_kernels.h"

namespace parvis {

Status CvfKernel::Prepare(int width, int height) {
  PARVIS_RETURN_IF_ERROR(CheckCvfOptions(options_, width, height));
  for (Image<Rgb8>& buffer : rgb_) {
    auto img = Image<Rgb8>::Create(width, height);
    if (!img.ok()) return img.status();
    buffer = std::move(*img);
  }
  return PrepareDisparity(width, height);
}

Status CvfKernel::Run(const FrameView& frame, Executor& executor) {
  PARVIS_RETURN_IF_ERROR(
      CheckFrameFits(frame, name(), true, disparity_.width(), disparity_.height()));
  auto left = RgbOf(frame.left, rgb_[0]);
  if (!left.ok()) return left.status();
  auto right = RgbOf(frame.right, rgb_[1]);
  if (!right.ok()) return right.status();
  PARVIS_RETURN_IF_ERROR(
      StereoCvf(*left, *right, options_, executor, disparity_.view(), workspace_, &stats_));
  have_frame_ = true;
  return Status::Ok();
}

}  // namespace parvis
