#include "parvis/runtime/model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <tuple>
#include <vector>

namespace parvis::rtm {
namespace {

KnobSpace PhiLikeSpace() {
  KnobSpace s;
  s.max_cores = 60;
  for (int i = 0; i < 10; ++i) {
    const int khz = 619000 + i * (1238000 - 619000) / 9;
    s.freq_khz.push_back(khz);
    s.volt.push_back(0.93 + 0.11 * khz / 1e6);
  }
  return s;
}

// Exact Table III models with known coefficients.
double TrueLatencyMs(const Knobs& k) {
  const double f = k.freq_khz / 1e6, c = k.cores;
  return 80.0 + 300.0 / f + 50000.0 / (f * c) + 2.0 * c;
}
double TruePowerW(const Knobs& k, double v) {
  const double f = k.freq_khz / 1e6, c = k.cores;
  return v * (2.0 + 6.0 * v + 0.35 * v * f * c);
}

std::vector<TrainingSample> Samples(const KnobSpace& s, const std::vector<Knobs>& plan) {
  std::vector<TrainingSample> out;
  for (const Knobs& k : plan) {
    const double v = VoltAt(s, k.freq_khz);
    out.push_back({k, v, TrueLatencyMs(k), TruePowerW(k, v)});
  }
  return out;
}

// The Table III models fitted exactly on the training plan of the Xeon-Phi-like space.
struct PlanModels {
  KnobSpace s = PhiLikeSpace();
  std::vector<TrainingSample> samples = Samples(s, TrainingPlan(s));
  Result<PerformanceModel> perf = PerformanceModel::Fit(samples, s);
  Result<PowerModel> power = PowerModel::Fit(samples, s);
  std::tuple<const KnobSpace&, const Result<PerformanceModel>&, const Result<PowerModel>&> Refs()
      const {
    return {s, perf, power};
  }
};

TEST(RtmTrainingPlan, FourCoresByThreeFrequenciesSpreadOverTheSpace) {
  const KnobSpace s = PhiLikeSpace();
  const std::vector<Knobs> plan = TrainingPlan(s);
  ASSERT_EQ(plan.size(), 12u);
  std::vector<int> cores, freqs;
  for (const Knobs& k : plan) {
    if (std::find(cores.begin(), cores.end(), k.cores) == cores.end()) cores.push_back(k.cores);
    if (std::find(freqs.begin(), freqs.end(), k.freq_khz) == freqs.end()) freqs.push_back(k.freq_khz);
  }
  EXPECT_EQ(cores, (std::vector<int>{4, 10, 24, 60}));  // geometric from 60/16 to 60
  EXPECT_EQ(freqs, (std::vector<int>{s.freq_khz[0], s.freq_khz[5], s.freq_khz[9]}));
}

TEST(RtmTrainingPlan, SmallSpacesAndNoFrequencyKnob) {
  KnobSpace three{.max_cores = 3, .freq_khz = {1000000, 2000000}};
  std::vector<Knobs> plan = TrainingPlan(three);
  EXPECT_EQ(plan.size(), 6u);  // 3 core counts x 2 levels
  KnobSpace cores_only{.max_cores = 16};
  plan = TrainingPlan(cores_only);
  ASSERT_EQ(plan.size(), 4u);
  for (const Knobs& k : plan) EXPECT_EQ(k.freq_khz, 0);
  EXPECT_EQ(plan.front().cores, 1);
  EXPECT_EQ(plan.back().cores, 16);
  KnobSpace one{.max_cores = 1};
  EXPECT_EQ(TrainingPlan(one).size(), 1u);
}

TEST(RtmModels, RecoverExactCoefficientsAndPredictEveryPoint) {
  const KnobSpace s = PhiLikeSpace();
  const auto samples = Samples(s, TrainingPlan(s));
  auto perf = PerformanceModel::Fit(samples, s);
  auto power = PowerModel::Fit(samples, s);
  ASSERT_TRUE(perf.ok()) << perf.status().ToString();
  ASSERT_TRUE(power.ok()) << power.status().ToString();
  EXPECT_NEAR(perf->coefficients()[0], 80.0, 1e-6);
  EXPECT_NEAR(perf->coefficients()[1], 300.0, 1e-6);
  EXPECT_NEAR(perf->coefficients()[2], 50000.0, 1e-5);
  EXPECT_NEAR(perf->coefficients()[3], 2.0, 1e-9);
  EXPECT_NEAR(power->coefficients()[0], 2.0, 1e-6);
  EXPECT_NEAR(power->coefficients()[1], 6.0, 1e-6);
  EXPECT_NEAR(power->coefficients()[2], 0.35, 1e-9);
  for (int f : s.freq_khz) {
    for (int c = 1; c <= s.max_cores; c += 7) {
      const Knobs k{.cores = c, .freq_khz = f};
      EXPECT_NEAR(perf->LatencyMs(k), TrueLatencyMs(k), 1e-6);
      EXPECT_NEAR(perf->Fps(k), 1000.0 / TrueLatencyMs(k), 1e-9);
      EXPECT_NEAR(power->PowerW(k, VoltAt(s, f)), TruePowerW(k, VoltAt(s, f)), 1e-6);
    }
  }
}

// 4 big cores then 4 little ones at 0.4 of their throughput (big.LITTLE): with core_capacity
// the model counts effective cores S(c) in the parallel term and recovers the coefficients;
// the alike model is 5-7 % optimistic at 5-7 cores on the same samples. Alike capacities
// give the plain model, digit for digit.
TEST(RtmModels, CoreCapacityCountsEffectiveCores) {
  KnobSpace s{.max_cores = 8, .freq_khz = {600000, 1000000, 1400000, 2000000}};
  s.core_capacity = {1, 1, 1, 1, 0.4, 0.4, 0.4, 0.4};
  const double sum[] = {1, 2, 3, 4, 4.4, 4.8, 5.2, 5.6};
  auto truth = [&](const Knobs& k) {
    const double f = k.freq_khz / 1e6;
    return 5.0 + 50.0 / f + 6000.0 / (f * sum[k.cores - 1]) + 0.5 * k.cores;
  };
  std::vector<TrainingSample> samples;
  for (const Knobs& k : TrainingPlan(s)) samples.push_back({k, 1.0, truth(k), std::nullopt});
  auto perf = PerformanceModel::Fit(samples, s);
  ASSERT_TRUE(perf.ok()) << perf.status().ToString();
  EXPECT_NEAR(perf->coefficients()[2], 6000.0, 1e-6);
  EXPECT_NEAR(perf->coefficients()[3], 0.5, 1e-9);
  for (int f : s.freq_khz) {
    for (int c = 1; c <= 8; ++c) {
      EXPECT_NEAR(perf->LatencyMs({c, f}), truth({c, f}), 1e-6) << c << " cores, " << f;
    }
  }
  EXPECT_DOUBLE_EQ(perf->EffectiveCores(5), 4.4);
  EXPECT_DOUBLE_EQ(perf->EffectiveCores(4.5), 4.2);  // between whole counts, linearly
  KnobSpace alike_space = s;
  alike_space.core_capacity.clear();
  auto alike = PerformanceModel::Fit(samples, alike_space);
  ASSERT_TRUE(alike.ok());
  EXPECT_GT(alike->Fps({6, 1000000}), 1.04 * 1000.0 / truth({6, 1000000}));
  EXPECT_DOUBLE_EQ(alike->EffectiveCores(6), 6.0);
  // Capacities all 2: a scale the parallel coefficient absorbs, the plain model exactly.
  KnobSpace twos = alike_space;
  twos.core_capacity.assign(8, 2.0);
  auto scaled = PerformanceModel::Fit(samples, twos);
  ASSERT_TRUE(scaled.ok());
  EXPECT_EQ(scaled->coefficients(), alike->coefficients());
  // The rule: empty or max_cores values, each finite in (0, 1e6].
  KnobSpace bad = s;
  bad.core_capacity.pop_back();
  auto r = PerformanceModel::Fit(samples, bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("core_capacity must be empty or have max_cores (8) values, "
                                      "got 7"),
            std::string::npos)
      << r.status().message();
  bad = s;
  bad.core_capacity[5] = 0;
  r = PerformanceModel::Fit(samples, bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("core_capacity[5] must be finite and in (0, 1e6], got 0"),
            std::string::npos)
      << r.status().message();
}

TEST(RtmModels, WithoutFrequencyKnobTheFrequencyTermsCollapse) {
  const KnobSpace s{.max_cores = 16};
  std::vector<TrainingSample> samples;
  for (const Knobs& k : TrainingPlan(s)) {
    const double c = k.cores;
    samples.push_back({k, 1.0, 10.0 + 200.0 / c + 0.5 * c, 5.0 + 3.0 * c});
  }
  auto perf = PerformanceModel::Fit(samples, s);
  auto power = PowerModel::Fit(samples, s);
  ASSERT_TRUE(perf.ok() && power.ok());
  EXPECT_NEAR(perf->LatencyMs({.cores = 7}), 10.0 + 200.0 / 7 + 3.5, 1e-9);
  EXPECT_NEAR(power->PowerW({.cores = 7}, 1.0), 26.0, 1e-9);
}

TEST(RtmModels, TwoCoresWithoutFrequencyKnobDropTheContentionTerm) {
  KnobSpace s;
  s.max_cores = 2;
  std::vector<TrainingSample> samples;
  for (const Knobs& k : TrainingPlan(s)) samples.push_back({k, 1.0, 20.0 + 60.0 / k.cores, 5.0 + 2.0 * k.cores});
  ASSERT_EQ(samples.size(), 2u);
  auto perf = PerformanceModel::Fit(samples, s);
  ASSERT_TRUE(perf.ok()) << perf.status().ToString();
  EXPECT_NEAR(perf->LatencyMs({1, 0}), 80.0, 1e-9);
  EXPECT_NEAR(perf->LatencyMs({2, 0}), 50.0, 1e-9);
  EXPECT_EQ(perf->coefficients()[3], 0.0);
  auto power = PowerModel::Fit(samples, s);
  ASSERT_TRUE(power.ok());
  EXPECT_NEAR(power->PowerW({2, 0}, 1.0), 9.0, 1e-9);
}

TEST(RtmModels, UnknownVoltagesFitCurrentWithoutTheVoltageTerm) {
  // cpufreq gives frequencies but no voltages: VoltAt is 1 everywhere, so i = b0 + b2 f c.
  KnobSpace s;
  s.max_cores = 8;
  s.freq_khz = {800000, 1600000, 2400000, 3200000};
  std::vector<TrainingSample> samples;
  for (const Knobs& k : TrainingPlan(s)) {
    samples.push_back({k, VoltAt(s, k.freq_khz), TrueLatencyMs(k), 3.0 + 0.5 * k.freq_khz / 1e6 * k.cores});
  }
  auto power = PowerModel::Fit(samples, s);
  ASSERT_TRUE(power.ok()) << power.status().ToString();
  EXPECT_NEAR(power->PowerW({5, 2400000}, 1.0), 3.0 + 0.5 * 2.4 * 5, 1e-9);
  EXPECT_EQ(power->coefficients()[1], 0.0);
}

TEST(RtmModels, BadSamples) {
  const KnobSpace s = PhiLikeSpace();
  auto samples = Samples(s, TrainingPlan(s));
  // Too few points.
  std::vector<TrainingSample> three(samples.begin(), samples.begin() + 3);
  auto r = PerformanceModel::Fit(three, s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("at least 4"), std::string::npos) << r.status().message();
  // Rank deficient: one core count only.
  std::vector<TrainingSample> one_core;
  for (int f : s.freq_khz) {
    const Knobs k{.cores = 8, .freq_khz = f};
    one_core.push_back({k, VoltAt(s, f), TrueLatencyMs(k), TruePowerW(k, VoltAt(s, f))});
  }
  r = PerformanceModel::Fit(one_core, s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("coefficients"), std::string::npos);
  // Bad latency, bad cores, missing power.
  auto bad = samples;
  bad[2].latency_ms = 0;
  EXPECT_NE(PerformanceModel::Fit(bad, s).status().message().find("latency_ms"), std::string::npos);
  bad = samples;
  bad[0].latency_ms = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(PerformanceModel::Fit(bad, s).ok());
  bad = samples;
  bad[1].knobs.cores = 61;
  EXPECT_NE(PerformanceModel::Fit(bad, s).status().message().find("got 61"), std::string::npos);
  bad = samples;
  bad[4].power_w.reset();
  EXPECT_NE(PowerModel::Fit(bad, s).status().message().find("power_w"), std::string::npos);
}

TEST(RtmOptimize, ExactIsTheTrueMinimumOverTheGrid) {
  const PlanModels m;
  ASSERT_TRUE(m.perf.ok() && m.power.ok());
  const auto& [s, perf, power] = m.Refs();
  for (double target : {0.1, 0.3, 0.5, 0.8}) {
    auto c = OptimizeExact(s, *perf, &*power, {.target_fps = target});
    ASSERT_TRUE(c.ok());
    ASSERT_TRUE(c->feasible) << target;
    EXPECT_GE(c->fps, target);
    // Brute force on the true model.
    double best = std::numeric_limits<double>::infinity();
    for (int f : s.freq_khz)
      for (int n = 1; n <= s.max_cores; ++n) {
        const Knobs k{.cores = n, .freq_khz = f};
        if (1000.0 / TrueLatencyMs(k) >= target) best = std::min(best, TruePowerW(k, VoltAt(s, f)));
      }
    EXPECT_NEAR(*c->power_w, best, 1e-6) << target;
    // Algorithm 2 finds a feasible point, never cheaper than the exact optimum.
    auto g = OptimizeGradient(s, *perf, &*power, {.target_fps = target});
    ASSERT_TRUE(g.ok());
    EXPECT_TRUE(g->feasible);
    EXPECT_GE(g->fps, target);
    EXPECT_GE(*g->power_w, *c->power_w - 1e-9);
  }
}

TEST(RtmOptimize, InfeasibleGivesTheFastestAndCapsAreRespected) {
  const PlanModels m;
  ASSERT_TRUE(m.perf.ok() && m.power.ok());
  const auto& [s, perf, power] = m.Refs();
  auto c = OptimizeExact(s, *perf, &*power, {.target_fps = 1000});
  ASSERT_TRUE(c.ok());
  EXPECT_FALSE(c->feasible);
  double fastest = 0;
  for (int f : s.freq_khz)
    for (int n = 1; n <= s.max_cores; ++n) fastest = std::max(fastest, perf->Fps({n, f}));
  EXPECT_DOUBLE_EQ(c->fps, fastest);
  // A cap below what the target needs: infeasible as well.
  auto capped = OptimizeExact(s, *perf, &*power, {.target_fps = 0.8, .power_cap_w = 5.0});
  ASSERT_TRUE(capped.ok());
  EXPECT_FALSE(capped->feasible);
  // A generous cap changes nothing.
  auto free = OptimizeExact(s, *perf, &*power, {.target_fps = 0.5});
  auto loose = OptimizeExact(s, *perf, &*power, {.target_fps = 0.5, .power_cap_w = 1000.0});
  EXPECT_EQ(free->knobs, loose->knobs);
}

TEST(RtmOptimize, WithoutPowerModelUsesTheDynamicPowerProxy) {
  const KnobSpace s{.max_cores = 8};
  std::vector<TrainingSample> samples;
  for (const Knobs& k : TrainingPlan(s)) samples.push_back({k, 1.0, 1000.0 / k.cores, {}});
  auto perf = PerformanceModel::Fit(samples, s);
  ASSERT_TRUE(perf.ok());
  auto c = OptimizeExact(s, *perf, nullptr, {.target_fps = 3.5});
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(c->feasible);
  EXPECT_EQ(c->knobs.cores, 4);  // the fewest cores reaching 3.5 fps (1 fps per core)
  EXPECT_FALSE(c->power_w.has_value());
}

TEST(RtmOptimize, BadArguments) {
  const KnobSpace s = PhiLikeSpace();
  const auto samples = Samples(s, TrainingPlan(s));
  auto perf = PerformanceModel::Fit(samples, s);
  ASSERT_TRUE(perf.ok());
  for (double t : {0.0, -1.0, std::numeric_limits<double>::infinity()}) {
    auto r = OptimizeExact(s, *perf, nullptr, {.target_fps = t});
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find("target_fps"), std::string::npos);
    EXPECT_FALSE(OptimizeGradient(s, *perf, nullptr, {.target_fps = t}).ok());
  }
  auto r = OptimizeExact(s, *perf, nullptr, {.target_fps = 1, .power_cap_w = -2});
  EXPECT_NE(r.status().message().find("power_cap_w"), std::string::npos);
  KnobSpace empty{.max_cores = 0};
  EXPECT_NE(OptimizeExact(empty, *perf, nullptr, {.target_fps = 1}).status().message().find("max_cores"),
            std::string::npos);
}

TEST(RtmCorrection, EmptyIsOneAndMeasuredPointsAreExact) {
  const KnobSpace s = PhiLikeSpace();
  ResidualCorrection corr(s);
  EXPECT_EQ(corr.LatencyFactor({10, s.freq_khz[3]}), 1.0);
  EXPECT_EQ(corr.PowerFactor({10, s.freq_khz[3]}), 1.0);
  corr.Set({10, s.freq_khz[0]}, 1.2, 0.9);
  corr.Set({40, s.freq_khz[9]}, 0.8, std::nullopt);
  EXPECT_NEAR(corr.LatencyFactor({10, s.freq_khz[0]}), 1.2, 1e-12);
  EXPECT_NEAR(corr.PowerFactor({10, s.freq_khz[0]}), 0.9, 1e-12);
  EXPECT_NEAR(corr.LatencyFactor({40, s.freq_khz[9]}), 0.8, 1e-12);
  // No power ratio at (40, top): the only power point speaks for it.
  EXPECT_NEAR(corr.PowerFactor({40, s.freq_khz[9]}), 0.9, 1e-12);
  // In between: between the two ratios, nearer the nearer point.
  const double near_first = corr.LatencyFactor({12, s.freq_khz[1]});
  EXPECT_GT(near_first, 1.0);
  EXPECT_LT(near_first, 1.2);
  const double near_second = corr.LatencyFactor({36, s.freq_khz[8]});
  EXPECT_LT(near_second, 1.0);
  EXPECT_GT(near_second, 0.8);
  // Setting a point again replaces it.
  corr.Set({10, s.freq_khz[0]}, 1.1, 0.9);
  EXPECT_EQ(corr.size(), 2u);
  EXPECT_NEAR(corr.LatencyFactor({10, s.freq_khz[0]}), 1.1, 1e-12);
}

TEST(RtmCorrection, MoreFramesWeighMoreAndBadRatiosAreIgnored) {
  const KnobSpace s = PhiLikeSpace();
  ResidualCorrection corr(s);
  // Two points at the same distance from (20, level 4): levels 2 and 6 at 20 cores.
  corr.Set({20, s.freq_khz[2]}, 1.2, std::nullopt, 1);
  corr.Set({20, s.freq_khz[6]}, 0.8, std::nullopt, 30);
  EXPECT_LT(corr.LatencyFactor({20, s.freq_khz[4]}), 0.85);
  ResidualCorrection bad(s);
  bad.Set({5, s.freq_khz[0]}, std::nan(""), 1.0);
  bad.Set({5, s.freq_khz[1]}, 0.0, 1.0);
  bad.Set({5, s.freq_khz[2]}, -1.0, 1.0);
  EXPECT_EQ(bad.size(), 0u);
  bad.Set({5, s.freq_khz[3]}, 1.5, std::numeric_limits<double>::infinity());
  EXPECT_EQ(bad.size(), 1u);
  EXPECT_EQ(bad.PowerFactor({5, s.freq_khz[3]}), 1.0);  // the bad power ratio was dropped
}

TEST(RtmCorrection, TheOptimiserFollowsTheCorrectedPredictions) {
  const PlanModels m;
  ASSERT_TRUE(m.perf.ok() && m.power.ok());
  const auto& [s, perf, power] = m.Refs();
  auto plain = OptimizeExact(s, *perf, &*power, {.target_fps = 0.5});
  ASSERT_TRUE(plain.ok());
  ASSERT_TRUE(plain->feasible);
  // Measured: the chosen point runs 20 % slower than the model says; the optimiser must not
  // pick it again, and what it picks must meet the target under the corrected prediction.
  ResidualCorrection corr(s);
  corr.Set(plain->knobs, 1.2, 1.0, 10);
  auto corrected = OptimizeExact(s, *perf, &*power, {.target_fps = 0.5}, &corr);
  ASSERT_TRUE(corrected.ok());
  EXPECT_NE(corrected->knobs, plain->knobs);
  EXPECT_TRUE(corrected->feasible);
  EXPECT_GE(corrected->fps, 0.5);
  EXPECT_NEAR(corrected->fps, perf->Fps(corrected->knobs) / corr.LatencyFactor(corrected->knobs),
              1e-9);
  auto grad = OptimizeGradient(s, *perf, &*power, {.target_fps = 0.5}, &corr);
  ASSERT_TRUE(grad.ok());
  EXPECT_NE(grad->knobs, plain->knobs);
}

// The training plan's cores and frequencies, as the manager hands them to SetGrid.
void SetPlanGrid(ResidualCorrection& corr, const KnobSpace& s) {
  std::vector<int> cores, freqs;
  for (const Knobs& k : TrainingPlan(s)) cores.push_back(k.cores), freqs.push_back(k.freq_khz);
  corr.SetGrid(cores, freqs);
}

TEST(RtmCorrection, AGridIsInterpolatedBilinearlyAndOffGridPointsStayLocal) {
  const KnobSpace s = PhiLikeSpace();
  const std::vector<Knobs> plan = TrainingPlan(s);
  // A ratio whose log is affine in cores and in frequency: bilinear interpolation of the
  // nodes reproduces it exactly everywhere inside the grid (linear in cores, not log cores).
  auto ratio = [](const Knobs& k) { return std::exp(0.004 * k.cores - 0.2 * k.freq_khz / 1e6); };
  ResidualCorrection corr(s);
  SetPlanGrid(corr, s);
  for (size_t i = 0; i + 1 < plan.size(); ++i) corr.Set(plan[i], ratio(plan[i]), ratio(plan[i]));
  // One node missing: not a grid yet, so Shepard interpolation, which is not affine.
  const Knobs inside{30, s.freq_khz[5]};
  EXPECT_GT(std::fabs(corr.LatencyFactor(inside) / ratio(inside) - 1), 1e-3);
  corr.Set(plan.back(), ratio(plan.back()), ratio(plan.back()));
  const int c_lo = plan.front().cores, c_hi = plan.back().cores;
  for (int c = c_lo; c <= c_hi; c += 3) {
    for (int f : s.freq_khz) {
      EXPECT_NEAR(corr.LatencyFactor({c, f}), ratio({c, f}), 1e-12) << c << " cores, " << f;
      EXPECT_NEAR(corr.PowerFactor({c, f}), ratio({c, f}), 1e-12) << c << " cores, " << f;
    }
  }
  // Outside the grid's core range the end nodes hold (clamped).
  EXPECT_NEAR(corr.LatencyFactor({1, s.freq_khz[0]}), ratio({c_lo, s.freq_khz[0]}), 1e-12);
  // A point measured off the grid, 20 % above the surface: exact there, felt nearby, faded far
  // away; the nodes stay exact.
  const Knobs off{30, s.freq_khz[5]};
  corr.Set(off, 1.2 * ratio(off), std::nullopt, 10);
  EXPECT_NEAR(corr.LatencyFactor(off), 1.2 * ratio(off), 1e-12);
  const double near = corr.LatencyFactor({32, s.freq_khz[5]}) / ratio({32, s.freq_khz[5]});
  const double far = corr.LatencyFactor({8, s.freq_khz[1]}) / ratio({8, s.freq_khz[1]});
  EXPECT_GT(near, 1.1);
  EXPECT_LT(far, near);
  EXPECT_LT(far, 1.1);
  for (const Knobs& k : plan) EXPECT_NEAR(corr.LatencyFactor(k), ratio(k), 1e-12);
  EXPECT_NEAR(corr.PowerFactor(off), ratio(off), 1e-12);  // no power ratio at `off`
}

TEST(RtmCorrection, FpsToleranceCountsAtItsPointOnly) {
  const PlanModels m;
  ASSERT_TRUE(m.perf.ok() && m.power.ok());
  const auto& [s, perf, power] = m.Refs();
  const Constraint target{.target_fps = 0.5};
  auto plain = OptimizeExact(s, *perf, &*power, target);
  ASSERT_TRUE(plain.ok() && plain->feasible);
  // Measured 3 % slower than needed: short without a tolerance, kept with a 5 % one (its
  // shortfall is within the noise of its mean), and only that point gets the benefit.
  const double ratio = 1.03 * perf->Fps(plain->knobs) / target.target_fps;
  for (double tol : {0.0, 0.05}) {
    ResidualCorrection corr(s);
    corr.Set(plain->knobs, ratio, 1.0, 20, tol);
    EXPECT_NEAR(corr.FpsToleranceFactor(plain->knobs), 1 + tol, 1e-15);
    EXPECT_EQ(corr.FpsToleranceFactor({plain->knobs.cores + 1, plain->knobs.freq_khz}), 1.0);
    auto r = OptimizeExact(s, *perf, &*power, target, &corr);
    ASSERT_TRUE(r.ok());
    if (tol > 0) {
      EXPECT_EQ(r->knobs, plain->knobs);
    } else {
      EXPECT_NE(r->knobs, plain->knobs);
      EXPECT_GE(r->fps, target.target_fps);
    }
  }
  ResidualCorrection bad(s);
  for (double tol : {-0.1, std::nan(""), std::numeric_limits<double>::infinity()}) {
    bad.Set({5, s.freq_khz[0]}, 1.0, 1.0, 1, tol);
    EXPECT_EQ(bad.FpsToleranceFactor({5, s.freq_khz[0]}), 1.0) << tol;
  }
}

// The deadline mode's fps factor multiplies the tolerance at its point only: a point kept with
// a 5 % tolerance is abandoned once a factor of 0.97 (its own latency quantile 3 % above the
// pooled one) applies too.
TEST(RtmCorrection, FpsFactorMultipliesTheToleranceAtItsPointOnly) {
  const PlanModels m;
  ASSERT_TRUE(m.perf.ok() && m.power.ok());
  const auto& [s, perf, power] = m.Refs();
  const Constraint target{.target_fps = 0.5};
  auto plain = OptimizeExact(s, *perf, &*power, target);
  ASSERT_TRUE(plain.ok() && plain->feasible);
  const double ratio = 1.03 * perf->Fps(plain->knobs) / target.target_fps;
  const Knobs other{plain->knobs.cores + 1, plain->knobs.freq_khz};
  for (double factor : {1.0, 0.97}) {
    ResidualCorrection corr(s);
    corr.Set(plain->knobs, ratio, 1.0, 20, 0.05, factor);
    EXPECT_NEAR(corr.FpsToleranceFactor(plain->knobs), 1.05 * factor, 1e-15);
    EXPECT_EQ(corr.FpsToleranceFactor(other), 1.0);
    EXPECT_NEAR(corr.FpsToleranceFactorMax(), std::max(1.0, 1.05 * factor), 1e-15);
    auto r = OptimizeExact(s, *perf, &*power, target, &corr);
    ASSERT_TRUE(r.ok());
    if (factor == 1.0) {
      EXPECT_EQ(r->knobs, plain->knobs);
    } else {
      EXPECT_NE(r->knobs, plain->knobs);
      EXPECT_GE(r->fps, target.target_fps);
    }
  }
  // A factor below 1 alone (no tolerance) is still seen: the shortcut for "no factors" is not
  // taken.
  ResidualCorrection strict(s);
  strict.Set(plain->knobs, 1.0, 1.0, 20, 0.0, 0.9);
  EXPECT_NEAR(strict.FpsToleranceFactor(plain->knobs), 0.9, 1e-15);
  EXPECT_EQ(strict.FpsToleranceFactorMax(), 1.0);
  ResidualCorrection bad(s);
  for (double factor : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    bad.Set({5, s.freq_khz[0]}, 1.0, 1.0, 1, 0.0, factor);
    EXPECT_EQ(bad.FpsToleranceFactor({5, s.freq_khz[0]}), 1.0) << factor;
  }
}

TEST(RtmCorrection, BoundsDoNotChangeTheChoice) {
  // The pruned search must choose exactly what evaluating every corrected point chooses, with
  // and without a grid surface.
  const PlanModels m;
  ASSERT_TRUE(m.perf.ok() && m.power.ok());
  const auto& [s, perf, power] = m.Refs();
  for (bool grid : {false, true}) {
  SCOPED_TRACE(grid ? "grid" : "no grid");
  ResidualCorrection corr(s);
  if (grid) {
    SetPlanGrid(corr, s);
    int i = 0;
    for (const Knobs& k : TrainingPlan(s)) corr.Set(k, 0.8 + 0.04 * (i % 7), 0.9 + 0.03 * (i % 5)), ++i;
  }
  for (int c = 5; c <= 60; c += 11) {
    for (size_t l = 0; l < s.freq_khz.size(); l += 3) {
      corr.Set({c, s.freq_khz[l]}, 0.85 + 0.01 * ((c * 7 + int(l) * 13) % 30),
               0.9 + 0.01 * ((c * 3 + int(l) * 5) % 20), 1 + c % 4);
    }
  }
  EXPECT_NEAR(corr.LatencyFactorMin(), 0.85, 0.3);
  for (double t = 0.05; t < 0.95; t += 0.01) {
    auto fast = OptimizeExact(s, *perf, &*power, {.target_fps = t}, &corr);
    ASSERT_TRUE(fast.ok());
    // Brute force over the grid with the same rules.
    std::optional<Knobs> best;
    double best_w = 0;
    for (int f : s.freq_khz) {
      for (int c = 1; c <= s.max_cores; ++c) {
        const Knobs k{c, f};
        const double fps = perf->Fps(k) / corr.LatencyFactor(k);
        const double w = power->PowerW(k, VoltAt(s, f)) * corr.PowerFactor(k);
        if (fps >= t && (!best || w < best_w)) best = k, best_w = w;
      }
    }
    if (best) {
      EXPECT_TRUE(fast->feasible);
      EXPECT_EQ(fast->knobs, *best) << "target " << t;
    } else {
      EXPECT_FALSE(fast->feasible);
    }
  }
  // The factor bounds hold everywhere.
  for (int f : s.freq_khz) {
    for (int c = 1; c <= s.max_cores; ++c) {
      EXPECT_GE(corr.LatencyFactor({c, f}), corr.LatencyFactorMin() * (1 - 1e-12));
      EXPECT_GE(corr.PowerFactor({c, f}), corr.PowerFactorMin() * (1 - 1e-12));
    }
  }
  }
}

}  // namespace
}  // namespace parvis::rtm
