#include "parvis/runtime/policy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "parvis/runtime/model.h"

namespace parvis::rtm {
namespace {

const KnobSpace kSpace{.max_cores = 8, .freq_khz = {800000, 1600000, 2400000}};

std::string CreateError(const KnobSpace& space, PolicyOptions o) {
  auto p = Policy::Create(space, std::move(o));
  EXPECT_FALSE(p.ok());
  if (p.ok()) return "";
  EXPECT_EQ(p.status().code(), StatusCode::kInvalidArgument);
  return p.status().message();
}

TEST(Policy, NamesRoundTripAndUnknownNamesListTheKnownOnes) {
  for (PolicyKind k : {PolicyKind::kManager, PolicyKind::kDvfsOnly, PolicyKind::kPerformance,
                       PolicyKind::kPowersave, PolicyKind::kFixed, PolicyKind::kOracle,
                       PolicyKind::kDvfsIdeal}) {
    auto back = ParsePolicyKind(PolicyKindName(k));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, k);
  }
  auto bad = ParsePolicyKind("ondemand");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("\"ondemand\""), std::string::npos);
  EXPECT_NE(bad.status().message().find("dvfs-only"), std::string::npos);
  EXPECT_NE(bad.status().message().find("dvfs-ideal"), std::string::npos);
  EXPECT_STREQ(PolicyKindName(PolicyKind::kDvfsIdeal), "dvfs-ideal");
}

TEST(Policy, BadOptionsAreErrorsNamingTheOptionNotClamped) {
  EXPECT_NE(CreateError({.max_cores = 0}, {}).find("cores"), std::string::npos);
  EXPECT_NE(CreateError(kSpace, {.manager = {.relearn_frames = 0}}).find("relearn_frames"),
            std::string::npos);
  EXPECT_NE(CreateError(kSpace, {.manager = {.hysteresis = NAN}}).find("hysteresis"),
            std::string::npos);
  EXPECT_NE(CreateError(kSpace, {.headroom_percent = 101}).find("--headroom"), std::string::npos);
  EXPECT_NE(CreateError(kSpace, {.kind = PolicyKind::kDvfsOnly, .power_cap_w = 10.0})
                .find("--power-cap"),
            std::string::npos);
  EXPECT_NE(CreateError(kSpace, {.power_cap_w = -1.0}).find("--power-cap"), std::string::npos);
  EXPECT_NE(CreateError(kSpace, {.kind = PolicyKind::kFixed, .fixed = {9, 0}}).find("cores"),
            std::string::npos);
  EXPECT_NE(CreateError(kSpace, {.kind = PolicyKind::kFixed, .fixed = {1, 1000000}})
                .find("not offered"),
            std::string::npos);
  EXPECT_NE(CreateError({.max_cores = 2}, {.kind = PolicyKind::kFixed, .fixed = {1, 800000}})
                .find("has none"),
            std::string::npos);
  EXPECT_NE(CreateError(kSpace, {.kind = PolicyKind::kPerformance, .fixed = {2, 0}})
                .find("only for --policy fixed"),
            std::string::npos);
  EXPECT_NE(CreateError(kSpace, {.kind = PolicyKind::kOracle}).find("truth"), std::string::npos);
  const std::string ideal = CreateError(kSpace, {.kind = PolicyKind::kDvfsIdeal});
  EXPECT_NE(ideal.find("dvfs-ideal"), std::string::npos) << ideal;
  EXPECT_NE(ideal.find("truth"), std::string::npos) << ideal;
}

TEST(Policy, BaselinesGiveTheirKnobs) {
  auto perf = Policy::Create(kSpace, {.kind = PolicyKind::kPerformance});
  auto save = Policy::Create(kSpace, {.kind = PolicyKind::kPowersave});
  auto fixed = Policy::Create(kSpace, {.kind = PolicyKind::kFixed, .fixed = {3, 1600000}});
  auto all = Policy::Create(kSpace, {.kind = PolicyKind::kFixed});
  ASSERT_TRUE(perf.ok() && save.ok() && fixed.ok() && all.ok());
  EXPECT_EQ((*perf)->Next(), (Knobs{8, 2400000}));
  EXPECT_EQ((*save)->Next(), (Knobs{8, 800000}));
  EXPECT_EQ((*fixed)->Next(), (Knobs{3, 1600000}));
  EXPECT_EQ((*all)->Next(), (Knobs{8, 2400000}));
  EXPECT_FALSE((*perf)->training());
  EXPECT_EQ((*perf)->manager(), nullptr);
}

