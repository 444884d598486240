#include "parvis/runtime/manager.h"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <random>

#include "parvis/runtime/scenario.h"
#include "quantile.h"

namespace parvis::rtm {
namespace {

// A workload following Table III exactly (times `slowdown`), with optional relative noise and
// an optional power sensor.
class ModelWorkload : public Workload {
 public:
  ModelWorkload(bool sensor, double noise, uint64_t seed) : sensor_(sensor), noise_(noise), rng_(seed) {
    space_.max_cores = 32;
    for (int i = 0; i < 8; ++i) {
      space_.freq_khz.push_back(800000 + i * 200000);
      space_.volt.push_back(0.8 + 0.15 * space_.freq_khz.back() / 1e6);
    }
  }
  KnobSpace Space() const override { return space_; }
  double TrueLatencyMs(const Knobs& k) const {
    const double f = k.freq_khz / 1e6, c = k.cores;
    return slowdown_ * (8.0 + 40.0 / f + 3000.0 / (f * c) + 0.8 * c);
  }
  double TruePowerW(const Knobs& k) const {
    const double v = VoltAt(space_, k.freq_khz), f = k.freq_khz / 1e6;
    return v * (1.0 + 4.0 * v + 0.6 * v * f * k.cores);
  }
  Result<FrameMeasurement> RunFrame(const Knobs& k) override {
    std::normal_distribution<double> n(1.0, noise_);
    FrameMeasurement m{TrueLatencyMs(k) * (noise_ > 0 ? n(rng_) : 1.0)};
    if (last_ && !(*last_ == k)) m.latency_ms += settle_ms_;
    last_ = k;
    if (sensor_) m.power_w = TruePowerW(k) * (noise_ > 0 ? n(rng_) : 1.0);
    return m;
  }
  void set_slowdown(double s) { slowdown_ = s; }
  // Every frame after a knob change takes settle_ms longer (migration, cache warm-up).
  void set_settle_ms(double ms) { settle_ms_ = ms; }

