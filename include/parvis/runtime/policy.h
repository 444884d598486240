// The one controller of parvis: what chooses the knobs (active cores, CPU frequency) of every
// frame, for real runs (`parvis run`, the pipeline module's PacedLoop) and for the simulator's
// scenarios (`parvis rtm simulate`) alike.
//
//   auto policy = parvis::rtm::Policy::Create(space, {.kind = PolicyKind::kManager,
//                                                     .headroom_percent = 10});
//   PARVIS_RETURN_IF_ERROR((*policy)->SetTarget(12.0));
//   const parvis::rtm::Knobs k = (*policy)->Next();      // apply, run the frame
//   PARVIS_RETURN_IF_ERROR((*policy)->Observe(k, measurement));
//
// Kinds:
//   manager      the run-time manager (manager.h), asked for target * (1 + headroom / 100)
//   dvfs-only    all cores; ondemand-like: a frame slower than the target raises the frequency
//                one level, slack that the next lower level would still cover (fps taken as
//                proportional to f, 5 % margin) lowers it; starts at the highest level
//   performance  all cores, highest frequency
//   powersave    all cores, lowest frequency
//   fixed        the knobs given (PolicyOptions::fixed)
//   oracle       the cheapest true point meeting each target (needs PolicyOptions::truth: only
//                a simulated platform knows it); the fastest point where none meets it
//   dvfs-ideal   all cores at the lowest frequency level whose true frame rate meets each target
//                (needs PolicyOptions::truth, like the oracle); the highest level where none
//                does: the best that DVFS alone can do, a baseline no governor can beat
// Thread-safety: none; one owner (the frame loop).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/runtime/manager.h"
#include "parvis/runtime/platform.h"

namespace parvis::rtm {

enum class PolicyKind {
  kManager,
  kDvfsOnly,
  kPerformance,
  kPowersave,
  kFixed,
  kOracle,
  kDvfsIdeal
};
// "rtm", "dvfs-only", "performance", "powersave", "fixed", "oracle", "dvfs-ideal".
PARVIS_API const char* PolicyKindName(PolicyKind kind);
// The name back; InvalidArgument "--policy: unknown policy ..." listing the known names.
PARVIS_API Result<PolicyKind> ParsePolicyKind(const std::string& name);

// True noise-free (fps, power_w) of a point, for the oracle and model errors; power_w empty
// where the platform has no sensor.
struct TruePerf {
  double fps = 0;
  std::optional<double> power_w;
};
using TruthFn = std::function<Result<TruePerf>(const Knobs&)>;

struct PolicyOptions {
  PolicyKind kind = PolicyKind::kManager;
  ManagerOptions manager;              // kManager
  // kManager: the manager is asked for target * (1 + headroom_percent / 100), in [0, 100]. A
  // real frame is late as soon as it exceeds its slot, so a point predicted to just meet the
  // target misses about half its deadlines on frame-to-frame jitter alone.
  double headroom_percent = 0;
  std::optional<double> power_cap_w;   // kManager only: > 0, finite
  // kFixed: the knobs; cores 0 = all, freq_khz 0 = the highest level (or none without a knob).
  Knobs fixed{0, 0};
  TruthFn truth;                       // kOracle, kDvfsIdeal
  // kOracle, kDvfsIdeal, optional: a counter that changes whenever `truth` does (a simulated
  // platform's events, SimulatedPlatform::events_applied). RunScenario calls RefreshTruth before
  // a frame when it has changed, so these follow the truth at the time of each frame.
  std::function<int64_t()> truth_version;
};

class PARVIS_API Policy {
 public:
  // InvalidArgument naming the option for: an empty space (max_cores < 1), manager options
  // out of range (CheckManagerOptions), headroom outside [0, 100], a power cap with another kind
  // or not finite > 0, fixed knobs outside the space (cores > max_cores, a frequency that is
  // not a level, a frequency without a knob), fixed knobs given to another kind, an oracle or
  // dvfs-ideal without truth. Nothing is clamped.
  static Result<std::unique_ptr<Policy>> Create(const KnobSpace& space, PolicyOptions options);

  // Sets or changes the target (finite, > 0). The manager re-optimises; the oracle and
  // dvfs-ideal look up (and cache) their choice.
  Status SetTarget(double target_fps);
  // The truth has changed: the oracle and dvfs-ideal forget their cached choices and re-choose
  // for the current target (if one is set). A no-op for the other kinds.
  Status RefreshTruth();
  // The knobs of the next frame. Before the first SetTarget: the manager's first training
  // point, the baselines' knobs.
  Knobs Next() const;
  // What the frame run with `ran` measured. The manager learns from it (power only where its
  // power model can be fitted, ManagerCanFitPower; otherwise it minimises its c f proxy);
  // dvfs-only steps its level.
  Status Observe(const Knobs& ran, const FrameMeasurement& m);

  bool training() const { return manager_ && manager_->training(); }
  PolicyKind kind() const { return options_.kind; }
  const KnobSpace& space() const { return space_; }
  // The manager (kManager), else null.
  const Manager* manager() const { return manager_ ? &*manager_ : nullptr; }

 private:
  Policy(const KnobSpace& space, PolicyOptions options);

  KnobSpace space_;
  PolicyOptions options_;
  std::vector<int> levels_;  // the frequency levels, or {0} without a knob
  int dvfs_level_ = 0;
  double target_fps_ = 0;
  Knobs oracle_{1, 0};                    // kOracle, kDvfsIdeal: the choice for the target
  std::map<double, Knobs> oracle_cache_;  // their choices by target
  std::optional<Manager> manager_;
  bool feed_power_ = true;
};

}  // namespace parvis::rtm
