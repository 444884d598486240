// `parvis run` on GStreamer inputs (docs/video.md): Middlebury crops encoded losslessly here
// (FFV1 in Matroska) give disparities equal to `parvis stereo` on the source PNGs bit for bit; a
// live 60 fps videotestsrc into a kernel that cannot keep up builds no backlog and counts its
// drops; --out-video round-trips; bad inputs fail clearly and keep what came before them.
#include <gst/gst.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "parvis/io/image_io.h"
#include "parvis/video/video_source.h"
#include "test_util.h"

namespace {

namespace fs = std::filesystem;
using parvis::Image;
using parvis::Rgb8;
using parvis::testing::Contains;
using parvis::testing::ParvisProcess;
using parvis::testing::TempDir;

constexpr int kW = 128, kH = 96, kFrames = 3;
// Frame i: the 128x96 crop of the bundled Tsukuba pair at (kOffsets[i][0], kOffsets[i][1]).
constexpr int kOffsets[kFrames][2] = {{0, 0}, {96, 64}, {200, 150}};

// Runs a gst-launch style description to its end in this process (no gst-launch-1.0 needed).
bool RunGst(const std::string& description) {
  gst_init(nullptr, nullptr);
  GError* err = nullptr;
  GstElement* p = gst_parse_launch(description.c_str(), &err);
  if (p == nullptr || err != nullptr) {
    ADD_FAILURE() << description << ": " << (err ? err->message : "?");
    if (err) g_error_free(err);
    return false;
  }
  gst_element_set_state(p, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(p);
  GstMessage* m = gst_bus_timed_pop_filtered(bus, 30 * GST_SECOND,
                                             static_cast<GstMessageType>(GST_MESSAGE_EOS |
                                                                         GST_MESSAGE_ERROR));
  const bool ok = m != nullptr && GST_MESSAGE_TYPE(m) == GST_MESSAGE_EOS;
  if (m != nullptr) gst_message_unref(m);
  gst_object_unref(bus);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
  EXPECT_TRUE(ok) << description;
  return ok;
}

// PNG frames NAME_%d.png -> NAME.mkv, FFV1 on BGRx (lossless for RGB), 10 fps.
bool EncodeFfv1(const fs::path& dir, const std::string& name) {
  return RunGst("multifilesrc location=" + (dir / (name + "_%d.png")).string() +
                " index=0 stop-index=" + std::to_string(kFrames - 1) +
                " caps=image/png,framerate=10/1 ! pngdec ! videoconvert ! "
                "video/x-raw,format=BGRx ! avenc_ffv1 ! matroskamux ! filesink location=" +
                (dir / (name + ".mkv")).string());
}

std::string RunCli(const std::vector<std::string>& args, parvis::testing::CliResult* out) {
  *out = ParvisProcess(args).Run();
  return out->err;
}

std::vector<std::map<std::string, std::string>> ReadCsv(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
  auto split = [](const std::string& l) {  // RFC 4180 quotes (the file column)
    std::vector<std::string> f(1);
    bool q = false;
    for (char c : l) {
      if (c == '"') q = !q;
      else if (c == ',' && !q) f.emplace_back();
      else f.back() += c;
    }
    return f;
  };
  if (std::getline(in, line)) header = split(line);
  while (std::getline(in, line)) {
    auto f = split(line);
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < header.size() && i < f.size(); ++i) row[header[i]] = f[i];
    rows.push_back(row);
  }
  return rows;
}

bool SameGrey(const std::string& a, const std::string& b) {
  auto x = parvis::ReadGrey8(a);
  auto y = parvis::ReadGrey8(b);
  if (!x.ok() || !y.ok() || x->width() != y->width() || x->height() != y->height()) return false;
  for (int r = 0; r < x->height(); ++r) {
    for (int c = 0; c < x->width(); ++c) {
      if ((*x)(c, r) != (*y)(c, r)) return false;
    }
  }
  return true;
}

bool SameRgb(parvis::ImageView<const Rgb8> a, parvis::ImageView<const Rgb8> b) {
  if (a.width() != b.width() || a.height() != b.height()) return false;
  for (int r = 0; r < a.height(); ++r) {
    for (int c = 0; c < a.width(); ++c) {
      if (!(a.Row(r)[c] == b.Row(r)[c])) return false;
    }
  }
  return true;
}

// One set of inputs for the suite: three 128x96 crops of the bundled Tsukuba pair as
// left_%d / right_%d / sbs_%d (side by side) PNGs, and their FFV1 videos.
class CliVideo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    const fs::path d = dir_->path();
    for (int i = 0; i < kFrames; ++i) {
      const fs::path scene = fs::path(parvis::testing::BundledDataDir()) / "middlebury" / "tsukuba";
      auto l = parvis::ReadRgb8((scene / "left.png").string());
      auto r = parvis::ReadRgb8((scene / "right.png").string());
      ASSERT_TRUE(l.ok() && r.ok()) << scene;
      auto sbs = Image<Rgb8>::Create(2 * kW, kH);
      for (const auto& [img, name, x0] :
           {std::tuple{&*l, "left", 0}, std::tuple{&*r, "right", kW}}) {
        auto crop = img->cview().SubView(kOffsets[i][0], kOffsets[i][1], kW, kH);
        ASSERT_TRUE(crop.ok());
        ASSERT_TRUE(parvis::WritePng((d / (std::string(name) + "_" + std::to_string(i) + ".png"))
                                         .string(),
                                     *crop)
                        .ok());
        for (int y = 0; y < kH; ++y) {
          std::copy(crop->Row(y), crop->Row(y) + kW, sbs->Row(y) + x0);
        }
      }
      ASSERT_TRUE(parvis::WritePng((d / ("sbs_" + std::to_string(i) + ".png")).string(),
                                   sbs->cview())
                      .ok());
    }
    for (const char* name : {"left", "right", "sbs"}) ASSERT_TRUE(EncodeFfv1(d, name));
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string File(const std::string& name) { return dir_->File(name); }

