// OpenVideoInput in a build without GStreamer (PARVIS_WITH_GSTREAMER=OFF).
#include "run/video_input.h"

namespace parvis::cli {

bool VideoInputBuilt() { return false; }

Result<std::unique_ptr<FrameSource>> OpenVideoInput(const VideoInputArgs& args, VideoInputInfo*) {
  const std::string spec = !args.input.empty() ? args.input : args.input_left;
  return InvalidArgumentError("\"" + spec.substr(0, 120) +
                              "\": a video input, but this parvis was built without GStreamer "
                              "(PARVIS_WITH_GSTREAMER=OFF); only folders of image files can be "
                              "read");
}

Status CheckVideoOutput(const std::string& spec) {
  return InvalidArgumentError("--out-video " + spec.substr(0, 120) +
                              ": this parvis was built without GStreamer "
                              "(PARVIS_WITH_GSTREAMER=OFF) and writes no video");
}

Result<std::unique_ptr<VideoOutput>> OpenVideoOutput(const std::string& spec, int, int, double) {
  return CheckVideoOutput(spec);
}

}  // namespace parvis::cli
