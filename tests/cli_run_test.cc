// End-to-end tests of `parvis run` and `parvis demo`: exit codes, messages, trace, JSON, fake
// cpufreq / hwmon trees. Small crops of the bundled Tsukuba pair keep them fast (also under
// ASan); nothing here asserts a speed.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "parvis/io/image_io.h"
#include "test_util.h"

namespace parvis {
namespace {

namespace fs = std::filesystem;
using parvis::testing::ReadWholeFile;
using parvis::testing::RunParvis;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

const std::string kTsukuba = std::string(PARVIS_SOURCE_DIR) + "/data/middlebury/tsukuba";

// The top-left w x h of a bundled Tsukuba image.
Image<Rgb8> Crop(const std::string& file, int w, int h) {
  auto full = ReadRgb8(kTsukuba + "/" + file);
  EXPECT_TRUE(full.ok());
  auto out = Image<Rgb8>::Create(w, h);
  EXPECT_TRUE(out.ok());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) (*out)(x, y) = (*full)(x + 100, y + 100);
  return std::move(*out);
}

// A small scene folder: left.png, right.png (96x72 crops) and meta.json (16 disparities).
std::string MakeScene(const TempDir& dir, int right_width = 96) {
  const fs::path scene = dir.path() / "scene";
  fs::create_directories(scene);
  EXPECT_TRUE(WritePng((scene / "left.png").string(), Crop("left.png", 96, 72).cview()).ok());
  EXPECT_TRUE(
      WritePng((scene / "right.png").string(), Crop("right.png", right_width, 72).cview()).ok());
  WriteText((scene / "meta.json").string(), "{\"max_disp\": 16}");
  return scene.string();
}

// left/ and right/ with n copies of the crop, named f0.png .. f<n-1>.png.
std::string MakeStereoSequence(const TempDir& dir, int n) {
  const fs::path seq = dir.path() / "seq";
  fs::create_directories(seq / "left");
  fs::create_directories(seq / "right");
  const Image<Rgb8> l = Crop("left.png", 96, 72), r = Crop("right.png", 96, 72);
  for (int i = 0; i < n; ++i) {
    // append, not "f" + ...: GCC 12 warns falsely (-Wrestrict) on literal + temporary here.
    const std::string name = std::string("f").append(std::to_string(i)).append(".png");
    EXPECT_TRUE(WritePng((seq / "left" / name).string(), l.cview()).ok());
    EXPECT_TRUE(WritePng((seq / "right" / name).string(), r.cview()).ok());
  }
  return seq.string();
}

// An empty sysfs root: no cpufreq, no sensor, whatever the test machine has.
std::string EmptySysfs(const TempDir& dir) {
  const fs::path root = dir.path() / "sys";
  fs::create_directories(root);
  return root.string();
}


std::vector<std::vector<std::string>> ReadCsv(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(ReadWholeFile(path));
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    rows.push_back(cells);
  }
  return rows;
}

size_t Column(const std::vector<std::string>& header, const std::string& name) {
  auto it = std::find(header.begin(), header.end(), name);
  EXPECT_NE(it, header.end()) << name;
  return static_cast<size_t>(it - header.begin());
}

TEST(CliRun, HelpListsPipelinesAndPolicies) {
  auto r = RunParvis("run --help");
  ASSERT_EQ(r.rc, 0);
  EXPECT_NE(r.out.find("stereo-cvf"), std::string::npos);
  EXPECT_NE(r.out.find("--target-from-depth"), std::string::npos);
  EXPECT_NE(r.out.find("dvfs-only"), std::string::npos);
  EXPECT_EQ(RunParvis("demo --help").rc, 0);
}

