// SplitStereo and StereoPairer (stereo_source.h).
#include "parvis/video/stereo_source.h"

#include <cmath>
#include <cstdlib>

namespace parvis::video {
namespace {

template <typename T>
Result<StereoPlanes> Split(ImageView<const T> v, StereoLayout layout,
                           PlaneView (*wrap)(ImageView<const T>)) {
  const int w = v.width(), h = v.height();
  const bool sbs = layout == StereoLayout::kSideBySide;
  auto a = sbs ? v.SubView(0, 0, w / 2, h) : v.SubView(0, 0, w, h / 2);
  auto b = sbs ? v.SubView(w / 2, 0, w / 2, h) : v.SubView(0, h / 2, w, h / 2);
  if (!a.ok()) return a.status();
  if (!b.ok()) return b.status();
  return StereoPlanes{wrap(*a), wrap(*b)};
}

}  // namespace

Result<StereoLayout> ParseStereoLayout(const std::string& text, const std::string& option) {
  if (text == "side-by-side") return StereoLayout::kSideBySide;
  if (text == "top-bottom") return StereoLayout::kTopBottom;
  return InvalidArgumentError(option + ": unknown layout \"" + text.substr(0, 64) +
                              "\" (known: side-by-side, top-bottom)");
}

Result<StereoPlanes> SplitStereo(const PlaneView& frame, StereoLayout layout) {
  if (frame.empty()) return InvalidArgumentError("SplitStereo: the frame is empty");
  const int w = frame.width(), h = frame.height();
  const bool sbs = layout == StereoLayout::kSideBySide;
  if ((sbs ? w : h) % 2 != 0 || (sbs ? w : h) < 2) {
    return InvalidArgumentError(std::string("--stereo-layout ") +
                                (sbs ? "side-by-side needs an even width" :
                                       "top-bottom needs an even height") +
                                " (two views of one size), but the frames are " +
                                std::to_string(w) + "x" + std::to_string(h));
  }
  if (frame.format == PixelFormat::kGrey8) return Split(frame.grey, layout, &PlaneView::Grey);
  return Split(frame.rgb, layout, &PlaneView::Rgb);
}

Result<std::unique_ptr<StereoPairer>> StereoPairer::Create(VideoSource& left, VideoSource& right,
                                                           const StereoPairOptions& options) {
  const SourceInfo& l = left.info();
  const SourceInfo& r = right.info();
  const std::string both = "--input-left \"" + left.spec() + "\" and --input-right \"" +
                           right.spec() + "\"";
  if (l.width != r.width || l.height != r.height) {
    return InvalidArgumentError(both + ": the views must have one size, but they are " +
                                std::to_string(l.width) + "x" + std::to_string(l.height) +
                                " and " + std::to_string(r.width) + "x" +
                                std::to_string(r.height));
  }
  if (l.format != r.format) {
    return InvalidArgumentError(both + ": the views must have one pixel format");
  }
  if (l.fps > 0 && r.fps > 0 && std::fabs(l.fps - r.fps) > 1e-3 * l.fps) {
    return InvalidArgumentError(both + ": the views must have one frame rate, but they are " +
                                std::to_string(l.fps) + " and " + std::to_string(r.fps) +
                                " fps");
  }
  if (l.live != r.live) {
    return InvalidArgumentError(both + ": one is live and the other is not; their timestamps "
                                "cannot be paired");
  }
  int64_t tol = options.tolerance_ns;
  if (tol < 0) tol = l.fps > 0 ? static_cast<int64_t>(0.5e9 / l.fps) : 10'000'000;
  auto p = std::unique_ptr<StereoPairer>(new StereoPairer(left, right, tol));
  p->live_ = l.live;
  return p;
}

int64_t StereoPairer::Stamp(const VideoFrame& f) const {
  return live_ ? f.capture_steady_ns() : f.pts_ns();
}

Result<std::optional<StereoPair>> StereoPairer::Next() {
  VideoSource* src[2] = {&left_, &right_};
  for (;;) {
    for (int i = 0; i < 2; ++i) {
      if (head_[i]) continue;
      auto f = src[i]->Next();
      if (!f.ok()) return f.status();
      if (!*f) return std::optional<StereoPair>();
      head_[i] = std::move(*f);
    }
    const int64_t a = Stamp(*head_[0]), b = Stamp(*head_[1]);
    if (std::llabs(a - b) <= tolerance_ns_) {
      StereoPair pair;
      pair.dropped_before =
          head_[0]->dropped_before() + head_[1]->dropped_before() + unpaired_pending_;
      unpaired_pending_ = 0;
      pair.left = std::move(head_[0]);
      pair.right = std::move(head_[1]);
      return std::optional<StereoPair>(std::move(pair));
    }
    // No partner within the tolerance: the older frame cannot pair with anything later.
    const int older = a < b ? 0 : 1;
    unpaired_pending_ += 1 + head_[older]->dropped_before();
    ++unpaired_;
    head_[older].reset();
  }
}

}  // namespace parvis::video
