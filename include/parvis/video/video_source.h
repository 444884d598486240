// Frames from GStreamer: a video file (any container and codec the installed plugins decode), a
// V4L2 camera, an RTSP stream, or a pipeline description, decoded to RGB or grey and handed out
// as views of the decoder's buffers (no copy). Contract: docs/video.md.
//
//   auto src = parvis::video::VideoSource::Open("clip.mkv", {});   // Result<unique_ptr<...>>
//   if (!src.ok()) return src.status();       // InvalidArgument / NotFound / DataLoss / ...
//   for (;;) {
//     auto f = (*src)->Next();                // Result<shared_ptr<const VideoFrame>>
//     if (!f.ok()) break;                     // the source failed, after every frame before it
//     if (!*f) break;                         // end of stream
//     parvis::PlaneView p = (*f)->plane();    // valid while *f lives
//   }
//
// Specs (ParseSourceSpec):
//   PATH                 a regular file, decoded by filesrc ! decodebin (never parsed: a file
//                        called "a ! fakesink" is a file name)
//   file:///PATH         the same
//   v4l2:///dev/videoN   v4l2src device=/dev/videoN ! decodebin (live)
//   rtsp://... rtsps://  uridecodebin (live)
//   gst:DESCRIPTION      gst_parse_bin_from_description(DESCRIPTION); its free source pad is
//                        linked to videoconvert ! appsink. Live when the description is.
// Any other "scheme://" is refused (InvalidArgument naming the spec).
//
// Live sources (and files with `realtime`) never build a backlog: one frame waits, a newer one
// replaces it, and VideoFrame::dropped_before counts the frames replaced since the previous
// frame handed out. Files without `realtime` are decoded as fast as Next() is called (a queue
// of `queue_frames`, nothing dropped).
// Thread-safety: Next() from one thread; Stop() from any thread. Frames may outlive the source.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/pipeline/frame.h"

namespace parvis::video {

enum class SourceKind { kFile, kV4l2, kRtsp, kDescription };
PARVIS_API const char* SourceKindName(SourceKind kind);  // "file", "v4l2", "rtsp", "gst"

struct SourceSpec {
  SourceKind kind = SourceKind::kFile;
  std::string target;  // the file path, the device, the URI, or the description
};

// True when `spec` names a video source by its form alone (a "scheme://" or "gst:" prefix);
// a plain path may be a folder or a video file: the caller looks at the file system.
PARVIS_API bool HasSourceScheme(const std::string& spec);

// Classifies a spec; no file is opened. InvalidArgument naming `option` and the spec for an
// unknown scheme, an empty description, "v4l2://" without a device, or a spec holding a NUL or
// newline.
PARVIS_API Result<SourceSpec> ParseSourceSpec(const std::string& spec,
                                              const std::string& option = "--input");

struct VideoSourceOptions {
  PixelFormat format = PixelFormat::kRgb8;  // kRgb8 or kGrey8: the caps asked of videoconvert
  bool realtime = false;   // files: play at their own frame rate, newest frame wins (as live)
  int queue_frames = 2;    // files without realtime: decoded frames kept ready, [1, 16]
  // Open waits this long for the first frame (or an error, or the end); Next() this long for
  // each later frame. A source silent longer is an error (Unavailable naming it), never a hang.
  int64_t timeout_ms = 10000;
  int64_t max_frame_bytes = int64_t{256} << 20;  // larger frames (caps) are refused
  std::string option = "--input";                // names the spec in messages
};

struct SourceInfo {
  int width = 0, height = 0;  // of the first frame; every frame must keep it
  double fps = 0;             // the caps' frame rate; 0 = unknown or variable
  bool live = false;          // a live source (or a file with realtime): frames can be dropped
  PixelFormat format = PixelFormat::kRgb8;
};

// One decoded frame; it holds the GStreamer buffer (mapped) until destroyed.
class PARVIS_API VideoFrame {
 public:
  struct Impl;
  explicit VideoFrame(std::unique_ptr<Impl> impl);
  ~VideoFrame();
  VideoFrame(const VideoFrame&) = delete;
  VideoFrame& operator=(const VideoFrame&) = delete;

  PlaneView plane() const;       // the pixels, with the buffer's stride
  int64_t index() const;         // frames the source produced before this one (drops included)
  int64_t pts_ns() const;        // running time of the buffer (the stream's own clock), ns
  // When the frame was captured, on std::chrono::steady_clock (CLOCK_MONOTONIC) in ns: live
  // sources and realtime files: the pipeline clock's time of the buffer (base time + running
  // time); files: when the decoder delivered it.
  int64_t capture_steady_ns() const;
  int64_t dropped_before() const;  // frames replaced (dropped) since the previous frame handed out

 private:
  std::unique_ptr<Impl> impl_;
};

class PARVIS_API VideoSource {
 public:
  // Builds and starts the pipeline and waits for its first frame (so info() is known).
  // Errors, each naming options.option and the spec:
  //   InvalidArgument  bad spec (ParseSourceSpec), a description that does not parse (with
  //                    GStreamer's message) or has no free source pad, bad options
  //   NotFound         a file that does not exist; DataLoss: not a regular file, not a video
  //                    that can be decoded, a frame larger than max_frame_bytes
  //   Unavailable      GStreamer or one of its elements missing, the device or stream cannot
  //                    be opened, no frame within timeout_ms
  static Result<std::unique_ptr<VideoSource>> Open(const std::string& spec,
                                                   const VideoSourceOptions& options = {});
  ~VideoSource();  // stops the pipeline
  VideoSource(const VideoSource&) = delete;
  VideoSource& operator=(const VideoSource&) = delete;

  // The next frame; nullptr at the end of the stream (and after Stop). A failure of the source
  // (IoError naming it, with GStreamer's message; DataLoss for a frame of another size) comes
  // after every frame decoded before it, then the stream ends.
  Result<std::shared_ptr<const VideoFrame>> Next();
  void Stop();  // ends the stream: Next() returns nullptr from now on

  const SourceInfo& info() const;
  const std::string& spec() const;
  int64_t dropped_frames() const;  // total replaced so far

  struct State;  // opaque: the pipeline and its queue (GStreamer's callbacks reach it)

 private:
  explicit VideoSource(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace parvis::video
