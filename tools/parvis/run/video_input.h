// The GStreamer inputs of `parvis run` (docs/video.md): --input VIDEO (a file, v4l2://, rtsp://,
// gst:DESCRIPTION), optionally split with --stereo-layout, or --input-left A --input-right B
// paired by timestamp; each a FrameSource (frame_source.h) over the library's parvis::video.
// In a build without GStreamer (PARVIS_WITH_GSTREAMER=OFF) OpenVideoInput refuses every spec.
//
//   VideoInputInfo info;
//   auto src = parvis::cli::OpenVideoInput({.input = "clip.mkv"}, &info);
#pragma once

#include <memory>
#include <string>

#include "parvis/core/image.h"
#include "parvis/core/status.h"
#include "run/frame_source.h"

namespace parvis::cli {

struct VideoInputArgs {
  std::string input;                     // one source (mono, or split by stereo_layout)
  std::string input_left, input_right;   // two sources, paired
  std::string stereo_layout;             // "", "side-by-side", "top-bottom"
  bool realtime = false;                 // files at their own rate, newest frame wins
};

struct VideoInputInfo {
  std::string kind;  // "video", "video side-by-side", "video top-bottom", "video pair"
  bool stereo = false;
  bool live = false;
  int width = 0, height = 0;  // of one view
  double fps = 0;             // the source's rate; 0 = unknown
};

// Whether this build has the video inputs.
bool VideoInputBuilt();

// Opens the source(s) and waits for the first frame. Errors name the option and the spec:
// InvalidArgument / NotFound / DataLoss (bad spec, missing or undecodable file, odd size for a
// layout, two sources of different sizes or rates), Unavailable (no GStreamer, a device or
// stream that does not start).
Result<std::unique_ptr<FrameSource>> OpenVideoInput(const VideoInputArgs& args,
                                                    VideoInputInfo* info);

// --out-video: the frames a person watches (Kernel::Render) into a file or a gst: sink, through
// parvis::video::VideoWriter (docs/video.md, "Output").
class VideoOutput {
 public:
  virtual ~VideoOutput() = default;  // without Finish: nothing is left at the path
  virtual Status Write(ImageView<const Rgb8> frame, int64_t pts_ns) = 0;
  virtual Status Finish() = 0;  // the file appears at its path
};
// The spec's form (extension or gst:) before anything runs; InvalidArgument naming it, or
// saying the build has no GStreamer.
Status CheckVideoOutput(const std::string& spec);
Result<std::unique_ptr<VideoOutput>> OpenVideoOutput(const std::string& spec, int width,
                                                     int height, double fps);

}  // namespace parvis::cli
