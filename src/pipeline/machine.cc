#include "parvis/pipeline/machine.h"

#include <filesystem>

#include "parvis/runtime/cpufreq.h"
#include "parvis/runtime/model.h"
#include "parvis/runtime/power_sensor.h"

namespace parvis {

Result<Machine> Machine::Open(const MachineOptions& o) {
  if (o.threads < 0) {
    return InvalidArgumentError("--threads must be >= 0 (0 = all CPUs), got " +
                                std::to_string(o.threads));
  }
  std::error_code ec;
  if (!std::filesystem::is_directory(o.sysfs_root, ec)) {
    return NotFoundError("--sysfs-root " + o.sysfs_root + ": is not a folder");
  }
  Machine m;
  if (o.want_frequency_knob) {
    // A knob that cannot be written (not root) is dropped before any frame: installing the
    // restore-on-signal handlers opens every file the knob writes, so it fails exactly then.
    auto knob = rtm::SysfsCpufreq::Open({.sysfs_root = o.sysfs_root});
    if (!knob.ok()) {
      m.knob_note = knob.status().message();
    } else if (Status st = (*knob)->InstallRestoreOnSignal(); !st.ok()) {
      m.knob_note = "cpufreq found but not writable: " + st.message();
    } else {
      m.knob = std::move(*knob);
    }
  } else {
    m.knob_note = "--policy fixed without --freq-mhz leaves the frequency alone";
  }
  auto sensor = rtm::DiscoverPowerSensor(o.sysfs_root);
  if (sensor.ok()) {
    m.sensor = std::move(*sensor);
  } else {
    m.sensor_note = sensor.status().message();
  }
  std::vector<int> freq_khz;
  if (m.knob) freq_khz = m.knob->AvailableKhz();

  const int cpus = o.threads == 0 ? AvailableCpuCount() : o.threads;
  int workers = cpus;
  if (o.for_manager) {
    auto needed = rtm::ManagerCoresNeeded(cpus, freq_khz);
    if (!needed.ok()) return needed.status();
    if (*needed > cpus && o.threads != 0) {
      // An explicit --threads is an upper bound the user chose: refuse rather than exceed it.
      return InvalidArgumentError(
          "--threads " + std::to_string(o.threads) + ": the manager's latency model needs " +
          std::to_string(*needed) + " core counts" +
          (freq_khz.empty() ? " without a frequency knob" : "") + "; give --threads " +
          std::to_string(*needed) + " or more, leave --threads out, or use --policy fixed");
    }
    if (*needed > cpus) {
      workers = *needed;
      m.notes.push_back("the manager's latency model needs " + std::to_string(workers) +
                        " core counts; this machine has " + std::to_string(cpus) +
                        " CPUs, so the executor has " + std::to_string(workers) + " workers (" +
                        std::to_string(workers - cpus) +
                        " oversubscribing; measured like any other point)");
    }
    if (m.sensor && !rtm::ManagerCanFitPower({.max_cores = workers, .freq_khz = freq_khz})) {
      m.notes.push_back("the manager's power model cannot be fitted from this machine's "
                        "training plan: it learns latency only and minimises cores x frequency; "
                        "power and energy are still measured and reported");
    }
  }
  auto executor = Executor::Create({.num_workers = workers});
  if (!executor.ok()) return executor.status();
  m.executor = std::move(*executor);
  return m;
}

rtm::KnobSpace Machine::Space() const {
  rtm::KnobSpace s;
  s.max_cores = executor ? executor->NumWorkers() : 0;
  if (knob) s.freq_khz = knob->AvailableKhz();
  return s;
}

Status KnobApplier::Apply(const rtm::Knobs& k) {
  if (k.cores < 1 || k.cores > executor_.NumWorkers()) {
    return InvalidArgumentError("knobs: cores must be in [1, " +
                                std::to_string(executor_.NumWorkers()) + "], got " +
                                std::to_string(k.cores));
  }
  if (knob_ == nullptr && k.freq_khz != 0) {
    return InvalidArgumentError("knobs: freq_khz must be 0 without a frequency knob, got " +
                                std::to_string(k.freq_khz));
  }
  PARVIS_RETURN_IF_ERROR(executor_.SetActiveWorkers(k.cores));
  if (knob_ != nullptr && k.freq_khz != applied_khz_) {
    PARVIS_RETURN_IF_ERROR(knob_->SetKhz(k.freq_khz));
    applied_khz_ = k.freq_khz;
    ++writes_;
  }
  return Status::Ok();
}

}  // namespace parvis
