#include "parvis/runtime/cpufreq.h"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/statfs.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <optional>
#include <sstream>
#include <system_error>
#include <utility>

#include "parvis/core/file_read.h"
#include "parvis/core/message_text.h"
#include "runtime/text_util.h"

namespace parvis::rtm {
namespace {

// ---------------------------------------------------------------------------------------------
// The real file system.

Status ErrnoStatus(int err, const std::string& message) {
  std::string m = message + ": " + std::error_code(err, std::generic_category()).message() +
                  " (errno " + std::to_string(err) + ")";
  switch (err) {
    case ENOENT:
    case ENOTDIR:
      return NotFoundError(std::move(m));
    case EACCES:
    case EPERM:
    case EROFS:
      return PermissionDeniedError(std::move(m));
    default:
      return IoError(std::move(m));
  }
}

class RealFs final : public SysfsFs {
 public:
  // Bounded like ReadFileBounded (regular files only, at most kMaxSysfsFileBytes) but with the
  // errno mapping of the SysfsFs contract (EACCES -> PermissionDenied: RAPL's energy_uj needs
  // it). A --sysfs-root tree is attacker-controlled: a FIFO there would block forever and a
  // link to /dev/zero never end. sysfs attributes are regular files whose st_size is a page,
  // so the size is enforced by the read, not by fstat.
  Result<std::string> ReadFile(const std::string& path) override {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
    if (fd < 0) return ErrnoStatus(errno, path + ": cannot open for reading");
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
      const int err = errno;
      ::close(fd);
      return ErrnoStatus(err, path + ": cannot stat");
    }
    if (!S_ISREG(st.st_mode)) {
      ::close(fd);
      return InvalidArgumentError(path + ": is not a regular file (" +
                                  (S_ISDIR(st.st_mode)    ? std::string("a directory")
                                   : S_ISFIFO(st.st_mode) ? std::string("a FIFO")
                                   : S_ISCHR(st.st_mode)  ? std::string("a character device")
                                                          : std::string("another file type")) +
                                  "); a sysfs attribute must be one");
    }
    const int flags = ::fcntl(fd, F_GETFL);
    if (flags >= 0) (void)::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
    std::string out;
    char buf[4096];
    for (;;) {
      const ssize_t n = ::read(fd, buf, sizeof(buf));
      if (n < 0) {
        if (errno == EINTR) continue;
        const int err = errno;
        ::close(fd);
        return ErrnoStatus(err, path + ": cannot read");
      }
      if (n == 0) break;
      if (out.size() + static_cast<size_t>(n) > kMaxSysfsFileBytes) {
        ::close(fd);
        return InvalidArgumentError(path + ": longer than the " +
                                    std::to_string(kMaxSysfsFileBytes) +
                                    "-byte limit of a sysfs attribute");
      }
      out.append(buf, static_cast<size_t>(n));
    }
    ::close(fd);
    return out;
  }

  Status WriteFile(const std::string& path, const std::string& text) override {
    const std::string what = path + ": cannot write \"" + text + "\"";
    const int fd = ::open(path.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
    if (fd < 0) return ErrnoStatus(errno, what);
    ssize_t n;
    do {
      n = ::write(fd, text.data(), text.size());
    } while (n < 0 && errno == EINTR);
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      return ErrnoStatus(err, what);
    }
    if (::close(fd) != 0) return ErrnoStatus(errno, what);
    if (static_cast<size_t>(n) != text.size()) {
      return IoError(what + ": short write of " + std::to_string(n) + " of " +
                     std::to_string(text.size()) + " bytes");
    }
    return Status::Ok();
  }

  Result<std::vector<std::string>> ListDir(const std::string& path) override {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!fs::is_directory(path, ec)) {
      return NotFoundError(path + ": no such directory");
    }
    std::vector<std::string> names;
    for (fs::directory_iterator it(path, ec), end; !ec && it != end; it.increment(ec)) {
      names.push_back(it->path().filename().string());
    }
    if (ec) return ErrnoStatus(ec.value(), path + ": cannot list directory");
    std::sort(names.begin(), names.end());
    return names;
  }

