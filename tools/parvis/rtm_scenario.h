// The Figure-9 scenario scaled to a platform, and one policy run on a fresh simulated platform:
// shared by `parvis rtm simulate` (cmd_rtm.cc) and `parvis rtm evaluate` (cmd_rtm_evaluate.cc)
// so both judge the manager on the same targets.
#pragma once

#include <cstdint>

#include "parvis/core/status.h"
#include "parvis/runtime/scenario.h"
#include "parvis/runtime/simulator.h"

namespace parvis::cli {

struct ScaledScenario {
  rtm::Scenario scenario;
  double min_fps = 0;  // the range the targets are drawn from
  double max_fps = 0;
};

// Figure 9's targets, 0.1 to 0.9 fps on a part whose best is 0.99 fps, scaled to this platform's
// best true fps in its worst state (rtm::WorstCaseBestFps: after a workload or thermal event the
// best may be lower), so every platform gets the same share of its range and the oracle can meet
// every target throughout the run.
Result<ScaledScenario> PlatformFig9Scenario(const rtm::PlatformModel& model, uint64_t seed);

// --deadline-quantile of `rtm simulate` and `rtm evaluate`: 0 (the mean mode) or [0.5, 0.999];
// InvalidArgument naming the flag, the rule and the value otherwise.
Status CheckDeadlineQuantileFlag(double q);

// Runs `scenario` under `policy` on a new SimulatedPlatform of `model` seeded with `seed` (every
// policy gets the same noise sequence). The oracle's truth is the platform's current state
// (SimulatedPlatform::TruePointNow), refreshed when an event applies.
Result<rtm::RunResult> RunOnPlatform(const rtm::PlatformModel& model, uint64_t seed,
                                     const rtm::Scenario& scenario, rtm::PolicyKind policy,
                                     const rtm::ManagerOptions& manager);

}  // namespace parvis::cli
