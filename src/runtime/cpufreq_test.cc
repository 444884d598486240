// SysfsCpufreq against fake cpufreq trees built in temp dirs.
//
// The tests run as root, where chmod does not stop a write, so the two driver behaviours that
// plain files cannot show are produced by a file-system decorator (CpufreqScriptedFs) in front
// of the real files: an injected errno on write (EACCES/EPERM/EROFS) and a write that is
// "accepted" but not applied, which is what active-mode intel_pstate/amd-pstate do to the value
// read back. (A symlink to /dev/null would swallow the write too, but it reads back "", which
// tests a parse error, not an ignored write.) One test also gets a genuine EACCES from the kernel
// as root: kernfs refuses O_WRONLY on a sysfs attribute without a store method even for root.
// The decorator can also enforce the pre-QoS kernel rule min <= max (EINVAL otherwise), which
// makes a wrong write order fail.

#include "parvis/runtime/cpufreq.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "parvis/core/file_read.h"
#include "test_util.h"

namespace parvis::rtm {
namespace {

namespace fs = std::filesystem;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

std::string ReadTrimmed(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

struct FakePolicy {
  std::string driver = "acpi-cpufreq";
  std::string governor = "ondemand";
  std::string governors = "conservative ondemand userspace powersave performance schedutil";
  std::string freqs = "2400000 2000000 1600000 1200000 800000 ";  // "" = no such file
  int cpuinfo_min = 800000;
  int cpuinfo_max = 2400000;
  int min = 800000;
  int max = 2400000;
  std::string setspeed = "<unsupported>";
  int cur = 1600000;
};

FakePolicy PstateActive() {
  FakePolicy p;
  p.driver = "intel_pstate";
  p.governor = "powersave";
  p.governors = "performance powersave";
  p.freqs = "";
  p.cpuinfo_min = 800000;
  p.cpuinfo_max = 3500000;
  p.min = 800000;
  p.max = 3500000;
  p.cur = 2100000;
  return p;
}

// <root>/devices/system/cpu/cpufreq/policyN with the given files, and cpuK/cpufreq links to it.
fs::path MakePolicy(const fs::path& root, int index, const FakePolicy& p, std::vector<int> cpus) {
  const fs::path cpu = root / "devices/system/cpu";
  const fs::path dir = cpu / "cpufreq" / ("policy" + std::to_string(index));
  fs::create_directories(dir);
  auto put = [&](const char* name, const std::string& v) {
    WriteText((dir / name).string(), v + "\n");
  };
  put("scaling_driver", p.driver);
  put("scaling_governor", p.governor);
  put("scaling_available_governors", p.governors);
  if (!p.freqs.empty()) put("scaling_available_frequencies", p.freqs);
  put("cpuinfo_min_freq", std::to_string(p.cpuinfo_min));
  put("cpuinfo_max_freq", std::to_string(p.cpuinfo_max));
  put("scaling_min_freq", std::to_string(p.min));
  put("scaling_max_freq", std::to_string(p.max));
  put("scaling_setspeed", p.setspeed);
  put("scaling_cur_freq", std::to_string(p.cur));
  std::string list;
  for (int c : cpus) {
    if (!list.empty()) list += ' ';
    list += std::to_string(c);
  }
  put("related_cpus", list);
  put("affected_cpus", list);
  for (int c : cpus) {
    const fs::path cdir = cpu / ("cpu" + std::to_string(c));
    fs::create_directories(cdir);
    fs::create_directory_symlink("../cpufreq/policy" + std::to_string(index), cdir / "cpufreq");
  }
  return dir;
}

using parvis::testing::EndsWith;

// Real files behind a script: injected errnos, ignored writes, a write log, and optionally the
// old kernel rule that scaling_min_freq may not exceed scaling_max_freq. Keys are path suffixes
// such as "policy0/scaling_governor".
class CpufreqScriptedFs final : public SysfsFs {
 public:
  std::map<std::string, int> write_errno;
  std::set<std::string> ignore_writes;
  bool enforce_min_le_max = false;
  std::vector<std::string> log;  // "policy0/scaling_min_freq=1200000"

  Result<std::string> ReadFile(const std::string& path) override { return real_->ReadFile(path); }
  Status WriteFile(const std::string& path, const std::string& text) override {
    const fs::path p(path);
    const std::string key = p.parent_path().filename().string() + "/" + p.filename().string();
    log.push_back(key + "=" + text);
    for (const auto& [suffix, err] : write_errno) {
      if (!EndsWith(path, suffix)) continue;
      const std::string m =
          path + ": cannot write \"" + text + "\": injected errno " + std::to_string(err);
      if (err == EACCES || err == EPERM || err == EROFS) return PermissionDeniedError(m);
      return IoError(m);
    }
    for (const auto& suffix : ignore_writes) {
      if (EndsWith(path, suffix)) return Status::Ok();
    }
    if (enforce_min_le_max && p.filename().string().find("_freq") != std::string::npos) {
      const std::string dir = p.parent_path().string();
      const int v = std::stoi(text);
      if (p.filename() == "scaling_min_freq" &&
          v > std::stoi(ReadTrimmed(dir + "/scaling_max_freq"))) {
        return IoError(path + ": cannot write \"" + text + "\": Invalid argument (errno 22)");
      }
      if (p.filename() == "scaling_max_freq" &&
          v < std::stoi(ReadTrimmed(dir + "/scaling_min_freq"))) {
        return IoError(path + ": cannot write \"" + text + "\": Invalid argument (errno 22)");
      }
    }
    return real_->WriteFile(path, text);
  }
  Result<std::vector<std::string>> ListDir(const std::string& path) override {
    return real_->ListDir(path);
  }
  std::string Resolve(const std::string& path) override { return real_->Resolve(path); }

 private:
  std::shared_ptr<SysfsFs> real_ = RealSysfs();
};

Result<std::unique_ptr<SysfsCpufreq>> OpenTree(const TempDir& t,
                                               std::shared_ptr<SysfsFs> fs = nullptr) {
  CpufreqOptions o;
  o.sysfs_root = t.path().string();
  o.fs = std::move(fs);
  return SysfsCpufreq::Open(o);
}

// ---------------------------------------------------------------------------------------------

TEST(CpufreqAcpi, OpenReadsDriverGovernorAndSortedFrequencies) {
  TempDir t;
  MakePolicy(t.path(), 0, FakePolicy{}, {0, 1});
  auto knob = OpenTree(t);
  ASSERT_TRUE(knob.ok()) << knob.status().ToString();
  EXPECT_EQ((*knob)->AvailableKhz(),
            (std::vector<int>{800000, 1200000, 1600000, 2000000, 2400000}));
  auto pol = (*knob)->Policies();
  ASSERT_EQ(pol.size(), 1u);  // cpu0/cpufreq and cpu1/cpufreq link to policy0
  EXPECT_EQ(pol[0].driver, "acpi-cpufreq");
  EXPECT_EQ(pol[0].governor, "ondemand");
  EXPECT_TRUE(pol[0].userspace);
  EXPECT_FALSE(pol[0].freq_from_fallback);
  EXPECT_EQ(pol[0].min_khz, 800000);
  EXPECT_EQ(pol[0].max_khz, 2400000);
  auto cur = (*knob)->CurrentKhz();
  ASSERT_TRUE(cur.ok());
  EXPECT_EQ(*cur, 1600000);
}

TEST(CpufreqAcpi, SetKhzUsesUserspaceGovernorAndRestoreIsIdempotent) {
  TempDir t;
  const fs::path dir = MakePolicy(t.path(), 0, FakePolicy{}, {0});
  auto sfs = std::make_shared<CpufreqScriptedFs>();
  auto knob = OpenTree(t, sfs);
  ASSERT_TRUE(knob.ok()) << knob.status().ToString();
  ASSERT_TRUE((*knob)->SetKhz(1200000).ok());
  EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "userspace");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_setspeed"), "1200000");
  EXPECT_EQ(sfs->log, (std::vector<std::string>{"policy0/scaling_governor=userspace",
                                                "policy0/scaling_setspeed=1200000"}));
  ASSERT_TRUE((*knob)->SetKhz(2400000).ok());  // governor already userspace: setspeed only
  EXPECT_EQ(sfs->log.back(), "policy0/scaling_setspeed=2400000");
  EXPECT_EQ(sfs->log.size(), 3u);

  sfs->log.clear();
  ASSERT_TRUE((*knob)->Restore().ok());
  EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "ondemand");
  EXPECT_EQ(sfs->log, (std::vector<std::string>{"policy0/scaling_governor=ondemand"}));
  EXPECT_EQ(ReadTrimmed(dir / "scaling_min_freq"), "800000");  // never touched
  EXPECT_EQ(ReadTrimmed(dir / "scaling_max_freq"), "2400000");
  sfs->log.clear();
  ASSERT_TRUE((*knob)->Restore().ok());
  EXPECT_TRUE(sfs->log.empty());
}

TEST(CpufreqAcpi, OriginalUserspaceGovernorGetsItsSetspeedBack) {
  TempDir t;
  FakePolicy p;
  p.governor = "userspace";
  p.setspeed = "1600000";
  const fs::path dir = MakePolicy(t.path(), 0, p, {0});
  auto sfs = std::make_shared<CpufreqScriptedFs>();
  auto knob = OpenTree(t, sfs);
  ASSERT_TRUE(knob.ok()) << knob.status().ToString();
  ASSERT_TRUE((*knob)->SetKhz(800000).ok());
  EXPECT_EQ(sfs->log, (std::vector<std::string>{"policy0/scaling_setspeed=800000"}));
  ASSERT_TRUE((*knob)->Restore().ok());
  EXPECT_EQ(ReadTrimmed(dir / "scaling_setspeed"), "1600000");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "userspace");
}

