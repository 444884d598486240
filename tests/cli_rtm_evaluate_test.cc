// End-to-end tests of `parvis rtm evaluate`: the table and the JSON on two shipped platform
// files over a small seed range (seconds), and the option errors.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "test_util.h"

namespace parvis {
namespace {

const std::string kPlatforms = std::string(PARVIS_SOURCE_DIR) + "/data/platforms/";

TEST(CliRtmEvaluate, JsonHasEveryFileSeedAndTheOverallSpread) {
  auto r = parvis::testing::RunParvis("rtm evaluate " + kPlatforms + "xeon-phi.json " + kPlatforms +
                                      "harder-scene-16.json --seeds 1-2 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["files"].size(), 2u);
  EXPECT_EQ(j["files"][0]["platform"], "xeon-phi");
  EXPECT_EQ(j["files"][1]["platform"], "harder-scene-16");
  for (const auto& f : j["files"]) {
    EXPECT_EQ(f["runs"], 2);
    ASSERT_EQ(f["seeds"].size(), 2u);
    for (const char* baseline : {"vs_dvfs_ideal", "vs_dvfs_only"}) {
      const auto& b = f[baseline];
      const auto& s = b["oracle_fraction"];
      EXPECT_LE(s["min"].get<double>(), s["median"].get<double>()) << baseline;
      EXPECT_LE(s["median"].get<double>(), s["max"].get<double>()) << baseline;
      EXPECT_TRUE(b.contains("oracle_power_saving_percent"));
      for (const char* key : {"share_oracle_fraction_ge_0_9", "share_oracle_fraction_ge_0_8"}) {
        EXPECT_GE(b[key].get<double>(), 0);
        EXPECT_LE(b[key].get<double>(), 1);
      }
      EXPECT_GE(b["share_oracle_fraction_ge_0_8"].get<double>(),
                b["share_oracle_fraction_ge_0_9"].get<double>());
    }
    EXPECT_GE(f["deadline_miss_percent"]["min"].get<double>(), 0);
    EXPECT_GE(f["tracking_error_excl_overshoot_percent"]["min"].get<double>(), 0);
    EXPECT_TRUE(f["deadline_power_cost_percent"].is_null());  // mean mode: no second run
  }
  // xeon-phi has no events, harder-scene-16 one (the scene 40 % harder at 150 s).
  EXPECT_TRUE(j["files"][0]["recovery_s"].is_null());
  EXPECT_EQ(j["files"][0]["seeds"][0]["recoveries"].size(), 0u);
  ASSERT_EQ(j["files"][1]["seeds"][0]["recoveries"].size(), 1u);
  const auto& rec = j["files"][1]["seeds"][0]["recoveries"][0];
  EXPECT_GE(rec["seconds"].get<double>(), 0);
  EXPECT_LE(rec["seconds"].get<double>(), 150);
  EXPECT_EQ(j["overall"]["runs"], 4);
  // Seed 1 on xeon-phi is `rtm simulate`'s run: the same saving.
  auto sim = parvis::testing::RunParvis("rtm simulate --platform " + kPlatforms +
                                        "xeon-phi.json --seed 1 --json");
  ASSERT_EQ(sim.rc, 0) << sim.err;
  auto js = nlohmann::json::parse(sim.out);
  const auto& seed1 = j["files"][0]["seeds"][0];
  EXPECT_DOUBLE_EQ(seed1["power_saving_vs_dvfs_only_percent"].get<double>(),
                   js["power_saving_percent"].get<double>());
  EXPECT_DOUBLE_EQ(seed1["oracle_power_saving_vs_dvfs_only_percent"].get<double>(),
                   js["oracle_power_saving_percent"].get<double>());
}

// The bars read "the manager's saving >= share x the oracle's", P_B - P_rtm >= share (P_B -
// P_oracle): where the oracle saves something that is fraction >= share; where it saves nothing
// (embedded-6 seeds 8 and 9 against dvfs-ideal: the best all-core level is the optimum, and the
// oracle's measured power comes out a little above it) the fraction is undefined but the bar is
// not, and the share counts it as the inequality says.
TEST(CliRtmEvaluate, SharesCountTheBarAsAnInequalityAlsoWithoutOracleSaving) {
  auto r = parvis::testing::RunParvis("rtm evaluate " + kPlatforms +
                                      "embedded-6.json --seeds 4-9 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto& f = j["files"][0];
  for (const std::string baseline : {"vs_dvfs_ideal", "vs_dvfs_only"}) {
    int undefined = 0;
    double met_090 = 0, met_080 = 0;
    for (const auto& seed : f["seeds"]) {
      const double saving = seed["power_saving_" + baseline + "_percent"].get<double>();
      const double oracle = seed["oracle_power_saving_" + baseline + "_percent"].get<double>();
      const bool m090 = seed["meets_0_9_" + baseline].get<bool>();
      const bool m080 = seed["meets_0_8_" + baseline].get<bool>();
      EXPECT_EQ(m090, saving >= 0.9 * oracle - 1e-9) << baseline << " seed " << seed["seed"];
      EXPECT_EQ(m080, saving >= 0.8 * oracle - 1e-9) << baseline << " seed " << seed["seed"];
      const auto& fraction = seed["oracle_fraction_" + baseline];
      if (fraction.is_null()) {
        ++undefined;
        EXPECT_LE(oracle, 0) << baseline << " seed " << seed["seed"];
      } else {
        EXPECT_EQ(m090, fraction.get<double>() >= 0.9) << baseline << " seed " << seed["seed"];
      }
      met_090 += m090, met_080 += m080;
    }
    const auto& b = f[baseline];
    EXPECT_EQ(b["runs_without_oracle_saving"].get<int>(), undefined) << baseline;
    EXPECT_DOUBLE_EQ(b["share_oracle_fraction_ge_0_9"].get<double>(), met_090 / 6) << baseline;
    EXPECT_DOUBLE_EQ(b["share_oracle_fraction_ge_0_8"].get<double>(), met_080 / 6) << baseline;
  }
  EXPECT_EQ(f["vs_dvfs_ideal"]["runs_without_oracle_saving"].get<int>(), 2);
}

TEST(CliRtmEvaluate, DeadlineModeReportsTheMeanModeAndThePowerCost) {
  auto r = parvis::testing::RunParvis("rtm evaluate " + kPlatforms +
                                      "desktop-16.json --seeds 4 --deadline-quantile 0.95 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_DOUBLE_EQ(j["deadline_quantile"].get<double>(), 0.95);
  const auto& seed = j["files"][0]["seeds"][0];
  // The same seed in `rtm simulate`: the deadline mode's misses and its cost over the mean mode.
  auto sim = parvis::testing::RunParvis("rtm simulate --platform " + kPlatforms +
                                        "desktop-16.json --seed 4 --deadline-quantile 0.95 --json");
  ASSERT_EQ(sim.rc, 0) << sim.err;
  auto js = nlohmann::json::parse(sim.out);
  EXPECT_DOUBLE_EQ(seed["deadline_miss_percent"].get<double>(),
                   js["deadline_miss_percent"].get<double>());
  EXPECT_DOUBLE_EQ(seed["deadline_power_cost_percent"].get<double>(),
                   js["deadline_power_cost_percent"].get<double>());
  EXPECT_LT(seed["deadline_miss_percent"].get<double>(),
            seed["mean_mode_deadline_miss_percent"].get<double>());
  auto bad = parvis::testing::RunParvis("rtm evaluate " + kPlatforms +
                                        "desktop-16.json --deadline-quantile 0.3");
  EXPECT_EQ(bad.rc, 2);
  EXPECT_NE(bad.err.find("--deadline-quantile must be 0 (mean mode) or in [0.5, 0.999], got 0.3"),
            std::string::npos)
      << bad.err;
}

TEST(CliRtmEvaluate, TablePrintsOneRowPerFileAndAnOverallRow) {
  auto r = parvis::testing::RunParvis("rtm evaluate " + kPlatforms + "fixed-freq-8.json --seeds 3");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("| fixed-freq-8 | 1 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| all | 1 |"), std::string::npos) << r.out;
}

TEST(CliRtmEvaluate, ErrorsNameTheOptionAndTheValue) {
  const std::string file = kPlatforms + "xeon-phi.json";
  for (const auto& [seeds, text] :
       {std::pair<std::string, std::string>{"5-2", "A <= B, got \"5-2\""},
        {"x", "got \"x\""},
        {"1-", "got \"1-\""},
        {"1-5000", "at most 1000 seeds"}}) {
    auto r = parvis::testing::RunParvis("rtm evaluate " + file + " --seeds " + seeds);
    EXPECT_EQ(r.rc, 2) << seeds;
    EXPECT_NE(r.err.find("--seeds: must be"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(text), std::string::npos) << r.err;
  }
  auto r = parvis::testing::RunParvis("rtm evaluate /nonexistent/p.json");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("/nonexistent/p.json"), std::string::npos) << r.err;
  EXPECT_EQ(parvis::testing::RunParvis("rtm evaluate").rc, 2);
}

// hybrid-12 charges 20 ms per core-count change and 5 ms per frequency change: the manager's
// settling estimate for a change of both (ManagerStats::settle_ms, `rtm simulate --json`)
// finds the 25 ms there and none on xeon-phi, whose file has none. The estimate is a median of
// first-frame-minus-steady differences on 2.5 % frame noise: seeds 1-8 give
// 20-31 ms, hence 25 ms +- 50 %.
TEST(CliRtmEvaluate, SimulateReportsTheSettlingEstimate) {
  auto hybrid = parvis::testing::RunParvis("rtm simulate --platform " + kPlatforms +
                                           "hybrid-12.json --seed 1 --json");
  ASSERT_EQ(hybrid.rc, 0) << hybrid.err;
  const double settle = nlohmann::json::parse(hybrid.out)["settle_ms"].get<double>();
  EXPECT_GT(settle, 12.5);
  EXPECT_LT(settle, 37.5);
  auto phi = parvis::testing::RunParvis("rtm simulate --platform " + kPlatforms +
                                        "xeon-phi.json --seed 1 --json");
  ASSERT_EQ(phi.rc, 0) << phi.err;
  EXPECT_EQ(nlohmann::json::parse(phi.out)["settle_ms"].get<double>(), 0.0);
}

}  // namespace
}  // namespace parvis
