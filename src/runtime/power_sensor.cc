#include "parvis/runtime/power_sensor.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <optional>
#include <utility>

#include "parvis/core/message_text.h"
#include "runtime/text_util.h"

namespace parvis::rtm {
namespace {

using internal::Trim;

template <typename T>
std::optional<T> ParseNumber(const std::string& text) {
  T v{};
  const char* b = text.data();
  const char* e = b + text.size();
  auto [ptr, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || ptr != e || b == e) return std::nullopt;
  return v;
}

// N where name == prefix + N + suffix with N decimal digits; -1 otherwise.
long IndexOf(const std::string& name, const std::string& prefix, const std::string& suffix) {
  if (name.size() <= prefix.size() + suffix.size()) return -1;
  if (name.compare(0, prefix.size(), prefix) != 0) return -1;
  if (name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) return -1;
  const std::string digits =
      name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  if (digits.find_first_not_of("0123456789") != std::string::npos) return -1;
  auto v = ParseNumber<long>(digits);
  return v ? *v : -1;
}

std::vector<std::pair<long, std::string>> Indexed(const std::vector<std::string>& names,
                                                  const std::string& prefix,
                                                  const std::string& suffix) {
  std::vector<std::pair<long, std::string>> out;
  for (const auto& n : names) {
    const long k = IndexOf(n, prefix, suffix);
    if (k >= 0) out.emplace_back(k, n);
  }
  std::sort(out.begin(), out.end());
  return out;
}

Result<std::string> ReadText(SysfsFs& fs, const std::string& path) {
  auto r = fs.ReadFile(path);
  if (!r.ok()) return r.status();
  return Trim(*r);
}

template <typename T>
Result<T> ReadNumber(SysfsFs& fs, const std::string& path, const char* what) {
  auto r = ReadText(fs, path);
  if (!r.ok()) return r.status();
  auto v = ParseNumber<T>(*r);
  if (!v) return DataLossError(path + ": expected " + what + ", got " + QuoteForMessage(*r));
  return *v;
}

// Device and zone names read from sysfs end up in messages, sensor names, plot titles and JSON
// output, and a --sysfs-root tree may be written by anyone: only the characters kernel drivers
// use are accepted (hwmon names hold no '-', ' ' or '*'; RAPL zones are "package-0", "dram").
constexpr size_t kMaxSysfsNameBytes = 64;
bool PlainSysfsName(const std::string& s) {
  if (s.empty() || s.size() > kMaxSysfsNameBytes) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-' || c == '.' || c == ':';
  });
}

std::string RefusedName(const std::string& name) {
  return "name " + QuoteForMessage(name, 16) + " refused: not 1.." +
         std::to_string(kMaxSysfsNameBytes) + " letters, digits, '_', '-', '.', ':'";
}

// An optional text file: "" when it does not exist.
Result<std::string> ReadOptionalText(SysfsFs& fs, const std::string& path) {
  auto r = ReadText(fs, path);
  if (!r.ok() && r.status().code() == StatusCode::kNotFound) return std::string();
  return r;
}

Status CheckRoot(SysfsFs& fs, const std::string& root) {
  if (root.empty()) return InvalidArgumentError("sysfs_root must not be empty");
  if (!fs.ListDir(root).ok()) {
    return NotFoundError("sysfs root \"" + root + "\" does not exist or is not a directory");
  }
  return Status::Ok();
}

Result<uint64_t> ReadEnergyUj(SysfsFs& fs, const std::string& zone_dir) {
  const std::string path = zone_dir + "/energy_uj";
  auto v = ReadNumber<uint64_t>(fs, path, "an energy in microjoules");
  if (!v.ok() && v.status().code() == StatusCode::kPermissionDenied) {
    return PermissionDeniedError(
        path +
        ": energy_uj is readable by root only on current kernels (CVE-2020-8694); run "
        "as root, or as root grant read access (chmod a+r " +
        path + ")");
  }
  return v;
}