  std::string Resolve(const std::string& path) override {
    std::error_code ec;
    std::filesystem::path p = std::filesystem::canonical(path, ec);
    return ec ? path : p.string();
  }
};

// ---------------------------------------------------------------------------------------------
// Parsing helpers.

using internal::Trim;

std::vector<std::string> SplitWords(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

std::optional<int> ParseKhz(const std::string& word) {
  long long v = 0;
  const char* b = word.data();
  const char* e = b + word.size();
  auto [ptr, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || ptr != e || v < 0 || v > 2147483647LL) return std::nullopt;
  return static_cast<int>(v);
}

// "policy12" with prefix "policy" -> 12; -1 when the name is not prefix + digits.
int NumberedName(const std::string& name, const std::string& prefix) {
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return -1;
  auto v = ParseKhz(name.substr(prefix.size()));
  return v ? *v : -1;
}

// Entries of `names` of the form prefix + number, in numeric order.
std::vector<std::string> NumberedEntries(const std::vector<std::string>& names,
                                         const std::string& prefix) {
  std::vector<std::pair<int, std::string>> found;
  for (const auto& n : names) {
    const int k = NumberedName(n, prefix);
    if (k >= 0) found.emplace_back(k, n);
  }
  std::sort(found.begin(), found.end());
  std::vector<std::string> out;
  for (auto& f : found) out.push_back(std::move(f.second));
  return out;
}

std::string DescribeKhz(const std::vector<int>& khz) {
  if (khz.empty()) return "none";
  std::string s = std::to_string(khz.size()) + " frequencies in [" + std::to_string(khz.front()) +
                  ", " + std::to_string(khz.back()) + "] kHz";
  if (khz.size() <= 24) {
    s += ":";
    for (int f : khz) {
      s += ' ';
      s += std::to_string(f);
    }
  }
  return s;
}

constexpr int kChangedGovernor = 1;
constexpr int kChangedSetspeed = 2;
constexpr int kChangedLimits = 4;
constexpr const char* kRootNeeded =
    "; changing CPU frequency needs root (run as root, e.g. with sudo)";

}  // namespace

std::shared_ptr<SysfsFs> RealSysfs() {
  static const std::shared_ptr<SysfsFs> fs = std::make_shared<RealFs>();
  return fs;
}

struct SysfsCpufreq::Policy {
  CpufreqPolicyInfo info;
  std::optional<int> setspeed_khz;  // scaling_setspeed at open, when the governor was userspace
  std::atomic<int> changed{0};      // kChanged* bits; read by the signal handler
  std::string File(const char* name) const { return info.dir + "/" + name; }
};

namespace {

Result<std::string> ReadText(SysfsFs& fs, const std::string& path) {
  auto r = fs.ReadFile(path);
  if (!r.ok()) return r.status();
  return Trim(*r);
}

Result<int> ReadKhz(SysfsFs& fs, const std::string& path) {
  auto r = ReadText(fs, path);
  if (!r.ok()) return r.status();
  auto v = ParseKhz(*r);
  if (!v) return DataLossError(path + ": expected a frequency in kHz, got " + QuoteForMessage(*r));
  return *v;
}

// Frequency levels built from a cpuinfo_min_freq..cpuinfo_max_freq range at most (a real CPU
// spans a few GHz: 10000 levels is 10 GHz at the smallest 1000 kHz step).
constexpr long long kMaxFallbackLevels = 10000;

// Driver and governor names are echoed in messages and JSON and the governor is written back
// on restore: only the characters of kernel names are accepted ("acpi-cpufreq", "schedutil").
Status CheckSysfsName(const std::string& path, const std::string& value) {
  const bool ok =
      !value.empty() && value.size() <= 64 && std::all_of(value.begin(), value.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
               c == '_' || c == '-' || c == '.';
      });
  if (ok) return Status::Ok();
  return DataLossError(path + ": expected a name of 1..64 letters, digits, '_', '-', '.', got " +
                       QuoteForMessage(value));
}

