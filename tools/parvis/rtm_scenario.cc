#include "rtm_scenario.h"

#include "parvis/core/message_text.h"

namespace parvis::cli {

Result<ScaledScenario> PlatformFig9Scenario(const rtm::PlatformModel& model, uint64_t seed) {
  auto best_fps = rtm::WorstCaseBestFps(model);
  if (!best_fps.ok()) return best_fps.status();
  const double scale = *best_fps / 0.99;
  ScaledScenario s;
  s.min_fps = 0.1 * scale;
  s.max_fps = 0.9 * scale;
  s.scenario = rtm::PaperFig9Scenario(seed, s.min_fps, s.max_fps);
  return s;
}

Status CheckDeadlineQuantileFlag(double q) {
  if (q == 0 || (q >= 0.5 && q <= 0.999)) return Status::Ok();
  return InvalidArgumentError("--deadline-quantile must be 0 (mean mode) or in [0.5, 0.999], got " +
                              NumText(q, 6));
}

Result<rtm::RunResult> RunOnPlatform(const rtm::PlatformModel& model, uint64_t seed,
                                     const rtm::Scenario& scenario, rtm::PolicyKind policy,
                                     const rtm::ManagerOptions& manager) {
  auto platform = rtm::SimulatedPlatform::Create(model, seed);
  if (!platform.ok()) return platform.status();
  rtm::SimulatedPlatform* p = platform->get();
  rtm::TruthFn truth = [p](const rtm::Knobs& k) -> Result<rtm::TruePerf> {
    auto t = p->TruePointNow(k);
    if (!t.ok()) return t.status();
    return rtm::TruePerf{t->fps, t->power_w};
  };
  return rtm::RunScenario(
      *p, scenario, {.kind = policy, .manager = manager, .truth = truth, .truth_version = [p] {
                       return p->events_applied();
                     }});
}

}  // namespace parvis::cli