TEST(CliRun, BadInputExitsTwoWithAClearMessage) {
  TempDir dir;
  const std::string scene = MakeScene(dir);
  const std::string sys = " --sysfs-root " + EmptySysfs(dir);
  struct Case {
    std::string args, expect;
  } cases[] = {
      {"run stereo-cvf --input " + dir.File("missing") + " --target-fps 5", "missing"},
      {"run stereo-cvf --input " + scene + " --target-fps 0", "--target-fps must be in [0.001, 1e+06] fps"},
      {"run stereo-cvf --input " + scene + " --target-fps 1e-300", "--target-fps must be in [0.001, 1e+06] fps, got 1e-300"},
      {"run stereo-cvf --input " + scene + " --target-fps -2", "--target-fps"},
      {"run stereo-cvf --input " + scene, "give the target once"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --target-schedule x", "give the target once"},
      {"run stereo-cvf --input " + scene + " --target-schedule " + dir.File("none.txt"), "none.txt"},
      {"run nope --input " + scene + " --target-fps 5", "unknown pipeline"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --frames 0", "--frames"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --frames 3", "add --loop"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --threads -1", "--threads"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --policy turbo", "turbo"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --max-disp 96", "--max-disp"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --power-cap 10", "power sensor"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --policy fixed --freq-mhz 1200",
       "cpufreq frequency knob"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --trace " + dir.File("no/t.csv"),
       "does not exist"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --depth-min-fps 2",
       "--target-from-depth"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --target-from-depth --depth-min-fps 9",
       "--depth-min-fps"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --deadline-quantile 0.3",
       "--deadline-quantile must be in [0.5, 0.999], got 0.3"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --deadline-quantile 1",
       "--deadline-quantile must be in [0.5, 0.999], got 1"},
      {"run stereo-cvf --input " + scene + " --target-fps 5 --deadline-quantile 0.95 --policy "
       "dvfs-only", "--policy dvfs-only does not use it"},
  };
  for (const Case& c : cases) {
    auto r = RunParvis(c.args + sys);
    EXPECT_EQ(r.rc, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.args << "\n" << r.err;
  }
  // A schedule that breaks its format, and a mono folder for a stereo pipeline.
  WriteText(dir.File("bad.txt"), "0 10\n5 0\n");
  auto r = RunParvis("run stereo-cvf --input " + scene + " --target-schedule " +
                     dir.File("bad.txt") + sys);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("bad.txt:2"), std::string::npos) << r.err;
  fs::create_directories(dir.path() / "mono");
  fs::copy_file(scene + "/left.png", dir.File("mono/a.png"));
  r = RunParvis("run stereo-cvf --input " + dir.File("mono") + " --target-fps 5" + sys);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("needs stereo input"), std::string::npos) << r.err;
}

TEST(CliRun, MismatchedPairSizesExitTwo) {
  TempDir dir;
  const std::string scene = MakeScene(dir, /*right_width=*/80);
  auto r = RunParvis("run stereo-cvf --input " + scene + " --target-fps 5 --sysfs-root " +
                     EmptySysfs(dir));
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("96x72"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("80x72"), std::string::npos) << r.err;
}

TEST(CliRun, CorruptFrameMidSequenceNamesItAndKeepsTheTrace) {
  TempDir dir;
  const std::string seq = MakeStereoSequence(dir, 5);
  WriteText(seq + "/left/f3.png", "\x89PNG\r\n\x1a\n this is not the rest of a PNG");
  const std::string trace = dir.File("trace.csv");
  auto r = RunParvis("run stereo-cvf --input " + seq + " --max-disp 16 --target-fps 200 "
                     "--policy performance --trace " + trace + " --sysfs-root " +
                     EmptySysfs(dir));
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("f3.png"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("after 3 frames"), std::string::npos) << r.err;
  const auto rows = ReadCsv(trace);
  ASSERT_EQ(rows.size(), 4u);  // header + f0, f1, f2
  EXPECT_NE(rows[3][Column(rows[0], "file")].find("f2.png"), std::string::npos);
  EXPECT_FALSE(fs::exists(trace + ".partial"));
}