 private:
  KnobSpace space_;
  bool sensor_;
  double noise_;
  std::mt19937_64 rng_;
  double slowdown_ = 1.0;
  double settle_ms_ = 0;
  std::optional<Knobs> last_;
};

void RunFrames(Manager& rtm, ModelWorkload& w, int frames) {
  for (int i = 0; i < frames; ++i) {
    const Knobs k = rtm.NextKnobs();
    auto m = w.RunFrame(k);
    ASSERT_TRUE(m.ok());
    ASSERT_TRUE(rtm.Observe(k, *m).ok());
  }
}

// The true minimum-power point meeting the target.
Knobs TrueOptimum(const ModelWorkload& w, double target) {
  Knobs best{};
  double best_p = INFINITY;
  for (int f : w.Space().freq_khz)
    for (int c = 1; c <= w.Space().max_cores; ++c) {
      const Knobs k{c, f};
      if (1000.0 / w.TrueLatencyMs(k) >= target && w.TruePowerW(k) < best_p) best = k, best_p = w.TruePowerW(k);
    }
  return best;
}

TEST(RtmManager, TrainsInTwelveFramesThenPicksTheTrueOptimum) {
  ModelWorkload w(/*sensor=*/true, /*noise=*/0.0, 1);
  Manager rtm(w.Space());
  ASSERT_TRUE(rtm.SetConstraint({.target_fps = 5.0}).ok());
  EXPECT_TRUE(rtm.training());
  RunFrames(rtm, w, 12);
  EXPECT_FALSE(rtm.training());
  EXPECT_EQ(rtm.stats().train_frames, 12);
  EXPECT_TRUE(rtm.stats().has_power_model);
  ASSERT_TRUE(rtm.choice().has_value());
  EXPECT_TRUE(rtm.choice()->feasible);
  EXPECT_EQ(rtm.NextKnobs(), TrueOptimum(w, 5.0));
  EXPECT_GT(rtm.stats().learn_us, 0.0);
  // A new target re-optimises at once.
  ASSERT_TRUE(rtm.SetConstraint({.target_fps = 8.0}).ok());
  EXPECT_EQ(rtm.NextKnobs(), TrueOptimum(w, 8.0));
  EXPECT_GE(1000.0 / w.TrueLatencyMs(rtm.NextKnobs()), 8.0);
}

TEST(RtmManager, NoisyMeasurementsStillMeetTheTargetNearTheOptimum) {
  ModelWorkload w(true, 0.02, 7);
  Manager rtm(w.Space());
  ASSERT_TRUE(rtm.SetConstraint({.target_fps = 6.0}).ok());
  RunFrames(rtm, w, 40);
  const Knobs k = rtm.NextKnobs();
  const Knobs opt = TrueOptimum(w, 6.0);
  EXPECT_GE(1000.0 / w.TrueLatencyMs(k), 6.0 * 0.97);
  EXPECT_LE(w.TruePowerW(k), w.TruePowerW(opt) * 1.10);
}

// A target 0.2 % below the true optimum's frame rate, 3 % frame noise: the optimum's running
// mean dips below the target now and then, but never by more than the noise of a mean can
// explain, so the manager keeps it; with the tolerance off (z = 0) it abandons it for a dearer
// point. A point that really is 5 % short is still left.
TEST(RtmManager, KeepsAPointWhoseShortfallIsWithinTheNoiseAndLeavesOneThatIsShort) {
  ModelWorkload probe_w(true, 0.0, 1);
  const Knobs opt = TrueOptimum(probe_w, 6.0);
  const double target = 0.998 * 1000.0 / probe_w.TrueLatencyMs(opt);
  ASSERT_EQ(TrueOptimum(probe_w, target), opt);
  auto options = [](double z) {
    ManagerOptions o;
    o.fps_tolerance_z = z;
    o.probes_per_target = 0;
    return o;
  };
  // Frames of 150 after training that ran at the optimum.
  auto frames_at_opt = [&](Manager& rtm, ModelWorkload& w) {
    EXPECT_TRUE(rtm.SetConstraint({.target_fps = target}).ok());
    RunFrames(rtm, w, 12);
    int at = 0;
    for (int i = 0; i < 150; ++i) {
      const Knobs k = rtm.NextKnobs();
      at += k == opt;
      auto m = w.RunFrame(k);
      EXPECT_TRUE(m.ok() && rtm.Observe(k, *m).ok());
    }
    return at;
  };
  ModelWorkload w2(true, 0.03, 5), w0(true, 0.03, 5);
  Manager rtm(w2.Space(), options(2.0)), strict(w0.Space(), options(0.0));
  const int with_tolerance = frames_at_opt(rtm, w2);
  EXPECT_GE(with_tolerance, 135) << "of 150 frames";
  EXPECT_EQ(rtm.NextKnobs(), opt);
  // Now 5 % slower everywhere: the point is short beyond the noise and must be left.
  w2.set_slowdown(1.05);
  RunFrames(rtm, w2, 40);
  EXPECT_GE(1000.0 / w2.TrueLatencyMs(rtm.NextKnobs()), target);
  const int without = frames_at_opt(strict, w0);
  EXPECT_LT(without, with_tolerance);
}

// The same allowance holds for a measured point the manager is not running. A target 0.2 %
// below the true optimum's frame rate, 3 % frame noise, no probes: after 100 frames, a target
// change and back, the manager chooses again the point it held before (one that truly meets
// the target, whose mean over 32 frames is as often a little below the target as above),
// instead of passing it over for a dearer one because its mean alone is short.
TEST(RtmManager, ReturnsToAMeasuredPointWhoseShortfallIsWithinTheNoise) {
  ModelWorkload probe_w(true, 0.0, 1);
  const Knobs opt = TrueOptimum(probe_w, 6.0);
  const double target = 0.998 * 1000.0 / probe_w.TrueLatencyMs(opt);
  ASSERT_EQ(TrueOptimum(probe_w, target), opt);
  ManagerOptions o;
  o.probes_per_target = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    ModelWorkload w(true, 0.03, seed);
    Manager rtm(w.Space(), o);
    ASSERT_TRUE(rtm.SetConstraint({.target_fps = target}).ok());
    RunFrames(rtm, w, 12 + 100);
    const Knobs held = rtm.NextKnobs();
    ASSERT_GE(1000.0 / w.TrueLatencyMs(held), target) << "seed " << seed;
    ASSERT_TRUE(rtm.SetConstraint({.target_fps = 0.6 * target}).ok());
    RunFrames(rtm, w, 40);
    ASSERT_NE(rtm.NextKnobs(), held) << "seed " << seed;
    ASSERT_TRUE(rtm.SetConstraint({.target_fps = target}).ok());
    EXPECT_EQ(rtm.NextKnobs(), held) << "seed " << seed;
  }
}

// A probe runs an unmeasured point for probe_frames steady frames once the choice has settled,
// at most probes_per_target times per target, and the manager then chooses again.
TEST(RtmManager, ProbesAreBoundedAndEndInAChoiceThatMeetsTheTarget) {
  for (int probes : {0, 1, 2}) {
    ModelWorkload w(true, 0.03, 3);
    ManagerOptions o;
    o.probes_per_target = probes;
    Manager rtm(w.Space(), o);
    ASSERT_TRUE(rtm.SetConstraint({.target_fps = 6.0}).ok());
    RunFrames(rtm, w, 12 + 60);
    EXPECT_LE(rtm.stats().probes, probes);
    if (probes == 0) {
      EXPECT_EQ(rtm.stats().probes, 0);
    }
    ASSERT_TRUE(rtm.SetConstraint({.target_fps = 4.0}).ok());
    RunFrames(rtm, w, 60);
    EXPECT_LE(rtm.stats().probes, 2 * probes);
    const Knobs k = rtm.NextKnobs();
    EXPECT_GE(1000.0 / w.TrueLatencyMs(k), 4.0 * 0.97) << probes << " probes";
    EXPECT_LE(w.TruePowerW(k), w.TruePowerW(TrueOptimum(w, 4.0)) * 1.10) << probes << " probes";
  }
}

TEST(RtmManager, WithoutASensorPowerIsUnavailableNotInvented) {
  ModelWorkload w(/*sensor=*/false, 0.0, 1);
  Manager rtm(w.Space());
  ASSERT_TRUE(rtm.SetConstraint({.target_fps = 5.0}).ok());
  RunFrames(rtm, w, 12);
  EXPECT_FALSE(rtm.training());
  EXPECT_FALSE(rtm.stats().has_power_model);
  EXPECT_FALSE(rtm.power_model().has_value());
  ASSERT_TRUE(rtm.choice().has_value());
  EXPECT_FALSE(rtm.choice()->power_w.has_value());
  EXPECT_GE(1000.0 / w.TrueLatencyMs(rtm.NextKnobs()), 5.0);
}

TEST(RtmManager, RelearnsWhenTheWorkloadChanges) {
  ModelWorkload w(true, 0.0, 1);
  ManagerOptions opt;
  opt.relearn_frames = 5;
  Manager rtm(w.Space(), opt);
  ASSERT_TRUE(rtm.SetConstraint({.target_fps = 4.0}).ok());
  RunFrames(rtm, w, 20);
  EXPECT_EQ(rtm.stats().learnings, 1);
  w.set_slowdown(1.8);  // e.g. a heavier scene: every frame now takes 80 % longer
  RunFrames(rtm, w, 6);
  EXPECT_TRUE(rtm.training()) << "5 bad steady frames must restart the training";
  RunFrames(rtm, w, 12);
  EXPECT_FALSE(rtm.training());
  EXPECT_EQ(rtm.stats().learnings, 2);
  EXPECT_EQ(rtm.NextKnobs(), TrueOptimum(w, 4.0));
}

TEST(RtmManager, HysteresisKeepsThePointForANearbyTarget) {
  ModelWorkload w(true, 0.0, 1);
  Manager rtm(w.Space());
  ASSERT_TRUE(rtm.SetConstraint({.target_fps = 5.0}).ok());
  RunFrames(rtm, w, 12);
  const Knobs before = rtm.NextKnobs();
  const KnobSpace space = w.Space();
  const PowerModel& power = *rtm.power_model();
  // Lower the target until the exact optimum moves to another point.
  for (double t = 5.0; t > 1.0; t -= 0.01) {
    auto exact = OptimizeExact(space, *rtm.performance_model(), &power, {.target_fps = t});
    ASSERT_TRUE(exact.ok());
    if (exact->knobs == before) continue;
    ASSERT_TRUE(rtm.SetConstraint({.target_fps = t}).ok());
    const double cur = power.PowerW(before, VoltAt(space, before.freq_khz));
    const double band = ManagerOptions{}.hysteresis;
    if (cur <= *exact->power_w * (1 + band)) {
      EXPECT_EQ(rtm.NextKnobs(), before) << "within the band: the current point is kept, t = " << t;
    } else {
      EXPECT_EQ(rtm.NextKnobs(), exact->knobs) << "dearer than the band: move, t = " << t;
    }
    return;
  }
  FAIL() << "the optimum never moved";
}

TEST(RtmScenario, ManagerSavesPowerAgainstDvfsAndApproachesTheOracle) {
  const Scenario scenario = PaperFig9Scenario(3, 1.0, 8.0, 60.0);
  ASSERT_FALSE(scenario.schedule.empty());
  EXPECT_DOUBLE_EQ(scenario.duration_s, 60.0);
  EXPECT_TRUE(CheckTargetSchedule(scenario.schedule, "fig9").ok());
  for (const auto& point : scenario.schedule) {
    EXPECT_GE(point.target_fps, 1.0);
    EXPECT_LE(point.target_fps, 8.0);
  }
  auto run = [&](PolicyKind p) {
    ModelWorkload w(true, 0.01, 11);
    const ModelWorkload* wp = &w;
    TruthFn truth = [wp](const Knobs& k) -> Result<TruePerf> {
      return TruePerf{1000.0 / wp->TrueLatencyMs(k), wp->TruePowerW(k)};
    };
    auto r = RunScenario(w, scenario, {.kind = p, .truth = p == PolicyKind::kOracle ? truth : nullptr});
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return std::move(*r);
  };
  const RunResult rtm = run(PolicyKind::kManager), dvfs = run(PolicyKind::kDvfsOnly),
                  oracle = run(PolicyKind::kOracle), perf = run(PolicyKind::kPerformance);
  EXPECT_EQ(rtm.train_frames, 12);
  EXPECT_TRUE(rtm.has_power && dvfs.has_power && oracle.has_power);
  const double saving = 1 - rtm.mean_power_w / dvfs.mean_power_w;
  const double oracle_saving = 1 - oracle.mean_power_w / dvfs.mean_power_w;
  EXPECT_GT(oracle_saving, 0.0);
  EXPECT_GE(saving, 0.9 * oracle_saving) << saving << " vs oracle " << oracle_saving;
  EXPECT_LT(rtm.tracking_error_excl_overshoot_percent, 5.0);
  EXPECT_GT(perf.mean_power_w, dvfs.mean_power_w);  // flat out costs the most
}

TEST(RtmScenario, BadArguments) {
  ModelWorkload w(true, 0.0, 1);
  const PolicyOptions manager{.kind = PolicyKind::kManager};
  EXPECT_FALSE(RunScenario(w, {{}, 10.0}, manager).ok());                    // no point
  EXPECT_FALSE(RunScenario(w, {{{0.0, 0.0}}, 10.0}, manager).ok());          // target 0
  EXPECT_FALSE(RunScenario(w, {{{1.0, 1.0}}, 10.0}, manager).ok());          // first time not 0
  EXPECT_FALSE(RunScenario(w, {{{0.0, 1.0}}, -1.0}, manager).ok());          // duration < 0
  auto r = RunScenario(w, {{{0.0, 1.0}}, 10.0}, {.kind = PolicyKind::kOracle});
  EXPECT_NE(r.status().message().find("truth"), std::string::npos);
}

TEST(RtmManager, BadArguments) {
  ModelWorkload w(true, 0.0, 1);
  Manager rtm(w.Space());
  EXPECT_EQ(rtm.SetConstraint({.target_fps = 0}).code(), StatusCode::kInvalidArgument);
  EXPECT_NE(rtm.SetConstraint({.target_fps = -2}).message().find("target_fps"), std::string::npos);
  EXPECT_NE(rtm.SetConstraint({.target_fps = 1, .power_cap_w = 0.0}).message().find("power_cap_w"),
            std::string::npos);
  const Status s = rtm.Observe(rtm.NextKnobs(), {.latency_ms = -1});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("latency_ms"), std::string::npos);
  Manager empty(KnobSpace{.max_cores = 0});
  EXPECT_NE(empty.SetConstraint({.target_fps = 1}).message().find("max_cores"), std::string::npos);
}

