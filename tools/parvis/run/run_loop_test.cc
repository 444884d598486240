#include "run/run_loop.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "parvis/core/image_io.h"
#include "test_util.h"

namespace parvis::cli {
namespace {

using parvis::testing::ReadWholeFile;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

// prefix + i + ".png", built with append: GCC 12 warns falsely (-Wrestrict) on
// literal + std::to_string(...) + literal.
std::string Numbered(const char* prefix, int i) {
  return std::string(prefix).append(std::to_string(i)).append(".png");
}

// A pipeline whose work is a trivial pass over the frame, so the loop itself is under test.
class CountingPipeline final : public Pipeline {
 public:
  Status Prepare(int width, int height) override {
    width_ = width, height_ = height;
    return Status::Ok();
  }
  Status Process(const Frame& f, Executor& ex) override {
    if (f.left.width() != width_ || f.left.height() != height_) {
      return InvalidArgumentError("size changed");
    }
    ex.ParallelFor(0, f.left.height(), [&](int64_t, int) {});
    ++processed;
    return Status::Ok();
  }
  std::optional<double> NearDisparityPx(double) const override { return 3.0; }
  double MaxDisparityPx() const override { return 6; }
  Result<std::vector<std::string>> WriteOutputs(const std::string&) const override {
    return std::vector<std::string>{};
  }
  int processed = 0;

 private:
  int width_ = 0, height_ = 0;
};

// A sensor that has used 2 J more at every read.
class CountingSensor final : public rtm::PowerSensor {
 public:
  std::string Name() const override { return "counting"; }
  Result<double> EnergyJ() override { return joules_ += 2.0; }

