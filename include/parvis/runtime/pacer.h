// The pacing rules every frame loop of parvis follows (the pipeline module's PacedLoop for real
// runs, RunScenario for the simulator's scenarios): one frame per slot, a slot of 1 / target
// seconds, the policy's knobs per frame, lateness and energy per frame. It runs no frame
// itself: the caller runs it between Begin and End, on whatever it paces.
//
//   parvis::rtm::Pacer pacer(clock, *policy, sensor, {});
//   for (;;) {
//     auto knobs = pacer.Begin(parvis::rtm::TargetAt(schedule, pacer.NextSlotS()));
//     ... apply *knobs, run the frame, measure ...
//     auto record = pacer.End(measurement);            // Result<SlotRecord>
//     PARVIS_RETURN_IF_ERROR(pacer.WaitForNextSlot(stop));
//   }
//
// Rules (docs/pipeline.md, "Pacing"):
// - Slot k starts at s_k; its deadline is s_k + 1 / target_k. Slot k + 1 starts at
//   max(deadline_k, end_k): a frame that ends early waits for its deadline, a late one starts
//   the next slot at once (no catching up by squeezing later frames).
// - A frame is late when its kernel ends after its deadline (end_k > deadline_k).
// - wait_ms: from the slot's start to the kernel's start (a late frame hand-over, the knobs).
// - energy_j: from the previous kernel's end (the start of the run for the first frame) to this
//   one's: the wait before this frame plus its kernel. With a sensor: its reading. Without:
//   the measurement's energy plus the energy the clock reports for the waits (a simulated
//   platform's idle power); empty when either is unknown.
// - power_w: the measurement's mean power while processing (energy / latency where only energy
//   is given).
// - With first_training_unpaced, the policy's first training plan runs back to back (no waits,
//   time_s 0) and time 0 of the run is the end of training: every policy then sees the same
//   targets for the same time (the simulator's scenarios). Later re-trainings are paced.
// Thread-safety: none; one owner (the frame loop).
#pragma once

#include <csignal>
#include <cstdint>
#include <optional>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/runtime/clock.h"
#include "parvis/runtime/platform.h"
#include "parvis/runtime/policy.h"

namespace parvis::rtm {

// One paced frame.
struct SlotRecord {
  int64_t slot = 0;       // 0-based count of frames this pacer has run
  double time_s = 0;      // slot start, from time 0 of the run
  double target_fps = 0;  // the target of this slot
  double slot_ms = 0;     // 1000 / target_fps: the deadline is time_s + slot_ms
  double latency_ms = 0;  // the kernel's time, as measured
  double wait_ms = 0;     // from the slot start to the kernel's start
  bool late = false;      // the kernel ended after the deadline
  Knobs knobs;
  std::optional<double> power_w;   // mean power while processing
  std::optional<double> energy_j;  // the wait before the frame plus the frame
  bool training = false;           // the policy was running a training plan
};

struct PacerOptions {
  bool first_training_unpaced = false;  // see the rules above
};

class PARVIS_API Pacer {
 public:
  // clock and policy must outlive the pacer; sensor may be null (no sensor).
  Pacer(Clock& clock, Policy& policy, PowerSensor* sensor, PacerOptions options = {});

  // Start of the next slot on the run's time axis (0 for the first slot, and during an unpaced
  // first training).
  double NextSlotS() const { return next_slot_s_; }
  // The same instant on the clock (NowS() units); -infinity before the first Begin (a first
  // frame never waits).
  double NextSlotClockS() const;
  // Starts the next slot at `target_fps` (in [kMinTargetFps, kMaxTargetFps]): tells the policy
  // when the target changed and returns the knobs to apply. InvalidArgument for a target out
  // of range or a Begin without End; the policy's errors.
  Result<Knobs> Begin(double target_fps);
  // Marks the kernel's start (after the knobs were applied and the frame handed over): the
  // slot's wait ends here. Optional: without it the kernel is taken to start latency_ms before
  // End.
  void KernelStarted();
  // The kernel ended now with `m` (latency_ms finite and > 0). The policy observes it; returns
  // the slot's record. InvalidArgument without a Begin or for a bad latency; the sensor's and
  // the policy's errors. `sensor_j`: the sensor's reading at the kernel's end where the caller
  // has just taken it (one sysfs read per frame less); read here otherwise.
  Result<SlotRecord> End(const FrameMeasurement& m, std::optional<double> sensor_j = std::nullopt);
  // Ends the current slot without a measurement (the frame failed): the policy observes
  // nothing, no record is made, and the next slot starts now. No-op outside a slot.
  void Cancel();
  // Waits (on the clock) for the next slot; `stop` (may be null) ends the wait early, and the
  // next slot then starts when the wait ended. The wait's energy, where the clock knows it,
  // goes to the next frame.
  Status WaitForNextSlot(const volatile std::sig_atomic_t* stop);

  const Policy& policy() const { return policy_; }
  int64_t slots() const { return slots_; }

 private:
  double RelNow() { return clock_.NowS() - origin_s_; }

  Clock& clock_;
  Policy& policy_;
  PowerSensor* sensor_;
  PacerOptions options_;
  bool started_ = false;     // the first Begin has fixed the origin
  bool in_slot_ = false;
  bool unpaced_ = false;     // the current slot belongs to the unpaced first training
  double origin_s_ = 0;      // clock time of time 0
  double next_slot_s_ = 0;
  double slot_start_s_ = 0;
  double kernel_start_s_ = -1;
  double target_fps_ = 0;
  double current_target_ = -1;  // the target the policy was last given
  Knobs knobs_;
  bool training_ = false;
  std::optional<double> sensor_mark_j_;   // the sensor at the previous kernel's end
  double idle_energy_j_ = 0;               // clock-reported wait energy since that end
  int64_t slots_ = 0;
};

}  // namespace parvis::rtm