TEST(CliRun, SceneLoopWritesTraceOutputsPlotAndNullPowerWithoutASensor) {
  TempDir dir;
  const std::string scene = MakeScene(dir);
  const std::string trace = dir.File("t.csv"), plot = dir.File("p.png"), out = dir.File("out");
  auto r = RunParvis("run stereo-cvf --input " + scene + " --loop --frames 8 --target-fps 40 "
                     "--trace " + trace + " --plot " + plot + " --out " + out +
                     " --json --sysfs-root " + EmptySysfs(dir));
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"frames", "achieved_fps", "deadline_miss_percent", "mean_threads",
                          "mean_freq_mhz", "mean_power_w", "energy_per_frame_j"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["frames"], 8);
  EXPECT_GT(j["achieved_fps"].get<double>(), 0);
  EXPECT_GE(j["mean_threads"].get<double>(), 1);
  EXPECT_TRUE(j["mean_freq_mhz"].is_null());       // no cpufreq in the empty tree
  EXPECT_TRUE(j["mean_power_w"].is_null());        // no sensor: never invented
  EXPECT_TRUE(j["energy_per_frame_j"].is_null());
  EXPECT_TRUE(j["power_sensor"].is_null());
  EXPECT_TRUE(j["power_sensor_note"].is_string());
  EXPECT_EQ(j["train_frames"].get<int>() + j["stream_frames"].get<int>(), 8);
  EXPECT_TRUE(fs::exists(out + "/disparity.png"));
  EXPECT_TRUE(fs::exists(out + "/disparity-color.png"));
  auto disp = ReadGrey8(out + "/disparity.png");
  ASSERT_TRUE(disp.ok());
  EXPECT_EQ(disp->width(), 96);
  const auto rows = ReadCsv(trace);
  ASSERT_EQ(rows.size(), 9u);
  const auto& h = rows[0];
  for (const char* col : {"frame", "time_s", "target_fps", "latency_ms", "late", "cores",
                          "freq_mhz", "power_w", "energy_j", "training"}) {
    Column(h, col);
  }
  for (size_t i = 1; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].size(), h.size()) << i;
    EXPECT_EQ(rows[i][Column(h, "frame")], std::to_string(i - 1));
    EXPECT_EQ(rows[i][Column(h, "power_w")], "");
    EXPECT_EQ(rows[i][Column(h, "freq_mhz")], "");
    EXPECT_GT(std::stod(rows[i][Column(h, "latency_ms")]), 0);
  }
  if (std::system("command -v gnuplot > /dev/null 2>&1") == 0) {
    const std::string png = ReadWholeFile(plot);
    ASSERT_GT(png.size(), 8u);
    EXPECT_EQ(png.substr(1, 3), "PNG");
  }
  // Without --json: one summary line naming the policy.
  r = RunParvis("run stereo-cvf --input " + scene + " --target-fps 40 --sysfs-root " +
                EmptySysfs(dir));
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("policy rtm"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("not measured (no sensor)"), std::string::npos) << r.out;
}

