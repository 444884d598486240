// OpenVideoInput in a build without GStreamer (PARVIS_WITH_GSTREAMER=OFF).
#include "run/video_input.h"

namespace parvis::cli {
namespace {

// Appended piece by piece: GCC 12's -Wrestrict misfires on a chain of operator+ here.
Status NoGstreamer(const std::string& option, const std::string& spec, const char* what) {
  std::string msg = option;
  msg += " \"";
  msg.append(spec, 0, 120);
  msg += "\": ";
  msg += what;
  msg += ", but this parvis was built without GStreamer (PARVIS_WITH_GSTREAMER=OFF)";
  return InvalidArgumentError(std::move(msg));
}

}  // namespace

bool VideoInputBuilt() { return false; }

Result<std::unique_ptr<FrameSource>> OpenVideoInput(const VideoInputArgs& args, VideoInputInfo*) {
  const bool one = !args.input.empty();
  return NoGstreamer(one ? "--input" : "--input-left", one ? args.input : args.input_left,
                     "a video input; only folders of image files can be read");
}

Status CheckVideoOutput(const std::string& spec) {
  return NoGstreamer("--out-video", spec, "writes a video");
}

Result<std::unique_ptr<VideoOutput>> OpenVideoOutput(const std::string& spec, int, int, double) {
  return CheckVideoOutput(spec);
}

}  // namespace parvis::cli
