// CPU frequency control through Linux cpufreq sysfs, plus the small file-system layer every
// sysfs reader in the run-time manager goes through (power_sensor.h uses it too).
//
// SysfsCpufreq is the real-hardware FrequencyKnob. It finds the cpufreq policies under
// <sysfs_root>/devices/system/cpu, offers the frequencies they list, and pins a frequency either
// with the `userspace` governor (scaling_setspeed) or, where that governor is not offered (e.g.
// intel_pstate / amd-pstate in active mode), by clamping scaling_min_freq = scaling_max_freq.
// Every write is read back; everything it changed is put back by Restore(), by the destructor,
// and (after InstallRestoreOnSignal) when the process gets SIGINT, SIGTERM or a fatal signal.
// The full contract, the write order and the failure messages: docs/runtime-platform.md.
//
//   auto knob = parvis::rtm::SysfsCpufreq::Open({});    // all cpus, real /sys
//   if (!knob.ok()) return knob.status();               // Unavailable on a VM without cpufreq
//   PARVIS_RETURN_IF_ERROR((*knob)->InstallRestoreOnSignal());
//   PARVIS_RETURN_IF_ERROR((*knob)->SetKhz((*knob)->AvailableKhz().front()));
//   ...                                                 // run frames
//   // ~SysfsCpufreq (or Restore()) puts governor, setspeed and limits back.
//
// Tests pass a fake tree in a temp dir as sysfs_root, and may inject a SysfsFs to produce errors
// that cannot be produced with plain files when running as root (EACCES, ignored writes).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/runtime/platform.h"

namespace parvis::rtm {

// The file operations the sysfs readers and writers need. Paths are absolute (they start with
// the sysfs root). Implementations must be safe to call from one thread at a time per object;
// RealSysfs() is stateless and safe from any thread.
class PARVIS_API SysfsFs {
 public:
  virtual ~SysfsFs() = default;
  // The whole content of a file, unmodified (sysfs values end with '\n').
  // Errors: NotFound (ENOENT, ENOTDIR), PermissionDenied (EACCES, EPERM, EROFS), IoError (other),
  // each message starting with the path and naming the errno.
  virtual Result<std::string> ReadFile(const std::string& path) = 0;
  // Replaces the content of an existing file with `text` in a single write(2) (sysfs takes one
  // write per open); never creates a file (NotFound). Same error mapping as ReadFile; a value the
  // kernel rejects (EINVAL, EBUSY) is IoError.
  virtual Status WriteFile(const std::string& path, const std::string& text) = 0;
  // The entry names of a directory ("." and ".." excluded), sorted bytewise. NotFound when the
  // directory does not exist or is not a directory.
  virtual Result<std::vector<std::string>> ListDir(const std::string& path) = 0;
  // The canonical path (symlinks resolved), or `path` unchanged where it cannot be resolved.
  // Used to notice that cpuN/cpufreq links of several cpus point at one policy.
  virtual std::string Resolve(const std::string& path) = 0;
};

// The operating system's file system (open/read/write/close). Shared, stateless, thread-safe.
PARVIS_API std::shared_ptr<SysfsFs> RealSysfs();

struct CpufreqOptions {
  std::string sysfs_root = "/sys";
  // Logical cpu numbers whose policies to control; empty = every policy found, i.e. the
  // directories <root>/devices/system/cpu/cpufreq/policy*, or where there are none (old kernels)
  // <root>/devices/system/cpu/cpu*/cpufreq. Given cpus use <root>/devices/system/cpu/cpuN/cpufreq
  // (a link to the policy on current kernels); cpus sharing a policy are controlled once.
  std::vector<int> cpus;
  // Where a policy has no scaling_available_frequencies (intel_pstate, amd-pstate,
  // intel_cpufreq, cppc), the offered list is built from cpuinfo_min_freq and cpuinfo_max_freq:
  // the minimum, every multiple of fallback_step_khz strictly between, and the maximum.
  // Must be >= 1000 (1 MHz).
  int fallback_step_khz = 100000;
  // File-system layer; null = RealSysfs(). Tests inject fakes here.
  std::shared_ptr<SysfsFs> fs;
};

// What Open found in one cpufreq policy.
struct CpufreqPolicyInfo {
  std::string dir;         // e.g. /sys/devices/system/cpu/cpufreq/policy0
  std::string driver;      // scaling_driver, e.g. "acpi-cpufreq", "intel_pstate"; "" if absent
  std::string governor;    // scaling_governor when opened
  bool userspace = false;  // pinned via the userspace governor + scaling_setspeed;
                           // false: via scaling_min_freq = scaling_max_freq
  bool freq_from_fallback = false;  // true: no scaling_available_frequencies, list was built
  std::vector<int> freq_khz;        // offered by this policy, ascending
  int min_khz = 0;                  // scaling_min_freq when opened
  int max_khz = 0;                  // scaling_max_freq when opened
};

// Not thread-safe: one owner calls SetKhz / CurrentKhz / Restore (the manager's loop). The signal
// handler installed by InstallRestoreOnSignal may run concurrently and only writes files.
class PARVIS_API SysfsCpufreq final : public FrequencyKnob {
 public:
  // Reads every selected policy: scaling_driver, scaling_governor, scaling_available_governors,
  // scaling_available_frequencies (or the cpuinfo_min/max fallback), scaling_min_freq,
  // scaling_max_freq and, when the governor is userspace, scaling_setspeed. Writes nothing.
  // Errors: InvalidArgument (negative cpu, fallback_step_khz < 1000), NotFound (sysfs_root or a
  // requested cpuN/cpufreq does not exist, naming the path), Unavailable (no cpufreq policies,
  // or no frequency offered by every selected policy), DataLoss (a file holds no number),
  // PermissionDenied (a file is not readable).
  static Result<std::unique_ptr<SysfsCpufreq>> Open(const CpufreqOptions& options);

