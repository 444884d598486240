// RaplSensor, HwmonSensor and DiscoverPowerSensor against fake powercap and hwmon trees in temp
// dirs. Unreadable energy_uj (mode 0400 on current kernels) cannot be produced with chmod when
// the tests run as root, so it is injected with a file-system decorator (PowerScriptedFs).

#include "parvis/runtime/power_sensor.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cerrno>
#include <chrono>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "test_util.h"

namespace parvis::rtm {
namespace {

namespace fs = std::filesystem;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

void Put(const fs::path& file, const std::string& value) {
  fs::create_directories(file.parent_path());
  WriteText(file.string(), value + "\n");
}

// <root>/class/powercap/<entry> with name, max_energy_range_uj and energy_uj.
fs::path MakeZone(const fs::path& root, const std::string& entry, const std::string& name,
                  uint64_t energy_uj, uint64_t max_uj = 262143328850ULL) {
  const fs::path z = root / "class/powercap" / entry;
  Put(z / "name", name);
  Put(z / "max_energy_range_uj", std::to_string(max_uj));
  Put(z / "energy_uj", std::to_string(energy_uj));
  Put(z / "enabled", "1");
  return z;
}

using parvis::testing::EndsWith;

// Real files, except that reads of paths ending in a key fail with the given errno.
class PowerScriptedFs final : public SysfsFs {
 public:
  std::map<std::string, int> read_errno;
  Result<std::string> ReadFile(const std::string& path) override {
    for (const auto& [suffix, err] : read_errno) {
      if (!EndsWith(path, suffix)) continue;
      const std::string m =
          path + ": cannot open for reading: injected errno " + std::to_string(err);
      if (err == EACCES || err == EPERM) return PermissionDeniedError(m);
      return IoError(m);
    }
    return real_->ReadFile(path);
  }
  Status WriteFile(const std::string& path, const std::string& text) override {
    return real_->WriteFile(path, text);
  }
  Result<std::vector<std::string>> ListDir(const std::string& path) override {
    return real_->ListDir(path);
  }
  std::string Resolve(const std::string& path) override { return real_->Resolve(path); }