  // `parvis stereo` on the source PNGs of frame i.
  static std::string Reference(const std::string& method, int i) {
    const std::string out = File(method + "_ref_" + std::to_string(i) + ".png");
    if (!fs::exists(out)) {
      parvis::testing::CliResult r;
      RunCli({"stereo", "--method", method, "--max-disp", "16", "--out-png", out,
           File("left_" + std::to_string(i) + ".png"), File("right_" + std::to_string(i) + ".png")},
          &r);
      EXPECT_EQ(r.rc, 0) << r.err;
    }
    return out;
  }

  static TempDir* dir_;
};
TempDir* CliVideo::dir_ = nullptr;

std::string FrameDir(const TempDir& t, int i) {
  char name[32];
  std::snprintf(name, sizeof(name), "out/frame-%06d", i);
  return t.File(name);
}

// Two lossless videos, left and right: every frame's disparity equals `parvis stereo` on the
// PNGs it was encoded from, and --out-video holds the colour disparity of every frame.
TEST_F(CliVideo, StereoCvfFromTwoVideosEqualsStereoBitForBit) {
  TempDir t;
  parvis::testing::CliResult r;
  RunCli({"run", "stereo-cvf", "--input-left", File("left.mkv"), "--input-right", File("right.mkv"),
       "--max-disp", "16", "--target-fps", "1000", "--policy", "fixed", "--out", t.File("out"),
       "--out-every-frame", "--trace", t.File("trace.csv"), "--out-video", t.File("depth.mkv")},
      &r);
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto rows = ReadCsv(t.File("trace.csv"));
  ASSERT_EQ(rows.size(), static_cast<size_t>(kFrames));
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_EQ(rows[i].at("dropped"), "0");
    EXPECT_TRUE(SameGrey(FrameDir(t, i) + "/disparity.png", Reference("cvf", i)))
        << "frame " << i << " (crop at " << kOffsets[i][0] << "," << kOffsets[i][1] << ")";
  }
  auto v = parvis::video::VideoSource::Open(t.File("depth.mkv"));
  ASSERT_TRUE(v.ok()) << v.status().message();
  for (int i = 0; i < kFrames; ++i) {
    auto f = (*v)->Next();
    ASSERT_TRUE(f.ok() && *f) << "frame " << i;
    auto png = parvis::ReadRgb8(FrameDir(t, i) + "/disparity-color.png");
    ASSERT_TRUE(png.ok());
    EXPECT_TRUE(SameRgb((*f)->plane().rgb, png->cview())) << "frame " << i;
    EXPECT_EQ((*f)->pts_ns(), i * 100'000'000) << "frame " << i;  // the input's 10 fps
  }
}