Result<std::unique_ptr<SysfsCpufreq::Policy>> ReadPolicy(SysfsFs& fs, const std::string& dir,
                                                         int step_khz) {
  auto p = std::make_unique<SysfsCpufreq::Policy>();
  p->info.dir = dir;
  auto driver = ReadText(fs, p->File("scaling_driver"));
  if (driver.ok()) {
    PARVIS_RETURN_IF_ERROR(CheckSysfsName(p->File("scaling_driver"), *driver));
    p->info.driver = *driver;
  } else if (driver.status().code() != StatusCode::kNotFound) {
    return driver.status();
  }
  auto governor = ReadText(fs, p->File("scaling_governor"));
  if (!governor.ok()) return governor.status();
  PARVIS_RETURN_IF_ERROR(CheckSysfsName(p->File("scaling_governor"), *governor));
  p->info.governor = *governor;

  auto governors = ReadText(fs, p->File("scaling_available_governors"));
  if (governors.ok()) {
    for (const auto& g : SplitWords(*governors)) p->info.userspace |= (g == "userspace");
  } else if (governors.status().code() != StatusCode::kNotFound) {
    return governors.status();
  }

  auto freqs = ReadText(fs, p->File("scaling_available_frequencies"));
  if (freqs.ok() && !SplitWords(*freqs).empty()) {
    for (const auto& w : SplitWords(*freqs)) {
      auto v = ParseKhz(w);
      if (!v || *v == 0) {
        return DataLossError(p->File("scaling_available_frequencies") +
                             ": expected frequencies in kHz, got " + QuoteForMessage(*freqs));
      }
      p->info.freq_khz.push_back(*v);
    }
  } else if (!freqs.ok() && freqs.status().code() != StatusCode::kNotFound) {
    return freqs.status();
  } else {
    // No list (intel_pstate, amd-pstate, intel_cpufreq, cppc): min, the multiples of step
    // strictly between, max.
    auto lo = ReadKhz(fs, p->File("cpuinfo_min_freq"));
    if (!lo.ok()) return lo.status();
    auto hi = ReadKhz(fs, p->File("cpuinfo_max_freq"));
    if (!hi.ok()) return hi.status();
    if (*lo <= 0 || *lo > *hi) {
      return DataLossError(dir + ": cpuinfo_min_freq " + std::to_string(*lo) +
                           " and cpuinfo_max_freq " + std::to_string(*hi) +
                           " kHz do not form a range");
    }
    // The two values come from files: bound the list they span before building it (1 kHz to
    // 2^31 kHz at a 1000 kHz step would be 2 million levels per policy).
    const long long levels = (static_cast<long long>(*hi) - *lo) / step_khz + 2;
    if (levels > kMaxFallbackLevels) {
      return DataLossError(dir + ": cpuinfo_min_freq " + std::to_string(*lo) +
                           " and cpuinfo_max_freq " + std::to_string(*hi) + " kHz at a " +
                           std::to_string(step_khz) + " kHz step give " + std::to_string(levels) +
                           " levels, more than " + std::to_string(kMaxFallbackLevels));
    }
    p->info.freq_from_fallback = true;
    p->info.freq_khz.push_back(*lo);
    for (long long f = (static_cast<long long>(*lo) / step_khz + 1) * step_khz; f < *hi;
         f += step_khz) {
      p->info.freq_khz.push_back(static_cast<int>(f));
    }
    p->info.freq_khz.push_back(*hi);
  }
  std::sort(p->info.freq_khz.begin(), p->info.freq_khz.end());
  p->info.freq_khz.erase(std::unique(p->info.freq_khz.begin(), p->info.freq_khz.end()),
                         p->info.freq_khz.end());

  auto min_khz = ReadKhz(fs, p->File("scaling_min_freq"));
  if (!min_khz.ok()) return min_khz.status();
  auto max_khz = ReadKhz(fs, p->File("scaling_max_freq"));
  if (!max_khz.ok()) return max_khz.status();
  p->info.min_khz = *min_khz;
  p->info.max_khz = *max_khz;
  if (p->info.governor == "userspace") {
    // Reads "<unsupported>" under other governors; only meaningful here.
    auto s = ReadKhz(fs, p->File("scaling_setspeed"));
    if (s.ok()) p->setspeed_khz = *s;
  }
  return p;
}

}  // namespace

