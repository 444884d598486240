// End-to-end tests of the parvis CLI: exit codes, messages, JSON.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_util.h"

namespace parvis {
namespace {

namespace fs = std::filesystem;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

using RunResult = parvis::testing::CliResult;
RunResult RunCli(const std::string& args) { return parvis::testing::RunParvis(args); }

const std::string kBundled = std::string(PARVIS_SOURCE_DIR) + "/data/middlebury";

// Copies the bundled Tsukuba scene into dir/name so a test can damage one file.
std::string CopyScene(const TempDir& dir, const std::string& name) {
  const fs::path dst = dir.path() / name;
  fs::copy(kBundled + "/tsukuba", dst, fs::copy_options::recursive);
  return dst.string();
}

TEST(Cli, HelpAndVersion) {
  EXPECT_EQ(RunCli("--help").rc, 0);
  RunResult r = RunCli("eval stereo --help");
  EXPECT_EQ(r.rc, 0);
  EXPECT_NE(r.out.find("--method"), std::string::npos);
  EXPECT_EQ(RunCli("--version").rc, 0);
  RunResult info = RunCli("info --json");
  ASSERT_EQ(info.rc, 0) << info.err;
  auto j = nlohmann::ordered_json::parse(info.out);
  EXPECT_TRUE(j["simd_target"].is_string());
  EXPECT_GE(j["cpus"].get<int>(), 1);
  // Each kernel's own dispatch: every one is compiled for every target, so all run the best.
  std::vector<std::string> kernels;
  for (const auto& [name, target] : j["kernel_targets"].items()) {
    kernels.push_back(name);
    EXPECT_EQ(target, j["simd_target"]) << name;
  }
  EXPECT_EQ(kernels, (std::vector<std::string>{"cvf", "ssd", "harris", "homography", "hog"}));
  RunResult text = RunCli("info");
  ASSERT_EQ(text.rc, 0) << text.err;
  const std::string t = j["simd_target"].get<std::string>();
  EXPECT_NE(text.out.find("kernel targets: cvf " + t + ", ssd " + t + ", harris " + t +
                          ", homography " + t + ", hog " + t),
            std::string::npos)
      << text.out;
}

TEST(Cli, BadUsageExitsTwo) {
  EXPECT_EQ(RunCli("").rc, 2);
  EXPECT_EQ(RunCli("no-such-command").rc, 2);
  EXPECT_EQ(RunCli("eval").rc, 2);
  EXPECT_EQ(RunCli("eval stereo").rc, 2);  // DIR is required
  EXPECT_EQ(RunCli("eval stereo " + kBundled + " --no-such-flag").rc, 2);
  RunResult r = RunCli("eval stereo " + kBundled + " --threads -1");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--threads"), std::string::npos) << r.err;
  r = RunCli("eval stereo " + kBundled + " --threads x");
  EXPECT_EQ(r.rc, 2);
  r = RunCli("eval stereo " + kBundled + " --method nope");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--method"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("nope"), std::string::npos) << r.err;
  // An unsigned seed: CLI11 alone would wrap -1 into 2^64 - 1.
  r = RunCli("rtm simulate --scenario paper-fig9 --seed -1");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--seed: must be an integer in [0, 2^64), got -1"), std::string::npos)
      << r.err;
}

// The Figure 9 reproduction prints every key the docs list, and seed 1 on the built-in Xeon Phi
// meets the paper's power, tracking and training figures (timings are not asserted: machines
// are noisy).
TEST(Cli, RtmSimulateJsonHasEveryKeyAndMeetsThePaperOnSeedOne) {
  RunResult r = RunCli("rtm simulate --scenario paper-fig9 --seed 1 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"power_saving_percent",
                          "energy_saving_percent",
                          "energy_efficiency_gain_percent",
                          "oracle_power_saving_percent",
                          "oracle_energy_saving_percent",
                          "tracking_error_percent",
                          "tracking_error_excl_overshoot_percent",
                          "train_frames",
                          "model_error_perf_percent",
                          "model_error_power_percent",
                          "held_out_points",
                          "learn_us",
                          "adapt_us",
                          "adapt_us_median",
                          "adapt_us_max",
                          "adaptations",
                          "learnings",
                          "probes",
                          "settle_ms",
                          "policies",
                          "dvfs_ideal_power_saving_percent",
                          "dvfs_ideal_energy_saving_percent",
                          "oracle_dvfs_ideal_power_saving_percent",
                          "oracle_dvfs_ideal_energy_saving_percent",
                          "vs_oracle_power_saving_percent",
                          "vs_oracle_energy_saving_percent",
                          "deadline_quantile",
                          "deadline_miss_percent",
                          "latency_p50_ms",
                          "latency_p95_ms",
                          "latency_p99_ms"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_FALSE(j.contains("mean_mode"));  // only in deadline mode
  EXPECT_GE(j["power_saving_percent"].get<double>(), 27.8);
  EXPECT_GE(j["power_saving_percent"].get<double>(),
            0.9 * j["oracle_power_saving_percent"].get<double>());
  EXPECT_LE(j["tracking_error_percent"].get<double>(), 5.56);
  EXPECT_EQ(j["train_frames"].get<int>(), 12);
  EXPECT_LE(j["model_error_perf_percent"].get<double>(), 5.95);
  EXPECT_LE(j["model_error_power_percent"].get<double>(), 4.25);
  ASSERT_EQ(j["policies"].size(), 6u);
  std::map<std::string, nlohmann::json> by_name;
  for (const auto& p : j["policies"]) {
    for (const char* key : {"latency_p50_ms", "latency_p95_ms", "latency_p99_ms"}) {
      EXPECT_TRUE(p[key].is_number()) << p["policy"] << " " << key;
    }
    EXPECT_LE(p["latency_p50_ms"].get<double>(), p["latency_p95_ms"].get<double>());
    EXPECT_LE(p["latency_p95_ms"].get<double>(), p["latency_p99_ms"].get<double>());
    by_name[p["policy"].get<std::string>()] = p;
  }
  ASSERT_TRUE(by_name.count("dvfs-ideal"));
  // dvfs-ideal is the best DVFS alone can do: never dearer than dvfs-only, never cheaper than
  // the oracle; the manager beats it too.
  const double ideal_w = by_name["dvfs-ideal"]["mean_power_w"].get<double>();
  EXPECT_LE(ideal_w, by_name["dvfs-only"]["mean_power_w"].get<double>());
  EXPECT_GE(ideal_w, by_name["oracle"]["mean_power_w"].get<double>());
  EXPECT_GT(j["dvfs_ideal_power_saving_percent"].get<double>(), 0.0);
  EXPECT_GE(j["oracle_dvfs_ideal_power_saving_percent"].get<double>(),
            j["dvfs_ideal_power_saving_percent"].get<double>() - 2.0);
  // The text report states the same comparisons.
  r = RunCli("rtm simulate --scenario paper-fig9 --seed 1");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("vs dvfs-ideal"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("vs the oracle"), std::string::npos) << r.out;
}

// Deadline mode on seed 1: far fewer late frames than the mean mode, at a power cost the JSON
// states against a mean-mode run of the same scenario.
TEST(Cli, RtmSimulateDeadlineModeMissesFewDeadlinesAndQuotesTheCost) {
  RunResult r = RunCli("rtm simulate --scenario paper-fig9 --seed 1 --deadline-quantile 0.95 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["deadline_quantile"], 0.95);
  ASSERT_TRUE(j.contains("mean_mode"));
  EXPECT_LE(j["deadline_miss_percent"].get<double>(), 10.0);
  EXPECT_LT(j["deadline_miss_percent"].get<double>(),
            j["mean_mode"]["deadline_miss_percent"].get<double>());
  EXPECT_GT(j["deadline_power_cost_percent"].get<double>(), 0.0);
  r = RunCli("rtm simulate --scenario paper-fig9 --seed 1 --deadline-quantile 0.95");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("against the mean mode"), std::string::npos) << r.out;
  r = RunCli("rtm simulate --scenario paper-fig9 --deadline-quantile 0.2");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--deadline-quantile must be 0 (mean mode) or in [0.5, 0.999], got 0.2"),
            std::string::npos)
      << r.err;
}

TEST(Cli, EvalStereoJsonOnBundledScene) {
  RunResult r = RunCli("eval stereo " + kBundled + " --json --threads 1");
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["method"], "cvf");  // the best method available is the default
  ASSERT_EQ(j["scenes"].size(), 1u);
  const auto& s = j["scenes"][0];
  EXPECT_EQ(s["name"], "tsukuba");
  double sum = 0;
  for (const char* key : {"nonocc", "all", "disc"}) {
    ASSERT_TRUE(s[key].is_number()) << key;
    EXPECT_GT(s[key].get<double>(), 0.0);
    EXPECT_LT(s[key].get<double>(), 100.0);
    sum += s[key].get<double>();
  }
  EXPECT_TRUE(s["ms"].is_number());
  EXPECT_DOUBLE_EQ(j["average"].get<double>(), sum / 3);
  // Local stereo is worse near discontinuities than over all non-occluded pixels.
  EXPECT_GT(s["disc"].get<double>(), s["nonocc"].get<double>());
}

TEST(Cli, EvalStereoIsIdenticalForOneTwoAndFourThreads) {
  // Under qemu (scripts/test-aarch64.sh) one run takes 20 s with the emulated SVE target: 1 and
  // 4 threads there (the kernels' own tests compare 1, 2 and 4 workers on every target).
  const std::vector<int> thread_counts = parvis::testing::kUnderEmulation
                                             ? std::vector<int>{1, 4}
                                             : std::vector<int>{1, 2, 4};
  std::vector<nlohmann::json> scenes;
  for (int threads : thread_counts) {
    RunResult r = RunCli("eval stereo " + kBundled + " --json --threads " + std::to_string(threads));
    ASSERT_EQ(r.rc, 0) << r.err;
    auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["threads"], threads);
    auto s = j["scenes"][0];
    s.erase("ms");
    scenes.push_back(s);
  }
  for (size_t i = 1; i < scenes.size(); ++i) {
    EXPECT_EQ(scenes[i], scenes[0]) << thread_counts[i] << " threads";
  }
}