 private:
  std::shared_ptr<SysfsFs> real_ = RealSysfs();
};

PowerSensorOptions Opts(const TempDir& t) {
  PowerSensorOptions o;
  o.sysfs_root = t.path().string();
  return o;
}

// ---------------------------------------------------------------------------------------------
// RAPL

TEST(RaplSensor, SumsTopLevelPackageZonesOnly) {
  TempDir t;
  const fs::path p0 = MakeZone(t.path(), "intel-rapl:0", "package-0", 1000000);
  MakeZone(t.path(), "intel-rapl:0:0", "core", 500000);  // subzone of package 0
  MakeZone(t.path(), "intel-rapl:0:1", "uncore", 100000);
  const fs::path p1 = MakeZone(t.path(), "intel-rapl:1", "package-1", 7000000);
  const fs::path psys = MakeZone(t.path(), "intel-rapl:2", "psys", 9000000);  // contains packages
  MakeZone(t.path(), "intel-rapl-mmio:0", "package-0", 1000000);   // same package, other interface
  fs::create_directories(t.path() / "class/powercap/intel-rapl");  // the control type itself
  auto s = RaplSensor::Open(Opts(t));
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ((*s)->Name(), "rapl(package-0+package-1)");
  ASSERT_EQ((*s)->Zones().size(), 2u);
  auto e0 = (*s)->EnergyJ();
  ASSERT_TRUE(e0.ok());
  EXPECT_DOUBLE_EQ(*e0, 0.0);
  Put(p0 / "energy_uj", "3500000");  // +2.5 J
  Put(p1 / "energy_uj", "7250000");  // +0.25 J
  Put(psys / "energy_uj", "99000000");
  Put(p0.parent_path() / "intel-rapl:0:0/energy_uj", "99000000");
  auto e1 = (*s)->EnergyJ();
  ASSERT_TRUE(e1.ok());
  EXPECT_NEAR(*e1, 2.75, 1e-9);
}

TEST(RaplSensor, CounterWrapIsHandledPerZone) {
  TempDir t;
  const fs::path a = MakeZone(t.path(), "intel-rapl:0", "package-0", 999000, 1000000);
  const fs::path b = MakeZone(t.path(), "intel-rapl:1", "package-1", 10, 5000000);
  auto s = RaplSensor::Open(Opts(t));
  ASSERT_TRUE(s.ok());
  Put(a / "energy_uj", "500");   // wrapped: 1000 to the top, then 500
  Put(b / "energy_uj", "2010");  // no wrap: +2000
  auto e = (*s)->EnergyJ();
  ASSERT_TRUE(e.ok());
  EXPECT_NEAR(*e, (1000 + 500 + 2000) * 1e-6, 1e-12);
  Put(a / "energy_uj", "999999");  // +999499, no wrap
  Put(b / "energy_uj", "1");       // wrapped: 5000000 - 2010 + 1
  auto e2 = (*s)->EnergyJ();
  ASSERT_TRUE(e2.ok());
  EXPECT_NEAR(*e2, (3500 + 999499 + (5000000 - 2010) + 1) * 1e-6, 1e-12);
  // Monotonic over several wraps.
  double last = *e2;
  for (int i = 0; i < 5; ++i) {
    Put(a / "energy_uj", std::to_string((i * 400000) % 1000000));
    auto ei = (*s)->EnergyJ();
    ASSERT_TRUE(ei.ok());
    EXPECT_GE(*ei, last);
    last = *ei;
  }
}

TEST(RaplSensor, UnreadableEnergyIsPermissionDeniedNamingTheCve) {
  TempDir t;
  MakeZone(t.path(), "intel-rapl:0", "package-0", 1);
  auto sfs = std::make_shared<PowerScriptedFs>();
  sfs->read_errno["intel-rapl:0/energy_uj"] = EACCES;
  PowerSensorOptions o = Opts(t);
  o.fs = sfs;
  auto s = RaplSensor::Open(o);
  EXPECT_EQ(s.status().code(), StatusCode::kPermissionDenied);
  EXPECT_NE(s.status().message().find(
                "energy_uj is readable by root only on current kernels (CVE-2020-8694)"),
            std::string::npos)
      << s.status().message();
  EXPECT_NE(s.status().message().find("intel-rapl:0/energy_uj"), std::string::npos);
}

TEST(RaplSensor, PermissionLostAfterOpenFailsWithoutLosingEnergy) {
  TempDir t;
  const fs::path z = MakeZone(t.path(), "intel-rapl:0", "package-0", 1000000);
  auto sfs = std::make_shared<PowerScriptedFs>();
  PowerSensorOptions o = Opts(t);
  o.fs = sfs;
  auto s = RaplSensor::Open(o);
  ASSERT_TRUE(s.ok());
  Put(z / "energy_uj", "2000000");
  sfs->read_errno["energy_uj"] = EACCES;
  EXPECT_EQ((*s)->EnergyJ().status().code(), StatusCode::kPermissionDenied);
  sfs->read_errno.clear();
  auto e = (*s)->EnergyJ();
  ASSERT_TRUE(e.ok());
  EXPECT_NEAR(*e, 1.0, 1e-12);
}

// A tree of many skipped zones and devices (the fuzzer's crash-c40cc126: 1097 bytes before the
// lists were bounded) gives one line of at most 1 KiB that still names the first of them.
TEST(DiscoverPowerSensor, ManySkippedEntriesGiveABoundedMessage) {
  TempDir t;
  for (int i = 0; i < 300; ++i) {
    MakeZone(t.path(), "intel-rapl:" + std::to_string(i),
             i % 2 ? "psys" : "bad name\n" + std::string(80, 'x'), 1);
    Put(t.path() / ("class/hwmon/hwmon" + std::to_string(i)) / "name", "acpitz");
  }
  PowerSensorOptions o = Opts(t);
  o.hwmon_name = std::string(5000, 'n');
  auto r = DiscoverPowerSensor(o);
  ASSERT_EQ(r.status().code(), StatusCode::kUnavailable) << r.status().ToString();
  const std::string& m = r.status().message();
  EXPECT_LE(m.size(), 1024u) << m;
  EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  EXPECT_NE(m.find("intel-rapl:0 (name \"bad name\\n"), std::string::npos) << m;
  EXPECT_NE(m.find("hwmon0 (acpitz)"), std::string::npos) << m;
  EXPECT_NE(m.find("more"), std::string::npos) << m;
}

TEST(RaplSensor, MissingZonesAreUnavailable) {
  TempDir t;
  auto none = RaplSensor::Open(Opts(t));  // no class/powercap at all
  EXPECT_EQ(none.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(none.status().message().find("class/powercap"), std::string::npos);

  fs::create_directories(t.path() / "class/powercap/intel-rapl");
  MakeZone(t.path(), "intel-rapl:0:0", "core", 1);  // a subzone without its package
  MakeZone(t.path(), "intel-rapl:1", "psys", 1);
  auto only_sub = RaplSensor::Open(Opts(t));
  EXPECT_EQ(only_sub.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(only_sub.status().message().find("no RAPL package zones"), std::string::npos);
  EXPECT_NE(only_sub.status().message().find("psys"), std::string::npos);

  PowerSensorOptions o;
  o.sysfs_root = "/nonexistent/parvis-sys";
  auto root = RaplSensor::Open(o);
  EXPECT_EQ(root.status().code(), StatusCode::kNotFound);
  EXPECT_NE(root.status().message().find("/nonexistent/parvis-sys"), std::string::npos);
}

TEST(RaplSensor, ZoneFileVanishingOrGarbageIsAnErrorNamingTheFile) {
  TempDir t;
  const fs::path z = MakeZone(t.path(), "intel-rapl:0", "package-0", 5);
  auto s = RaplSensor::Open(Opts(t));
  ASSERT_TRUE(s.ok());
  fs::remove(z / "energy_uj");
  auto gone = (*s)->EnergyJ();
  EXPECT_EQ(gone.status().code(), StatusCode::kNotFound);
  EXPECT_NE(gone.status().message().find((z / "energy_uj").string()), std::string::npos);
  Put(z / "energy_uj", "lots");
  EXPECT_EQ((*s)->EnergyJ().status().code(), StatusCode::kDataLoss);
  Put(z / "energy_uj", "1000005");
  auto e = (*s)->EnergyJ();
  ASSERT_TRUE(e.ok());
  EXPECT_NEAR(*e, 1.0, 1e-12);

  TempDir t2;
  const fs::path z2 = MakeZone(t2.path(), "intel-rapl:0", "package-0", 5);
  fs::remove(z2 / "max_energy_range_uj");
  EXPECT_EQ(RaplSensor::Open(Opts(t2)).status().code(), StatusCode::kNotFound);
}

// ---------------------------------------------------------------------------------------------
// hwmon

struct FakeClock {
  double t = 100.0;
  std::function<double()> Fn() {
    return [this] { return t; };
  }
};

TEST(HwmonSensor, PowerInputIsIntegratedWithTheInjectedClock) {
  TempDir t;
  const fs::path h0 = t.path() / "class/hwmon/hwmon0";
  Put(h0 / "name", "acpitz");
  Put(h0 / "temp1_input", "45000");
  const fs::path h1 = t.path() / "class/hwmon/hwmon1";
  Put(h1 / "name", "fam15h_power");
  Put(h1 / "power1_input", "20000000");  // 20 W
  FakeClock clock;
  PowerSensorOptions o = Opts(t);
  o.now_s = clock.Fn();
  auto s = HwmonSensor::Open(o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ((*s)->Name(), "hwmon(fam15h_power: power1)");
  clock.t = 102.0;
  Put(h1 / "power1_input", "30000000");  // 30 W
  auto e = (*s)->EnergyJ();
  ASSERT_TRUE(e.ok());
  EXPECT_NEAR(*e, 50.0, 1e-9);  // trapezoid: (20 + 30) / 2 * 2 s
  clock.t = 102.5;
  auto e2 = (*s)->EnergyJ();
  ASSERT_TRUE(e2.ok());
  EXPECT_NEAR(*e2, 65.0, 1e-9);
  auto w = (*s)->PowerW();
  ASSERT_TRUE(w.ok());
  EXPECT_NEAR(*w, 30.0, 1e-12);
  clock.t = 101.0;
  auto back = (*s)->EnergyJ();
  EXPECT_EQ(back.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(back.status().message().find("backwards"), std::string::npos);
}

TEST(HwmonSensor, SumsPowerChannelsAndFallsBackToAverage) {
  TempDir t;
  const fs::path h = t.path() / "class/hwmon/hwmon3";
  Put(h / "name", "amdgpu");
  Put(h / "power1_average", "15000000");  // no power1_input: average used
  Put(h / "power2_input", "5000000");
  Put(h / "power2_average", "999000000");  // ignored: power2_input exists
  auto s = HwmonSensor::Open(Opts(t));
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ((*s)->Name(), "hwmon(amdgpu: power1+power2)");
  auto w = (*s)->PowerW();
  ASSERT_TRUE(w.ok());
  EXPECT_NEAR(*w, 20.0, 1e-12);
}

TEST(HwmonSensor, CurrentTimesVoltageMatchedByLabel) {
  TempDir t;
  const fs::path h = t.path() / "class/hwmon/hwmon0";
  Put(h / "name", "ina3221");
  Put(h / "in1_label", "VDD_IN");
  Put(h / "in1_input", "5000");  // mV
  Put(h / "in2_label", "VDD_CPU");
  Put(h / "in2_input", "1000");
  Put(h / "curr1_label", "VDD_CPU");  // labels cross the indices
  Put(h / "curr1_input", "1000");     // mA: 1 A * 1 V = 1 W
  Put(h / "curr2_label", "VDD_IN");
  Put(h / "curr2_input", "500");  // 0.5 A * 5 V = 2.5 W
  FakeClock clock;
  PowerSensorOptions o = Opts(t);
  o.now_s = clock.Fn();
  auto s = HwmonSensor::Open(o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ((*s)->Name(), "hwmon(ina3221: curr1*in2+curr2*in1)");
  auto w = (*s)->PowerW();
  ASSERT_TRUE(w.ok());
  EXPECT_NEAR(*w, 3.5, 1e-12);
  clock.t += 4.0;
  auto e = (*s)->EnergyJ();
  ASSERT_TRUE(e.ok());
  EXPECT_NEAR(*e, 14.0, 1e-9);
}

TEST(HwmonSensor, CurrentTimesVoltageMatchedByIndexAndUnpairedSkipped) {
  TempDir t;
  const fs::path h = t.path() / "class/hwmon/hwmon0";
  Put(h / "name", "ina2xx");
  Put(h / "in0_input", "12");  // shunt voltage, no matching current
  Put(h / "in1_input", "12000");
  Put(h / "curr1_input", "250");  // 3 W
  Put(h / "curr5_input", "100");  // no in5: skipped
  auto s = HwmonSensor::Open(Opts(t));
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ((*s)->Channels().size(), 1u);
  auto w = (*s)->PowerW();
  ASSERT_TRUE(w.ok());
  EXPECT_NEAR(*w, 3.0, 1e-12);
}

TEST(HwmonSensor, NameSelectsTheDeviceAndOldDeviceSubdirectoryWorks) {
  TempDir t;
  Put(t.path() / "class/hwmon/hwmon0/name", "first");
  Put(t.path() / "class/hwmon/hwmon0/power1_input", "1000000");
  const fs::path old = t.path() / "class/hwmon/hwmon1/device";
  Put(old / "name", "old_driver");
  Put(old / "power1_input", "7000000");
  PowerSensorOptions o = Opts(t);
  auto first = HwmonSensor::Open(o);
  ASSERT_TRUE(first.ok());
  EXPECT_EQ((*first)->Name(), "hwmon(first: power1)");
  o.hwmon_name = "old_driver";
  auto named = HwmonSensor::Open(o);
  ASSERT_TRUE(named.ok()) << named.status().ToString();
  auto w = (*named)->PowerW();
  ASSERT_TRUE(w.ok());
  EXPECT_NEAR(*w, 7.0, 1e-12);
  o.hwmon_name = "nope";
  auto none = HwmonSensor::Open(o);
  EXPECT_EQ(none.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(none.status().message().find("\"nope\""), std::string::npos);
}

TEST(HwmonSensor, NoPowerChannelIsUnavailableListingDevices) {
  TempDir t;
  Put(t.path() / "class/hwmon/hwmon0/name", "coretemp");
  Put(t.path() / "class/hwmon/hwmon0/temp1_input", "40000");
  Put(t.path() / "class/hwmon/hwmon1/name", "nct6775");
  Put(t.path() / "class/hwmon/hwmon1/in0_input", "1000");  // voltage without current
  auto s = HwmonSensor::Open(Opts(t));
  EXPECT_EQ(s.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(s.status().message().find("power*_input"), std::string::npos) << s.status().message();
  EXPECT_NE(s.status().message().find("coretemp"), std::string::npos);
  EXPECT_NE(s.status().message().find("nct6775"), std::string::npos);

  TempDir bare;
  EXPECT_EQ(HwmonSensor::Open(Opts(bare)).status().code(), StatusCode::kUnavailable);
}

TEST(HwmonSensor, GarbageValueIsDataLoss) {
  TempDir t;
  const fs::path h = t.path() / "class/hwmon/hwmon0";
  Put(h / "power1_input", "n/a");
  auto s = HwmonSensor::Open(Opts(t));
  EXPECT_EQ(s.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(s.status().message().find("power1_input"), std::string::npos);
}

// Issue 14: a hwmon `name` under --sysfs-root reached the plot script; names are now checked
// where they are read.
TEST(HwmonSensor, OddDeviceNameIsSkippedAndQuoted) {
  TempDir t;
  Put(t.path() / "class/hwmon/hwmon0/name", "inj\nsystem \"touch PWNED\"\n#");
  Put(t.path() / "class/hwmon/hwmon0/power1_input", "1000000");
  auto alone = HwmonSensor::Open(Opts(t));
  ASSERT_FALSE(alone.ok());
  EXPECT_EQ(alone.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(alone.status().message().find("refused"), std::string::npos)
      << alone.status().message();
  EXPECT_EQ(alone.status().message().find('\n'), std::string::npos) << alone.status().message();
  Put(t.path() / "class/hwmon/hwmon1/name", "ina3221");
  Put(t.path() / "class/hwmon/hwmon1/power1_input", "2000000");
  auto s = HwmonSensor::Open(Opts(t));
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ((*s)->Name(), "hwmon(ina3221: power1)");
}

TEST(RaplSensor, OddZoneNameIsSkipped) {
  TempDir t;
  MakeZone(t.path(), "intel-rapl:0", "package-0\x1b[31m", 1);
  auto s = RaplSensor::Open(Opts(t));
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kUnavailable);
  EXPECT_EQ(s.status().message().find('\x1b'), std::string::npos) << s.status().message();
  EXPECT_NE(s.status().message().find("refused"), std::string::npos) << s.status().message();
}

TEST(HwmonSensor, FifoOrHugeValueFailsInsteadOfHanging) {
  TempDir t;
  const fs::path h = t.path() / "class/hwmon/hwmon0";
  Put(h / "name", "ina3221");
  fs::create_directories(h);
  ASSERT_EQ(::mkfifo((h / "power1_input").c_str(), 0600), 0);
  auto s = HwmonSensor::Open(Opts(t));
  EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument) << s.status().ToString();
  fs::remove(h / "power1_input");
  WriteText((h / "power1_input").string(), std::string(1 << 20, '7'));
  s = HwmonSensor::Open(Opts(t));
  EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument) << s.status().ToString();
  EXPECT_LT(s.status().message().size(), 400u);
}

// ---------------------------------------------------------------------------------------------
// Discovery

TEST(PowerSensorDiscover, PrefersRaplOverHwmon) {
  TempDir t;
  MakeZone(t.path(), "intel-rapl:0", "package-0", 1);
  Put(t.path() / "class/hwmon/hwmon0/power1_input", "1000000");
  auto s = DiscoverPowerSensor(t.path().string());
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ((*s)->Name(), "rapl(package-0)");
}

TEST(PowerSensorDiscover, FallsBackToHwmon) {
  TempDir t;
  fs::create_directories(t.path() / "class/powercap");
  Put(t.path() / "class/hwmon/hwmon0/name", "ina3221");
  Put(t.path() / "class/hwmon/hwmon0/power1_input", "1000000");
  auto s = DiscoverPowerSensor(t.path().string());
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ((*s)->Name(), "hwmon(ina3221: power1)");
  // 1 W integrated over time: the energy grows between two readings (>= 0 could not fail).
  auto e1 = (*s)->EnergyJ();
  ASSERT_TRUE(e1.ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  auto e2 = (*s)->EnergyJ();
  ASSERT_TRUE(e2.ok());
  EXPECT_GT(*e2, *e1);
}

TEST(PowerSensorDiscover, NothingFoundIsUnavailableListingWhatWasLookedFor) {
  TempDir t;
  fs::create_directories(t.path() / "class");
  auto s = DiscoverPowerSensor(t.path().string());
  EXPECT_EQ(s.status().code(), StatusCode::kUnavailable);
  const std::string& m = s.status().message();
  EXPECT_NE(m.find("intel-rapl:N"), std::string::npos) << m;
  EXPECT_NE(m.find("power*_input"), std::string::npos) << m;
  EXPECT_NE(m.find("curr*_input"), std::string::npos) << m;
  EXPECT_NE(m.find("unavailable"), std::string::npos) << m;
}

TEST(PowerSensorDiscover, MissingRootIsNotFound) {
  auto s = DiscoverPowerSensor("/nonexistent/parvis-sys");
  EXPECT_EQ(s.status().code(), StatusCode::kNotFound);
  EXPECT_NE(s.status().message().find("/nonexistent/parvis-sys"), std::string::npos);
}

TEST(PowerSensorDiscover, UnreadableRaplWithoutHwmonIsPermissionDenied) {
  TempDir t;
  MakeZone(t.path(), "intel-rapl:0", "package-0", 1);
  auto sfs = std::make_shared<PowerScriptedFs>();
  sfs->read_errno["energy_uj"] = EACCES;
  PowerSensorOptions o = Opts(t);
  o.fs = sfs;
  auto s = DiscoverPowerSensor(o);
  EXPECT_EQ(s.status().code(), StatusCode::kPermissionDenied);
  EXPECT_NE(s.status().message().find("CVE-2020-8694"), std::string::npos);
  Put(t.path() / "class/hwmon/hwmon0/power1_input", "2000000");
  auto h = DiscoverPowerSensor(o);
  ASSERT_TRUE(h.ok()) << h.status().ToString();
  EXPECT_EQ((*h)->Name(), "hwmon(hwmon0: power1)");
}

TEST(PowerSensorThisMachine, DiscoveryReportsOrFailsCleanly) {
  // On the development VM there is neither powercap nor hwmon: Unavailable, never a number.
  auto s = DiscoverPowerSensor();
  if (s.ok()) {
    EXPECT_TRUE((*s)->EnergyJ().ok());
  } else {
    EXPECT_TRUE(s.status().code() == StatusCode::kUnavailable ||
                s.status().code() == StatusCode::kPermissionDenied)
        << s.status().ToString();
    RecordProperty("power", s.status().ToString());
  }
}

}  // namespace
}  // namespace parvis::rtm