// What one list of skipped zones or seen devices may take of a message. DiscoverPowerSensor joins
// the RAPL and the hwmon message, and the whole must stay one readable line of at most 1 KiB
// (docs/fuzzing.md) however many entries a hostile tree holds.
constexpr size_t kListBytes = 200;

// What each sensor looks for, said in its Unavailable message whether the folder is missing or
// holds nothing usable.
constexpr const char* kRaplLookedFor = "looked for intel-rapl:N package zones";
constexpr const char* kHwmonLookedFor =
    "looked for hwmon*/power*_input, power*_average, or curr*_input with a matching in*_input";

}  // namespace

// ---------------------------------------------------------------------------------------------
// RAPL

Result<std::unique_ptr<RaplSensor>> RaplSensor::Open(const PowerSensorOptions& options) {
  std::shared_ptr<SysfsFs> fsp = options.fs ? options.fs : RealSysfs();
  SysfsFs& fs = *fsp;
  PARVIS_RETURN_IF_ERROR(CheckRoot(fs, options.sysfs_root));
  const std::string base = options.sysfs_root + "/class/powercap";
  auto names = fs.ListDir(base);
  if (!names.ok()) {
    return UnavailableError("no RAPL: " + base + " does not exist (" + kRaplLookedFor +
                            "; no powercap driver: not an Intel or AMD Zen CPU with RAPL, or a "
                            "virtual machine)");
  }
  std::unique_ptr<RaplSensor> s(new RaplSensor());
  s->fs_ = fsp;
  std::vector<std::string> skipped;
  for (const auto& [index, entry] : Indexed(*names, "intel-rapl:", "")) {
    Zone z;
    z.dir = base + "/" + entry;
    auto name = ReadOptionalText(fs, z.dir + "/name");
    if (!name.ok()) return name.status();
    z.name = *name;
    if (!z.name.empty() && !PlainSysfsName(z.name)) {
      skipped.push_back(entry + " (" + RefusedName(z.name) + ")");
      continue;
    }
    if (!z.name.empty() && z.name.rfind("package", 0) != 0) {  // "psys" contains the packages
      skipped.push_back(entry + " (" + z.name + ")");
      continue;
    }
    auto range = ReadNumber<uint64_t>(fs, z.dir + "/max_energy_range_uj", "microjoules");
    if (!range.ok()) return range.status();
    if (*range == 0) return DataLossError(z.dir + "/max_energy_range_uj: is 0");
    z.max_range_uj = *range;
    auto e = ReadEnergyUj(fs, z.dir);
    if (!e.ok()) return e.status();
    z.last_uj = *e;
    s->zones_.push_back(std::move(z));
  }
  if (s->zones_.empty()) {
    std::string m = "no RAPL package zones under " + base + " (" + kRaplLookedFor;
    if (!skipped.empty()) {
      m += "; skipped" + ListForMessage(skipped, kListBytes);
    }
    return UnavailableError(m + ")");
  }
  return s;
}

std::string RaplSensor::Name() const {
  std::string n = "rapl(";
  for (size_t i = 0; i < zones_.size(); ++i) {
    if (i) n += "+";
    n += zones_[i].name.empty() ? zones_[i].dir.substr(zones_[i].dir.rfind('/') + 1)
                                : zones_[i].name;
  }
  return n + ")";
}

Result<double> RaplSensor::EnergyJ() {
  std::vector<uint64_t> now(zones_.size());
  for (size_t i = 0; i < zones_.size(); ++i) {
    auto e = ReadEnergyUj(*fs_, zones_[i].dir);
    if (!e.ok()) return e.status();
    now[i] = *e;
  }
  for (size_t i = 0; i < zones_.size(); ++i) {
    Zone& z = zones_[i];
    // The counter runs 0 .. max_range_uj and starts again at 0; one wrap at most between reads.
    const uint64_t delta =
        now[i] >= z.last_uj
            ? now[i] - z.last_uj
            : (z.max_range_uj >= z.last_uj ? z.max_range_uj - z.last_uj : 0) + now[i];
    total_uj_ += delta;
    z.last_uj = now[i];
  }
  return static_cast<double>(total_uj_) * 1e-6;
}