TEST(CpufreqAcpi, WidensLimitsWhenTheFrequencyIsOutsideThemAndRestoresThem) {
  TempDir t;
  FakePolicy p;
  p.min = 1200000;
  p.max = 2000000;
  const fs::path dir = MakePolicy(t.path(), 0, p, {0});
  auto sfs = std::make_shared<CpufreqScriptedFs>();
  sfs->enforce_min_le_max = true;
  auto knob = OpenTree(t, sfs);
  ASSERT_TRUE(knob.ok()) << knob.status().ToString();
  ASSERT_TRUE((*knob)->SetKhz(2400000).ok());
  EXPECT_EQ(ReadTrimmed(dir / "scaling_max_freq"), "2400000");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_min_freq"), "1200000");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_setspeed"), "2400000");
  ASSERT_TRUE((*knob)->Restore().ok());
  EXPECT_EQ(ReadTrimmed(dir / "scaling_max_freq"), "2000000");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_min_freq"), "1200000");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "ondemand");
}

TEST(CpufreqPstate, ClampsMinAndMaxInAnOrderTheKernelAcceptsAndRestores) {
  TempDir t;
  const fs::path dir = MakePolicy(t.path(), 0, PstateActive(), {0});
  auto sfs = std::make_shared<CpufreqScriptedFs>();
  sfs->enforce_min_le_max = true;  // a wrong order fails with EINVAL
  auto knob = OpenTree(t, sfs);
  ASSERT_TRUE(knob.ok()) << knob.status().ToString();
  EXPECT_FALSE((*knob)->Policies()[0].userspace);

  ASSERT_TRUE((*knob)->SetKhz(1200000).ok());  // lowering: min first
  EXPECT_EQ(sfs->log, (std::vector<std::string>{"policy0/scaling_min_freq=1200000",
                                                "policy0/scaling_max_freq=1200000"}));
  EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "powersave");
  sfs->log.clear();
  ASSERT_TRUE((*knob)->SetKhz(3000000).ok());  // raising: max first
  EXPECT_EQ(sfs->log, (std::vector<std::string>{"policy0/scaling_max_freq=3000000",
                                                "policy0/scaling_min_freq=3000000"}));
  sfs->log.clear();
  ASSERT_TRUE((*knob)->SetKhz(1000000).ok());
  EXPECT_EQ(sfs->log, (std::vector<std::string>{"policy0/scaling_min_freq=1000000",
                                                "policy0/scaling_max_freq=1000000"}));
  sfs->log.clear();
  ASSERT_TRUE((*knob)->Restore().ok());  // back to [800000, 3500000]: max rises, so max first
  EXPECT_EQ(sfs->log, (std::vector<std::string>{"policy0/scaling_max_freq=3500000",
                                                "policy0/scaling_min_freq=800000"}));
  EXPECT_EQ(ReadTrimmed(dir / "scaling_min_freq"), "800000");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_max_freq"), "3500000");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "powersave");
}

