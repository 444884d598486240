// The knobs and sensors of this machine in one call: the executor (the core knob), the cpufreq
// frequency knob and the RAPL/hwmon power sensor under a sysfs root, and the applier that turns
// a policy's knobs into settings, writing each only when it changes.
//
//   auto m = parvis::Machine::Open({.sysfs_root = "/sys", .threads = 0,
//                                   .for_manager = true});            // Result<Machine>
//   for (const std::string& n : m->notes) std::fprintf(stderr, "note: %s\n", n.c_str());
//   rtm::KnobSpace space = m->Space();
//
// Contract:
// - threads 0 = every CPU this process may run on. With for_manager, the executor gets at least
//   rtm::ManagerCoresNeeded workers (a 1-CPU machine without cpufreq: 2, oversubscribing), with
//   a note; an explicit thread count below that is InvalidArgument naming --threads.
// - want_frequency_knob false never touches cpufreq (`--policy fixed` without a frequency).
// - A knob that cannot be written (not root) or is absent is left out with its reason in
//   knob_note, as a missing sensor is in sensor_note: the loop then runs without them.
// - The knob installs its restore-on-signal handlers when opened; it puts the governor back
//   when the Machine is destroyed (rtm::SysfsCpufreq).
// Thread-safety: one owner (the frame loop).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/runtime/platform.h"

namespace parvis {

struct MachineOptions {
  std::string sysfs_root = "/sys";
  int threads = 0;                   // >= 0; 0 = all CPUs
  bool want_frequency_knob = true;
  bool for_manager = false;          // size the executor for the manager's training plan
};

struct PARVIS_API Machine {
  std::unique_ptr<Executor> executor;
  std::unique_ptr<rtm::FrequencyKnob> knob;    // null: none (knob_note says why)
  std::unique_ptr<rtm::PowerSensor> sensor;    // null: none (sensor_note says why)
  std::string knob_note, sensor_note;
  std::vector<std::string> notes;              // what a user should know (oversubscription...)

  // NotFound for a sysfs_root that is not a folder; InvalidArgument for threads < 0 or below
  // what the manager needs; the executor's errors.
  static Result<Machine> Open(const MachineOptions& options);
  // max_cores = the executor's workers; the knob's levels where there is one.
  rtm::KnobSpace Space() const;
};

// Applies knobs to an executor and a frequency knob (may be null): SetActiveWorkers every time
// (cheap), the frequency only when it differs from the last one this applier set (a sysfs write
// and read-back per frame would cost more than the knob saves).
class PARVIS_API KnobApplier {
 public:
  KnobApplier(Executor& executor, rtm::FrequencyKnob* knob) : executor_(executor), knob_(knob) {}
  // InvalidArgument for cores outside [1, NumWorkers()] or a frequency without a knob; the
  // knob's errors.
  Status Apply(const rtm::Knobs& knobs);
  int frequency_writes() const { return writes_; }

 private:
  Executor& executor_;
  rtm::FrequencyKnob* knob_;
  int applied_khz_ = 0;  // 0 = none applied yet
  int writes_ = 0;
};

}  // namespace parvis