Result<std::unique_ptr<SysfsCpufreq>> SysfsCpufreq::Open(const CpufreqOptions& options) {
  for (int cpu : options.cpus) {
    if (cpu < 0) {
      return InvalidArgumentError("SysfsCpufreq::Open: cpus must be >= 0, got " +
                                  std::to_string(cpu));
    }
  }
  if (options.fallback_step_khz < 1000) {
    return InvalidArgumentError("SysfsCpufreq::Open: fallback_step_khz must be >= 1000, got " +
                                std::to_string(options.fallback_step_khz));
  }
  if (options.sysfs_root.empty()) {
    return InvalidArgumentError("SysfsCpufreq::Open: sysfs_root must not be empty");
  }

  std::unique_ptr<SysfsCpufreq> knob(new SysfsCpufreq());
  knob->fs_ = options.fs ? options.fs : RealSysfs();
  SysfsFs& fs = *knob->fs_;
  if (!fs.ListDir(options.sysfs_root).ok()) {
    return NotFoundError("sysfs root \"" + options.sysfs_root +
                         "\" does not exist or is not a directory");
  }
  const std::string cpu_dir = options.sysfs_root + "/devices/system/cpu";
  auto cpu_names = fs.ListDir(cpu_dir);
  if (!cpu_names.ok()) {
    return UnavailableError("no cpufreq: " + cpu_dir + " does not exist");
  }

  std::vector<std::string> dirs;
  if (options.cpus.empty()) {
    auto policy_names = fs.ListDir(cpu_dir + "/cpufreq");
    if (policy_names.ok()) {
      for (const auto& n : NumberedEntries(*policy_names, "policy")) {
        dirs.push_back(cpu_dir + "/cpufreq/" + n);
      }
    }
    if (dirs.empty()) {  // kernels before 4.3 have no policy directories
      for (const auto& n : NumberedEntries(*cpu_names, "cpu")) {
        const std::string d = cpu_dir + "/" + n + "/cpufreq";
        if (fs.ListDir(d).ok()) dirs.push_back(d);
      }
    }
  } else {
    for (int cpu : options.cpus) {
      const std::string d = cpu_dir + "/cpu" + std::to_string(cpu) + "/cpufreq";
      if (!fs.ListDir(d).ok()) {
        return NotFoundError("cpu " + std::to_string(cpu) + " has no cpufreq directory: " + d +
                             " does not exist");
      }
      dirs.push_back(d);
    }
  }
  if (dirs.empty()) {
    return UnavailableError("no cpufreq policies under " + cpu_dir +
                            " (looked for cpufreq/policy* and cpu*/cpufreq): the kernel has no "
                            "cpufreq driver for this CPU, which is usual in virtual machines");
  }

  std::vector<std::string> seen;
  for (const auto& d : dirs) {
    const std::string real = fs.Resolve(d);
    if (std::find(seen.begin(), seen.end(), real) != seen.end()) continue;
    seen.push_back(real);
    auto p = ReadPolicy(fs, d, options.fallback_step_khz);
    if (!p.ok()) return p.status();
    knob->policies_.push_back(std::move(*p));
  }

  knob->available_khz_ = knob->policies_.front()->info.freq_khz;
  for (const auto& p : knob->policies_) {
    std::vector<int> common;
    std::set_intersection(knob->available_khz_.begin(), knob->available_khz_.end(),
                          p->info.freq_khz.begin(), p->info.freq_khz.end(),
                          std::back_inserter(common));
    knob->available_khz_ = std::move(common);
  }
  if (knob->available_khz_.empty()) {
    // A server has a policy per core: the message shows what fits in one bounded line.
    std::vector<std::string> offers;
    for (const auto& p : knob->policies_) {
      offers.push_back(p->info.dir + " offers " + DescribeKhz(p->info.freq_khz) + ";");
    }
    return UnavailableError("the selected cpufreq policies offer no common frequency:" +
                            ListForMessage(offers, 640));
  }
  return knob;
}

