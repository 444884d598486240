#include "parvis/runtime/scenario.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include "parvis/runtime/clock.h"
#include "quantile.h"

namespace parvis::rtm {
namespace {

// Uniform in [0, 1) from the raw 64-bit engine output (std::uniform_real_distribution is not
// specified bit for bit across standard libraries).
double Uniform01(std::mt19937_64& rng) { return (rng() >> 11) * (1.0 / 9007199254740992.0); }

}  // namespace

Scenario PaperFig9Scenario(uint64_t seed, double min_fps, double max_fps, double total_s) {
  std::mt19937_64 rng(seed);
  Scenario s;
  double t = 0;
  while (t < total_s) {
    const double duration = std::min(20.0 + 20.0 * Uniform01(rng), total_s - t);
    const double target = min_fps + (max_fps - min_fps) * Uniform01(rng);
    const double step = (max_fps - min_fps) / 80;
    s.schedule.push_back({t, min_fps + std::round((target - min_fps) / step) * step});
    t += duration;
  }
  s.duration_s = t;
  return s;
}

Result<RunResult> RunScenario(Workload& w, const Scenario& scenario, const PolicyOptions& options) {
  PARVIS_RETURN_IF_ERROR(CheckTargetSchedule(scenario.schedule, "RunScenario"));
  if (!(std::isfinite(scenario.duration_s) && scenario.duration_s > 0)) {
    return InvalidArgumentError("RunScenario: duration_s must be finite and > 0, got " +
                                std::to_string(scenario.duration_s));
  }
  auto policy = Policy::Create(w.Space(), options);
  if (!policy.ok()) return policy.status();
  ManualClock clock(0, [&w](double seconds) { return w.Idle(seconds); });
  Pacer pacer(clock, **policy, nullptr, {.first_training_unpaced = true});

  RunResult r;
  r.policy = options.kind;
  double sum_power = 0, sum_energy = 0, sum_err = 0, sum_err_under = 0;
  int power_frames = 0, misses = 0;
  std::vector<double> latencies_ms;
  bool first_training = (*policy)->training();
  if (!first_training) w.ScheduleStarts();
  std::optional<int64_t> truth_version;
  if (options.truth_version) truth_version = options.truth_version();
  for (;;) {
    if (first_training && !(*policy)->training()) {
      first_training = false;
      r.train_frames = static_cast<int>(r.trace.size());
      w.ScheduleStarts();
    }
    if (first_training && r.trace.size() > 1000) {
      return InternalError("RunScenario: training did not end");
    }
    const double time_s = pacer.NextSlotS();
    if (!first_training && time_s >= scenario.duration_s) break;
    if (options.truth_version && options.truth_version() != *truth_version) {
      truth_version = options.truth_version();
      PARVIS_RETURN_IF_ERROR((*policy)->RefreshTruth());
    }
    auto knobs = pacer.Begin(TargetAt(scenario.schedule, time_s));
    if (!knobs.ok()) return knobs.status();
    auto m = w.RunFrame(*knobs);
    if (!m.ok()) return m.status();
    clock.AdvanceS(m->latency_ms / 1000.0);
    auto row = pacer.End(*m);
    if (!row.ok()) return row.status();
    PARVIS_RETURN_IF_ERROR(pacer.WaitForNextSlot(nullptr));
    r.trace.push_back(*row);
    if (first_training) continue;
    ++r.frames;
    latencies_ms.push_back(row->latency_ms);
    const double fps = 1000.0 / row->latency_ms;
    const double err = std::fabs(fps - row->target_fps) / row->target_fps;
    sum_err += err;
    if (fps < row->target_fps) sum_err_under += err, ++misses;
    if (row->power_w) {
      sum_power += *row->power_w;
      sum_energy += row->energy_j.value_or(0.0);
      ++power_frames;
    }
  }
  r.has_power = power_frames == r.frames && r.frames > 0;
  if (r.frames > 0) {
    r.tracking_error_percent = 100.0 * sum_err / r.frames;
    r.tracking_error_excl_overshoot_percent = 100.0 * sum_err_under / r.frames;
    r.deadline_miss_percent = 100.0 * misses / r.frames;
    r.latency_p50_ms = internal::EmpiricalQuantile(latencies_ms, 0.50);
    r.latency_p95_ms = internal::EmpiricalQuantile(latencies_ms, 0.95);
    r.latency_p99_ms = internal::EmpiricalQuantile(latencies_ms, 0.99);
  }
  if (r.has_power) {
    r.mean_power_w = sum_power / power_frames;
    r.mean_energy_j = sum_energy / power_frames;
  }
  if (const Manager* m = (*policy)->manager()) r.manager = m->stats();
  return r;
}

Result<ModelError> HeldOutModelError(const Manager& manager, const TruthFn& truth) {
  if (!manager.performance_model()) {
    return InvalidArgumentError("HeldOutModelError: the manager has not learned yet");
  }
  if (!truth) return InvalidArgumentError("HeldOutModelError: no truth given");
  const KnobSpace& space = manager.space();
  const std::vector<Knobs> plan = TrainingPlan(space);
  const std::set<std::pair<int, int>> trained = [&] {
    std::set<std::pair<int, int>> s;
    for (const Knobs& k : plan) s.insert({k.cores, k.freq_khz});
    return s;
  }();
  const std::vector<int> levels = space.freq_khz.empty() ? std::vector<int>{0} : space.freq_khz;
  ModelError e;
  double perf_sum = 0, power_sum = 0;
  for (int f : levels) {
    for (int c = 1; c <= space.max_cores; ++c) {
      if (trained.count({c, f})) continue;
      const Knobs k{c, f};
      auto t = truth(k);
      if (!t.ok()) return t.status();
      perf_sum += std::fabs(manager.performance_model()->Fps(k) - t->fps) / t->fps;
      if (manager.power_model() && t->power_w) {
        power_sum += std::fabs(manager.power_model()->PowerW(k, VoltAt(space, f)) - *t->power_w) /
                     *t->power_w;
      }
      ++e.points;
    }
  }
  if (e.points == 0) return e;
  e.perf_percent = 100.0 * perf_sum / e.points;
  if (manager.power_model()) e.power_percent = 100.0 * power_sum / e.points;
  return e;
}

}  // namespace parvis::rtm