TEST(CpufreqPstate, FallbackListIsMinStepsAndMax) {
  TempDir t;
  FakePolicy p = PstateActive();
  p.cpuinfo_min = 1234567;
  p.cpuinfo_max = 2000000;
  MakePolicy(t.path(), 0, p, {0});
  auto knob = OpenTree(t);
  ASSERT_TRUE(knob.ok()) << knob.status().ToString();
  EXPECT_TRUE((*knob)->Policies()[0].freq_from_fallback);
  EXPECT_EQ((*knob)->AvailableKhz(), (std::vector<int>{1234567, 1300000, 1400000, 1500000, 1600000,
                                                       1700000, 1800000, 1900000, 2000000}));

  CpufreqOptions o;
  o.sysfs_root = t.path().string();
  o.fallback_step_khz = 250000;
  auto coarse = SysfsCpufreq::Open(o);
  ASSERT_TRUE(coarse.ok());
  EXPECT_EQ((*coarse)->AvailableKhz(),
            (std::vector<int>{1234567, 1250000, 1500000, 1750000, 2000000}));
}

TEST(CpufreqPstate, DefaultFallbackFor800To3500MHzHas28Levels) {
  TempDir t;
  MakePolicy(t.path(), 0, PstateActive(), {0});
  auto knob = OpenTree(t);
  ASSERT_TRUE(knob.ok());
  const auto khz = (*knob)->AvailableKhz();
  ASSERT_EQ(khz.size(), 28u);
  EXPECT_EQ(khz.front(), 800000);
  EXPECT_EQ(khz[1], 900000);
  EXPECT_EQ(khz.back(), 3500000);
}

TEST(CpufreqIgnored, ReadBackDifferenceIsUnavailableNamingFileAndValues) {
  TempDir t;
  const fs::path dir = MakePolicy(t.path(), 0, PstateActive(), {0});
  auto sfs = std::make_shared<CpufreqScriptedFs>();
  sfs->ignore_writes.insert("policy0/scaling_min_freq");
  auto knob = OpenTree(t, sfs);
  ASSERT_TRUE(knob.ok());
  Status st = (*knob)->SetKhz(1200000);
  EXPECT_EQ(st.code(), StatusCode::kUnavailable);
  const std::string file = (dir / "scaling_min_freq").string();
  EXPECT_NE(st.message().find(file), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("wrote \"1200000\""), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("read back \"800000\""), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("intel_pstate"), std::string::npos) << st.message();
}