TEST(RtmManager, DeadlineQuantileIsZeroOrInItsRange) {
  EXPECT_TRUE(CheckManagerOptions({}).ok());
  for (double q : {0.5, 0.95, 0.999}) {
    EXPECT_TRUE(CheckManagerOptions({.deadline_quantile = q}).ok()) << q;
  }
  for (double q : {-0.1, 0.3, 0.9995, 1.0, std::nan("")}) {
    const Status s = CheckManagerOptions({.deadline_quantile = q});
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << q;
    EXPECT_NE(s.message().find("deadline_quantile"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("[0.5, 0.999]"), std::string::npos) << s.message();
  }
}

TEST(RtmQuantile, LinearBetweenOrderStatisticsAsNumpy) {
  std::vector<double> v = {5, 1, 4, 2, 3};
  EXPECT_DOUBLE_EQ(internal::EmpiricalQuantile(v, 0.5), 3.0);
  EXPECT_DOUBLE_EQ(internal::EmpiricalQuantile(v, 0.95), 4.8);  // numpy.percentile(v, 95)
  EXPECT_DOUBLE_EQ(internal::EmpiricalQuantile(v, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(internal::EmpiricalQuantile(v, 1.0), 5.0);
  std::vector<double> one = {7};
  EXPECT_DOUBLE_EQ(internal::EmpiricalQuantile(one, 0.95), 7.0);
  std::vector<double> none;
  EXPECT_EQ(internal::EmpiricalQuantile(none, 0.5), 0.0);
}

// One target held for 600 frames on the Table III workload with 3 % frame noise: the mean mode
// settles near the point that just meets the target and misses close to half the deadlines;
// deadline mode (Q = 0.95) learns a margin from the residuals and misses few, at a higher power.
TEST(RtmManager, DeadlineModeMissesFewDeadlinesOnANoisyWorkload) {
  auto run = [](double q) {
    ModelWorkload w(true, 0.03, 7);
    auto r = RunScenario(w, {{{0.0, 5.0}}, 120.0},
                         {.kind = PolicyKind::kManager, .manager = {.deadline_quantile = q}});
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return std::move(*r);
  };
  const RunResult mean = run(0), deadline = run(0.95);
  std::printf("one target, 3 %% noise: mean mode %.1f %% missed at %.3f W, deadline mode "
              "(0.95) %.1f %% at %.3f W; p95 %.1f vs %.1f ms (slot 200 ms)\n",
              mean.deadline_miss_percent, mean.mean_power_w, deadline.deadline_miss_percent,
              deadline.mean_power_w, mean.latency_p95_ms, deadline.latency_p95_ms);
  EXPECT_LE(deadline.deadline_miss_percent, 10.0);
  EXPECT_LT(deadline.deadline_miss_percent, mean.deadline_miss_percent);
  EXPECT_GT(deadline.mean_power_w, mean.mean_power_w);
  EXPECT_LE(deadline.latency_p95_ms, 200.0 * 1.02);
  EXPECT_LE(deadline.latency_p50_ms, deadline.latency_p95_ms);
  EXPECT_LE(deadline.latency_p95_ms, deadline.latency_p99_ms);
}

// Deadline mode starts from the training frames' residuals: right after training the margin is
// already their Q-quantile, so the first choice does not aim at the mean. Mean mode keeps none.
TEST(RtmManager, DeadlineMarginStartsFromTheTrainingResiduals) {
  for (double q : {0.0, 0.95}) {
    ModelWorkload w(true, 0.05, 3);
    Manager rtm(w.Space(), {.deadline_quantile = q});
    ASSERT_TRUE(rtm.SetConstraint({.target_fps = 5.0}).ok());
    RunFrames(rtm, w, 12);
    ASSERT_FALSE(rtm.training());
    if (q == 0) {
      EXPECT_EQ(rtm.pooled_deadline_margin(), 0.0);
      continue;
    }
    EXPECT_GT(rtm.pooled_deadline_margin(), 0.0);
    EXPECT_LT(rtm.pooled_deadline_margin(), 0.5);
    // The first choice is asked for target x (1 + margin).
    ASSERT_TRUE(rtm.choice().has_value());
    EXPECT_GE(rtm.choice()->fps, 5.0 * (1 + rtm.pooled_deadline_margin()) * (1 - 1e-9));
  }
}

// In deadline mode a probe is held to the same rule as a choice: no one-sigma optimism, so
// every point the manager runs after training is one it predicts to meet target x (1 + the
// pooled margin) (measured points: their own quantile, through the corrections).
TEST(RtmManager, DeadlineModeProbesAreHeldToTheDeadlineRule) {
  ModelWorkload w(true, 0.03, 11);
  Manager rtm(w.Space(), {.deadline_quantile = 0.95});
  int probes_checked = 0;
  for (double target : {5.0, 7.0, 4.0, 6.0}) {
    ASSERT_TRUE(rtm.SetConstraint({.target_fps = target}).ok());
    for (int i = 0; i < 60; ++i) {
      const Knobs k = rtm.NextKnobs();
      auto m = w.RunFrame(k);
      ASSERT_TRUE(m.ok());
      const int probes_before = rtm.stats().probes;
      ASSERT_TRUE(rtm.Observe(k, *m).ok());
      if (rtm.stats().probes > probes_before) {
        ++probes_checked;
        EXPECT_GE(rtm.choice()->fps, target * (1 + rtm.pooled_deadline_margin()) * (1 - 1e-9))
            << "probe at " << rtm.choice()->knobs.cores << " cores, target " << target;
      }
    }
  }
  EXPECT_GT(probes_checked, 0);
}

// A platform whose knob changes cost time (simulated: ModelWorkload adds settle_ms to the
// latency it reports; no clock is read, so the 60 ms asserted below is the injected cost, not a
// speed): every training frame is the first at its point, so
// each looks slower by the settling cost, and a fit on them thinks the cheap points too slow.
// The manager learns the cost from its own changes after training and takes it off the
// training frames: once the estimate stands, it runs the true optimum of each target.
TEST(RtmManager, LearnsTheSettlingCostOfAKnobChange) {
  ModelWorkload w(true, 0.01, 5);
  w.set_settle_ms(60);  // about a third of a frame at these targets
  Manager rtm(w.Space());
  const double targets[] = {5.0, 6.5, 4.5, 6.0, 5.5, 4.0, 5.0, 6.5, 4.5, 6.0};
  int at_optimum = 0;  // of the last 5 targets
  for (size_t t = 0; t < std::size(targets); ++t) {
    const double target = targets[t];
    ASSERT_TRUE(rtm.SetConstraint({.target_fps = target}).ok());
    RunFrames(rtm, w, 60);
    const Knobs opt = TrueOptimum(w, target);
    ASSERT_TRUE(rtm.choice().has_value());
    const Knobs got = rtm.choice()->knobs;
    // Meeting the target within 1 % at no more than 1 % over the optimum's true power.
    const bool optimal = 1000.0 / w.TrueLatencyMs(got) >= target * 0.99 &&
                         w.TruePowerW(got) <= w.TruePowerW(opt) * 1.01;
    if (t >= 5) at_optimum += optimal;
  }
  // The training points the manager never ran again hold only their (first) training frame:
  // the refitted model must predict their true latency, not the latency plus the settling.
  double err = 0;
  int points = 0;
  for (const Knobs& k : TrainingPlan(w.Space())) {
    err += std::fabs(rtm.performance_model()->LatencyMs(k) / w.TrueLatencyMs(k) - 1);
    ++points;
  }
  err /= points;
  std::printf(
      "settling 60 ms: estimate %.1f ms, %d of the last 5 targets at the true optimum, "
      "model error at the training points %.1f %%\n",
      rtm.stats().settle_ms, at_optimum, 100 * err);
  EXPECT_NEAR(rtm.stats().settle_ms, 60.0, 6.0);
  EXPECT_GE(at_optimum, 4);
  EXPECT_LT(err, 0.05);
}

// Without a settling cost the estimate stays 0 (frame noise alone is not significant).
TEST(RtmManager, NoSettlingCostIsEstimatedWhereThereIsNone) {
  ModelWorkload w(true, 0.03, 9);
  Manager rtm(w.Space());
  for (double target : {5.0, 6.5, 4.5, 6.0, 5.5, 4.0, 5.0, 6.5, 4.5, 6.0}) {
    ASSERT_TRUE(rtm.SetConstraint({.target_fps = target}).ok());
    RunFrames(rtm, w, 60);
    EXPECT_EQ(rtm.stats().settle_ms, 0.0) << "target " << target;
  }
}

}  // namespace
}  // namespace parvis::rtm
