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
    const auto& s = f["oracle_fraction"];
    EXPECT_LE(s["min"].get<double>(), s["median"].get<double>());
    EXPECT_LE(s["median"].get<double>(), s["max"].get<double>());
    EXPECT_TRUE(f.contains("oracle_power_saving_percent"));
    for (const char* key : {"share_oracle_fraction_ge_0_9", "share_oracle_fraction_ge_0_8"}) {
      EXPECT_GE(f[key].get<double>(), 0);
      EXPECT_LE(f[key].get<double>(), 1);
    }
    EXPECT_GE(f["share_oracle_fraction_ge_0_8"].get<double>(),
              f["share_oracle_fraction_ge_0_9"].get<double>());
    EXPECT_GE(f["deadline_miss_percent"]["min"].get<double>(), 0);
    EXPECT_GE(f["tracking_error_excl_overshoot_percent"]["min"].get<double>(), 0);
  }
  EXPECT_EQ(j["overall"]["runs"], 4);
  // Seed 1 on xeon-phi is `rtm simulate`'s run: the same saving.
  auto sim = parvis::testing::RunParvis("rtm simulate --platform " + kPlatforms +
                                        "xeon-phi.json --seed 1 --json");
  ASSERT_EQ(sim.rc, 0) << sim.err;
  auto js = nlohmann::json::parse(sim.out);
  EXPECT_DOUBLE_EQ(j["files"][0]["seeds"][0]["power_saving_percent"].get<double>(),
                   js["power_saving_percent"].get<double>());
  EXPECT_DOUBLE_EQ(j["files"][0]["seeds"][0]["oracle_power_saving_percent"].get<double>(),
                   js["oracle_power_saving_percent"].get<double>());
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

}  // namespace
}  // namespace parvis
