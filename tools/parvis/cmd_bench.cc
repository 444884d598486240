// parvis bench [--quick] [--reps N] [--threads T] [--tables LIST] [--json]
// Reproduces the seed papers' performance tables on this machine: paper 001's Tables 1, 3, 4,
// 5, 6 and paper 000's operating-space sweep (fps over cores), the paper's figures beside this
// machine's. The measuring is in bench/bench_tables.cc; this file checks the arguments, writes
// the header (machine, SIMD target, threads, load average) and prints Markdown or JSON.
// Contract: docs/bench.md.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "bench/bench_tables.h"
#include "commands.h"
#include "parvis/core/simd.h"

namespace parvis::cli {
namespace {

const std::vector<std::string>& TableNames() {
  static const std::vector<std::string> names = {"harris", "ssd", "mpds", "ransac", "hog", "cores"};
  return names;
}

constexpr int kMaxThreads = 256;
constexpr int kMaxReps = 1000;

struct BenchArgs {
  bool quick = false;
  bool json = false;
  int reps = 0;
  int threads = 0;
  std::vector<std::string> tables;
};

// "model name" of /proc/cpuinfo (x86), else "CPU part"-less ARM kernels' "Hardware"; reads at
// most 64 KiB (the first CPU's block comes first).
std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  size_t read = 0;
  for (std::string line; read < (64u << 10) && std::getline(in, line);) {
    read += line.size() + 1;
    for (const char* key : {"model name", "Hardware"}) {
      if (line.rfind(key, 0) == 0 && line.find(':') != std::string::npos) {
        return line.substr(std::min(line.size(), line.find(':') + 2));
      }
    }
  }
  return "unknown CPU";
}

Json LoadAverage() {
  double l[3] = {-1, -1, -1};
  if (getloadavg(l, 3) != 3) return nullptr;
  return Json::array({l[0], l[1], l[2]});
}

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buf;
}

Status CheckArgs(BenchArgs& a) {
  if (a.threads < 0 || a.threads > kMaxThreads) {
    return InvalidArgumentError("--threads must be in [0, " + std::to_string(kMaxThreads) +
                                "] (0 = all CPUs), got " + std::to_string(a.threads));
  }
  if (a.reps < 0 || a.reps > kMaxReps) {
    return InvalidArgumentError("--reps must be in [1, " + std::to_string(kMaxReps) +
                                "] (0 or absent = each table's default), got " +
                                std::to_string(a.reps));
  }
  if (a.tables.empty()) a.tables = TableNames();
  std::set<std::string> seen;
  for (const std::string& t : a.tables) {
    if (std::find(TableNames().begin(), TableNames().end(), t) == TableNames().end()) {
      std::string all;
      for (const std::string& n : TableNames()) all += (all.empty() ? "" : ", ") + n;
      return InvalidArgumentError("--tables: unknown table '" + t + "' (known: " + all + ")");
    }
    if (!seen.insert(t).second) {
      return InvalidArgumentError("--tables: '" + t + "' given twice");
    }
  }
  return Status::Ok();
}

std::string Cell(const Json& v) {
  if (v.is_null()) return "-";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_integer() || v.is_number_unsigned()) return v.dump();
  const double d = v.get<double>(), m = std::fabs(d);
  char buf[32];
  std::snprintf(buf, sizeof buf,
                m >= 100  ? "%.0f"
                : m >= 10 ? "%.1f"
                : m >= 1  ? "%.2f"
                          : "%.3g",
                d);
  return buf;
}

void PrintTable(const Json& t) {
  std::printf("\n## %s\n\nsource: %s\n\n|", t["title"].get<std::string>().c_str(),
              t["source"].get<std::string>().c_str());
  for (const Json& c : t["columns"]) std::printf(" %s |", c.get<std::string>().c_str());
  std::printf("\n|");
  for (size_t i = 0; i < t["columns"].size(); ++i) std::printf("---|");
  std::printf("\n");
  for (const Json& r : t["rows"]) {
    std::printf("|");
    for (const Json& c : t["columns"]) std::printf(" %s |", Cell(r[c.get<std::string>()]).c_str());
    std::printf("\n");
  }
  if (t.contains("paper_points")) {
    std::printf("\npaper operating points (000 Table II): ");
    for (const Json& p : t["paper_points"]) {
      std::printf("%s %s cores %s MHz %s fps %s W; ", p["point"].get<std::string>().c_str(),
                  Cell(p["cores"]).c_str(), Cell(p["mhz"]).c_str(), Cell(p["fps"]).c_str(),
                  Cell(p["watts"]).c_str());
    }
    std::printf("\n");
  }
  for (const Json& n : t["notes"]) std::printf("\n%s\n", n.get<std::string>().c_str());
}

