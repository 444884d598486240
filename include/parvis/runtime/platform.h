// The run-time manager's view of the machine: knobs it can turn, sensors it can read, and the
// workload it paces. Each piece is an interface so real sysfs implementations, fakes for tests
// and the simulated many-core platform are interchangeable. Depends on parvis core only; the
// manager never sees a kernel, only a Workload.
//
//   parvis::rtm::Knobs k{.cores = 8, .freq_khz = 1238000};
//   auto m = workload.RunFrame(k);            // Result<FrameMeasurement>
//   if (m.ok() && m->energy_j) { ... }       // energy only where a sensor exists
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/core/status.h"

namespace parvis::rtm {

// One operating point.
struct Knobs {
  int cores = 1;     // active workers, 1..KnobSpace::max_cores
  int freq_khz = 0;  // one of KnobSpace::freq_khz; 0 where there is no frequency knob
  friend bool operator==(const Knobs&, const Knobs&) = default;
};

// What can be chosen. freq_khz empty: no frequency knob (the models drop their f terms).
// volt per frequency level (same length as freq_khz) where known; empty: unknown (the power
// model then uses v = 1). core_capacity: the relative throughput of each core in the order the
// core knob adds them (max_cores values, each finite and in (0, 1e6]), where the cores differ
// (big.LITTLE, hybrid parts); empty: all alike. The latency model then counts effective cores
// (the sum of the first c capacities) instead of c.
struct KnobSpace {
  int max_cores = 1;
  std::vector<int> freq_khz;  // ascending
  std::vector<double> volt;
  std::vector<double> core_capacity;
};

// What one frame measured.
struct FrameMeasurement {
  double latency_ms = 0;
  std::optional<double> energy_j;  // energy of the frame, where a sensor exists
  std::optional<double> power_w;   // mean power over the frame, where a sensor exists
};

// CPU frequency control (cpufreq sysfs, or a simulator). Set* read back what the hardware
// took; Restore puts back what was there before the first change.
class PARVIS_API FrequencyKnob {
 public:
  virtual ~FrequencyKnob() = default;
  virtual std::vector<int> AvailableKhz() const = 0;  // ascending
  // Fails (InvalidArgument) for a frequency not in AvailableKhz, PermissionDenied when not
  // allowed, Unavailable when the driver ignored the write (read-back differs).
  virtual Status SetKhz(int freq_khz) = 0;
  virtual Result<int> CurrentKhz() const = 0;
  virtual Status Restore() = 0;
};

// Energy or power (RAPL powercap, hwmon, or a simulator).
class PARVIS_API PowerSensor {
 public:
  virtual ~PowerSensor() = default;
  virtual std::string Name() const = 0;
  // Energy consumed since the sensor was opened, joules, monotonic (counter wraps handled).
  // Sensors that only give power integrate it between calls.
  virtual Result<double> EnergyJ() = 0;
};

// The thing being paced: runs one frame with the given knobs and says what happened.
class PARVIS_API Workload {
 public:
  virtual ~Workload() = default;
  virtual KnobSpace Space() const = 0;
  virtual Result<FrameMeasurement> RunFrame(const Knobs& knobs) = 0;
  // Waits `seconds` for the next frame slot and returns the energy spent meanwhile where known.
  // The default knows none (a real machine's sensor sees the idle energy by itself); the
  // simulator charges its idle power.
  virtual Result<std::optional<double>> Idle(double seconds) {
    (void)seconds;
    return std::optional<double>();
  }
  // The schedule's time 0 is now: RunScenario calls it once, after an unpaced first training
  // (PacerOptions::first_training_unpaced) or before the first frame. A workload whose
  // behaviour changes at set times (the simulator's events) counts them from here, so a
  // policy that trains first meets them at the same point of the schedule as one that does
  // not. Real workloads ignore it.
  virtual void ScheduleStarts() {}
};

}  // namespace parvis::rtm