TEST(Cli, HumanReadableTable) {
  RunResult r = RunCli("eval stereo " + kBundled + "/tsukuba --method ref-sad");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("ref-sad"), std::string::npos);
  EXPECT_NE(r.out.find("tsukuba"), std::string::npos);
  EXPECT_NE(r.out.find("average"), std::string::npos);
}

TEST(Cli, MissingCorruptAndTruncatedFilesExitTwoNamingTheFile) {
  TempDir dir;
  RunResult r = RunCli("eval stereo " + dir.File("does-not-exist"));
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("does-not-exist"), std::string::npos) << r.err;

  // Corrupt PNG: right signature, garbage after it.
  const std::string corrupt = CopyScene(dir, "corrupt");
  WriteText(corrupt + "/left.png", std::string("\x89PNG\r\n\x1a\n", 8) + "garbage garbage");
  r = RunCli("eval stereo " + corrupt);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find(corrupt + "/left.png"), std::string::npos) << r.err;

  // Truncated PFM ground truth.
  const std::string trunc = CopyScene(dir, "truncated");
  fs::remove(trunc + "/disp_left.png");
  WriteText(trunc + "/disp_left.pfm", "Pf\n384 288\n-1.0\n" + std::string(1000, '\0'));
  r = RunCli("eval stereo " + trunc);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find(trunc + "/disp_left.pfm"), std::string::npos) << r.err;

  // Missing right image.
  const std::string missing = CopyScene(dir, "missing");
  fs::remove(missing + "/right.png");
  r = RunCli("eval stereo " + missing);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find(missing + "/right.png"), std::string::npos) << r.err;

  // Bad meta.json.
  const std::string meta = CopyScene(dir, "meta");
  WriteText(meta + "/meta.json", R"({"max_disp": -3})");
  r = RunCli("eval stereo " + meta);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("meta.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("max_disp"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace parvis
