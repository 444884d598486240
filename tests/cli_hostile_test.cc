// The bad-input sweep of issue 14, end to end: each case used to fail (command injection through
// --plot, silent wrong results, crashes that skipped the cpufreq restore, waits, lost data on
// SIGTERM, inconsistent exit codes) and must now give a clear error or a correct result.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "parvis/io/image_io.h"
#include "test_util.h"

namespace parvis {
namespace {

namespace fs = std::filesystem;
using parvis::testing::CliResult;
using parvis::testing::ParvisProcess;
using parvis::testing::ReadWholeFile;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

const std::string kTsukubaLeft = std::string(PARVIS_SOURCE_DIR) + "/data/middlebury/tsukuba/left.png";

// A folder of `n` small grey frames for the mono pipelines.
void WriteMonoFrames(const fs::path& dir, int n) {
  fs::create_directories(dir);
  auto full = ReadRgb8(kTsukubaLeft);
  ASSERT_TRUE(full.ok());
  auto img = Image<Rgb8>::Create(96, 72);
  ASSERT_TRUE(img.ok());
  for (int y = 0; y < 72; ++y)
    for (int x = 0; x < 96; ++x) (*img)(x, y) = (*full)(x + 100, y + 100);
  for (int i = 0; i < n; ++i) {
    const std::string name = std::string("f").append(std::to_string(i)).append(".png");
    ASSERT_TRUE(WritePng((dir / name).string(), img->cview()).ok());
  }
}

std::string Governor(const fs::path& policy) {
  std::string g = ReadWholeFile((policy / "scaling_governor").string());
  while (!g.empty() && (g.back() == '\n' || g.back() == ' ')) g.pop_back();
  return g;
}

bool IsPng(const std::string& path) {
  const std::string b = ReadWholeFile(path);
  return b.size() > 8 && b.compare(1, 3, "PNG") == 0;
}

// No file named PWNED, PWNED2, ... anywhere under dir (the input folder's own name holds the
// word, but not at its start).
bool Pwned(const fs::path& dir) {
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.path().filename().string().rfind("PWNED", 0) == 0) return true;
  }
  return false;
}

int Lines(const std::string& path) {
  const std::string t = ReadWholeFile(path);
  return static_cast<int>(std::count(t.begin(), t.end(), '\n'));
}

// 1. Text from data reaches gnuplot only as a quoted literal: a folder name, a hwmon name and a
// platform name that each try to run `touch PWNED` create nothing, and the plot is drawn.
TEST(CliHostile, PlotDoesNotRunTextFromDataAsCommands) {
  TempDir t;
  const std::string attack = "inj\nsystem \"touch PWNED\"\n!touch PWNED2\n#'";
  const fs::path in = t.path() / attack;
  WriteMonoFrames(in, 1);
  const fs::path sys = t.path() / "sys";
  const fs::path hwmon = sys / "class/hwmon/hwmon0";
  fs::create_directories(hwmon);
  WriteText((hwmon / "name").string(), "x'\nsystem \"touch PWNED3\"\n");
  WriteText((hwmon / "power1_input").string(), "5000000\n");
  auto r = ParvisProcess({"run", "harris", "--input", in.string(), "--loop", "--frames", "3",
                          "--target-fps", "50", "--plot", "y.png", "--sysfs-root", sys.string()},
                         t.path().string())
               .Run();
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(IsPng(t.File("y.png"))) << r.err;
  EXPECT_FALSE(Pwned(t.path()));

  // The platform file's name, through `rtm simulate --plot`: a name with a control byte is
  // refused where it is read; one that tries to close the quote and chain a command is drawn.
  const std::string platform =
      ReadWholeFile(std::string(PARVIS_SOURCE_DIR) + "/data/platforms/xeon-phi.json");
  nlohmann::json j = nlohmann::json::parse(platform);
  j["name"] = "p'\nsystem \"touch PWNED4\"\n#";
  WriteText(t.File("p.json"), j.dump());
  const std::vector<std::string> simulate = {"rtm", "simulate", "--scenario", "paper-fig9",
                                             "--platform", t.File("p.json"), "--plot", "s.png"};
  r = ParvisProcess(simulate, t.path().string()).Run();
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("control characters"), std::string::npos) << r.err;
  j["name"] = "p'; system \"touch PWNED5\"; '";
  WriteText(t.File("p.json"), j.dump());
  r = ParvisProcess(simulate, t.path().string()).Run();
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(IsPng(t.File("s.png"))) << r.err;
  EXPECT_FALSE(Pwned(t.path()));
}

// 2. A repeat count past the cap is refused, not wrapped into "the kernel never ran".
TEST(CliHostile, HugeRepeatIsRefused) {
  for (const char* cmd : {"harris", "detect"}) {
    auto r = ParvisProcess({cmd, kTsukubaLeft, "--repeat", "2147483647"}).Run();
    EXPECT_EQ(r.rc, 2) << cmd << r.out;
    EXPECT_NE(r.err.find("--repeat must be in [1, 1000000], got 2147483647"), std::string::npos)
        << r.err;
  }
}

