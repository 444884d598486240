// parvis::video: spec parsing, sources from descriptions and files, live drops, stereo split and
// pairing, the writer's round trip and its atomic publish. No camera, no network: videotestsrc
// and files written here.
#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "parvis/video/stereo_source.h"
#include "parvis/video/video_source.h"
#include "parvis/video/video_writer.h"
#include "test_util.h"

namespace parvis::video {
namespace {

namespace fs = std::filesystem;
using parvis::testing::Contains;
using parvis::testing::TempDir;

int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// n frames of seeded noise (noise so that a lossy or shifted copy cannot pass as equal).
std::vector<Image<Rgb8>> NoiseFrames(int n, int w, int h) {
  std::mt19937 rng(7);
  std::vector<Image<Rgb8>> out;
  for (int i = 0; i < n; ++i) {
    auto img = Image<Rgb8>::Create(w, h);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        (*img)(x, y) = {static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng()),
                        static_cast<uint8_t>(rng())};
      }
    }
    out.push_back(std::move(*img));
  }
  return out;
}

bool Equal(ImageView<const Rgb8> a, ImageView<const Rgb8> b) {
  if (a.width() != b.width() || a.height() != b.height()) return false;
  for (int y = 0; y < a.height(); ++y) {
    for (int x = 0; x < a.width(); ++x) {
      const Rgb8 p = a.Row(y)[x], q = b.Row(y)[x];
      if (p.r != q.r || p.g != q.g || p.b != q.b) return false;
    }
  }
  return true;
}

TEST(VideoSpec, KindsAndUnknownSchemes) {
  EXPECT_EQ(ParseSourceSpec("clip.mkv")->kind, SourceKind::kFile);
  EXPECT_EQ(ParseSourceSpec("a ! fakesink.mkv")->target, "a ! fakesink.mkv");
  EXPECT_EQ(ParseSourceSpec("dir:with:colons/x.mp4")->kind, SourceKind::kFile);
  EXPECT_EQ(ParseSourceSpec("file:///tmp/a%20b.mkv")->target, "/tmp/a b.mkv");
  EXPECT_EQ(ParseSourceSpec("v4l2:///dev/video0")->target, "/dev/video0");
  EXPECT_EQ(ParseSourceSpec("rtsp://cam.local/stream")->kind, SourceKind::kRtsp);
  EXPECT_EQ(ParseSourceSpec("gst:videotestsrc")->target, "videotestsrc");
  for (const char* bad : {"http://x/y.mp4", "ftp://a", "v4l2://", "gst:  ", "v4l2://video0"}) {
    auto r = ParseSourceSpec(bad, "--input");
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_TRUE(Contains(r.status().message(), "--input")) << r.status().message();
  }
  EXPECT_TRUE(Contains(ParseSourceSpec("http://x").status().message(), "unknown URI scheme"));
}

TEST(VideoSource, DescriptionErrorsAreInvalidArgument) {
  auto bad = VideoSource::Open("gst:videotestsrc ! nosuchelement_xyz");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(bad.status().message(), "nosuchelement_xyz")) << bad.status().message();
  auto sink = VideoSource::Open("gst:videotestsrc ! fakesink");
  ASSERT_FALSE(sink.ok());
  EXPECT_EQ(sink.status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(sink.status().message(), "fakesink")) << sink.status().message();
}

