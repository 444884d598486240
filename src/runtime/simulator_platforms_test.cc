// Tests of the generalisation platform files (data/platforms/, docs/simulator.md): each loads,
// its ground truth is sane (faster and hungrier with frequency, power inside the range its
// description states) and it has the property it was written for.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "parvis/runtime/simulator.h"

namespace parvis::rtm {
namespace {

PlatformModel LoadShipped(const std::string& name) {
  Result<PlatformModel> m =
      LoadPlatformModel(std::string(PARVIS_SOURCE_DIR) + "/data/platforms/" + name + ".json");
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  if (m.ok()) {
    EXPECT_EQ(m->name, name);
  }
  return m.ok() ? *m : PlatformModel{};
}

OperatingPoint At(const PlatformModel& m, int cores, int freq_khz, double time_s = 0) {
  Result<OperatingPoint> p = TruePoint(m, {.cores = cores, .freq_khz = freq_khz}, time_s);
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return p.ok() ? *p : OperatingPoint{};
}

// At time 0: fps and power rise with frequency at every core count; power within [lo_w, hi_w].
void ExpectSaneTruth(const PlatformModel& m, double lo_w, double hi_w) {
  for (int c = 1; c <= m.usable_cores; ++c) {
    double prev_fps = 0, prev_w = 0;
    for (int khz : m.freq_khz) {
      const OperatingPoint p = At(m, c, khz);
      EXPECT_GT(p.fps, prev_fps) << m.name << " " << c << " " << khz;
      EXPECT_GT(p.power_w, prev_w) << m.name << " " << c << " " << khz;
      EXPECT_GE(p.power_w, lo_w) << m.name << " " << c << " " << khz;
      EXPECT_LE(p.power_w, hi_w) << m.name << " " << c << " " << khz;
      prev_fps = p.fps;
      prev_w = p.power_w;
    }
  }
  const OperatingPoint lo = At(m, 1, m.freq_khz.front());
  const OperatingPoint hi = At(m, m.usable_cores, m.freq_khz.back());
  std::printf("%s: %.2f W .. %.2f W, %.3f fps .. %.3f fps, worst-case best %.3f fps\n",
              m.name.c_str(), lo.power_w, hi.power_w, lo.fps, hi.fps, *WorstCaseBestFps(m));
}

double BestFpsOverCores(const PlatformModel& m, int khz, double time_s = 0) {
  double best = 0;
  for (int c = 1; c <= m.usable_cores; ++c) best = std::max(best, At(m, c, khz, time_s).fps);
  return best;
}

TEST(SimShippedPlatforms, Server96ScalesToAboutSixtyCores) {
  const PlatformModel m = LoadShipped("server-96");
  EXPECT_EQ(m.usable_cores, 96);
  ExpectSaneTruth(m, 100, 480);
  const int top = m.freq_khz.back();
  EXPECT_GT(At(m, 48, top).fps / At(m, 1, top).fps, 20);
  EXPECT_LT(At(m, 96, top).fps / At(m, 64, top).fps, 1.15);
}

TEST(SimShippedPlatforms, Embedded6IsNoisyWithLowClocksAndASteepCurve) {
  const PlatformModel m = LoadShipped("embedded-6");
  EXPECT_EQ(m.usable_cores, 6);
  EXPECT_GE(m.freq_khz.size(), 10u);
  EXPECT_LE(m.freq_khz.front(), 150000);
  EXPECT_LE(m.freq_khz.back(), 2100000);
  ASSERT_EQ(m.voltage_coefficients.size(), 3u);
  EXPECT_GT(m.voltage_coefficients[2], 0);  // the quadratic term
  EXPECT_GE(m.noise.latency_sigma, 0.04);
  EXPECT_GE(m.noise.power_sigma, 0.04);
  ExpectSaneTruth(m, 1.5, 13);
}

TEST(SimShippedPlatforms, Hybrid12HasSlowFrugalCoresAndSettlingCosts) {
  const PlatformModel m = LoadShipped("hybrid-12");
  ASSERT_EQ(m.core_types.size(), 2u);
  EXPECT_EQ(m.core_types[0].count, 4);
  EXPECT_EQ(m.core_types[1].count, 8);
  EXPECT_NEAR(m.core_types[1].speed, 0.5, 0.05);
  EXPECT_NEAR(m.core_types[1].power, 1.0 / 3, 0.05);
  EXPECT_GT(m.transition.freq_change_ms, 0);
  EXPECT_GT(m.transition.cores_change_ms, 0);
  ExpectSaneTruth(m, 8, 125);
  const int top = m.freq_khz.back();
  const double fast_core = (At(m, 4, top).fps - At(m, 1, top).fps) / 3;
  const double slow_core = (At(m, 12, top).fps - At(m, 4, top).fps) / 8;
  EXPECT_LT(slow_core, 0.7 * fast_core);
  // The knob space carries the speeds in activation order (the manager's effective cores);
  // a part with alike cores carries none.
  const KnobSpace space = PlatformSpace(m);
  ASSERT_EQ(space.core_capacity.size(), 12u);
  EXPECT_EQ(space.core_capacity[3], m.core_types[0].speed);
  EXPECT_EQ(space.core_capacity[4], m.core_types[1].speed);
  EXPECT_TRUE(PlatformSpace(LoadShipped("desktop-16")).core_capacity.empty());
}

TEST(SimShippedPlatforms, FixedFreq8HasNoFrequencyKnob) {
  const PlatformModel m = LoadShipped("fixed-freq-8");
  ASSERT_EQ(m.freq_khz.size(), 1u);
  EXPECT_TRUE(PlatformSpace(m).freq_khz.empty());
  EXPECT_DOUBLE_EQ(At(m, 8, 0).fps, At(m, 8, m.freq_khz[0]).fps);  // 0 = the only level
  ExpectSaneTruth(m, 5, 15);
  EXPECT_GT(At(m, 8, 0).fps, 3 * At(m, 1, 0).fps);
}

TEST(SimShippedPlatforms, HarderScene16Gets40PercentHarderMidRun) {
  const PlatformModel m = LoadShipped("harder-scene-16");
  ASSERT_EQ(m.events.size(), 1u);
  EXPECT_EQ(*m.events[0].parallel_gcycles_scale, 1.4);
  const double t = m.events[0].time_s;
  EXPECT_GT(t, 0);
  EXPECT_LT(t, 300);  // inside the Figure-9 scenario
  ExpectSaneTruth(m, 15, 150);
  const Knobs k{8, 2400000};
  const double slower = At(m, k.cores, k.freq_khz).fps / At(m, k.cores, k.freq_khz, t).fps;
  EXPECT_GT(slower, 1.2);
  EXPECT_LE(slower, 1.4 + 1e-9);
  EXPECT_NEAR(*WorstCaseBestFps(m), BestFpsOverCores(m, m.freq_khz.back(), t), 1e-12);
}

TEST(SimShippedPlatforms, ThermalCap8LosesItsTopLevelsMidRun) {
  const PlatformModel m = LoadShipped("thermal-cap-8");
  ASSERT_EQ(m.events.size(), 1u);
  const double t = m.events[0].time_s;
  EXPECT_GT(t, 0);
  EXPECT_LT(t, 300);
  const int cap = *m.events[0].max_freq_khz;
  EXPECT_LT(cap, m.freq_khz.back());
  ExpectSaneTruth(m, 2.5, 32);
  EXPECT_DOUBLE_EQ(At(m, 8, m.freq_khz.back(), t).fps, At(m, 8, cap, t).fps);
  EXPECT_DOUBLE_EQ(At(m, 8, m.freq_khz.front(), t).fps, At(m, 8, m.freq_khz.front()).fps);
  EXPECT_NEAR(*WorstCaseBestFps(m), BestFpsOverCores(m, cap), 1e-12);
  EXPECT_LT(*WorstCaseBestFps(m), BestFpsOverCores(m, m.freq_khz.back()));
}

}  // namespace
}  // namespace parvis::rtm