TEST(CpufreqIgnored, IgnoredSetspeedIsUnavailableAndGovernorIsStillRestored) {
  TempDir t;
  const fs::path dir = MakePolicy(t.path(), 0, FakePolicy{}, {0});
  auto sfs = std::make_shared<CpufreqScriptedFs>();
  sfs->ignore_writes.insert("policy0/scaling_setspeed");
  {
    auto knob = OpenTree(t, sfs);
    ASSERT_TRUE(knob.ok());
    Status st = (*knob)->SetKhz(2000000);
    EXPECT_EQ(st.code(), StatusCode::kUnavailable);
    EXPECT_NE(st.message().find("scaling_setspeed"), std::string::npos) << st.message();
    EXPECT_NE(st.message().find("read back \"<unsupported>\""), std::string::npos) << st.message();
    EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "userspace");
  }  // destructor restores
  EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "ondemand");
}

TEST(CpufreqPermission, InjectedEaccesEpermErofsArePermissionDeniedNamingFileAndRoot) {
  for (int err : {EACCES, EPERM, EROFS}) {
    TempDir t;
    const fs::path dir = MakePolicy(t.path(), 0, FakePolicy{}, {0});
    auto sfs = std::make_shared<CpufreqScriptedFs>();
    sfs->write_errno["policy0/scaling_governor"] = err;
    auto knob = OpenTree(t, sfs);
    ASSERT_TRUE(knob.ok());
    Status st = (*knob)->SetKhz(1200000);
    EXPECT_EQ(st.code(), StatusCode::kPermissionDenied) << err;
    EXPECT_NE(st.message().find((dir / "scaling_governor").string()), std::string::npos)
        << st.message();
    EXPECT_NE(st.message().find("root"), std::string::npos) << st.message();
    EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "ondemand");
  }
}

TEST(CpufreqPermission, KernelEaccesAsRootFromReadOnlySysfsAttribute) {
  // kernfs refuses O_WRONLY on an attribute without a store method, even for root.
  const std::string ro = "/sys/devices/system/cpu/kernel_max";
  const int probe = ::open(ro.c_str(), O_WRONLY);
  if (probe >= 0) {
    ::close(probe);
    GTEST_SKIP() << ro << " is writable here";
  }
  if (errno != EACCES && errno != EROFS) GTEST_SKIP() << ro << ": errno " << errno;
  TempDir t;
  const fs::path dir = MakePolicy(t.path(), 0, FakePolicy{}, {0});
  fs::remove(dir / "scaling_setspeed");
  fs::create_symlink(ro, dir / "scaling_setspeed");
  auto knob = OpenTree(t);  // the real file system, no injection
  ASSERT_TRUE(knob.ok()) << knob.status().ToString();
  Status st = (*knob)->SetKhz(1200000);
  EXPECT_EQ(st.code(), StatusCode::kPermissionDenied) << st.ToString();
  EXPECT_NE(st.message().find("scaling_setspeed"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("needs root"), std::string::npos) << st.message();
  ASSERT_TRUE((*knob)->Restore().ok());
  EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "ondemand");
}

TEST(CpufreqPermission, FailedRestoreKeepsItsItemsForALaterCall) {
  TempDir t;
  const fs::path dir = MakePolicy(t.path(), 0, FakePolicy{}, {0});
  auto sfs = std::make_shared<CpufreqScriptedFs>();
  auto knob = OpenTree(t, sfs);
  ASSERT_TRUE(knob.ok());
  ASSERT_TRUE((*knob)->SetKhz(1200000).ok());
  sfs->write_errno["policy0/scaling_governor"] = EACCES;
  EXPECT_EQ((*knob)->Restore().code(), StatusCode::kPermissionDenied);
  EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "userspace");
  sfs->write_errno.clear();
  EXPECT_TRUE((*knob)->Restore().ok());
  EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "ondemand");
}

TEST(CpufreqPermission, KernelRejectionIsIoError) {
  TempDir t;
  MakePolicy(t.path(), 0, FakePolicy{}, {0});
  auto sfs = std::make_shared<CpufreqScriptedFs>();
  sfs->write_errno["policy0/scaling_setspeed"] = EINVAL;
  auto knob = OpenTree(t, sfs);
  ASSERT_TRUE(knob.ok());
  EXPECT_EQ((*knob)->SetKhz(1200000).code(), StatusCode::kIoError);
}

TEST(CpufreqArgs, SetKhzNotOfferedNamesValueAndRange) {
  TempDir t;
  const fs::path dir = MakePolicy(t.path(), 0, FakePolicy{}, {0});
  auto knob = OpenTree(t);
  ASSERT_TRUE(knob.ok());
  for (int bad : {1300000, 0, -5, 3000000}) {
    Status st = (*knob)->SetKhz(bad);
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(st.message().find(std::to_string(bad)), std::string::npos) << st.message();
    EXPECT_NE(st.message().find("[800000, 2400000] kHz"), std::string::npos) << st.message();
  }
  EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "ondemand");
}