  ~SysfsCpufreq() override;  // Restore() (status dropped), then UninstallRestoreOnSignal()
  SysfsCpufreq(const SysfsCpufreq&) = delete;
  SysfsCpufreq& operator=(const SysfsCpufreq&) = delete;

  // Frequencies offered by every selected policy, kHz, ascending, no duplicates.
  std::vector<int> AvailableKhz() const override;
  // Pins every selected policy to freq_khz (one of AvailableKhz). Userspace policies: switch
  // scaling_governor to userspace (once), widen scaling_min/max_freq if freq_khz lies outside
  // them, write scaling_setspeed. Other policies: scaling_min_freq = scaling_max_freq = freq_khz,
  // max first when raising the max, min first otherwise. Each write is read back.
  // Errors: InvalidArgument (not offered; names the value and the offered range),
  // PermissionDenied (EACCES/EPERM/EROFS; names the file, says root is needed), Unavailable
  // (read-back differs: the driver ignored the write; names file, written and read values),
  // IoError (the kernel rejected the value). After a failure some policies may already be
  // changed; Restore() puts them back.
  Status SetKhz(int freq_khz) override;
  // scaling_cur_freq (else cpuinfo_cur_freq) of the first selected policy, kHz.
  Result<int> CurrentKhz() const override;
  // Puts back, for every policy this object changed, the original scaling_setspeed (when the
  // governor was userspace), scaling_min_freq / scaling_max_freq (in an order the kernel
  // accepts) and scaling_governor. Idempotent: a second call with nothing changed since writes
  // nothing and returns Ok. On a failure it still tries every remaining file, returns the first
  // error, and keeps the failed items for a later call.
  Status Restore() override;

  // Installs handlers for SIGINT, SIGTERM, SIGHUP, SIGQUIT and the fatal signals (SIGABRT, as
  // from std::terminate, SIGSEGV, SIGBUS, SIGFPE, SIGILL) that put back the original values of
  // every policy this object has changed by the time the signal arrives, using only
  // async-signal-safe calls on files opened and strings formatted here, then let the signal
  // terminate the process with its default action. The handler runs on an alternate signal
  // stack on the installing thread, so a stack overflow there is covered; an overflow on another
  // thread, SIGKILL and a power loss cannot be (docs/runtime-platform.md). One object at a time may own the handlers (InvalidArgument otherwise);
  // installing twice on the same object is Ok. The files are opened with open(2) on the real
  // paths under sysfs_root, whatever SysfsFs was injected. Errors: as opening the files for
  // writing (PermissionDenied without root, NotFound), IoError from sigaction.
  Status InstallRestoreOnSignal();
  // Puts the previous signal dispositions back and closes the files. No-op if this
  // object does not own the handlers. Called by the destructor.
  void UninstallRestoreOnSignal();

  // What Open found, one entry per selected policy, in policy order.
  std::vector<CpufreqPolicyInfo> Policies() const;

  struct Policy;  // implementation detail (public name so the .cc's helpers can see it)

 private:
  SysfsCpufreq() = default;
  Status WriteChecked(const std::string& file, const std::string& value, bool as_int);
  Status WriteLimits(Policy& p, int min_khz, int max_khz);

  std::shared_ptr<SysfsFs> fs_;
  std::vector<std::unique_ptr<Policy>> policies_;
  std::vector<int> available_khz_;
  bool owns_signal_handlers_ = false;
};

// Same as knob->InstallRestoreOnSignal(); InvalidArgument for a null knob.
PARVIS_API Status InstallRestoreOnSignal(SysfsCpufreq* knob);

}  // namespace parvis::rtm
