// SsdKernel (stereo_kernels.h): StereoSsd (plain, 5-window or left-right checked, as the options
// say) with its reusable workspace.
#include "parvis/pipeline/stereo_kernels.h"

namespace parvis {

Status SsdKernel::Prepare(int width, int height) {
  PARVIS_RETURN_IF_ERROR(CheckSsdOptions(options_, width, height));
  for (Image<uint8_t>& buffer : grey_) {
    auto img = Image<uint8_t>::Create(width, height);
    if (!img.ok()) return img.status();
    buffer = std::move(*img);
  }
  return PrepareDisparity(width, height);
}

Status SsdKernel::Run(const FrameView& frame, Executor& executor) {
  PARVIS_RETURN_IF_ERROR(
      CheckFrameFits(frame, name(), true, disparity_.width(), disparity_.height()));
  auto left = GreyOf(frame.left, grey_[0]);
  if (!left.ok()) return left.status();
  auto right = GreyOf(frame.right, grey_[1]);
  if (!right.ok()) return right.status();
  PARVIS_RETURN_IF_ERROR(
      StereoSsd(*left, *right, options_, executor, disparity_.view(), workspace_));
  have_frame_ = true;
  return Status::Ok();
}

}  // namespace parvis