TEST(CpufreqArgs, MissingRootIsNotFoundNamingThePath) {
  CpufreqOptions o;
  o.sysfs_root = "/nonexistent/parvis-sysfs";
  auto knob = SysfsCpufreq::Open(o);
  EXPECT_EQ(knob.status().code(), StatusCode::kNotFound);
  EXPECT_NE(knob.status().message().find("/nonexistent/parvis-sysfs"), std::string::npos);
}

TEST(CpufreqArgs, NoCpufreqDirectoriesIsUnavailable) {
  TempDir t;
  fs::create_directories(t.path() / "devices/system/cpu/cpu0");
  fs::create_directories(t.path() / "devices/system/cpu/cpu1");
  fs::create_directories(t.path() / "devices/system/cpu/cpufreq");  // empty, as on this VM
  auto knob = OpenTree(t);
  EXPECT_EQ(knob.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(knob.status().message().find("no cpufreq policies"), std::string::npos)
      << knob.status().message();
  EXPECT_NE(knob.status().message().find(t.path().string()), std::string::npos);

  TempDir empty;
  EXPECT_EQ(OpenTree(empty).status().code(), StatusCode::kUnavailable);
}

TEST(CpufreqArgs, BadOptionsAreInvalidArgument) {
  TempDir t;
  MakePolicy(t.path(), 0, FakePolicy{}, {0});
  CpufreqOptions o;
  o.sysfs_root = t.path().string();
  o.cpus = {0, -1};
  auto r = SysfsCpufreq::Open(o);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("-1"), std::string::npos);
  o.cpus = {};
  o.fallback_step_khz = 10;
  EXPECT_EQ(SysfsCpufreq::Open(o).status().code(), StatusCode::kInvalidArgument);
}

TEST(CpufreqArgs, GarbageFrequencyIsDataLoss) {
  TempDir t;
  const fs::path dir = MakePolicy(t.path(), 0, FakePolicy{}, {0});
  WriteText((dir / "scaling_max_freq").string(), "fast\n");
  auto r = OpenTree(t);
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(r.status().message().find("scaling_max_freq"), std::string::npos);
}

TEST(CpufreqCpus, SelectsPoliciesOfTheGivenCpusOnceAndIntersectsFrequencies) {
  TempDir t;
  const fs::path p0 = MakePolicy(t.path(), 0, FakePolicy{}, {0, 1});
  FakePolicy little;
  little.freqs = "1600000 1200000 800000 600000";
  const fs::path p1 = MakePolicy(t.path(), 2, little, {2, 3});
  CpufreqOptions o;
  o.sysfs_root = t.path().string();
  o.cpus = {0, 1};
  auto one = SysfsCpufreq::Open(o);
  ASSERT_TRUE(one.ok()) << one.status().ToString();
  EXPECT_EQ((*one)->Policies().size(), 1u);
  o.cpus = {1, 3};
  auto two = SysfsCpufreq::Open(o);
  ASSERT_TRUE(two.ok());
  EXPECT_EQ((*two)->Policies().size(), 2u);
  EXPECT_EQ((*two)->AvailableKhz(), (std::vector<int>{800000, 1200000, 1600000}));
  ASSERT_TRUE((*two)->SetKhz(800000).ok());
  EXPECT_EQ(ReadTrimmed(p0 / "scaling_setspeed"), "800000");
  EXPECT_EQ(ReadTrimmed(p1 / "scaling_setspeed"), "800000");
  (*two).reset();
  EXPECT_EQ(ReadTrimmed(p0 / "scaling_governor"), "ondemand");
  EXPECT_EQ(ReadTrimmed(p1 / "scaling_governor"), "ondemand");

  auto all = OpenTree(t);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ((*all)->Policies().size(), 2u);

  o.cpus = {7};
  auto missing = SysfsCpufreq::Open(o);
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("cpu7/cpufreq"), std::string::npos);
}

TEST(CpufreqCpus, OldKernelsWithoutPolicyDirectoriesUseCpuDirectories) {
  TempDir t;
  MakePolicy(t.path(), 0, FakePolicy{}, {});
  // Move policy0 to cpu0/cpufreq as a real directory (no policy* dirs, no links).
  const fs::path cpu = t.path() / "devices/system/cpu";
  fs::create_directories(cpu / "cpu0");
  fs::rename(cpu / "cpufreq/policy0", cpu / "cpu0/cpufreq");
  auto knob = OpenTree(t);
  ASSERT_TRUE(knob.ok()) << knob.status().ToString();
  ASSERT_EQ((*knob)->Policies().size(), 1u);
  EXPECT_EQ((*knob)->Policies()[0].dir, (cpu / "cpu0/cpufreq").string());
}

