// OpenVideoInput over parvis::video (video_input.h).
#include "run/video_input.h"

#include <chrono>
#include <cmath>
#include <optional>
#include <utility>

#include "parvis/video/stereo_source.h"
#include "parvis/video/video_source.h"
#include "parvis/video/video_writer.h"

namespace parvis::cli {
namespace {

int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Capture times arrive on std::chrono::steady_clock; the loop's clock has its own origin.
class ClockMap {
 public:
  void Use(rtm::Clock& clock) {
    offset_ns_ = SteadyNowNs() - static_cast<int64_t>(std::llround(clock.NowS() * 1e9));
    set_ = true;
  }
  int64_t OnLoopClock(int64_t steady_ns) const { return set_ ? steady_ns - offset_ns_ : 0; }

 private:
  int64_t offset_ns_ = 0;
  bool set_ = false;
};

// One source: mono, or both views of each frame side by side / top and bottom.
class SingleVideoSource final : public FrameSource {
 public:
  SingleVideoSource(std::unique_ptr<video::VideoSource> src,
                    std::optional<video::StereoLayout> layout)
      : src_(std::move(src)), layout_(layout) {}
  Result<std::optional<SourceFrame>> Next() override {
    auto f = src_->Next();
    if (!f.ok()) return f.status();
    if (!*f) return std::optional<SourceFrame>();
    const video::VideoFrame& vf = **f;
    SourceFrame out;
    if (layout_) {
      auto lr = video::SplitStereo(vf.plane(), *layout_);
      if (!lr.ok()) return lr.status();
      out.view.left = lr->left;
      out.view.right = lr->right;
    } else {
      out.view.left = vf.plane();
    }
    out.view.index = vf.index();
    out.view.capture_ns = clock_.OnLoopClock(vf.capture_steady_ns());
    out.view.dropped = vf.dropped_before();
    out.view.name = src_->spec();
    if (vf.pts_ns() >= 0) out.pts_ns = vf.pts_ns();
    out.keep = std::move(*f);
    return std::optional<SourceFrame>(std::move(out));
  }
  void Stop() override { src_->Stop(); }
  bool live() const override { return src_->info().live; }
  void UseClock(rtm::Clock& clock) override { clock_.Use(clock); }

 private:
  std::unique_ptr<video::VideoSource> src_;
  std::optional<video::StereoLayout> layout_;
  ClockMap clock_;
};

// Two sources paired by timestamp.
class PairedVideoSource final : public FrameSource {
 public:
  PairedVideoSource(std::unique_ptr<video::VideoSource> l, std::unique_ptr<video::VideoSource> r,
                    std::unique_ptr<video::StereoPairer> pairer)
      : left_(std::move(l)), right_(std::move(r)), pairer_(std::move(pairer)) {}
  Result<std::optional<SourceFrame>> Next() override {
    auto p = pairer_->Next();
    if (!p.ok()) return p.status();
    if (!*p) return std::optional<SourceFrame>();
    SourceFrame out;
    out.view.left = (*p)->left->plane();
    out.view.right = (*p)->right->plane();
    out.view.index = (*p)->left->index();
    out.view.capture_ns = clock_.OnLoopClock(
        std::max((*p)->left->capture_steady_ns(), (*p)->right->capture_steady_ns()));
    out.view.dropped = (*p)->dropped_before;
    out.view.name = left_->spec();
    if ((*p)->left->pts_ns() >= 0) out.pts_ns = (*p)->left->pts_ns();
    out.keep = std::make_shared<video::StereoPair>(std::move(**p));
    return std::optional<SourceFrame>(std::move(out));
  }
  void Stop() override {
    left_->Stop();
    right_->Stop();
  }
  bool live() const override { return left_->info().live; }
  void UseClock(rtm::Clock& clock) override { clock_.Use(clock); }

 private:
  std::unique_ptr<video::VideoSource> left_, right_;
  std::unique_ptr<video::StereoPairer> pairer_;
  ClockMap clock_;
};

class WriterOutput final : public VideoOutput {
 public:
  explicit WriterOutput(std::unique_ptr<video::VideoWriter> w) : w_(std::move(w)) {}
  Status Write(ImageView<const Rgb8> frame, int64_t pts_ns) override {
    return w_->Write(frame, pts_ns);
  }
  Status Finish() override { return w_->Finish(); }

 private:
  std::unique_ptr<video::VideoWriter> w_;
};

}  // namespace

bool VideoInputBuilt() { return true; }

Status CheckVideoOutput(const std::string& spec) {
  auto kind = video::VideoOutputKindOf(spec, "--out-video");
  return kind.ok() ? Status::Ok() : kind.status();
}

Result<std::unique_ptr<VideoOutput>> OpenVideoOutput(const std::string& spec, int width,
                                                     int height, double fps) {
  auto w = video::VideoWriter::Open(spec, {.width = width, .height = height, .fps = fps});
  if (!w.ok()) return w.status();
  return std::unique_ptr<VideoOutput>(new WriterOutput(std::move(*w)));
}

Result<std::unique_ptr<FrameSource>> OpenVideoInput(const VideoInputArgs& a,
                                                    VideoInputInfo* info) {
  video::VideoSourceOptions options{.realtime = a.realtime};
  if (!a.input_left.empty() || !a.input_right.empty()) {
    options.option = "--input-left";
    auto l = video::VideoSource::Open(a.input_left, options);
    if (!l.ok()) return l.status();
    options.option = "--input-right";
    auto r = video::VideoSource::Open(a.input_right, options);
    if (!r.ok()) return r.status();
    auto pairer = video::StereoPairer::Create(**l, **r);
    if (!pairer.ok()) return pairer.status();
    const video::SourceInfo& li = (*l)->info();
    *info = {"video pair", true, li.live, li.width, li.height, li.fps};
    return std::unique_ptr<FrameSource>(
        new PairedVideoSource(std::move(*l), std::move(*r), std::move(*pairer)));
  }
  std::optional<video::StereoLayout> layout;
  if (!a.stereo_layout.empty()) {
    auto parsed = video::ParseStereoLayout(a.stereo_layout);
    if (!parsed.ok()) return parsed.status();
    layout = *parsed;
  }
  auto src = video::VideoSource::Open(a.input, options);
  if (!src.ok()) return src.status();
  const video::SourceInfo& si = (*src)->info();
  *info = {"video", false, si.live, si.width, si.height, si.fps};
  if (layout) {
    const bool sbs = *layout == video::StereoLayout::kSideBySide;
    if ((sbs ? si.width : si.height) % 2 != 0) {
      return InvalidArgumentError("--stereo-layout " + a.stereo_layout + ": --input \"" +
                                  a.input.substr(0, 120) + "\" has frames of " +
                                  std::to_string(si.width) + "x" + std::to_string(si.height) +
                                  (sbs ? "; side-by-side needs an even width"
                                       : "; top-bottom needs an even height"));
    }
    info->kind = "video " + a.stereo_layout;
    info->stereo = true;
    if (sbs) info->width /= 2; else info->height /= 2;
  }
  return std::unique_ptr<FrameSource>(new SingleVideoSource(std::move(*src), layout));
}

}  // namespace parvis::cli