SysfsCpufreq::~SysfsCpufreq() {
  (void)Restore();
  UninstallRestoreOnSignal();
}

std::vector<int> SysfsCpufreq::AvailableKhz() const { return available_khz_; }

std::vector<CpufreqPolicyInfo> SysfsCpufreq::Policies() const {
  std::vector<CpufreqPolicyInfo> out;
  for (const auto& p : policies_) out.push_back(p->info);
  return out;
}

Status SysfsCpufreq::WriteChecked(const std::string& file, const std::string& value, bool as_int) {
  Status st = fs_->WriteFile(file, value);
  if (!st.ok()) {
    if (st.code() == StatusCode::kPermissionDenied) {
      return PermissionDeniedError(st.message() + kRootNeeded);
    }
    return st;
  }
  auto back = ReadText(*fs_, file);
  if (!back.ok()) return back.status();
  const bool same = as_int ? (ParseKhz(*back) == ParseKhz(value)) : (*back == value);
  if (!same) {
    std::string driver = policies_.front()->info.driver;
    for (const auto& p : policies_) {
      if (file.compare(0, p->info.dir.size() + 1, p->info.dir + "/") == 0) driver = p->info.driver;
    }
    return UnavailableError(file + ": wrote \"" + value + "\" but read back " +
                            QuoteForMessage(*back) + ": the cpufreq driver (" +
                            (driver.empty() ? "unknown" : driver) +
                            ") ignored the write; intel_pstate and amd-pstate in active mode "
                            "choose frequencies themselves (boot with intel_pstate=passive or "
                            "amd_pstate=passive to control them)");
  }
  return Status::Ok();
}

// Writes scaling_max_freq and scaling_min_freq in the order the kernel accepts from the current
// limits: when the new max is not below the current max, max first (so min never exceeds max);
// otherwise min first (then the new min <= new max < current max).
Status SysfsCpufreq::WriteLimits(Policy& p, int min_khz, int max_khz) {
  auto cur_max = ReadKhz(*fs_, p.File("scaling_max_freq"));
  if (!cur_max.ok()) return cur_max.status();
  const std::string min_file = p.File("scaling_min_freq");
  const std::string max_file = p.File("scaling_max_freq");
  if (max_khz >= *cur_max) {
    PARVIS_RETURN_IF_ERROR(WriteChecked(max_file, std::to_string(max_khz), true));
    return WriteChecked(min_file, std::to_string(min_khz), true);
  }
  PARVIS_RETURN_IF_ERROR(WriteChecked(min_file, std::to_string(min_khz), true));
  return WriteChecked(max_file, std::to_string(max_khz), true);
}