TEST(CpufreqCpus, NoCommonFrequencyIsUnavailable) {
  TempDir t;
  MakePolicy(t.path(), 0, FakePolicy{}, {0});
  FakePolicy other;
  other.freqs = "700000 900000";
  MakePolicy(t.path(), 1, other, {1});
  auto r = OpenTree(t);
  EXPECT_EQ(r.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(r.status().message().find("no common frequency"), std::string::npos);
}

TEST(CpufreqCpus, NoCommonFrequencyOnManyPoliciesIsOneBoundedLine) {
  TempDir t;
  for (int i = 0; i < 96; ++i) {  // a server with a policy per core, no two alike
    FakePolicy p;
    p.freqs = std::to_string(800000 + 1000 * i) + " " + std::to_string(2000000 + 1000 * i);
    MakePolicy(t.path(), i, p, {i});
  }
  auto r = OpenTree(t);
  ASSERT_EQ(r.status().code(), StatusCode::kUnavailable) << r.status().ToString();
  const std::string& m = r.status().message();
  EXPECT_LE(m.size(), 1024u) << m;
  EXPECT_NE(m.find("policy0 offers 2 frequencies"), std::string::npos) << m;
  EXPECT_NE(m.find(" more"), std::string::npos) << m;
}

TEST(CpufreqRestore, DestructorRestoresEveryPolicyTouched) {
  TempDir t;
  const fs::path dir = MakePolicy(t.path(), 0, PstateActive(), {0});
  {
    auto knob = OpenTree(t);
    ASSERT_TRUE(knob.ok());
    ASSERT_TRUE((*knob)->SetKhz(1500000).ok());
    EXPECT_EQ(ReadTrimmed(dir / "scaling_min_freq"), "1500000");
    EXPECT_EQ(ReadTrimmed(dir / "scaling_max_freq"), "1500000");
  }
  EXPECT_EQ(ReadTrimmed(dir / "scaling_min_freq"), "800000");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_max_freq"), "3500000");
}

// ---------------------------------------------------------------------------------------------
// Signals: a child opens the knob, changes it, installs the handlers and is killed.

// In the forked child: opens the knob on the tree, installs the handlers and changes it. Exit
// codes 10..12 mean a step failed. The knob is returned so it lives until the child dies.
std::unique_ptr<SysfsCpufreq> ChildOpenInstallAndChange(const std::string& root, int freq_khz) {
  CpufreqOptions o;
  o.sysfs_root = root;
  auto knob = SysfsCpufreq::Open(o);
  if (!knob.ok()) _exit(10);
  if (!InstallRestoreOnSignal(knob->get()).ok()) _exit(11);
  if (!(*knob)->SetKhz(freq_khz).ok()) _exit(12);
  return std::move(*knob);
}

// Runs in the forked child; never returns. Exit codes 10.. mean a step failed.
[[noreturn]] void ChildChangeThenWait(const std::string& root, int freq_khz, int ready_fd) {
  const auto knob = ChildOpenInstallAndChange(root, freq_khz);
  const char c = 'r';
  if (::write(ready_fd, &c, 1) != 1) _exit(13);
  for (;;) ::pause();
}

// Forks the child, waits until it has changed the tree, sends `sig`, and returns the wait status.
int RunChildAndSignal(const std::string& root, int freq_khz, int sig) {
  int fds[2];
  if (::pipe(fds) != 0) return -1;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    ChildChangeThenWait(root, freq_khz, fds[1]);
  }
  ::close(fds[1]);
  char c = 0;
  const ssize_t n = ::read(fds[0], &c, 1);
  ::close(fds[0]);
  if (n == 1) ::kill(pid, sig);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

TEST(CpufreqSignal, SigtermInChildRestoresGovernor) {
  TempDir t;
  const fs::path dir = MakePolicy(t.path(), 0, FakePolicy{}, {0});
  const int status = RunChildAndSignal(t.path().string(), 1200000, SIGTERM);
  ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);
  EXPECT_EQ(WTERMSIG(status), SIGTERM);
  EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "ondemand");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_min_freq"), "800000");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_max_freq"), "2400000");
}

TEST(CpufreqSignal, SigtermInChildRestoresUserspaceSetspeedAndWidenedLimits) {
  TempDir t;
  FakePolicy p;
  p.governor = "userspace";
  p.setspeed = "1600000";
  p.min = 1200000;
  p.max = 2000000;
  const fs::path dir = MakePolicy(t.path(), 0, p, {0});
  const int status = RunChildAndSignal(t.path().string(), 800000, SIGTERM);
  ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);
  EXPECT_EQ(WTERMSIG(status), SIGTERM);
  EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "userspace");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_setspeed"), "1600000");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_min_freq"), "1200000");
  EXPECT_EQ(ReadTrimmed(dir / "scaling_max_freq"), "2000000");
}

TEST(CpufreqSignal, SigintInChildRestoresClampedLimitsOfEveryPolicy) {
  TempDir t;
  const fs::path p0 = MakePolicy(t.path(), 0, PstateActive(), {0});
  const fs::path p1 = MakePolicy(t.path(), 1, PstateActive(), {1});
  const int status = RunChildAndSignal(t.path().string(), 1100000, SIGINT);
  ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);
  EXPECT_EQ(WTERMSIG(status), SIGINT);
  for (const auto& dir : {p0, p1}) {
    EXPECT_EQ(ReadTrimmed(dir / "scaling_min_freq"), "800000");
    EXPECT_EQ(ReadTrimmed(dir / "scaling_max_freq"), "3500000");
    EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "powersave");
  }
}

