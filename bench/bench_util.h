// Shared pieces of the benchmarks: a console reporter that also records each run's real time
// (the median when --benchmark_repetitions is used), and a description of the machine.
#pragma once

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/core/simd.h"

namespace parvis::bench {

class RecordingReporter : public benchmark::ConsoleReporter {
 public:
  // Colour on a terminal only (the library's own --benchmark_color handling is not reachable).
  RecordingReporter() : ConsoleReporter(isatty(STDOUT_FILENO) ? OO_ColorTabular : OO_Tabular) {}

  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& r : runs) {
      if (r.error_occurred) continue;
      const bool median = r.run_type == Run::RT_Aggregate && r.aggregate_name == "median";
      if (r.run_type == Run::RT_Aggregate && !median) continue;
      const std::string key = r.run_name.function_name + "/" + r.run_name.args;
      const double seconds =
          r.GetAdjustedRealTime() / benchmark::GetTimeUnitMultiplier(r.time_unit);
      if (median || !has_median_[key]) {
        real_time_s_[key] = seconds;
        cpu_time_s_[key] = r.GetAdjustedCPUTime() / benchmark::GetTimeUnitMultiplier(r.time_unit);
      }
      has_median_[key] = has_median_[key] || median;
    }
  }
  // Real seconds per iteration by "function/args", e.g. "BM_CvfParvis/teddy/d60/threads:2".
  const std::map<std::string, double>& real_time_s() const { return real_time_s_; }
  // CPU seconds per iteration of the benchmark's thread (the same median), -1 when absent. On a
  // shared machine this leaves out the time the thread was preempted; with 1 worker it is the
  // kernel's whole cost, with more it misses the pool threads' share.
  double CpuTimeS(const std::string& key) const {
    const auto it = cpu_time_s_.find(key);
    return it == cpu_time_s_.end() ? -1.0 : it->second;
  }
  // One of them; -1 when that benchmark did not run (filtered out or failed).
  double RealTimeS(const std::string& key) const {
    const auto it = real_time_s_.find(key);
    return it == real_time_s_.end() ? -1.0 : it->second;
  }

 private:
  std::map<std::string, double> real_time_s_;
  std::map<std::string, double> cpu_time_s_;
  std::map<std::string, bool> has_median_;
};

inline std::string OpenCvParallelFramework() {
  std::istringstream info(cv::getBuildInformation());
  for (std::string line; std::getline(info, line);) {
    const size_t p = line.find("Parallel framework:");
    if (p != std::string::npos) return line.substr(line.find_first_not_of(' ', p + 19));
  }
  return "unknown";
}

inline std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  }
  return "unknown CPU";
}

// "load average 1.02 0.87 0.80" (getloadavg; "unknown" if it fails).
inline std::string LoadAverageText() {
  double l[3];
  if (getloadavg(l, 3) != 3) return "load average unknown";
  char buf[64];
  std::snprintf(buf, sizeof buf, "load average %.2f %.2f %.2f", l[0], l[1], l[2]);
  return buf;
}

// "machine: AMD EPYC, 2 CPUs available, SIMD AVX3, OpenCV 4.6.0 (pthreads)"
inline void PrintMachine() {
  std::printf("machine: %s, %d CPUs available, parvis SIMD target %s, OpenCV %s (%s)\n",
              CpuModel().c_str(), AvailableCpuCount(), SimdTargetName(), CV_VERSION,
              OpenCvParallelFramework().c_str());
}

}  // namespace parvis::bench