// A fake cpufreq policy (userspace governor offered) and a hwmon sensor reading a constant 5 W:
// the run must drive the knob, report power from the sensor, and put the governor back.
TEST(CliRun, FakeCpufreqAndHwmonAreUsedAndRestored) {
  TempDir dir;
  const std::string scene = MakeScene(dir);
  const fs::path sys = dir.path() / "sys";
  const fs::path policy = parvis::testing::MakeFakeCpufreqPolicy(sys);
  auto put = [](const fs::path& p, const std::string& v) { WriteText(p.string(), v + "\n"); };
  const fs::path hwmon = sys / "class/hwmon/hwmon0";
  fs::create_directories(hwmon);
  put(hwmon / "name", "fake");
  put(hwmon / "power1_input", "5000000");  // 5 W

  const std::string trace = dir.File("t.csv");
  auto r = RunParvis("run stereo-cvf --input " + scene + " --loop --frames 10 --target-fps 40 "
                     "--threads 2 --trace " + trace + " --json --sysfs-root " + sys.string());
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frequency_knob"], "cpufreq");
  EXPECT_EQ(j["workers"], 2);  // with a frequency knob 2 cores are enough for the models
  EXPECT_EQ(j["train_frames"], 6);  // 2 core counts x 3 levels
  ASSERT_TRUE(j["mean_freq_mhz"].is_number());
  EXPECT_GE(j["mean_freq_mhz"].get<double>(), 800);
  EXPECT_LE(j["mean_freq_mhz"].get<double>(), 2400);
  ASSERT_TRUE(j["mean_power_w"].is_number());
  // The sensor integrates a constant 5 W over each kernel call (plus a few microseconds).
  EXPECT_GT(j["mean_power_w"].get<double>(), 4.5);
  EXPECT_LT(j["mean_power_w"].get<double>(), 8.0);
  ASSERT_TRUE(j["energy_per_frame_j"].is_number());
  EXPECT_GT(j["energy_per_frame_j"].get<double>(), 0);
  const auto rows = ReadCsv(trace);
  ASSERT_EQ(rows.size(), 11u);
  std::set<std::string> mhz;
  for (size_t i = 1; i < rows.size(); ++i) mhz.insert(rows[i][Column(rows[0], "freq_mhz")]);
  EXPECT_TRUE(mhz.count("800") && mhz.count("1600") && mhz.count("2400")) << r.out;
  // Restored on exit.
  EXPECT_EQ(ReadWholeFile((policy / "scaling_governor").string()).substr(0, 8), "ondemand");
  EXPECT_EQ(ReadWholeFile((policy / "scaling_min_freq").string()).substr(0, 6), "800000");
  // A cap needs the power model: cpufreq gives no voltages, so it is fitted without its
  // voltage term (i = b0 + b2 f c) and the cap is accepted.
  r = RunParvis("run stereo-cvf --input " + scene + " --loop --frames 8 --target-fps 40 "
                "--power-cap 50 --json --sysfs-root " + sys.string());
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(nlohmann::json::parse(r.out)["mean_power_w"].is_number());
  // With the sensor but no frequency knob the power model is fitted and the cap accepted.
  const fs::path sensor_only = dir.path() / "sensor-only";
  fs::create_directories(sensor_only / "class/hwmon/hwmon0");
  put(sensor_only / "class/hwmon/hwmon0/name", "fake");
  put(sensor_only / "class/hwmon/hwmon0/power1_input", "5000000");
  r = RunParvis("run stereo-cvf --input " + scene + " --loop --frames 5 --target-fps 40 "
                "--power-cap 50 --json --sysfs-root " + sensor_only.string());
  ASSERT_EQ(r.rc, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["mean_freq_mhz"].is_null());
  EXPECT_TRUE(j["mean_power_w"].is_number());
  // fixed with an offered level, and with one that is not offered.
  r = RunParvis("run stereo-cvf --input " + scene + " --loop --frames 3 --target-fps 40 "
                "--policy fixed --threads 1 --freq-mhz 1600 --json --sysfs-root " + sys.string());
  ASSERT_EQ(r.rc, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["mean_freq_mhz"], 1600.0);
  EXPECT_EQ(j["mean_threads"], 1.0);
  r = RunParvis("run stereo-cvf --input " + scene + " --target-fps 40 --policy fixed "
                "--freq-mhz 1000 --sysfs-root " + sys.string());
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("offered"), std::string::npos) << r.err;
}

TEST(CliRun, TargetScheduleAndTargetFromDepth) {
  TempDir dir;
  const std::string scene = MakeScene(dir);
  const std::string sys = " --sysfs-root " + EmptySysfs(dir);
  WriteText(dir.File("targets.txt"), "# t fps\n0 50\n1000 5\n");
  const std::string trace = dir.File("t.csv");
  auto r = RunParvis("run stereo-cvf --input " + scene + " --loop --frames 5 --policy "
                     "performance --target-schedule " + dir.File("targets.txt") + " --trace " +
                     trace + sys);
  ASSERT_EQ(r.rc, 0) << r.err;
  auto rows = ReadCsv(trace);
  ASSERT_EQ(rows.size(), 6u);
  for (size_t i = 1; i < rows.size(); ++i) {
    EXPECT_EQ(std::stod(rows[i][Column(rows[0], "target_fps")]), 50);
  }

  r = RunParvis("run stereo-cvf --input " + scene + " --loop --frames 5 --policy performance "
                "--target-fps 60 --target-from-depth --depth-min-fps 10 --trace " + trace +
                " --json" + sys);
  ASSERT_EQ(r.rc, 0) << r.err;
  rows = ReadCsv(trace);
  ASSERT_EQ(rows.size(), 6u);
  const size_t target = Column(rows[0], "target_fps"), near = Column(rows[0], "near_disp_px");
  EXPECT_EQ(std::stod(rows[1][target]), 60);  // nothing measured before the first frame
  for (size_t i = 1; i < rows.size(); ++i) {
    const double t = std::stod(rows[i][target]);
    EXPECT_GE(t, 10);
    EXPECT_LE(t, 60);
    ASSERT_FALSE(rows[i][near].empty());
    const double d = std::stod(rows[i][near]);
    EXPECT_GT(d, 0);  // Tsukuba's nearest objects are at 14 px (>= 0 could not fail)
    EXPECT_LE(d, 15);
    if (i + 1 < rows.size()) {
      // The next frame's target follows this frame's disparity: 60 * d / 15, clamped.
      EXPECT_NEAR(std::stod(rows[i + 1][target]), std::clamp(60 * d / 15, 10.0, 60.0), 1e-3);
    }
  }
}