TEST(Policy, DvfsOnlyStartsFastStepsDownOnSlackAndUpOnASlowFrame) {
  auto p = Policy::Create(kSpace, {.kind = PolicyKind::kDvfsOnly});
  ASSERT_TRUE(p.ok());
  ASSERT_TRUE((*p)->SetTarget(10).ok());
  EXPECT_EQ((*p)->Next().freq_khz, 2400000);
  // 30 fps at 2.4 GHz: 1.6 GHz would give about 20 >= 10.5, so one level down.
  ASSERT_TRUE((*p)->Observe((*p)->Next(), {.latency_ms = 1000.0 / 30}).ok());
  EXPECT_EQ((*p)->Next().freq_khz, 1600000);
  // 12 fps at 1.6 GHz: 0.8 GHz would give 6 < 10.5: stay.
  ASSERT_TRUE((*p)->Observe((*p)->Next(), {.latency_ms = 1000.0 / 12}).ok());
  EXPECT_EQ((*p)->Next().freq_khz, 1600000);
  // 9 fps < 10: one level up; never past the top.
  ASSERT_TRUE((*p)->Observe((*p)->Next(), {.latency_ms = 1000.0 / 9}).ok());
  EXPECT_EQ((*p)->Next().freq_khz, 2400000);
  ASSERT_TRUE((*p)->Observe((*p)->Next(), {.latency_ms = 1000.0 / 9}).ok());
  EXPECT_EQ((*p)->Next(), (Knobs{8, 2400000}));
}

TEST(Policy, OracleTakesTheCheapestTruePointMeetingTheTarget) {
  // fps = c * f_GHz, power = c * f^2: for 4 fps the cheapest is few cores at a low clock.
  TruthFn truth = [](const Knobs& k) -> Result<TruePerf> {
    const double f = k.freq_khz / 1e6;
    return TruePerf{k.cores * f, k.cores * f * f};
  };
  auto p = Policy::Create(kSpace, {.kind = PolicyKind::kOracle, .truth = truth});
  ASSERT_TRUE(p.ok());
  ASSERT_TRUE((*p)->SetTarget(4).ok());
  EXPECT_EQ((*p)->Next(), (Knobs{5, 800000}));  // 4.0 fps at 3.2 W
  ASSERT_TRUE((*p)->SetTarget(1000).ok());      // unreachable: the fastest
  EXPECT_EQ((*p)->Next(), (Knobs{8, 2400000}));
  EXPECT_FALSE((*p)->SetTarget(0).ok());
  EXPECT_FALSE((*p)->SetTarget(NAN).ok());
}

TEST(Policy, DvfsIdealTakesAllCoresAtTheLowestTrueLevelMeetingTheTarget) {
  // fps = c * f_GHz as above; power favours few cores, but dvfs-ideal moves the frequency only.
  TruthFn truth = [](const Knobs& k) -> Result<TruePerf> {
    const double f = k.freq_khz / 1e6;
    return TruePerf{k.cores * f, k.cores * f * f};
  };
  auto p = Policy::Create(kSpace, {.kind = PolicyKind::kDvfsIdeal, .truth = truth});
  ASSERT_TRUE(p.ok());
  EXPECT_FALSE((*p)->training());
  ASSERT_TRUE((*p)->SetTarget(4).ok());          // 8 cores at 0.8 GHz: 6.4 fps >= 4
  EXPECT_EQ((*p)->Next(), (Knobs{8, 800000}));
  ASSERT_TRUE((*p)->SetTarget(12.8).ok());       // exactly 8 x 1.6: met, not the top
  EXPECT_EQ((*p)->Next(), (Knobs{8, 1600000}));
  ASSERT_TRUE((*p)->SetTarget(13).ok());
  EXPECT_EQ((*p)->Next(), (Knobs{8, 2400000}));
  ASSERT_TRUE((*p)->SetTarget(1000).ok());       // unreachable: the highest level
  EXPECT_EQ((*p)->Next(), (Knobs{8, 2400000}));
  ASSERT_TRUE((*p)->SetTarget(4).ok());          // back again (cached)
  EXPECT_EQ((*p)->Next(), (Knobs{8, 800000}));
  // What a frame measured changes nothing: the choice is the truth's.
  ASSERT_TRUE((*p)->Observe((*p)->Next(), {.latency_ms = 1000.0}).ok());
  EXPECT_EQ((*p)->Next(), (Knobs{8, 800000}));
  EXPECT_FALSE((*p)->SetTarget(0).ok());
  // A truth that fails fails SetTarget.
  auto broken = Policy::Create(kSpace, {.kind = PolicyKind::kDvfsIdeal,
                                        .truth = [](const Knobs&) -> Result<TruePerf> {
                                          return InvalidArgumentError("no truth here");
                                        }});
  ASSERT_TRUE(broken.ok());
  EXPECT_NE((*broken)->SetTarget(1).message().find("no truth here"), std::string::npos);
}

TEST(Policy, ManagerTrainsFirstOnItsPlan) {
  auto p = Policy::Create(kSpace, {.kind = PolicyKind::kManager, .headroom_percent = 10});
  ASSERT_TRUE(p.ok());
  ASSERT_TRUE((*p)->SetTarget(5).ok());
  EXPECT_TRUE((*p)->training());
  ASSERT_NE((*p)->manager(), nullptr);
  EXPECT_EQ((*p)->Next(), TrainingPlan(kSpace).front());
}

}  // namespace
}  // namespace parvis::rtm
