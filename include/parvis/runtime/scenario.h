// Target-fps scenarios run under every policy on a simulated (or any clock-less) workload, for
// reproductions such as the reference paper's Figure 9 (`parvis rtm simulate`).
//
//   auto scenario = parvis::rtm::PaperFig9Scenario(/*seed=*/1);
//   auto result = parvis::rtm::RunScenario(platform, scenario, {.kind = PolicyKind::kManager});
//
// The frames are paced by the one Pacer (pacer.h) on simulated time (a ManualClock): each frame
// advances it by its latency, a frame that ends early waits for its slot (Workload::Idle charges
// the wait's energy), and the scenario ends at the first slot that starts at or after
// duration_s. The manager's first training runs before time 0 (PacerOptions::
// first_training_unpaced), so every policy is compared over the same targets for the same
// time. Energy per frame is the wait before it plus the frame (pacer.h); power per frame is the
// mean while processing.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/runtime/manager.h"
#include "parvis/runtime/pacer.h"
#include "parvis/runtime/platform.h"
#include "parvis/runtime/policy.h"
#include "parvis/runtime/target.h"

namespace parvis::rtm {

struct Scenario {
  TargetSchedule schedule;  // a valid schedule (CheckTargetSchedule)
  double duration_s = 0;    // > 0, finite
};

// About 300 s of targets between 0.1 and 0.9 fps, each held for 20-40 s, drawn from `seed`
// (std::mt19937_64 with explicit arithmetic, so the same on every standard library); targets in
// steps of 1/80 of the range, as Figure 9's 0.01 fps steps.
PARVIS_API Scenario PaperFig9Scenario(uint64_t seed, double min_fps = 0.1, double max_fps = 0.9,
                                      double total_s = 300);

struct RunResult {
  PolicyKind policy = PolicyKind::kManager;
  std::vector<SlotRecord> trace;  // the first training's frames (time_s 0), then the scenario's
  int train_frames = 0;           // frames of the first training
  // Over the scenario's frames (after the first training):
  int frames = 0;
  double mean_power_w = 0;        // mean of per-frame power (0 without a sensor)
  double mean_energy_j = 0;       // mean energy per frame (0 without a sensor)
  bool has_power = false;
  double tracking_error_percent = 0;                 // mean |fps - target| / target
  double tracking_error_excl_overshoot_percent = 0;  // overshoot counted as 0
  double deadline_miss_percent = 0;                  // frames with fps < target
  // Frame latency percentiles (linear interpolation between order statistics, numpy's
  // default), settling costs included.
  double latency_p50_ms = 0, latency_p95_ms = 0, latency_p99_ms = 0;
  ManagerStats manager;                              // kManager only
};

// Runs `scenario` on `workload` under the policy (PolicyOptions::truth for the oracle; with
// PolicyOptions::truth_version, the oracle re-chooses before the first frame after a change).
// InvalidArgument for a bad scenario or policy options (Policy::Create); the workload's errors.
PARVIS_API Result<RunResult> RunScenario(Workload& workload, const Scenario& scenario,
                                         const PolicyOptions& policy);

// Mean relative error (%) of the manager's learned models against `truth` over every grid
// point not in the training plan (held-out points). power: nullopt without a power model.
struct ModelError {
  double perf_percent = 0;
  std::optional<double> power_percent;
  int points = 0;
};
PARVIS_API Result<ModelError> HeldOutModelError(const Manager& manager, const TruthFn& truth);

}  // namespace parvis::rtm
