// libFuzzer target: the sysfs readers of the run-time manager, i.e. the contents of cpufreq,
// RAPL powercap and hwmon files (include/parvis/runtime/cpufreq.h, power_sensor.h), served by an
// in-memory tree built from the input (fake_sysfs.h documents the format).
//
// Steps: SysfsCpufreq::Open, then, if it worked, SetKhz to the lowest and the highest offered
// frequency, one frequency that is not offered (must be InvalidArgument), CurrentKhz and Restore
// twice; then DiscoverPowerSensor and three EnergyJ reads. Options: "--- @cpus" (cpu numbers),
// "--- @step" (fallback_step_khz), "--- @hwmon_name".
// Invariants: errors carry a message naming the file or the root; offered frequencies ascending
// and unique; after a successful Restore every governor/min/max file that was written holds its
// value from Open again, and a second Restore writes nothing; energy finite, and for RAPL never
// decreasing. docs/fuzzing.md.
#include <charconv>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>

#include "fake_sysfs.h"
#include "fuzz_util.h"
#include "parvis/runtime/cpufreq.h"
#include "parvis/runtime/power_sensor.h"

namespace {

using parvis::fuzz::CheckError;
using parvis::fuzz::FakeSysfs;

std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

void FuzzCpufreq(const std::shared_ptr<FakeSysfs>& fs) {
  parvis::rtm::CpufreqOptions o;
  o.sysfs_root = FakeSysfs::kRoot;
  o.fs = fs;
  std::istringstream cpus(fs->Option("cpus"));
  for (int c; cpus >> c && o.cpus.size() < 64;) o.cpus.push_back(c);
  const std::string step = Trim(fs->Option("step"));
  if (!step.empty()) {
    int v = 0;
    auto [p, ec] = std::from_chars(step.data(), step.data() + step.size(), v);
    if (ec == std::errc()) o.fallback_step_khz = v;
  }
  auto knob = parvis::rtm::SysfsCpufreq::Open(o);
  if (!knob.ok()) {
    // Messages name a path under the root, or an option ("SysfsCpufreq::Open: ...").
    const std::string& m = knob.status().message();
    CheckError(knob.status(), m.find(FakeSysfs::kRoot) != std::string::npos
                                  ? FakeSysfs::kRoot
                                  : "SysfsCpufreq::Open");
    return;
  }
  FUZZ_CHECK(fs->writes() == 0, "Open wrote to sysfs");
  parvis::rtm::SysfsCpufreq& k = **knob;
  const std::vector<int> khz = k.AvailableKhz();
  FUZZ_CHECK(!khz.empty(), "Open succeeded with no common frequency");
  for (size_t i = 1; i < khz.size(); ++i) {
    FUZZ_CHECK(khz[i - 1] < khz[i], "AvailableKhz not ascending and unique");
  }
  const std::vector<parvis::rtm::CpufreqPolicyInfo> policies = k.Policies();
  FUZZ_CHECK(!policies.empty(), "no policies");

  for (int f : {khz.front(), khz.back()}) {
    parvis::Status st = k.SetKhz(f);
    if (!st.ok()) CheckError(st, FakeSysfs::kRoot);
  }
  if (khz.back() < 2147483647) {
    parvis::Status st = k.SetKhz(khz.back() + 1);
    FUZZ_CHECK(st.code() == parvis::StatusCode::kInvalidArgument,
               "SetKhz of a frequency not offered: " + st.ToString());
    FUZZ_CHECK(!st.message().empty(), "empty message");
  }
  auto cur = k.CurrentKhz();
  if (!cur.ok()) CheckError(cur.status(), FakeSysfs::kRoot);

  parvis::Status restored = k.Restore();
  if (!restored.ok()) {
    CheckError(restored, FakeSysfs::kRoot);
    return;
  }
  for (const auto& p : policies) {
    const std::string gov = p.dir + "/scaling_governor";
    if (fs->Written(gov)) {
      auto g = fs->ReadFile(gov);
      FUZZ_CHECK(g.ok() && Trim(*g) == p.governor,
                 gov + " not restored to \"" + p.governor + "\"");
    }
    for (const auto& [name, want] : {std::pair<const char*, int>{"scaling_min_freq", p.min_khz},
                                     std::pair<const char*, int>{"scaling_max_freq", p.max_khz}}) {
      const std::string file = p.dir + "/" + name;
      if (!fs->Written(file)) continue;
      auto v = fs->ReadFile(file);
      // Compared as numbers: a file the driver never changed (!ignore) may spell it "0714000".
      const std::string got = v.ok() ? Trim(*v) : "";
      long long n = -1;
      auto [end, ec] = std::from_chars(got.data(), got.data() + got.size(), n);
      FUZZ_CHECK(ec == std::errc() && end == got.data() + got.size() && n == want,
                 file + " not restored to " + std::to_string(want) + ": holds \"" + got + "\"");
    }
  }
  const int writes = fs->writes();
  parvis::Status again = k.Restore();
  FUZZ_CHECK(again.ok(), "second Restore failed: " + again.message());
  FUZZ_CHECK(fs->writes() == writes, "second Restore wrote again");
}

void FuzzPowerSensor(const std::shared_ptr<FakeSysfs>& fs) {
  parvis::rtm::PowerSensorOptions o;
  o.sysfs_root = FakeSysfs::kRoot;
  o.fs = fs;
  auto clock = std::make_shared<double>(100.0);
  o.now_s = [clock] { return *clock += 0.25; };
  // An option from the command line, not a sysfs value: one line (the messages echo it).
  const std::string hwmon_name = Trim(fs->Option("hwmon_name"));
  o.hwmon_name = hwmon_name.substr(0, hwmon_name.find('\n'));
  auto sensor = parvis::rtm::DiscoverPowerSensor(o);
  if (!sensor.ok()) {
    CheckError(sensor.status(), FakeSysfs::kRoot);
    return;
  }
  const std::string name = (*sensor)->Name();
  FUZZ_CHECK(!name.empty(), "empty sensor name");
  const bool rapl = name.rfind("rapl(", 0) == 0;
  double last = 0;
  for (int i = 0; i < 3; ++i) {
    auto e = (*sensor)->EnergyJ();
    if (!e.ok()) {
      CheckError(e.status(), FakeSysfs::kRoot);
      continue;
    }
    FUZZ_CHECK(std::isfinite(*e), "energy not finite");
    if (rapl) {
      FUZZ_CHECK(*e >= last, "RAPL energy went down from " + std::to_string(last) + " to " +
                                 std::to_string(*e) + " J");
      last = *e;
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text = parvis::fuzz::AsText(data, size);
  FuzzCpufreq(std::make_shared<FakeSysfs>(text));
  FuzzPowerSensor(std::make_shared<FakeSysfs>(text));
  return 0;
}