Result<Json> RunTable(const std::string& name, const bench::BenchConfig& c, Executor& ex,
                      const Json* ssd) {
  if (name == "harris") return bench::HarrisTable(c, ex);
  if (name == "ssd") return bench::SsdTable(c, ex);
  if (name == "mpds") return bench::MpdsTable(c, ex, ssd);
  if (name == "ransac") return bench::RansacTable(c, ex);
  if (name == "hog") return bench::HogTable(c);
  return bench::CoresTable(c, ex);
}

int RunBench(BenchArgs a) {
  if (Status st = CheckArgs(a); !st.ok()) return Fail(st);
  auto ex = MakeExecutor(a.threads);
  if (!ex.ok()) return Fail(ex.status());
  const bench::BenchConfig config{.threads = (*ex)->NumWorkers(), .quick = a.quick, .reps = a.reps};
  Json head = {{"command", "bench"},
               {"version", PARVIS_VERSION},
               {"date_utc", UtcNow()},
               {"cpu", CpuModel()},
               {"cpus_available", AvailableCpuCount()},
               {"simd_target", SimdTargetName()},
               {"kernel_targets", KernelTargetsJson(AllKernels())},
               {"threads", config.threads},
               {"quick", a.quick},
               {"reps", a.reps},
               {"load_average_start", LoadAverage()}};
  const auto start = std::chrono::steady_clock::now();
  Json tables = Json::array();
  Json ssd;  // Table 3, when it ran: Table 4 reads its 1280x720 rows instead of measuring again
  for (const std::string& name : TableNames()) {
    if (std::find(a.tables.begin(), a.tables.end(), name) == a.tables.end()) continue;
    Result<Json> t = RunTable(name, config, **ex, ssd.is_null() ? nullptr : &ssd);
    if (!t.ok()) return Fail(t.status().WithContext("bench " + name));
    if (name == "ssd") ssd = *t;
    tables.push_back(std::move(*t));
  }
  head["load_average_end"] = LoadAverage();
  head["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  head["tables"] = std::move(tables);
  if (a.json) {
    PrintJson(head);
    return kExitOk;
  }
  auto load = [](const Json& l) {
    return l.is_null() ? std::string("unknown")
                       : Cell(l[0]) + ", " + Cell(l[1]) + ", " + Cell(l[2]);
  };
  std::printf("# parvis bench%s\n\n", a.quick ? " --quick" : "");
  std::printf("- date: %s, parvis %s\n", head["date_utc"].get<std::string>().c_str(),
              PARVIS_VERSION);
  std::printf("- machine: %s, %d CPUs available\n", head["cpu"].get<std::string>().c_str(),
              AvailableCpuCount());
  std::printf("- SIMD target: %s (kernels: %s)\n", SimdTargetName(),
              KernelTargetsText(AllKernels()).c_str());
  std::printf(
      "- threads: %d (Tables 1, 3, 4, 5; Table 6 at 1 and 2 workers; cores sweep 1 .. "
      "%d)\n",
      config.threads, config.threads);
  std::printf("- load average (1, 5, 15 min): %s at start, %s at end\n",
              load(head["load_average_start"]).c_str(), load(head["load_average_end"]).c_str());
  if (a.reps == 1) {
    std::printf("- latencies: one timed call per cell, no warm-up; wall %.1f s\n",
                head["wall_s"].get<double>());
  } else {
    std::printf("- latencies: medians of %s timed calls after one warm-up; wall %.1f s\n",
                a.reps > 0 ? std::to_string(a.reps).c_str() : (a.quick ? "5-21" : "9-51"),
                head["wall_s"].get<double>());
  }
  for (const Json& t : head["tables"]) PrintTable(t);
  return kExitOk;
}

}  // namespace

void AddBenchCommand(CLI::App& app, std::vector<Command>& commands) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand(
      "bench",
      "The seed papers' performance tables on this machine, the papers' figures beside "
      "(docs/bench.md)");
  cmd->add_flag("--quick", args->quick, "Fewer repetitions: the whole run in about 30 s");
  cmd->add_option("--reps", args->reps,
                  "Timed calls per cell (1 .. 1000; default: each table's own, fewer with "
                  "--quick)");
  cmd->add_option("--threads", args->threads, "Worker threads (0 = all CPUs)")->default_val(0);
  cmd->add_option("--tables", args->tables,
                  "Comma-separated subset of harris, ssd, mpds, ransac, hog, cores (default all)")
      ->delimiter(',');
  cmd->add_flag("--json", args->json, "Print JSON");
  commands.push_back({cmd, [args] { return RunBench(*args); }});
}

}  // namespace parvis::cli