// Policies on this machine: fixed uses exactly its threads; a target met by one core uses no
// more threads than a target nothing meets.
TEST(CliRun, PoliciesChooseSensibleThreadCounts) {
  TempDir dir;
  const std::string scene = MakeScene(dir);
  const std::string sys = " --sysfs-root " + EmptySysfs(dir);
  auto run = [&](const std::string& extra) {
    auto r = RunParvis("run stereo-cvf --input " + scene + " --loop --json" + sys + " " + extra);
    EXPECT_EQ(r.rc, 0) << extra << "\n" << r.err;
    return r.rc == 0 ? nlohmann::json::parse(r.out) : nlohmann::json();
  };
  // Deadline mode runs, says so, and drops the default headroom (the quantile is its margin).
  auto j = run("--frames 14 --target-fps 4 --deadline-quantile 0.95");
  EXPECT_EQ(j["deadline_quantile"], 0.95);
  EXPECT_EQ(j["headroom_percent"], 0.0);
  j = run("--frames 3 --target-fps 4 --deadline-quantile 0.9 --headroom 5");
  EXPECT_EQ(j["headroom_percent"], 5.0);
  EXPECT_TRUE(run("--frames 3 --target-fps 4")["deadline_quantile"].is_null());
  j = run("--frames 3 --target-fps 50 --policy fixed --threads 1");
  EXPECT_EQ(j["mean_threads"], 1.0);
  j = run("--frames 3 --target-fps 50 --policy performance --threads 2");
  EXPECT_EQ(j["mean_threads"], 2.0);
  const auto low = run("--frames 6 --target-fps 4");
  const auto high = run("--frames 6 --target-fps 100000");
  ASSERT_TRUE(low.is_object() && high.is_object());
  EXPECT_LE(low["mean_threads"].get<double>(), high["mean_threads"].get<double>());
  // Two CPUs and no frequency knob: the manager fits t = a0 + a2/c from the 2 core counts, so
  // it needs no extra worker and an explicit --threads 2 is accepted.
  EXPECT_EQ(low["workers"], high["workers"]);
  EXPECT_GE(low["workers"].get<int>(), 2);
  auto r = RunParvis("run stereo-cvf --input " + scene + " --loop --frames 4 --target-fps 4 --threads 2 --json" + sys);
  EXPECT_EQ(r.rc, 0) << r.err;
  // One thread cannot give the manager two core counts: refused, not exceeded.
  r = RunParvis("run stereo-cvf --input " + scene + " --target-fps 4 --threads 1" + sys);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("needs 2 core counts"), std::string::npos) << r.err;
}

TEST(CliDemo, WritesEveryOutputIntoItsFolder) {
  TempDir dir;
  const std::string scene = MakeScene(dir);
  const std::string out = dir.File("demo");
  auto r = RunParvis("demo --data " + scene + " --out " + out + " --seconds 1.5");
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const char* f : {"disparity.png", "disparity-color.png", "trace.csv", "summary.json"}) {
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  }
  if (std::system("command -v gnuplot > /dev/null 2>&1") == 0) {
    EXPECT_TRUE(fs::exists(out + "/plot.png"));
  }
  auto j = nlohmann::json::parse(ReadWholeFile(out + "/summary.json"));
  EXPECT_GT(j["frames"].get<int>(), 0);
  EXPECT_TRUE(j["demo_max_fps"].is_number());
  EXPECT_NE(r.out.find("parvis demo"), std::string::npos);
  EXPECT_EQ(RunParvis("demo --data " + dir.File("nope") + " --out " + out).rc, 2);
  EXPECT_EQ(RunParvis("demo --data " + scene + " --seconds 0 --out " + out).rc, 2);
}

TEST(CliRtmSimulate, PlotUsesTheSharedPlotter) {
  if (std::system("command -v gnuplot > /dev/null 2>&1") != 0) GTEST_SKIP() << "no gnuplot";
  TempDir dir;
  auto r = RunParvis("rtm simulate --scenario paper-fig9 --plot " + dir.File("fig9.png"));
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir.File("fig9.png")));
}

}  // namespace
}  // namespace parvis