// One side-by-side video, split without a copy: SSD equals `parvis stereo --method ssd`.
TEST_F(CliVideo, StereoSsdFromSideBySideEqualsStereoBitForBit) {
  TempDir t;
  parvis::testing::CliResult r;
  RunCli({"run", "stereo-ssd", "--input", File("sbs.mkv"), "--stereo-layout", "side-by-side",
       "--max-disp", "16", "--target-fps", "1000", "--policy", "fixed", "--out", t.File("out"),
       "--out-every-frame", "--json"},
      &r);
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames"], kFrames);
  EXPECT_EQ(j["width"], kW);
  EXPECT_EQ(j["input_kind"], "video side-by-side");
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_TRUE(SameGrey(FrameDir(t, i) + "/disparity.png", Reference("ssd", i)))
        << "frame " << i << " (crop at " << kOffsets[i][0] << "," << kOffsets[i][1] << ")";
  }
}

// A live source far faster than the kernel (1000 fps against CVF on two 512x384 views on one
// worker, some 20 ms a frame) into `parvis run`: the newest frame wins, so every frame after
// the first skips the ones that arrived while the kernel ran (a backlog would hand them over in
// order), and the frames never taken are counted in the trace and the summary. No wall-clock
// bound is asserted: the pacing itself is tested on a manual clock (paced_loop_test.cc).
TEST_F(CliVideo, LiveSourceBuildsNoBacklogAndCountsDrops) {
  TempDir t;
  parvis::testing::CliResult r;
  RunCli({"run", "stereo-cvf", "--input",
          "gst:videotestsrc is-live=true pattern=ball ! "
          "video/x-raw,width=1024,height=384,framerate=1000/1",
          "--stereo-layout", "side-by-side", "--max-disp", "16", "--target-fps", "1000", "--policy",
          "fixed", "--threads", "1", "--frames", "10", "--trace", t.File("trace.csv"), "--json"},
         &r);
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto rows = ReadCsv(t.File("trace.csv"));
  ASSERT_EQ(rows.size(), 10u);
  int64_t dropped = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    const int64_t d = std::stoll(rows[i].at("dropped"));
    dropped += d;
    if (i == 0) continue;  // waited through the warm-up
    const int64_t skipped =
        std::stoll(rows[i].at("frame")) - std::stoll(rows[i - 1].at("frame")) - 1;
    EXPECT_EQ(d, skipped) << "row " << i;
    EXPECT_GT(d, 0) << "row " << i << ": a frame queued while the kernel ran was handed over";
  }
  std::printf("live 1000 fps: %lld dropped over 10 frames, mean latency %.2f ms\n",
              static_cast<long long>(dropped), j["mean_latency_ms"].get<double>());
  EXPECT_EQ(j["dropped_frames"].get<int64_t>(), dropped);
}

// --out-video .mkv of a mono pipeline: the frames with the corners drawn, losslessly, with the
// input's timestamps; the file name is never parsed as a pipeline.
TEST_F(CliVideo, OutVideoRoundTripAndAFileNameWithBang) {
  TempDir t;
  const std::string input = t.File("clip a ! fakesink.mkv");
  fs::copy_file(File("left.mkv"), input);
  parvis::testing::CliResult r;
  RunCli({"run", "harris", "--input", input, "--target-fps", "1000", "--policy", "fixed", "--out",
       t.File("out"), "--out-every-frame", "--out-video", t.File("corners.mkv")},
      &r);
  ASSERT_EQ(r.rc, 0) << r.err;
  int leftovers = 0;
  for (const auto& e : fs::directory_iterator(t.path())) {
    leftovers += Contains(e.path().filename().string(), ".tmp.");
  }
  EXPECT_EQ(leftovers, 0);
  auto v = parvis::video::VideoSource::Open(t.File("corners.mkv"));
  ASSERT_TRUE(v.ok()) << v.status().message();
  for (int i = 0;; ++i) {
    auto f = (*v)->Next();
    ASSERT_TRUE(f.ok());
    if (!*f) {
      EXPECT_EQ(i, kFrames);
      break;
    }
    auto png = parvis::ReadRgb8(FrameDir(t, i) + "/corners.png");
    ASSERT_TRUE(png.ok()) << "frame " << i;
    EXPECT_TRUE(SameRgb((*f)->plane().rgb, png->cview())) << "frame " << i;
    EXPECT_EQ((*f)->pts_ns(), i * 100'000'000) << "frame " << i;
  }
}