TEST(VideoSource, FilesThatAreNoVideo) {
  TempDir t;
  parvis::testing::WriteText(t.File("notes.mkv"), "this is not a video at all\n");
  auto r = VideoSource::Open(t.File("notes.mkv"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_TRUE(Contains(r.status().message(), "notes.mkv")) << r.status().message();
  EXPECT_EQ(VideoSource::Open(t.File("missing.mkv")).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(VideoSource::Open(t.path().string()).status().code(), StatusCode::kDataLoss);
}

// Frames come as views of GStreamer's buffers: the stride is the buffer's (RGB rows padded to
// 4 bytes), and a file plays to its end with nothing dropped.
TEST(VideoSource, DescriptionFramesAndEnd) {
  auto src = VideoSource::Open(
      "gst:videotestsrc num-buffers=5 ! video/x-raw,width=30,height=20,framerate=25/1");
  ASSERT_TRUE(src.ok()) << src.status().message();
  EXPECT_EQ((*src)->info().width, 30);
  EXPECT_DOUBLE_EQ((*src)->info().fps, 25.0);
  EXPECT_FALSE((*src)->info().live);
  int n = 0;
  for (;; ++n) {
    auto f = (*src)->Next();
    ASSERT_TRUE(f.ok()) << f.status().message();
    if (!*f) break;
    EXPECT_EQ((*f)->plane().rgb.stride_bytes(), 92);  // 90 rounded up to 4
    EXPECT_EQ((*f)->index(), n);
    EXPECT_EQ((*f)->pts_ns(), n * 40'000'000);
    EXPECT_EQ((*f)->dropped_before(), 0);
  }
  EXPECT_EQ(n, 5);
}

// An error mid-stream comes after every frame before it, naming the source.
TEST(VideoSource, ErrorMidStreamAfterTheFramesBeforeIt) {
  auto src = VideoSource::Open(
      "gst:videotestsrc num-buffers=20 ! video/x-raw,width=16,height=16 ! identity "
      "error-after=4");
  ASSERT_TRUE(src.ok()) << src.status().message();
  int frames = 0;
  Status error;
  for (;;) {
    auto f = (*src)->Next();
    if (!f.ok()) {
      error = f.status();
      break;
    }
    if (!*f) break;
    ++frames;
  }
  EXPECT_EQ(frames, 3);  // identity fails on its 4th buffer
  EXPECT_EQ(error.code(), StatusCode::kIoError);
  EXPECT_TRUE(Contains(error.message(), "identity")) << error.message();
  auto after = (*src)->Next();
  EXPECT_TRUE(after.ok() && !*after);
}

// Live: a consumer slower than the source gets the newest frame, never a backlog, and every
// frame it missed is counted.
TEST(VideoSource, LiveNewestFrameWinsAndDropsAreCounted) {
  auto src = VideoSource::Open(
      "gst:videotestsrc is-live=true ! video/x-raw,width=32,height=24,framerate=60/1");
  ASSERT_TRUE(src.ok()) << src.status().message();
  EXPECT_TRUE((*src)->info().live);
  int64_t dropped = 0, last_index = -1, max_age_ns = 0;
  for (int i = 0; i < 8; ++i) {
    auto f = (*src)->Next();
    ASSERT_TRUE(f.ok() && *f);
    const int64_t age = SteadyNowNs() - (*f)->capture_steady_ns();
    if (i > 0) {
      max_age_ns = std::max(max_age_ns, age);
      EXPECT_EQ((*f)->index() - last_index - 1, (*f)->dropped_before());
      dropped += (*f)->dropped_before();
    }
    last_index = (*f)->index();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // 3 frame periods
  }
  EXPECT_GT(dropped, 7);
  EXPECT_LT(max_age_ns, 2 * 16'666'667) << "frames aged: a backlog";
}

TEST(VideoStereo, SplitIsZeroCopyAndRefusesOddSizes) {
  auto img = Image<Rgb8>::Create(8, 6);
  auto lr = SplitStereo(PlaneView::Rgb(img->cview()), StereoLayout::kSideBySide);
  ASSERT_TRUE(lr.ok());
  EXPECT_EQ(lr->left.rgb.data(), img->cview().data());
  EXPECT_EQ(lr->right.rgb.data(), img->cview().data() + 4);
  EXPECT_EQ(lr->right.width(), 4);
  auto tb = SplitStereo(PlaneView::Rgb(img->cview()), StereoLayout::kTopBottom);
  ASSERT_TRUE(tb.ok());
  EXPECT_EQ(tb->right.rgb.data(), img->cview().Row(3));
  auto odd = Image<Rgb8>::Create(7, 6);
  auto e = SplitStereo(PlaneView::Rgb(odd->cview()), StereoLayout::kSideBySide);
  ASSERT_FALSE(e.ok());
  EXPECT_TRUE(Contains(e.status().message(), "7x6")) << e.status().message();
  EXPECT_FALSE(ParseStereoLayout("over-under").ok());
}

TEST(VideoStereo, PairsByTimestampAndRefusesMismatches) {
  const std::string a = "gst:videotestsrc num-buffers=6 ! video/x-raw,width=16,height=8,framerate=10/1";
  auto l = VideoSource::Open(a);
  auto r = VideoSource::Open(a);
  ASSERT_TRUE(l.ok() && r.ok());
  auto pairer = StereoPairer::Create(**l, **r);
  ASSERT_TRUE(pairer.ok());
  EXPECT_EQ((*pairer)->tolerance_ns(), 50'000'000);
  int pairs = 0;
  for (;;) {
    auto p = (*pairer)->Next();
    ASSERT_TRUE(p.ok());
    if (!*p) break;
    EXPECT_EQ((*p)->left->pts_ns(), (*p)->right->pts_ns());
    ++pairs;
  }
  EXPECT_EQ(pairs, 6);

  auto big = VideoSource::Open("gst:videotestsrc ! video/x-raw,width=20,height=8,framerate=10/1");
  auto l2 = VideoSource::Open(a);
  ASSERT_TRUE(big.ok() && l2.ok());
  auto size = StereoPairer::Create(**l2, **big);
  ASSERT_FALSE(size.ok());
  EXPECT_TRUE(Contains(size.status().message(), "16x8 and 20x8")) << size.status().message();
  auto fast = VideoSource::Open("gst:videotestsrc ! video/x-raw,width=16,height=8,framerate=30/1");
  ASSERT_TRUE(fast.ok());
  auto rate = StereoPairer::Create(**l2, **fast);
  ASSERT_FALSE(rate.ok());
  EXPECT_TRUE(Contains(rate.status().message(), "frame rate")) << rate.status().message();
}

// A frame offset by more than the tolerance finds no partner: dropped and counted.
TEST(VideoStereo, UnpairedFramesAreDroppedAndCounted) {
  auto l = VideoSource::Open(
      "gst:videotestsrc num-buffers=5 ! video/x-raw,width=16,height=8,framerate=10/1");
  // The right view starts one frame later (timestamp-offset shifts its pts by 100 ms).
  auto r = VideoSource::Open(
      "gst:videotestsrc num-buffers=5 timestamp-offset=100000000 ! "
      "video/x-raw,width=16,height=8,framerate=10/1");
  ASSERT_TRUE(l.ok() && r.ok()) << l.status().message() << r.status().message();
  auto pairer = StereoPairer::Create(**l, **r);
  ASSERT_TRUE(pairer.ok());
  auto first = (*pairer)->Next();
  ASSERT_TRUE(first.ok() && *first);
  EXPECT_EQ((*first)->dropped_before, 1);
  EXPECT_EQ((*pairer)->unpaired_frames(), 1);
}

// .mkv is lossless: every frame decodes back equal, with its timestamp; the file appears only at
// Finish, under a name a description would have split ("a ! fakesink").
TEST(VideoWriter, MkvRoundTripIsLosslessWithTimestamps) {
  TempDir t;
  const std::string path = t.File("clip a ! fakesink.mkv");
  const auto frames = NoiseFrames(4, 33, 17);  // odd sizes and a padded stride
  const int64_t pts[] = {1'000'000'000, 1'040'000'000, 1'080'000'000, 1'200'000'000};
  auto w = VideoWriter::Open(path, {.width = 33, .height = 17, .fps = 25});
  ASSERT_TRUE(w.ok()) << w.status().message();
  for (int i = 0; i < 4; ++i) ASSERT_TRUE((*w)->Write(frames[i].cview(), pts[i]).ok());
  EXPECT_FALSE(fs::exists(path));
  ASSERT_TRUE((*w)->Finish().ok());
  ASSERT_TRUE(fs::exists(path));
  int leftovers = 0;
  for (const auto& e : fs::directory_iterator(t.path())) leftovers += e.path() != path;
  EXPECT_EQ(leftovers, 0);

  auto src = VideoSource::Open(path);
  ASSERT_TRUE(src.ok()) << src.status().message();
  for (int i = 0;; ++i) {
    auto f = (*src)->Next();
    ASSERT_TRUE(f.ok()) << f.status().message();
    if (!*f) {
      EXPECT_EQ(i, 4);
      break;
    }
    ASSERT_LT(i, 4);
    EXPECT_TRUE(Equal((*f)->plane().rgb, frames[i].cview())) << "frame " << i;
    EXPECT_EQ((*f)->pts_ns(), pts[i] - pts[0]) << "frame " << i;
  }
}

// --realtime: a file plays at its own rate as a camera would; a slow consumer sees drops.
TEST(VideoSource, RealtimeFilePlaysAtItsRateAndDrops) {
  TempDir t;
  const std::string path = t.File("clip.mkv");
  const auto frames = NoiseFrames(8, 16, 16);
  auto w = VideoWriter::Open(path, {.width = 16, .height = 16, .fps = 20});
  ASSERT_TRUE(w.ok());
  for (int i = 0; i < 8; ++i) ASSERT_TRUE((*w)->Write(frames[i].cview(), i * 50'000'000).ok());
  ASSERT_TRUE((*w)->Finish().ok());
  auto src = VideoSource::Open(path, {.realtime = true});
  ASSERT_TRUE(src.ok()) << src.status().message();
  EXPECT_TRUE((*src)->info().live);
  const int64_t t0 = SteadyNowNs();
  int64_t seen = 0, dropped = 0;
  for (;;) {
    auto f = (*src)->Next();
    ASSERT_TRUE(f.ok());
    if (!*f) break;
    ++seen;
    dropped += (*f)->dropped_before();
    std::this_thread::sleep_for(std::chrono::milliseconds(120));  // 2.4 frame periods
  }
  EXPECT_GE(SteadyNowNs() - t0, 350'000'000);  // 8 frames at 20 fps take 350 ms at least
  EXPECT_GT(dropped, 0);
  EXPECT_EQ(seen + dropped, 8);
}

TEST(VideoWriter, NothingLeftWithoutFinishAndBadSpecs) {
  TempDir t;
  {
    auto w = VideoWriter::Open(t.File("x.webm"), {.width = 16, .height = 16});
    ASSERT_TRUE(w.ok()) << w.status().message();
    const auto frames = NoiseFrames(1, 16, 16);
    ASSERT_TRUE((*w)->Write(frames[0].cview(), 0).ok());
  }  // destroyed without Finish: an interrupted run
  EXPECT_TRUE(fs::is_empty(t.path()));
  auto ext = VideoWriter::Open(t.File("x.avi"), {.width = 16, .height = 16});
  ASSERT_FALSE(ext.ok());
  EXPECT_TRUE(Contains(ext.status().message(), ".avi")) << ext.status().message();
  auto odd = VideoWriter::Open(t.File("x.mp4"), {.width = 15, .height = 16});
  EXPECT_EQ(odd.status().code(), StatusCode::kInvalidArgument);
  auto desc = VideoWriter::Open("gst:nosuchsink_xyz", {.width = 16, .height = 16});
  ASSERT_FALSE(desc.ok());
  EXPECT_TRUE(Contains(desc.status().message(), "nosuchsink_xyz"));
  auto folder = VideoWriter::Open(t.File("no/x.mkv"), {.width = 16, .height = 16});
  EXPECT_EQ(folder.status().code(), StatusCode::kNotFound);
}

// gst: sends the frames into any sink; mp4 and webm are written and decode to the right size.
TEST(VideoWriter, DescriptionAndLossyContainers) {
  TempDir t;
  const auto frames = NoiseFrames(3, 32, 16);
  for (const std::string& spec :
       {std::string("gst:fakesink"), t.File("a.mp4"), t.File("a.webm")}) {
    auto w = VideoWriter::Open(spec, {.width = 32, .height = 16, .fps = 10});
    ASSERT_TRUE(w.ok()) << spec << ": " << w.status().message();
    for (int i = 0; i < 3; ++i) ASSERT_TRUE((*w)->Write(frames[i].cview(), i * 100'000'000).ok());
    ASSERT_TRUE((*w)->Finish().ok()) << spec;
    if (spec.rfind("gst:", 0) == 0) continue;
    auto src = VideoSource::Open(spec);
    ASSERT_TRUE(src.ok()) << spec << ": " << src.status().message();
    EXPECT_EQ((*src)->info().width, 32);
    EXPECT_EQ((*src)->info().height, 16);
  }
}

}  // namespace
}  // namespace parvis::video