// A child that changes the knob and then dies of a fault, not of a signal sent from outside.
enum class ChildDeath { kAbort, kBadWrite, kStackOverflow };

volatile int g_recursion_limit = 1 << 30;  // volatile: the compiler cannot see it never ends

[[gnu::noinline]] int Recurse(int depth) {
  if (depth >= g_recursion_limit) return 0;
  volatile char frame[1024];
  frame[0] = static_cast<char>(depth);
  // Used after the call, so the recursion cannot become a loop.
  return Recurse(depth + 1) + frame[0] + frame[depth % 1024];
}

int RunChildAndDie(const std::string& root, int freq_khz, ChildDeath death) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const auto knob = ChildOpenInstallAndChange(root, freq_khz);
    switch (death) {
      case ChildDeath::kAbort: std::abort();
      case ChildDeath::kBadWrite: {
        // A write to a page without access: a real SIGSEGV, and no undefined behaviour for
        // UBSan to stop at first (a null store would be).
        void* page = ::mmap(nullptr, 4096, PROT_NONE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (page == MAP_FAILED) _exit(13);
        *static_cast<volatile int*>(page) = 1;
        break;
      }
      case ChildDeath::kStackOverflow: _exit(Recurse(0) == 0 ? 14 : 15);
    }
    _exit(16);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

TEST(CpufreqSignal, FatalSignalsInChildRestoreTheKnob) {
  const std::pair<ChildDeath, int> cases[] = {{ChildDeath::kAbort, SIGABRT},
                                              {ChildDeath::kBadWrite, SIGSEGV},
                                              {ChildDeath::kStackOverflow, SIGSEGV}};
  for (const auto& [death, sig] : cases) {
    SCOPED_TRACE(strsignal(sig));
    TempDir t;
    const fs::path dir = MakePolicy(t.path(), 0, FakePolicy{}, {0});
    const int status = RunChildAndDie(t.path().string(), 1200000, death);
    ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);
    EXPECT_EQ(WTERMSIG(status), sig);
    EXPECT_EQ(ReadTrimmed(dir / "scaling_governor"), "ondemand");
    EXPECT_EQ(ReadTrimmed(dir / "scaling_min_freq"), "800000");
    EXPECT_EQ(ReadTrimmed(dir / "scaling_max_freq"), "2400000");
  }
}

void MarkerHandler(int) {}