TEST_F(CliVideo, BadInputsFailClearly) {
  TempDir t;
  parvis::testing::WriteText(t.File("notes.mkv"), "not a video\n");
  const std::string sbs = File("sbs.mkv");
  const std::vector<std::string> base = {"--target-fps", "1000", "--policy", "fixed"};
  struct Case {
    std::vector<std::string> args;
    int rc;
    std::vector<std::string> says;
  };
  const std::vector<Case> cases = {
      {{"run", "harris", "--input", "http://example.com/a.mkv"}, 2, {"unknown URI scheme", "http"}},
      {{"run", "harris", "--input", "gst:videotestsrc ! nosuchelement_xyz"}, 2,
       {"does not parse", "nosuchelement_xyz"}},
      {{"run", "harris", "--input", t.File("notes.mkv")}, 2, {"notes.mkv", "not a video"}},
      {{"run", "stereo-cvf", "--max-disp", "16", "--input-left", File("left.mkv"),
        "--input-right", sbs}, 2, {"left.mkv", "sbs.mkv", "128x96 and 256x96"}},
      {{"run", "stereo-cvf", "--max-disp", "16", "--input-left", File("left.mkv"),
        "--input-right", "gst:videotestsrc ! video/x-raw,width=128,height=96,framerate=25/1"},
       2, {"frame rate", "left.mkv"}},
      {{"run", "stereo-cvf", "--max-disp", "16", "--input", "gst:videotestsrc ! "
        "video/x-raw,width=63,height=8", "--stereo-layout", "side-by-side"}, 2, {"even width"}},
      {{"run", "stereo-cvf", "--max-disp", "16", "--input", File("left.mkv")}, 2,
       {"needs stereo input"}},
      {{"run", "harris", "--input", File("left.mkv"), "--out-video", t.File("x.avi")}, 2,
       {"--out-video", ".avi"}},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = c.args;
    args.insert(args.end(), base.begin(), base.end());
    parvis::testing::CliResult r;
    RunCli(args, &r);
    EXPECT_EQ(r.rc, c.rc) << args[3] << "\n" << r.err;
    for (const std::string& s : c.says) EXPECT_TRUE(Contains(r.err, s)) << s << "\n" << r.err;
  }
}

// An error mid-stream: exit 1 naming the source, after the frames before it, whose trace,
// outputs and video are kept.
TEST_F(CliVideo, ErrorMidStreamKeepsTheFramesBeforeIt) {
  TempDir t;
  parvis::testing::CliResult r;
  RunCli({"run", "harris", "--input",
       "gst:videotestsrc num-buffers=20 ! video/x-raw,width=64,height=48 ! identity "
       "error-after=5",
       "--target-fps", "1000", "--policy", "fixed", "--trace", t.File("trace.csv"), "--out",
       t.File("out"), "--out-video", t.File("v.mkv")},
      &r);
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_TRUE(Contains(r.err, "after 4 frames")) << r.err;
  EXPECT_TRUE(Contains(r.err, "identity")) << r.err;
  EXPECT_EQ(ReadCsv(t.File("trace.csv")).size(), 4u);
  EXPECT_TRUE(fs::exists(t.File("out/corners.png")));
  EXPECT_TRUE(fs::exists(t.File("v.mkv")));

  // A truncated file is no error to GStreamer's demuxer: it ends at the last whole frame.
  const std::string cut = t.File("cut.mkv");
  fs::copy_file(File("left.mkv"), cut);
  fs::resize_file(cut, fs::file_size(cut) * 2 / 3);
  RunCli({"run", "harris", "--input", cut, "--target-fps", "1000", "--policy", "fixed", "--json"}, &r);
  EXPECT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_GE(j["frames"].get<int>(), 1);
  EXPECT_LT(j["frames"].get<int>(), kFrames);
}

}  // namespace
