// The GStreamer elements (gst/, docs/gstreamer.md) in real pipelines: lossless video in,
// parvisstereo's disparity equal bit for bit to the library's kernel on the source images,
// the side-by-side layout equal to two streams, the filters' messages equal to their kernels,
// and bad pipelines reported as element errors.
#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <gst/video/video.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/io/image_io.h"
#include "parvis/pipeline/harris_kernel.h"
#include "parvis/pipeline/overlay.h"
#include "parvis/pipeline/stereo_kernels.h"
#include "test_util.h"

namespace parvis {
namespace {

// gst_deinit at the end of the program: GStreamer's thread pools are stopped before the process
// exits, so LeakSanitizer's end-of-process check never meets a streaming thread mid-exit (its
// tracer crashed there under ASan).
class GstEnvironment : public ::testing::Environment {
 public:
  void TearDown() override {
    if (gst_is_initialized()) gst_deinit();
  }
};
const ::testing::Environment* const kGstEnvironment =
    ::testing::AddGlobalTestEnvironment(new GstEnvironment);

void InitGst() {
  static const bool once = [] {
    setenv("GST_PLUGIN_PATH", PARVIS_GST_PLUGIN_DIR, 1);
    // Scan plugins in this process: the scanner helper is not built with the sanitizers, and
    // under ASan it cannot load an instrumented plugin.
    setenv("GST_REGISTRY_FORK", "no", 1);
    gst_init(nullptr, nullptr);
    return true;
  }();
  (void)once;
}

// Runs `description` to the end. Buffers reaching the appsink named "out" are returned in
// order; an error message's text goes to *error (and the run stops).
std::vector<GstSample*> RunPipeline(const std::string& description, std::string* error) {
  InitGst();
  std::vector<GstSample*> samples;
  GError* parse_error = nullptr;
  GstElement* pipeline = gst_parse_launch(description.c_str(), &parse_error);
  if (!pipeline || parse_error) {  // a missing element is a recoverable error: still a failure
    *error = parse_error ? parse_error->message : "parse failed";
    if (parse_error) g_error_free(parse_error);
    if (pipeline) gst_object_unref(pipeline);
    ADD_FAILURE() << "gst_parse_launch: " << *error;
    return samples;
  }
  GstElement* sink = gst_bin_get_by_name(GST_BIN(pipeline), "out");
  gst_element_set_state(pipeline, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(pipeline);
  for (bool done = false; !done;) {
    if (sink) {
      GstSample* s = gst_app_sink_try_pull_sample(GST_APP_SINK(sink), 10 * GST_MSECOND);
      if (s) {
        samples.push_back(s);
        continue;
      }
    }
    GstMessage* m = gst_bus_timed_pop_filtered(
        bus, sink ? 0 : 100 * GST_MSECOND,
        static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
    if (!m) continue;
    if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) {
      GError* e = nullptr;
      gst_message_parse_error(m, &e, nullptr);
      *error = e ? e->message : "error";
      if (e) g_error_free(e);
      done = true;
    } else {
      // EOS: the appsink may still hold samples.
      while (sink) {
        GstSample* s = gst_app_sink_try_pull_sample(GST_APP_SINK(sink), 0);
        if (!s) break;
        samples.push_back(s);
      }
      done = true;
    }
    gst_message_unref(m);
  }
  gst_element_set_state(pipeline, GST_STATE_NULL);
  gst_object_unref(bus);
  if (sink) gst_object_unref(sink);
  gst_object_unref(pipeline);
  return samples;
}

void Free(std::vector<GstSample*>& samples) {
  for (GstSample* s : samples) gst_sample_unref(s);
  samples.clear();
}

Image<Rgb8> Copy(ImageView<const Rgb8> v) {
  Image<Rgb8> img = Image<Rgb8>::Create(v.width(), v.height()).value();
  for (int y = 0; y < v.height(); ++y)
    for (int x = 0; x < v.width(); ++x) img(x, y) = v(x, y);
  return img;
}

struct Pair {
  Image<Rgb8> left, right;
};

// Frames of a stream: crops of the bundled Tsukuba pair at shifting offsets.
std::vector<Pair> TsukubaCrops(int n, int w, int h) {
  const std::string dir = std::string(PARVIS_SOURCE_DIR) + "/data/middlebury/tsukuba/";
  auto l = ReadRgb8(dir + "left.png");
  auto r = ReadRgb8(dir + "right.png");
  EXPECT_TRUE(l.ok() && r.ok());
  std::vector<Pair> out;
  for (int i = 0; i < n; ++i) {
    auto lv = l->cview().SubView(8 * i, 4 * i, w, h);
    auto rv = r->cview().SubView(8 * i, 4 * i, w, h);
    EXPECT_TRUE(lv.ok() && rv.ok());
    out.push_back({Copy(*lv), Copy(*rv)});
  }
  return out;
}

// PNG frames dir/NAME_%d.png encoded losslessly (FFV1 of BGRx, Matroska) into dir/NAME.mkv.
std::string EncodeLossless(const std::string& dir, const std::string& name,
                           const std::vector<const Image<Rgb8>*>& frames) {
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_TRUE(WritePng(dir + "/" + name + "_" + std::to_string(i) + ".png", frames[i]->cview())
                    .ok());
  }
  const std::string mkv = dir + "/" + name + ".mkv";
  std::string error;
  auto s = RunPipeline("multifilesrc location=" + dir + "/" + name + "_%d.png index=0 stop-index=" +
                   std::to_string(frames.size() - 1) +
                   " caps=image/png,framerate=10/1 ! pngdec ! videoconvert ! "
                   "video/x-raw,format=BGRx ! avenc_ffv1 ! matroskamux ! filesink location=" +
                   mkv,
               &error);
  EXPECT_EQ(error, "");
  return mkv;
}

std::string Decode(const std::string& mkv) {
  return "filesrc location=" + mkv +
         " ! matroskademux ! avdec_ffv1 ! videoconvert ! video/x-raw,format=RGB";
}

// The GRAY16 disparity of a sample against the kernel's float disparity: count of differences.
int64_t DifferingFixed16(GstSample* sample, ImageView<const float> expected) {
  GstVideoInfo info;
  EXPECT_TRUE(gst_video_info_from_caps(&info, gst_sample_get_caps(sample)));
  EXPECT_EQ(GST_VIDEO_INFO_FORMAT(&info), GST_VIDEO_FORMAT_GRAY16_LE);
  EXPECT_EQ(GST_VIDEO_INFO_WIDTH(&info), expected.width());
  EXPECT_EQ(GST_VIDEO_INFO_HEIGHT(&info), expected.height());
  Image<uint16_t> want = Image<uint16_t>::Create(expected.width(), expected.height()).value();
  EXPECT_TRUE(DisparityToFixed16(expected, want.view()).ok());
  GstVideoFrame f;
  EXPECT_TRUE(gst_video_frame_map(&f, &info, gst_sample_get_buffer(sample), GST_MAP_READ));
  int64_t differing = 0;
  for (int y = 0; y < expected.height(); ++y) {
    const uint16_t* row = reinterpret_cast<const uint16_t*>(
        static_cast<const uint8_t*>(GST_VIDEO_FRAME_PLANE_DATA(&f, 0)) +
        y * GST_VIDEO_FRAME_PLANE_STRIDE(&f, 0));
    for (int x = 0; x < expected.width(); ++x) differing += row[x] != want(x, y);
  }
  gst_video_frame_unmap(&f);
  return differing;
}

TEST(ParvisStereo, LosslessVideoGivesTheKernelsDisparityBitForBit) {
  testing::TempDir dir;
  const std::vector<Pair> frames = TsukubaCrops(3, 320, 240);
  std::vector<const Image<Rgb8>*> lefts, rights;
  for (const Pair& p : frames) lefts.push_back(&p.left), rights.push_back(&p.right);
  const std::string l = EncodeLossless(dir.path().string(), "left", lefts);
  const std::string r = EncodeLossless(dir.path().string(), "right", rights);
  auto ex = Executor::Create({.num_workers = 2});
  ASSERT_TRUE(ex.ok());
  for (const char* method : {"cvf", "ssd-lr"}) {
    std::string error;
    auto samples = RunPipeline(Decode(l) + " ! s.sink_left " + Decode(r) +
                           " ! s.sink_right parvisstereo name=s max-disp=16 method=" + method +
                           " ! appsink name=out sync=false",
                       &error);
    EXPECT_EQ(error, "") << method;
    ASSERT_EQ(samples.size(), frames.size()) << method;
    std::unique_ptr<DisparityKernel> k;
    if (std::string(method) == "cvf") {
      k = std::make_unique<CvfKernel>(CvfOptions{.num_disparities = 16});
    } else {
      k = std::make_unique<SsdKernel>(SsdOptions{.num_disparities = 16, .lr_check = true});
    }
    ASSERT_TRUE(k->Prepare(320, 240).ok());
    for (size_t i = 0; i < frames.size(); ++i) {
      ASSERT_TRUE(
          k->Run(FrameView::Stereo(frames[i].left.cview(), frames[i].right.cview()), **ex).ok());
      EXPECT_EQ(DifferingFixed16(samples[i], k->disparity()), 0) << method << " frame " << i;
      // And `parvis stereo` on the PNGs the video was encoded from gives the same map.
      const std::string d = dir.File("cli_" + std::to_string(i) + ".pfm");
      const testing::CliResult cli = testing::RunParvis(
          "stereo " + dir.File("left_" + std::to_string(i) + ".png") + " " +
          dir.File("right_" + std::to_string(i) + ".png") + " --method " + method +
          " --max-disp 16 --out-pfm " + d);
      ASSERT_EQ(cli.rc, 0) << cli.err;
      auto pfm = ReadPfm(d);
      ASSERT_TRUE(pfm.ok()) << pfm.status().message();
      EXPECT_EQ(DifferingFixed16(samples[i], pfm->cview()), 0) << method << " frame " << i;
      EXPECT_EQ(GST_BUFFER_PTS(gst_sample_get_buffer(samples[i])), i * GST_SECOND / 10)
          << "timestamps are the left stream's";
    }
    Free(samples);
  }
}

TEST(ParvisStereo, SideBySideEqualsTwoStreams) {
  testing::TempDir dir;
  const std::vector<Pair> frames = TsukubaCrops(1, 160, 120);
  Image<Rgb8> sbs = Image<Rgb8>::Create(320, 120).value();
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) {
      sbs(x, y) = frames[0].left(x, y);
      sbs(160 + x, y) = frames[0].right(x, y);
    }
  const std::string v = EncodeLossless(dir.path().string(), "sbs", {&sbs});
  std::string error;
  auto samples = RunPipeline(Decode(v) +
                         " ! parvisstereo stereo-layout=side-by-side max-disp=16 method=ssd ! "
                         "appsink name=out sync=false",
                     &error);
  EXPECT_EQ(error, "");
  ASSERT_EQ(samples.size(), 1u);
  SsdKernel k({.num_disparities = 16});
  auto ex = Executor::Create({.num_workers = 1});
  ASSERT_TRUE(k.Prepare(160, 120).ok());
  ASSERT_TRUE(k.Run(FrameView::Stereo(frames[0].left.cview(), frames[0].right.cview()), **ex).ok());
  EXPECT_EQ(DifferingFixed16(samples[0], k.disparity()), 0);
  Free(samples);
}

TEST(ParvisStereo, BadPipelinesAreElementErrors) {
  std::string error;
  auto s = RunPipeline("videotestsrc num-buffers=2 ! video/x-raw,format=RGB,width=64,height=48 ! "
               "parvisstereo ! fakesink",
               &error);
  EXPECT_TRUE(testing::Contains(error, "needs sink_right linked")) << error;
  error.clear();
  s = RunPipeline("videotestsrc num-buffers=2 ! video/x-raw,format=RGB,width=65,height=48 ! "
          "parvisstereo stereo-layout=side-by-side ! fakesink",
          &error);
  EXPECT_TRUE(testing::Contains(error, "needs an even width, got 65x48")) << error;
  error.clear();
  s = RunPipeline("videotestsrc num-buffers=2 ! video/x-raw,format=RGB,width=64,height=48 ! s.sink_left "
          "videotestsrc num-buffers=2 ! video/x-raw,format=RGB,width=80,height=48 ! s.sink_right "
          "parvisstereo name=s max-disp=8 ! fakesink",
          &error);
  EXPECT_TRUE(testing::Contains(error, "same size and format, got 64x48 RGB and 80x48 RGB"))
      << error;
  error.clear();
  s = RunPipeline("videotestsrc num-buffers=2 ! video/x-raw,format=RGB,width=64,height=48 ! s.sink_left "
          "videotestsrc num-buffers=2 ! video/x-raw,format=RGB,width=64,height=48 ! s.sink_right "
          "parvisstereo name=s max-disp=64 ! fakesink",
          &error);
  EXPECT_TRUE(testing::Contains(error, "num_disparities")) << error;
}

// The element messages of a pipeline run to its end (the bus is read after EOS).
std::vector<GstStructure*> Messages(const std::string& description, const char* name) {
  InitGst();
  std::vector<GstStructure*> out;
  GError* parse_error = nullptr;
  GstElement* pipeline = gst_parse_launch(description.c_str(), &parse_error);
  if (!pipeline || parse_error) {
    ADD_FAILURE() << "gst_parse_launch: " << (parse_error ? parse_error->message : "failed");
    if (parse_error) g_error_free(parse_error);
    if (pipeline) gst_object_unref(pipeline);
    return out;
  }
  gst_element_set_state(pipeline, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(pipeline);
  for (;;) {
    GstMessage* m = gst_bus_timed_pop_filtered(
        bus, 30 * GST_SECOND,
        static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR | GST_MESSAGE_ELEMENT));
    if (!m) break;
    const GstMessageType t = GST_MESSAGE_TYPE(m);
    if (t == GST_MESSAGE_ELEMENT && gst_structure_has_name(gst_message_get_structure(m), name)) {
      out.push_back(gst_structure_copy(gst_message_get_structure(m)));
    }
    gst_message_unref(m);
    if (t != GST_MESSAGE_ELEMENT) break;
  }
  gst_element_set_state(pipeline, GST_STATE_NULL);
  gst_object_unref(bus);
  gst_object_unref(pipeline);
  return out;
}

TEST(ParvisFilters, HarrisMessageCountsTheKernelsCorners) {
  testing::TempDir dir;
  const std::vector<Pair> frames = TsukubaCrops(2, 320, 240);
  const std::string v = EncodeLossless(dir.path().string(), "mono", {&frames[0].left, &frames[1].left});
  auto msgs = Messages(Decode(v) + " ! parvisharris ! fakesink", "parvis-harris");
  ASSERT_EQ(msgs.size(), 2u);
  HarrisKernel k;
  auto ex = Executor::Create({.num_workers = 1});
  ASSERT_TRUE(k.Prepare(320, 240).ok());
  for (int i = 0; i < 2; ++i) {
    ASSERT_TRUE(k.Run(FrameView::Mono(frames[i].left.cview()), **ex).ok());
    int corners = -1;
    gint64 frame = -1;
    EXPECT_TRUE(gst_structure_get_int(msgs[i], "corners", &corners));
    EXPECT_TRUE(gst_structure_get_int64(msgs[i], "frame", &frame));
    EXPECT_EQ(corners, static_cast<int>(k.corners().size()));
    EXPECT_GT(corners, 0);
    EXPECT_EQ(frame, i);
    gst_structure_free(msgs[i]);
  }
}

TEST(ParvisFilters, RegisterFindsTheShiftBetweenCrops) {
  testing::TempDir dir;
  const std::vector<Pair> frames = TsukubaCrops(2, 320, 240);  // crop 1 is crop 0 moved (8, 4)
  const std::string v = EncodeLossless(dir.path().string(), "mono", {&frames[0].left, &frames[1].left});
  auto msgs = Messages(Decode(v) + " ! parvisregister ! fakesink", "parvis-register");
  ASSERT_EQ(msgs.size(), 2u);
  gboolean found = TRUE;
  EXPECT_TRUE(gst_structure_get_boolean(msgs[0], "found", &found));
  EXPECT_FALSE(found) << "the first frame has no previous one";
  EXPECT_TRUE(gst_structure_get_boolean(msgs[1], "found", &found));
  ASSERT_TRUE(found);
  const GValue* h = gst_structure_get_value(msgs[1], "homography");
  ASSERT_NE(h, nullptr);
  ASSERT_EQ(gst_value_array_get_size(h), 9u);
  auto H = [&](int i) { return g_value_get_double(gst_value_array_get_value(h, i)); };
  // Previous -> this frame: content moves by (-8, -4).
  EXPECT_NEAR(H(2) / H(8), -8.0, 0.5);
  EXPECT_NEAR(H(5) / H(8), -4.0, 0.5);
  for (GstStructure* s : msgs) gst_structure_free(s);
}

TEST(ParvisFilters, ManagedRunPacesToTheTarget) {
  // 20 frames at target-fps 40: the manager paces the stream, so it takes about 0.5 s, far
  // longer than Harris on 160x120 frames needs unpaced.
  const auto t0 = std::chrono::steady_clock::now();
  auto msgs = Messages(
      "videotestsrc num-buffers=20 pattern=ball ! video/x-raw,format=RGB,width=160,height=120 ! "
      "parvisharris target-fps=40 ! fakesink",
      "parvis-harris");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(msgs.size(), 20u);
  EXPECT_GT(s, 0.4);
  for (GstStructure* m : msgs) gst_structure_free(m);
}

}  // namespace
}  // namespace parvis