// ---------------------------------------------------------------------------------------------
// hwmon

namespace {

// The channels of one hwmon attribute directory; empty when it has none.
Result<std::vector<HwmonSensor::Channel>> FindChannels(SysfsFs& fs, const std::string& dir) {
  std::vector<HwmonSensor::Channel> out;
  auto names = fs.ListDir(dir);
  if (!names.ok()) return out;
  auto has = [&](const std::string& n) {
    return std::binary_search(names->begin(), names->end(), n);
  };
  std::vector<long> power_index;
  for (const auto& [k, n] : Indexed(*names, "power", "_input")) power_index.push_back(k);
  for (const auto& [k, n] : Indexed(*names, "power", "_average")) {
    if (!has("power" + std::to_string(k) + "_input")) power_index.push_back(k);
  }
  std::sort(power_index.begin(), power_index.end());
  for (long k : power_index) {
    const std::string input = "power" + std::to_string(k) + "_input";
    HwmonSensor::Channel c;
    c.power_file = dir + "/" + (has(input) ? input : "power" + std::to_string(k) + "_average");
    c.label = "power" + std::to_string(k);
    out.push_back(std::move(c));
  }
  if (!out.empty()) return out;

  const auto ins = Indexed(*names, "in", "_input");
  std::vector<std::string> in_labels;
  for (const auto& [k, n] : ins) {
    auto l = ReadOptionalText(fs, dir + "/in" + std::to_string(k) + "_label");
    if (!l.ok()) return l.status();
    in_labels.push_back(*l);
  }
  for (const auto& [k, n] : Indexed(*names, "curr", "_input")) {
    auto label = ReadOptionalText(fs, dir + "/curr" + std::to_string(k) + "_label");
    if (!label.ok()) return label.status();
    long match = -1;
    for (size_t i = 0; i < ins.size() && !label->empty(); ++i) {
      if (in_labels[i] == *label) match = ins[i].first;
    }
    if (match < 0 && has("in" + std::to_string(k) + "_input")) match = k;
    if (match < 0) continue;
    HwmonSensor::Channel c;
    c.curr_file = dir + "/" + n;
    c.in_file = dir + "/in" + std::to_string(match) + "_input";
    c.label = "curr" + std::to_string(k) + "*in" + std::to_string(match);
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace

Result<std::unique_ptr<HwmonSensor>> HwmonSensor::Open(const PowerSensorOptions& options) {
  std::shared_ptr<SysfsFs> fsp = options.fs ? options.fs : RealSysfs();
  SysfsFs& fs = *fsp;
  PARVIS_RETURN_IF_ERROR(CheckRoot(fs, options.sysfs_root));
  const std::string base = options.sysfs_root + "/class/hwmon";
  auto names = fs.ListDir(base);
  if (!names.ok()) {
    return UnavailableError("no hwmon power sensor: " + base + " does not exist (" +
                            kHwmonLookedFor + ")");
  }
  std::unique_ptr<HwmonSensor> s(new HwmonSensor());
  s->fs_ = fsp;
  std::vector<std::string> seen;
  for (const auto& [index, entry] : Indexed(*names, "hwmon", "")) {
    const std::string dev = base + "/" + entry;
    // Drivers before Linux 5.x kept the attributes in hwmonN/device/.
    for (const std::string& dir : {dev, dev + "/device"}) {
      auto name = ReadOptionalText(fs, dir + "/name");
      if (!name.ok()) return name.status();
      if (!name->empty() && !PlainSysfsName(*name)) {
        seen.push_back(entry + " (" + RefusedName(*name) + ")");
        continue;
      }
      if (!name->empty()) seen.push_back(entry + " (" + *name + ")");
      if (!options.hwmon_name.empty() && *name != options.hwmon_name) continue;
      auto channels = FindChannels(fs, dir);
      if (!channels.ok()) return channels.status();
      if (channels->empty()) continue;
      s->device_dir_ = dir;
      s->device_name_ = name->empty() ? entry : *name;
      s->channels_ = std::move(*channels);
      break;
    }
    if (!s->channels_.empty()) break;
  }
  if (s->channels_.empty()) {
    std::string m = "no hwmon power sensor under " + base;
    if (!options.hwmon_name.empty()) m += " named " + QuoteForMessage(options.hwmon_name, 32);
    m += std::string(" (") + kHwmonLookedFor + "; devices:";
    m += seen.empty() ? " none" : ListForMessage(seen, kListBytes);
    return UnavailableError(m + ")");
  }
  s->now_s_ = options.now_s ? options.now_s : [] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  };
  auto w = s->PowerW();
  if (!w.ok()) return w.status();
  s->last_w_ = *w;
  s->last_t_s_ = s->now_s_();
  return s;
}

std::string HwmonSensor::Name() const {
  std::string n = "hwmon(" + device_name_ + ":";
  for (size_t i = 0; i < channels_.size(); ++i) n += (i ? "+" : " ") + channels_[i].label;
  return n + ")";
}

Result<double> HwmonSensor::PowerW() {
  double uw = 0;
  for (const Channel& c : channels_) {
    if (!c.power_file.empty()) {
      auto p = ReadNumber<int64_t>(*fs_, c.power_file, "a power in microwatts");
      if (!p.ok()) return p.status();
      uw += static_cast<double>(*p);
    } else {
      auto ma = ReadNumber<int64_t>(*fs_, c.curr_file, "a current in milliamps");
      if (!ma.ok()) return ma.status();
      auto mv = ReadNumber<int64_t>(*fs_, c.in_file, "a voltage in millivolts");
      if (!mv.ok()) return mv.status();
      uw += static_cast<double>(*ma) * static_cast<double>(*mv);  // mA * mV = uW
    }
  }
  return uw * 1e-6;
}

Result<double> HwmonSensor::EnergyJ() {
  auto w = PowerW();
  if (!w.ok()) return w.status();
  const double t = now_s_();
  if (t < last_t_s_) {
    return InvalidArgumentError("HwmonSensor: now_s went backwards, from " +
                                std::to_string(last_t_s_) + " s to " + std::to_string(t) + " s");
  }
  total_j_ += 0.5 * (last_w_ + *w) * (t - last_t_s_);
  last_w_ = *w;
  last_t_s_ = t;
  return total_j_;
}

// ---------------------------------------------------------------------------------------------
// Discovery

Result<std::unique_ptr<PowerSensor>> DiscoverPowerSensor(const std::string& sysfs_root) {
  PowerSensorOptions o;
  o.sysfs_root = sysfs_root;
  return DiscoverPowerSensor(o);
}

Result<std::unique_ptr<PowerSensor>> DiscoverPowerSensor(const PowerSensorOptions& options) {
  std::shared_ptr<SysfsFs> fs = options.fs ? options.fs : RealSysfs();
  PARVIS_RETURN_IF_ERROR(CheckRoot(*fs, options.sysfs_root));
  auto rapl = RaplSensor::Open(options);
  if (rapl.ok()) return std::unique_ptr<PowerSensor>(std::move(*rapl));
  auto hwmon = HwmonSensor::Open(options);
  if (hwmon.ok()) return std::unique_ptr<PowerSensor>(std::move(*hwmon));
  if (rapl.status().code() == StatusCode::kPermissionDenied &&
      hwmon.status().code() == StatusCode::kUnavailable) {
    return rapl.status();
  }
  if (hwmon.status().code() != StatusCode::kUnavailable) return hwmon.status();
  if (rapl.status().code() != StatusCode::kUnavailable) return rapl.status();
  // Each part says what it looked for and what it found; the root is the one thing they share.
  return UnavailableError("no power sensor under " + options.sysfs_root + ": " +
                          rapl.status().message() + "; " + hwmon.status().message() +
                          "; energy and power are unavailable");
}

}  // namespace parvis::rtm