 private:
  double joules_ = 0;
};

class FakeKnob final : public rtm::FrequencyKnob {
 public:
  std::vector<int> AvailableKhz() const override { return {800000, 1600000, 2400000}; }
  Status SetKhz(int khz) override {
    ++sets;
    current = khz;
    return Status::Ok();
  }
  Result<int> CurrentKhz() const override { return current; }
  Status Restore() override { return Status::Ok(); }
  int sets = 0, current = 0;
};

void WritePair(const TempDir& dir, int w, int h) {
  auto img = Image<Rgb8>::Create(w, h);
  ASSERT_TRUE(img.ok());
  ASSERT_TRUE(WritePng(dir.File("left.png"), img->cview()).ok());
  ASSERT_TRUE(WritePng(dir.File("right.png"), img->cview()).ok());
}

TEST(RunPolicy, NamesRoundTrip) {
  for (const char* n : {"rtm", "dvfs-only", "performance", "powersave", "fixed"}) {
    auto p = ParseRunPolicy(n);
    ASSERT_TRUE(p.ok()) << n;
    EXPECT_STREQ(RunPolicyName(*p), n);
  }
  auto bad = ParseRunPolicy("turbo");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("turbo"), std::string::npos);
}

TEST(ManagerCoresNeeded, WidensOnlyWhereThePlanCannotBeFitted) {
  // Without a frequency knob: 2 core counts fit t = a0 + a2/c (the contention term goes), one
  // cannot fit anything, so a 1-CPU machine gets a second, oversubscribing worker.
  EXPECT_EQ(*ManagerCoresNeeded(2, {}), 2);
  EXPECT_EQ(*ManagerCoresNeeded(1, {}), 2);
  EXPECT_EQ(*ManagerCoresNeeded(8, {}), 8);
  EXPECT_EQ(*ManagerCoresNeeded(2, {800000, 1600000, 2400000}), 2);  // 6 points, 4 coefficients
  EXPECT_FALSE(ManagerCoresNeeded(0, {}).ok());
  EXPECT_FALSE(ManagerCoresNeeded(-2, {}).ok());
}

TEST(ManagerCanFitPower, AlsoWithFrequenciesButNoVoltages) {
  EXPECT_TRUE(ManagerCanFitPower({.max_cores = 4}));
  // cpufreq gives no voltages: the model drops its b1 v term (i = b0 + b2 f c) and still fits.
  EXPECT_TRUE(ManagerCanFitPower({.max_cores = 4, .freq_khz = {800000, 1600000, 2400000}}));
  EXPECT_TRUE(ManagerCanFitPower(
      {.max_cores = 4, .freq_khz = {800000, 1600000, 2400000}, .volt = {0.8, 0.95, 1.1}}));
}

TEST(Trace, CsvLineHasEveryColumnAndEmptyFieldsForMissingValues) {
  FrameRecord r;
  r.frame = 3;
  r.file = "a,b.png";
  r.target_fps = 10;
  r.slot_ms = 100;
  r.latency_ms = 40;
  r.knobs = {2, 0};
  const std::string line = TraceCsvLine(r);
  EXPECT_NE(line.find("\"a,b.png\""), std::string::npos) << line;
  const auto commas = [](const std::string& s) { return std::count(s.begin(), s.end(), ','); };
  EXPECT_EQ(commas(TraceCsvHeader()), commas(line) - 1);  // the quoted comma
  EXPECT_NE(line.find(",2,,,,0,\n"), std::string::npos) << line;  // no MHz, W, J, near
}

TEST(PipelineWorkload, RefusesBadKnobs) {
  CountingPipeline p;
  auto ex = Executor::Create({.num_workers = 2});
  ASSERT_TRUE(ex.ok());
  PipelineWorkload w(p, **ex, nullptr, nullptr);
  EXPECT_EQ(w.Space().max_cores, 2);
  EXPECT_TRUE(w.Space().freq_khz.empty());
  EXPECT_FALSE(w.RunFrame({1, 0}).ok());  // no frame set
  Frame f;
  f.left = std::move(*Image<Rgb8>::Create(4, 4));
  ASSERT_TRUE(p.Prepare(4, 4).ok());
  w.SetFrame(&f);
  EXPECT_FALSE(w.RunFrame({0, 0}).ok());
  EXPECT_FALSE(w.RunFrame({3, 0}).ok());
  EXPECT_FALSE(w.RunFrame({1, 800000}).ok());  // no frequency knob
  auto m = w.RunFrame({2, 0});
  ASSERT_TRUE(m.ok());
  EXPECT_GT(m->latency_ms, 0);
  EXPECT_FALSE(m->energy_j.has_value());  // no sensor: nothing invented
  EXPECT_EQ(PipelineWorkload(p, **ex, nullptr, nullptr, 1).Space().max_cores, 1);
}

TEST(RunStream, RefusesBadConfigs) {
  TempDir dir;
  WritePair(dir, 8, 4);
  auto in = DiscoverInput(dir.path().string());
  ASSERT_TRUE(in.ok());
  CountingPipeline p;
  auto ex = Executor::Create({.num_workers = 2});
  ASSERT_TRUE(ex.ok());
  PipelineWorkload w(p, **ex, nullptr, nullptr);
  auto expect_bad = [&](RunConfig c, const char* what) {
    FrameReader reader(*in, {});
    auto r = RunStream(w, reader, c);
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find(what), std::string::npos) << r.status().message();
  };
  RunConfig c;
  expect_bad(c, "give the target once");
  c.target.fps = 0;
  expect_bad(c, "--target-fps must be in [0.001, 1e+06] fps");
  c.target.fps = 1e-300;  // would overflow the deadline arithmetic
  expect_bad(c, "--target-fps must be in [0.001, 1e+06] fps, got 1e-300");
  c.target.fps = std::nan("");
  expect_bad(c, "--target-fps must be in");
  c.target.fps = 10;
  c.target.schedule = {{0, 5}};
  expect_bad(c, "give the target once");
  c.target.schedule.clear();
  c.power_cap_w = 5;
  expect_bad(c, "--power-cap needs a power sensor");
  c.power_cap_w.reset();
  c.fixed_freq_khz = 800000;
  c.policy = RunPolicy::kFixed;
  expect_bad(c, "--freq-mhz needs a cpufreq frequency knob");
  c.fixed_freq_khz = 0;
  c.headroom_percent = -1;
  expect_bad(c, "--headroom");
  EXPECT_EQ(p.processed, 0);  // refused before any frame
}