// 3. An error deep in a run (no temporary folder for the plot) exits 1 with a message, and the
// cpufreq knob is put back (it used to end in std::terminate with the governor left changed).
TEST(CliHostile, MissingTmpdirFailsCleanlyAndRestoresTheKnob) {
  TempDir t;
  WriteMonoFrames(t.path() / "in", 1);
  const fs::path policy = parvis::testing::MakeFakeCpufreqPolicy(t.path() / "sys");
  auto r = ParvisProcess({"run", "harris", "--input", t.File("in"), "--loop", "--frames", "3",
                          "--target-fps", "50", "--sysfs-root", t.File("sys"), "--plot",
                          t.File("a.png")},
                         "", {"TMPDIR=" + t.File("nonexistent")})
               .Run();
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_NE(r.err.find("temporary folder"), std::string::npos) << r.err;
  EXPECT_EQ(Governor(policy), "ondemand");
  EXPECT_FALSE(fs::exists(t.File("a.png")));
}

// 6. Output paths under a regular file are bad input (2) for every option alike.
TEST(CliHostile, OutputsUnderARegularFileAreBadInput) {
  TempDir t;
  WriteMonoFrames(t.path() / "in", 1);
  WriteText(t.File("regfile"), "x");
  const std::vector<std::string> base = {"run", "harris", "--input", t.File("in"),
                                         "--target-fps", "50", "--sysfs-root", t.path().string()};
  for (const auto& [option, path] : std::vector<std::pair<std::string, std::string>>{
           {"--out", t.File("regfile/sub")},
           {"--trace", t.File("regfile/x.csv")},
           {"--plot", t.File("regfile/a.png")}}) {
    std::vector<std::string> args = base;
    args.push_back(option);
    args.push_back(path);
    auto r = ParvisProcess(args).Run();
    EXPECT_EQ(r.rc, 2) << option << "\n" << r.err;
    EXPECT_NE(r.err.find("is not a folder"), std::string::npos) << r.err;
  }
}

// 5. SIGTERM is handled like Ctrl-C: the stream stops after the current frame (the wait for the
// next slot ends at once), trace, outputs, plot and JSON are written, the knob is put back, and
// the exit code is 143.
TEST(CliHostile, SigtermWritesEverythingAndExits143) {
  TempDir t;
  WriteMonoFrames(t.path() / "in", 2);
  const fs::path policy = parvis::testing::MakeFakeCpufreqPolicy(t.path() / "sys");
  const std::string trace = t.File("t.csv");
  ParvisProcess p({"run", "harris", "--input", t.File("in"), "--loop", "--target-fps", "4",
                   "--policy", "performance", "--sysfs-root", t.File("sys"), "--trace", trace,
                   "--plot", t.File("p.png"), "--out", t.File("out"), "--json"});
  ASSERT_TRUE(p.Start());
  // Rows are written when a frame ends, so the .partial file shows progress during the wait.
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (Lines(trace + ".partial") < 3 && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_GE(Lines(trace + ".partial"), 3);
  p.Signal(SIGTERM);
  CliResult r = p.Wait();
  EXPECT_EQ(r.rc, 143) << r.err;
  ASSERT_FALSE(r.out.empty()) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["interrupted"].get<bool>());
  const int frames = j["frames"].get<int>();
  EXPECT_GE(frames, 2);
  EXPECT_EQ(Lines(trace), frames + 1);  // header + every frame
  EXPECT_FALSE(fs::exists(trace + ".partial"));
  EXPECT_TRUE(IsPng(t.File("p.png")));
  EXPECT_FALSE(fs::is_empty(t.File("out")));
  EXPECT_EQ(Governor(policy), "ondemand");
}

// 5. The first Ctrl-C does not wait for the rest of a long slot: at 0.001 fps the slot is
// 1000 s, so a wait that did not end at once would hang this test past ctest's timeout.
TEST(CliHostile, CtrlCEndsALongWaitAtOnce) {
  TempDir t;
  WriteMonoFrames(t.path() / "in", 1);
  const std::string trace = t.File("t.csv");
  ParvisProcess p({"run", "harris", "--input", t.File("in"), "--loop", "--target-fps", "0.001",
                   "--policy", "performance", "--sysfs-root", t.path().string(), "--trace",
                   trace});
  ASSERT_TRUE(p.Start());
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (Lines(trace + ".partial") < 2 && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(Lines(trace + ".partial"), 2);  // the first frame's row, written before its wait
  p.Signal(SIGINT);
  CliResult r = p.Wait();
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(Lines(trace), 2);
}

// 6. A pair of different sizes is an error alone: no summary of "0 frames of 0x0" beside it,
// and no trace file of a stream that never ran.
TEST(CliHostile, MismatchedStereoSizesGiveTheErrorOnly) {
  TempDir t;
  const fs::path scene = t.path() / "scene";
  fs::create_directories(scene);
  auto left = Image<uint8_t>::Create(64, 48);
  auto right = Image<uint8_t>::Create(60, 48);
  ASSERT_TRUE(left.ok() && right.ok());
  ASSERT_TRUE(WritePng((scene / "left.png").string(), left->cview()).ok());
  ASSERT_TRUE(WritePng((scene / "right.png").string(), right->cview()).ok());
  auto r = ParvisProcess({"run", "stereo-cvf", "--input", scene.string(), "--max-disp", "8",
                          "--target-fps", "5", "--sysfs-root", t.path().string(), "--trace",
                          t.File("t.csv")})
               .Run();
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("60x48"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("frames of"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(t.File("t.csv")));
  EXPECT_FALSE(fs::exists(t.File("t.csv.partial")));
}

}  // namespace
}  // namespace parvis
