// Helpers shared by the tests: a temporary directory that cleans up after itself.
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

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

struct CliResult {
  int rc = -1;
  std::string out, err;
};

#ifdef PARVIS_CLI_PATH
// Runs `parvis <args>` (the built CLI) and captures its exit code, stdout and stderr.
inline CliResult RunParvis(const std::string& args) {
  TempDir tmp;
  const std::string cmd = std::string(PARVIS_CLI_PATH) + " " + args + " >" + tmp.File("out") +
                          " 2>" + tmp.File("err");
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = ReadWholeFile(tmp.File("out"));
  r.err = ReadWholeFile(tmp.File("err"));
  return r;
}
#endif

inline std::string SharedDataDir() {
#ifdef PARVIS_SHARED_DATA_DIR
  return PARVIS_SHARED_DATA_DIR;
#else
  return "../shared/data";
#endif
}

}  // namespace parvis::testing