Status SysfsCpufreq::SetKhz(int freq_khz) {
  if (!std::binary_search(available_khz_.begin(), available_khz_.end(), freq_khz)) {
    return InvalidArgumentError("SetKhz: freq_khz " + std::to_string(freq_khz) +
                                " is not offered; offered: " + DescribeKhz(available_khz_));
  }
  for (auto& pp : policies_) {
    Policy& p = *pp;
    if (!p.info.userspace) {
      p.changed.fetch_or(kChangedLimits);
      PARVIS_RETURN_IF_ERROR(WriteLimits(p, freq_khz, freq_khz));
      continue;
    }
    auto governor = ReadText(*fs_, p.File("scaling_governor"));
    if (!governor.ok()) return governor.status();
    if (*governor != "userspace") {
      p.changed.fetch_or(kChangedGovernor);
      PARVIS_RETURN_IF_ERROR(WriteChecked(p.File("scaling_governor"), "userspace", false));
    }
    // The userspace governor clamps scaling_setspeed into [scaling_min_freq, scaling_max_freq]
    // without saying so; widen the limits just enough first.
    auto lo = ReadKhz(*fs_, p.File("scaling_min_freq"));
    if (!lo.ok()) return lo.status();
    auto hi = ReadKhz(*fs_, p.File("scaling_max_freq"));
    if (!hi.ok()) return hi.status();
    if (freq_khz < *lo || freq_khz > *hi) {
      p.changed.fetch_or(kChangedLimits);
      PARVIS_RETURN_IF_ERROR(WriteLimits(p, std::min(*lo, freq_khz), std::max(*hi, freq_khz)));
    }
    p.changed.fetch_or(kChangedSetspeed);
    PARVIS_RETURN_IF_ERROR(
        WriteChecked(p.File("scaling_setspeed"), std::to_string(freq_khz), true));
  }
  return Status::Ok();
}

Result<int> SysfsCpufreq::CurrentKhz() const {
  const Policy& p = *policies_.front();
  auto cur = ReadKhz(*fs_, p.File("scaling_cur_freq"));
  if (cur.ok() || cur.status().code() != StatusCode::kNotFound) return cur;
  return ReadKhz(*fs_, p.File("cpuinfo_cur_freq"));
}

Status SysfsCpufreq::Restore() {
  Status first;
  auto note = [&first](const Status& st) {
    if (!st.ok() && first.ok()) first = st;
    return st.ok();
  };
  for (auto& pp : policies_) {
    Policy& p = *pp;
    const int bits = p.changed.load();
    if (bits & kChangedSetspeed) {
      // Under another original governor, restoring the governor below is what counts.
      if (p.info.governor != "userspace" || !p.setspeed_khz ||
          note(WriteChecked(p.File("scaling_setspeed"), std::to_string(*p.setspeed_khz), true))) {
        p.changed.fetch_and(~kChangedSetspeed);
      }
    }
    if ((bits & kChangedLimits) && note(WriteLimits(p, p.info.min_khz, p.info.max_khz))) {
      p.changed.fetch_and(~kChangedLimits);
    }
    if ((bits & kChangedGovernor) &&
        note(WriteChecked(p.File("scaling_governor"), p.info.governor, false))) {
      p.changed.fetch_and(~kChangedGovernor);
    }
  }
  return first;
}

// ---------------------------------------------------------------------------------------------
// Restore on SIGINT / SIGTERM.
//
// Everything the handler touches is prepared by InstallRestoreOnSignal: file descriptors opened
// O_WRONLY, the original values formatted into fixed char arrays, and a pointer to each policy's
// atomic `changed` bits. The handler only loads atomics, calls pwrite(2)/ftruncate(2)/raise(3)
// (async-signal-safe per POSIX) and iterates a vector that is never resized after publication.

