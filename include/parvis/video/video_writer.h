// RGB frames into a video file or any GStreamer sink, timestamps kept. Contract: docs/video.md,
// "Output".
//
//   auto w = parvis::video::VideoWriter::Open("depth.mkv", {.width = 384, .height = 288});
//   PARVIS_RETURN_IF_ERROR((*w)->Write(rgb.cview(), pts_ns));   // copies the pixels
//   PARVIS_RETURN_IF_ERROR((*w)->Finish());                     // depth.mkv appears now
//
// Specs (by extension, any case):
//   .mkv   FFV1 (avenc_ffv1, lossless: RGB as BGRx) in Matroska (matroskamux)
//   .webm  VP8 (vp8enc, realtime deadline) in WebM (webmmux)
//   .mp4   MPEG-4 part 2 (avenc_mpeg4) in MP4 (mp4mux)
//   gst:DESCRIPTION  appsrc ! videoconvert ! DESCRIPTION (its free sink pad), e.g.
//                    "gst:autovideosink" or "gst:vp8enc ! rtpvp8pay ! udpsink host=... port=..."
// Files are written to "<path>.tmp.<random>" beside <path> and renamed over it when Finish()
// has seen the muxer's end of stream: <path> never holds a half-written video. A writer
// destroyed without a successful Finish (an error, an interruption) removes its temporary file.
// Timestamps: a frame's pts is its pts_ns minus the first frame's (the video starts at 0);
// Matroska and WebM store them in milliseconds.
// Thread-safety: one caller.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis::video {

enum class VideoOutputKind { kMkvFfv1, kWebmVp8, kMp4Mpeg4, kDescription };

// The kind a spec asks for; InvalidArgument naming `option` and the extension when it is none
// of .mkv .webm .mp4 and the spec is not gst:.
PARVIS_API Result<VideoOutputKind> VideoOutputKindOf(const std::string& spec,
                                                     const std::string& option = "--out-video");

struct VideoWriterOptions {
  int width = 0, height = 0;  // every frame's size, >= 2 (and even for .webm/.mp4: 4:2:0)
  double fps = 30;            // nominal rate in the caps, (0, 1000]; timestamps are kept as given
  int64_t timeout_ms = 30000;  // Write (a stalled sink) and Finish (the end of stream) wait this long
  std::string option = "--out-video";  // names the spec in messages
};

class PARVIS_API VideoWriter {
 public:
  // Checks the options and the spec, builds and starts the pipeline. InvalidArgument for bad
  // options, an unknown extension, a description that does not parse or has no free sink pad;
  // NotFound when the folder of the file does not exist; Unavailable when an element is missing.
  static Result<std::unique_ptr<VideoWriter>> Open(const std::string& spec,
                                                   const VideoWriterOptions& options);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // Queues one frame (copied; the encoder runs on GStreamer's threads). InvalidArgument for a
  // frame of another size or a pts before the previous one; IoError naming the spec when the
  // pipeline has failed (with GStreamer's message) or stalls past timeout_ms.
  Status Write(ImageView<const Rgb8> frame, int64_t pts_ns);
  // Ends the stream, waits for the muxer, renames the file into place. Idempotent; after an
  // error the temporary file is removed and the error returned again.
  Status Finish();

  const std::string& spec() const;
  int64_t frames() const;

 private:
  struct State;
  explicit VideoWriter(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace parvis::video