TEST(RunStream, ManagerRunsWithKnobAndSensorAndTracesEveryFrame) {
  TempDir dir;
  WritePair(dir, 8, 4);
  auto in = DiscoverInput(dir.path().string());
  ASSERT_TRUE(in.ok());
  CountingPipeline p;
  auto ex = Executor::Create({.num_workers = 2});
  ASSERT_TRUE(ex.ok());
  FakeKnob knob;
  CountingSensor sensor;
  PipelineWorkload w(p, **ex, &knob, &sensor);
  FrameReader reader(*in, {.loop = true, .max_frames = 12});
  RunConfig c;
  c.target.fps = 2000;  // fast, so the test is quick; lateness is not under test here
  c.trace_path = dir.File("trace.csv");
  auto r = RunStream(w, reader, c);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_TRUE(r->error.ok()) << r->error.message();
  EXPECT_EQ(r->frames.size(), 12u);
  EXPECT_EQ(p.processed, 13);  // plus the untimed warm-up
  EXPECT_EQ(r->train_frames, 6);  // 2 core counts x 3 levels
  EXPECT_EQ(r->stream_frames, 6);
  ASSERT_TRUE(r->mean_freq_mhz.has_value());
  ASSERT_TRUE(r->mean_power_w.has_value());
  ASSERT_TRUE(r->energy_per_frame_j.has_value());
  // 2 J per read; three reads per slot: before and after the kernel, and at the slot end.
  EXPECT_NEAR(*r->energy_per_frame_j, 6.0, 1e-9);
  EXPECT_GE(knob.sets, 3);  // the plan visits every level
  for (const FrameRecord& f : r->frames) {
    EXPECT_GE(f.knobs.cores, 1);
    EXPECT_LE(f.knobs.cores, 2);
  }
  const std::string csv = ReadWholeFile(dir.File("trace.csv"));
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 13);
  EXPECT_FALSE(std::filesystem::exists(dir.File("trace.csv.partial")));
}

TEST(RunStream, MidStreamErrorKeepsTheFramesBeforeIt) {
  TempDir dir;
  for (int i = 0; i < 5; ++i) {
    auto img = Image<Rgb8>::Create(8, 4);
    ASSERT_TRUE(img.ok());
    ASSERT_TRUE(WritePng(dir.File(Numbered("f", i)), img->cview()).ok());
  }
  WriteText(dir.File("f3.png"), "not a png at all");
  auto in = DiscoverInput(dir.path().string());
  ASSERT_TRUE(in.ok());
  CountingPipeline p;
  auto ex = Executor::Create({.num_workers = 1});
  ASSERT_TRUE(ex.ok());
  PipelineWorkload w(p, **ex, nullptr, nullptr);
  FrameReader reader(*in, {});
  RunConfig c;
  c.policy = RunPolicy::kPerformance;
  c.target.fps = 2000;
  c.trace_path = dir.File("trace.csv");
  auto r = RunStream(w, reader, c);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_FALSE(r->error.ok());
  EXPECT_NE(r->error.message().find("f3.png"), std::string::npos) << r->error.message();
  EXPECT_EQ(r->frames.size(), 3u);
  const std::string csv = ReadWholeFile(dir.File("trace.csv"));
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4);  // header + 3 frames
  EXPECT_FALSE(r->mean_power_w.has_value());
}

TEST(RunStream, DepthTargetFollowsTheMeasuredDisparity) {
  TempDir dir;
  WritePair(dir, 8, 4);
  auto in = DiscoverInput(dir.path().string());
  ASSERT_TRUE(in.ok());
  CountingPipeline p;
  auto ex = Executor::Create({.num_workers = 1});
  ASSERT_TRUE(ex.ok());
  PipelineWorkload w(p, **ex, nullptr, nullptr);
  FrameReader reader(*in, {.loop = true, .max_frames = 3});
  RunConfig c;
  c.policy = RunPolicy::kPerformance;
  c.target.fps = 2000;
  c.target.depth = DepthTargetRule{.max_fps = 2000, .min_fps = 100, .ref_disp_px = 6};
  auto r = RunStream(w, reader, c);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_EQ(r->frames.size(), 3u);
  EXPECT_EQ(r->frames[0].target_fps, 2000);  // nothing measured before the first frame
  EXPECT_DOUBLE_EQ(r->frames[1].target_fps, 1000);  // 2000 * 3 / 6
  EXPECT_EQ(r->frames[1].near_disp_px, 3.0);
}

TEST(SeriesFromTrace, MhzIsMissingWithoutAKnob) {
  FrameRecord r;
  r.latency_ms = 50;
  r.knobs = {2, 0};
  PlotSeries s = SeriesFromTrace("rtm", {r, r}, false);
  ASSERT_EQ(s.fps.size(), 2u);
  EXPECT_EQ(s.fps[0], 20);
  EXPECT_TRUE(std::isnan(s.freq_mhz[0]));
  EXPECT_FALSE(s.power_w[0].has_value());
}

}  // namespace
}  // namespace parvis::cli