namespace {

static_assert(std::atomic<int>::is_always_lock_free, "the signal handler reads atomic<int>");
static_assert(std::atomic<void*>::is_always_lock_free, "the signal handler reads atomic<T*>");

struct SignalFile {
  int fd = -1;
  bool truncate = false;  // a plain file (fake trees): cut it to the value's length
  char text[32] = {};
  size_t len = 0;
};

struct SignalPolicy {
  const std::atomic<int>* changed = nullptr;
  SignalFile setspeed, min, max, governor;  // fd -1: not restored by the handler
};

// The signals whose default action ends the process and that a program can catch: the two a
// user sends (SIGINT, SIGTERM), a closed terminal (SIGHUP) or Ctrl-\ (SIGQUIT), and the fatal
// ones (SIGABRT from std::terminate or an assert, SIGSEGV, SIGBUS, SIGFPE, SIGILL). SIGKILL and a
// power loss cannot be caught: docs/runtime-platform.md says so.
constexpr int kRestoreSignals[] = {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGABRT,
                                   SIGSEGV, SIGBUS, SIGFPE, SIGILL};
constexpr size_t kNumRestoreSignals = sizeof(kRestoreSignals) / sizeof(kRestoreSignals[0]);

struct SignalPlan {
  std::vector<SignalPolicy> policies;
  struct sigaction old_action[kNumRestoreSignals] = {};
  // The handler runs on its own stack, so a stack overflow (SIGSEGV on a full stack) still
  // restores the knobs, on the thread that installed the handlers; other threads' overflows
  // cannot be caught (their stacks are full and they have no alternate stack).
  stack_t old_alt_stack {};
  bool alt_stack_set = false;
};

std::atomic<SignalPlan*> g_plan{nullptr};
// Static, never freed: the thread that installed it may still have it registered when another
// thread uninstalls the handlers.
alignas(64) char g_alt_stack[64 * 1024];
std::atomic<int> g_in_handler{0};
std::mutex g_install_mu;        // install/uninstall only; never taken by the handler
const void* g_owner = nullptr;  // guarded by g_install_mu

void PutSignalFile(const SignalFile& f) {
  if (f.fd < 0) return;
  if (::pwrite(f.fd, f.text, f.len, 0) < 0) return;
  if (f.truncate) (void)!::ftruncate(f.fd, static_cast<off_t>(f.len));
}

extern "C" void RestoreOnSignalHandler(int sig) {
  const int saved_errno = errno;
  g_in_handler.fetch_add(1);
  if (const SignalPlan* plan = g_plan.load()) {
    for (const SignalPolicy& p : plan->policies) {
      const int bits = p.changed->load();
      if (bits & kChangedSetspeed) PutSignalFile(p.setspeed);
      if (bits & kChangedLimits) {
        // max, min, max reaches [min, max] from any current limits, whichever of the two the
        // kernel refused first (see WriteLimits).
        PutSignalFile(p.max);
        PutSignalFile(p.min);
        PutSignalFile(p.max);
      }
      if (bits & kChangedGovernor) PutSignalFile(p.governor);
    }
  }
  g_in_handler.fetch_sub(1);
  errno = saved_errno;
  // SA_RESETHAND restored the default action on entry; the raised signal is blocked until this
  // handler returns and then terminates the process with the usual status. (A fault signal
  // would also come back by itself when the faulting instruction runs again.)
  ::raise(sig);
}

void CloseSignalFiles(SignalPlan& plan) {
  for (SignalPolicy& p : plan.policies) {
    for (SignalFile* f : {&p.setspeed, &p.min, &p.max, &p.governor}) {
      if (f->fd >= 0) ::close(f->fd);
      f->fd = -1;
    }
  }
}

Status OpenSignalFile(const std::string& path, const std::string& value, SignalFile& f) {
  if (value.size() >= sizeof(f.text)) {
    return InternalError(path + ": value \"" + value + "\" too long for the signal plan");
  }
  f.fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (f.fd < 0) {
    Status st = ErrnoStatus(errno, path + ": cannot open for writing");
    if (st.code() == StatusCode::kPermissionDenied)
      return PermissionDeniedError(st.message() + kRootNeeded);
    return st;
  }
  struct statfs sfs {};
  constexpr long kSysfsMagic = 0x62656572;  // SYSFS_MAGIC in <linux/magic.h>
  f.truncate = ::fstatfs(f.fd, &sfs) == 0 && static_cast<long>(sfs.f_type) != kSysfsMagic;
  std::memcpy(f.text, value.data(), value.size());
  f.len = value.size();
  return Status::Ok();
}

}  // namespace

