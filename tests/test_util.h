// Helpers shared by the tests: a temporary directory that cleans up after itself, the CLI
// runners, and where the test data is (the committed fixtures, the shared data and its skip).
#pragma once

#include <fcntl.h>
#include <grp.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace parvis::testing {

class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("parvis_test_" + std::to_string(rd()) + "_" + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

inline bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

inline bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

inline std::string ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A fake cpufreq policy under `sysfs_root` (acpi-cpufreq, governor ondemand with userspace
// offered, levels 800/1600/2400 MHz); returns the policy folder.
inline std::filesystem::path MakeFakeCpufreqPolicy(const std::filesystem::path& sysfs_root) {
  const std::filesystem::path policy = sysfs_root / "devices/system/cpu/cpufreq/policy0";
  std::filesystem::create_directories(policy);
  auto put = [&](const char* name, const std::string& v) {
    WriteText((policy / name).string(), v + "\n");
  };
  put("scaling_driver", "acpi-cpufreq");
  put("scaling_governor", "ondemand");
  put("scaling_available_governors", "ondemand userspace performance");
  put("scaling_available_frequencies", "2400000 1600000 800000");
  put("cpuinfo_min_freq", "800000");
  put("cpuinfo_max_freq", "2400000");
  put("scaling_min_freq", "800000");
  put("scaling_max_freq", "2400000");
  put("scaling_setspeed", "<unsupported>");
  put("scaling_cur_freq", "1600000");
  return policy;
}

// Runs `body` (returning an exit code) in a forked child and returns that code (128 + signal when
// it was killed). Where this process is root, the child first becomes uid/gid 65534 ("nobody",
// no supplementary groups), so file permissions bind it as they bind any user: a test of a
// mode-000 file then runs as root too (CI runs as root). 125: root could not be given up.
template <typename F>
int RunAsUnprivilegedChild(F body) {
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::geteuid() == 0 &&
        (::setgroups(0, nullptr) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0)) {
      ::_exit(125);
    }
    const int code = body();
    std::fflush(nullptr);
    ::_exit(code);
  }
  int status = 0;
  if (pid < 0 || ::waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

struct CliResult {
  int rc = -1;
  std::string out, err;
};

// Whether the tests run under an emulator (a cross build: scripts/test-aarch64.sh runs the ARM
// build under qemu-aarch64), where a few of the slowest inputs are trimmed, each saying so.
#ifdef PARVIS_CLI_EMULATOR
inline constexpr bool kUnderEmulation = true;
inline constexpr const char* kEmulatorName = PARVIS_CLI_EMULATOR;
#else
inline constexpr bool kUnderEmulation = false;
inline constexpr const char* kEmulatorName = "";
#endif

#ifdef PARVIS_CLI_PATH
// The words that start the CLI: its path, after the emulator's words in a cross build
// (PARVIS_CLI_EMULATOR, e.g. "/usr/bin/qemu-aarch64 -L /", from CMAKE_CROSSCOMPILING_EMULATOR).
inline std::vector<std::string> ParvisCommandWords() {
  std::vector<std::string> words;
#ifdef PARVIS_CLI_EMULATOR
  std::istringstream emulator(PARVIS_CLI_EMULATOR);
  for (std::string w; emulator >> w;) words.push_back(w);
#endif
  words.push_back(PARVIS_CLI_PATH);
  return words;
}

// Runs `parvis <args>` (the built CLI) and captures its exit code, stdout and stderr.
inline CliResult RunParvis(const std::string& args) {
  TempDir tmp;
  std::string cmd;
  for (const std::string& w : ParvisCommandWords()) cmd += w + " ";
  cmd += args + " >" + tmp.File("out") + " 2>" + tmp.File("err");
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = ReadWholeFile(tmp.File("out"));
  r.err = ReadWholeFile(tmp.File("err"));
  return r;
}

// `parvis` started without a shell: arguments are passed as they are (a folder name holding a
// newline or quotes reaches the program unchanged), in working folder `cwd` (empty: this one),
// with `env` entries ("NAME=value") added to the environment. Start() returns at once; Wait()
// collects the exit code (128 + signal when killed) and the output.
class ParvisProcess {
 public:
  ParvisProcess(std::vector<std::string> args, std::string cwd = "",
                std::vector<std::string> env = {})
      : args_(std::move(args)), cwd_(std::move(cwd)), env_(std::move(env)) {}
  ~ParvisProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  ParvisProcess(const ParvisProcess&) = delete;
  ParvisProcess& operator=(const ParvisProcess&) = delete;

  bool Start() {
    std::vector<std::string> argv_s = ParvisCommandWords();
    argv_s.insert(argv_s.end(), args_.begin(), args_.end());
    std::vector<char*> argv;
    for (std::string& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> env_s;
    for (char** e = environ; *e != nullptr; ++e) env_s.push_back(*e);
    env_s.insert(env_s.end(), env_.begin(), env_.end());
    std::vector<char*> envp;
    for (std::string& e : env_s) envp.push_back(e.data());
    envp.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    if (!cwd_.empty()) posix_spawn_file_actions_addchdir_np(&fa, cwd_.c_str());
    const std::string out = out_dir_.File("out"), err = out_dir_.File("err");
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, out.c_str(), O_WRONLY | O_CREAT, 0600);
    posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, err.c_str(), O_WRONLY | O_CREAT, 0600);
    posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    const int rc = posix_spawn(&pid_, argv_s[0].c_str(), &fa, nullptr, argv.data(), envp.data());
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) pid_ = -1;
    return rc == 0;
  }
  void Signal(int sig) const {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  CliResult Wait() {
    CliResult r;
    int status = 0;
    if (pid_ > 0 && ::waitpid(pid_, &status, 0) == pid_) {
      r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    pid_ = -1;
    r.out = ReadWholeFile(out_dir_.File("out"));
    r.err = ReadWholeFile(out_dir_.File("err"));
    return r;
  }
  CliResult Run() {
    if (!Start()) return {};
    return Wait();
  }

 private:
  std::vector<std::string> args_;
  std::string cwd_;
  std::vector<std::string> env_;
  TempDir out_dir_;
  pid_t pid_ = -1;
};
#endif

// The evaluation data outside the repository (CMake cache variable PARVIS_SHARED_DATA_DIR,
// by default ../shared/data beside the checkout). CI has it; a clean clone may not.
inline std::string SharedDataDir() {
#ifdef PARVIS_SHARED_DATA_DIR
  return PARVIS_SHARED_DATA_DIR;
#else
  return "../shared/data";
#endif
}

inline bool SharedDataPresent() { return std::filesystem::is_directory(SharedDataDir()); }

#ifdef PARVIS_SOURCE_DIR
// The committed test fixtures (tests/data/README.md: crops of the shared data with their ground
// truth and OpenCV's outputs) and the data bundled with parvis (data/README.md); always present.
inline std::string FixtureDir() { return std::string(PARVIS_SOURCE_DIR) + "/tests/data"; }
inline std::string BundledDataDir() { return std::string(PARVIS_SOURCE_DIR) + "/data"; }
#endif

// The words every shared-data skip starts with; tests/skip_summary.sh counts the skips that
// carry them as explained and any other skip as unexplained.
inline constexpr const char* kSharedDataSkip = "parvis: needs the shared data: ";

// The one way a test skips for want of ../shared/data. Where the folder is there, a file
// missing from it is a failure of the test that reads it, never a skip.
#define PARVIS_REQUIRE_SHARED_DATA()                                                       \
  if (!::parvis::testing::SharedDataPresent())                                             \
  GTEST_SKIP() << ::parvis::testing::kSharedDataSkip << ::parvis::testing::SharedDataDir() \
               << " is absent (set the CMake variable PARVIS_SHARED_DATA_DIR)"

}  // namespace parvis::testing