TEST(CpufreqSignal, OneOwnerAtATimeAndUninstallPutsThePreviousHandlerBack) {
  TempDir t;
  MakePolicy(t.path(), 0, FakePolicy{}, {0});
  struct sigaction mine {
  }, saved_int{}, saved_term{}, now{};
  mine.sa_handler = MarkerHandler;
  sigemptyset(&mine.sa_mask);
  ASSERT_EQ(::sigaction(SIGINT, &mine, &saved_int), 0);
  ASSERT_EQ(::sigaction(SIGTERM, &mine, &saved_term), 0);
  {
    auto a = OpenTree(t);
    auto b = OpenTree(t);
    ASSERT_TRUE(a.ok() && b.ok());
    ASSERT_TRUE((*a)->InstallRestoreOnSignal().ok());
    EXPECT_TRUE((*a)->InstallRestoreOnSignal().ok());  // again on the owner: Ok
    EXPECT_EQ((*b)->InstallRestoreOnSignal().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(InstallRestoreOnSignal(nullptr).code(), StatusCode::kInvalidArgument);
    ::sigaction(SIGTERM, nullptr, &now);
    EXPECT_NE(now.sa_handler, &MarkerHandler);
    (*b)->UninstallRestoreOnSignal();  // not the owner: no-op
    ::sigaction(SIGTERM, nullptr, &now);
    EXPECT_NE(now.sa_handler, &MarkerHandler);
  }
  ::sigaction(SIGTERM, nullptr, &now);
  EXPECT_EQ(now.sa_handler, &MarkerHandler);
  ::sigaction(SIGINT, nullptr, &now);
  EXPECT_EQ(now.sa_handler, &MarkerHandler);
  ::sigaction(SIGINT, &saved_int, nullptr);
  ::sigaction(SIGTERM, &saved_term, nullptr);
}

// ---------------------------------------------------------------------------------------------

TEST(CpufreqRealFs, ErrnoMapping) {
  auto real = RealSysfs();
  TempDir t;
  EXPECT_EQ(real->ReadFile(t.File("missing")).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(real->ListDir(t.File("missing")).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(real->WriteFile(t.File("missing/x"), "1").code(), StatusCode::kNotFound);
  // Like sysfs attributes, files are never created: writing a missing one is NotFound.
  EXPECT_EQ(real->WriteFile(t.File("f"), "123").code(), StatusCode::kNotFound);
  WriteText(t.File("f"), "old content\n");
  ASSERT_TRUE(real->WriteFile(t.File("f"), "123").ok());
  auto back = real->ReadFile(t.File("f"));
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(*back, "123");
  fs::create_directory(t.path() / "d");
  EXPECT_EQ(real->WriteFile(t.File("d"), "1").code(), StatusCode::kIoError);  // EISDIR
  const std::string ro = "/sys/devices/system/cpu/kernel_max";
  if (fs::exists(ro)) {
    Status st = real->WriteFile(ro, "1");
    EXPECT_EQ(st.code(), StatusCode::kPermissionDenied) << st.ToString();
    EXPECT_NE(st.message().find(ro), std::string::npos);
  }
}

// Issue 14: ReadFile read anything whole: a FIFO in a --sysfs-root tree blocked forever,
// /dev/zero read until memory ran out.
TEST(CpufreqRealFs, ReadsRegularFilesOnlyAndAtMost64KiB) {
  auto real = RealSysfs();
  TempDir t;
  const std::string fifo = t.File("fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto f = real->ReadFile(fifo);
  EXPECT_EQ(f.status().code(), StatusCode::kInvalidArgument) << f.status().ToString();
  EXPECT_NE(f.status().message().find("FIFO"), std::string::npos);
  auto z = real->ReadFile("/dev/zero");
  EXPECT_EQ(z.status().code(), StatusCode::kInvalidArgument) << z.status().ToString();
  fs::create_directory(t.path() / "d");
  EXPECT_EQ(real->ReadFile(t.File("d")).status().code(), StatusCode::kInvalidArgument);
  WriteText(t.File("max"), std::string(kMaxSysfsFileBytes, '1'));
  auto max = real->ReadFile(t.File("max"));
  ASSERT_TRUE(max.ok()) << max.status().ToString();
  EXPECT_EQ(max->size(), kMaxSysfsFileBytes);
  WriteText(t.File("big"), std::string(kMaxSysfsFileBytes + 1, '1'));
  auto big = real->ReadFile(t.File("big"));
  EXPECT_EQ(big.status().code(), StatusCode::kInvalidArgument) << big.status().ToString();
  EXPECT_NE(big.status().message().find("65536"), std::string::npos);
}

TEST(CpufreqArgs, FifoInTheTreeFailsInsteadOfBlocking) {
  TempDir t;
  const fs::path dir = MakePolicy(t.path(), 0, FakePolicy{}, {0});
  fs::remove(dir / "scaling_governor");
  ASSERT_EQ(::mkfifo((dir / "scaling_governor").c_str(), 0600), 0);
  auto r = OpenTree(t);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << r.status().ToString();
  EXPECT_NE(r.status().message().find("scaling_governor"), std::string::npos);
}

TEST(CpufreqArgs, GarbageIsQuotedAndCutInMessages) {
  TempDir t;
  const fs::path dir = MakePolicy(t.path(), 0, FakePolicy{}, {0});
  WriteText((dir / "scaling_max_freq").string(), "fast\x1b[2J" + std::string(5000, 'x') + "\n");
  auto r = OpenTree(t);
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(r.status().message().find('\x1b'), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("\"fast\\x1b[2J"), std::string::npos) << r.status().message();
  EXPECT_LT(r.status().message().size(), 400u);
}

TEST(CpufreqPstate, AbsurdCpuinfoRangeIsDataLossNotMillionsOfLevels) {
  TempDir t;
  FakePolicy p = PstateActive();
  p.cpuinfo_min = 1;
  p.cpuinfo_max = 2147483647;
  p.min = 1;
  p.max = 2147483647;
  MakePolicy(t.path(), 0, p, {0});
  CpufreqOptions o;
  o.sysfs_root = t.path().string();
  o.fallback_step_khz = 1000;
  auto r = SysfsCpufreq::Open(o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss) << r.status().ToString();
  EXPECT_NE(r.status().message().find("2147485 levels, more than 10000"), std::string::npos)
      << r.status().message();
}

TEST(CpufreqArgs, DriverAndGovernorNamesMustBeKernelNames) {
  // They are echoed in messages and JSON, and the governor is written back on restore.
  for (const char* file : {"scaling_governor", "scaling_driver"}) {
    TempDir t;
    const fs::path dir = MakePolicy(t.path(), 0, FakePolicy{}, {0});
    WriteText((dir / file).string(), "on\ndemand\"; system\n");
    auto r = OpenTree(t);
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss) << file;
    EXPECT_NE(r.status().message().find(file), std::string::npos) << r.status().message();
    EXPECT_NE(r.status().message().find("\"on\\ndemand\\\"; system\""), std::string::npos)
        << r.status().message();
  }
}

TEST(CpufreqThisMachine, OpenNeverWritesAndFailsCleanly) {
  // Reads only. On the development VM there is no cpufreq driver: Unavailable.
  auto knob = SysfsCpufreq::Open({});
  if (knob.ok()) {
    EXPECT_FALSE((*knob)->AvailableKhz().empty());
  } else {
    EXPECT_TRUE(knob.status().code() == StatusCode::kUnavailable ||
                knob.status().code() == StatusCode::kPermissionDenied)
        << knob.status().ToString();
    RecordProperty("cpufreq", knob.status().ToString());
  }
}

}  // namespace
}  // namespace parvis::rtm