Status SysfsCpufreq::InstallRestoreOnSignal() {
  std::lock_guard<std::mutex> lock(g_install_mu);
  if (g_owner == this) return Status::Ok();
  if (g_owner != nullptr) {
    return InvalidArgumentError(
        "InstallRestoreOnSignal: another SysfsCpufreq already owns the restore-on-signal handlers; "
        "one object at a time may install them");
  }
  auto plan = std::make_unique<SignalPlan>();
  for (auto& pp : policies_) {
    Policy& p = *pp;
    SignalPolicy sp;
    sp.changed = &p.changed;
    Status st = OpenSignalFile(p.File("scaling_min_freq"), std::to_string(p.info.min_khz), sp.min);
    if (st.ok()) {
      st = OpenSignalFile(p.File("scaling_max_freq"), std::to_string(p.info.max_khz), sp.max);
    }
    if (st.ok() && p.info.userspace && p.info.governor != "userspace") {
      st = OpenSignalFile(p.File("scaling_governor"), p.info.governor, sp.governor);
    }
    if (st.ok() && p.info.governor == "userspace" && p.setspeed_khz) {
      st = OpenSignalFile(p.File("scaling_setspeed"), std::to_string(*p.setspeed_khz), sp.setspeed);
    }
    plan->policies.push_back(sp);
    if (!st.ok()) {
      CloseSignalFiles(*plan);
      return st;
    }
  }

  stack_t ss {};
  ss.ss_sp = g_alt_stack;
  ss.ss_size = sizeof(g_alt_stack);
  plan->alt_stack_set = ::sigaltstack(&ss, &plan->old_alt_stack) == 0;

  struct sigaction sa {};
  sa.sa_handler = RestoreOnSignalHandler;
  sigemptyset(&sa.sa_mask);
  for (int sig : kRestoreSignals) sigaddset(&sa.sa_mask, sig);
  sa.sa_flags = SA_RESETHAND | SA_ONSTACK;
  g_plan.store(plan.get());
  for (size_t i = 0; i < kNumRestoreSignals; ++i) {
    if (::sigaction(kRestoreSignals[i], &sa, &plan->old_action[i]) != 0) {
      const int err = errno;
      for (size_t k = 0; k < i; ++k) ::sigaction(kRestoreSignals[k], &plan->old_action[k], nullptr);
      g_plan.store(nullptr);
      if (plan->alt_stack_set) ::sigaltstack(&plan->old_alt_stack, nullptr);
      CloseSignalFiles(*plan);
      return ErrnoStatus(err, "InstallRestoreOnSignal: sigaction(" +
                                  std::string(strsignal(kRestoreSignals[i])) + ")");
    }
  }
  plan.release();  // owned through g_plan until UninstallRestoreOnSignal
  g_owner = this;
  owns_signal_handlers_ = true;
  return Status::Ok();
}

void SysfsCpufreq::UninstallRestoreOnSignal() {
  std::lock_guard<std::mutex> lock(g_install_mu);
  if (!owns_signal_handlers_ || g_owner != this) return;
  SignalPlan* plan = g_plan.load();
  for (size_t i = 0; i < kNumRestoreSignals; ++i) {
    ::sigaction(kRestoreSignals[i], &plan->old_action[i], nullptr);
  }
  g_plan.store(nullptr);
  // A handler that loaded the plan before it was unpublished may still be writing with its fds.
  while (g_in_handler.load() != 0) sched_yield();
  CloseSignalFiles(*plan);
  if (plan->alt_stack_set) {
    // Only on the thread that installed it, and only when the handler is not running on it.
    stack_t current {};
    if (::sigaltstack(nullptr, &current) == 0 && current.ss_sp == g_alt_stack &&
        !(current.ss_flags & SS_ONSTACK)) {
      ::sigaltstack(&plan->old_alt_stack, nullptr);
    }
  }
  delete plan;
  g_owner = nullptr;
  owns_signal_handlers_ = false;
}

Status InstallRestoreOnSignal(SysfsCpufreq* knob) {
  if (knob == nullptr) return InvalidArgumentError("InstallRestoreOnSignal: knob must not be null");
  return knob->InstallRestoreOnSignal();
}

}  // namespace parvis::rtm
