// Stereo from video: one source whose frames hold both views (side by side or top and bottom,
// as ZED-type cameras send them), split into zero-copy sub-views; or two sources paired by
// timestamp. Contract: docs/video.md, "Stereo".
//
//   auto layout = parvis::video::ParseStereoLayout("side-by-side", "--stereo-layout");
//   auto lr = parvis::video::SplitStereo(frame->plane(), *layout);   // Result<StereoPlanes>
//
//   auto pairer = parvis::video::StereoPairer::Create(*left_src, *right_src, {});
//   for (;;) {
//     auto p = (*pairer)->Next();          // Result<optional<StereoPair>>; nullopt = the end
//     if (!p.ok() || !*p) break;
//     use(p->left->plane(), p->right->plane());
//   }
// Thread-safety: a pairer has one caller; the sources must outlive it.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/pipeline/frame.h"
#include "parvis/video/video_source.h"

namespace parvis::video {

enum class StereoLayout { kSideBySide, kTopBottom };
// "side-by-side" or "top-bottom"; InvalidArgument naming `option` otherwise.
PARVIS_API Result<StereoLayout> ParseStereoLayout(const std::string& text,
                                                  const std::string& option = "--stereo-layout");

struct StereoPlanes {
  PlaneView left, right;
};
// Side by side: left = the left half, right = the right half; top-bottom: left = the top half.
// Views into `frame` (no copy). InvalidArgument for an empty frame or an odd width
// (side-by-side) or height (top-bottom), naming the size.
PARVIS_API Result<StereoPlanes> SplitStereo(const PlaneView& frame, StereoLayout layout);

struct StereoPairOptions {
  // Two frames pair when their timestamps differ by at most this much. < 0: half the left
  // source's frame period (its caps), or 10 ms when the rate is unknown.
  int64_t tolerance_ns = -1;
};

struct StereoPair {
  std::shared_ptr<const VideoFrame> left, right;
  int64_t dropped_before = 0;  // frames of either source dropped since the previous pair:
                               // by the sources (live) and frames that found no partner
};

// Pairs two sources of one size and rate. The timestamp compared is the buffer's running time
// for files (both start at 0) and the capture time for live sources (one clock for both).
class PARVIS_API StereoPairer {
 public:
  // InvalidArgument naming both specs when their sizes, pixel formats or known frame rates
  // differ (rates: by more than 0.1 %), or when one is live and the other is not.
  static Result<std::unique_ptr<StereoPairer>> Create(VideoSource& left, VideoSource& right,
                                                      const StereoPairOptions& options = {});
  // The next pair; nullopt when either source ends. An error of either source ends the stream.
  // A frame with no partner within the tolerance is dropped (the older one of the two heads),
  // counted in the next pair's dropped_before and in unpaired_frames().
  Result<std::optional<StereoPair>> Next();
  int64_t unpaired_frames() const { return unpaired_; }
  int64_t tolerance_ns() const { return tolerance_ns_; }

 private:
  StereoPairer(VideoSource& left, VideoSource& right, int64_t tolerance_ns)
      : left_(left), right_(right), tolerance_ns_(tolerance_ns) {}
  int64_t Stamp(const VideoFrame& f) const;

  VideoSource& left_;
  VideoSource& right_;
  int64_t tolerance_ns_;
  bool live_ = false;
  int64_t unpaired_ = 0, unpaired_pending_ = 0;
  std::shared_ptr<const VideoFrame> head_[2];
};

}  // namespace parvis::video
