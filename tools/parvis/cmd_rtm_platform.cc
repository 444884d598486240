// parvis rtm platform [--simulated NAME | --platform FILE]
//                     (--cores C --freq-mhz F | --calibration | --list) [--json]
// The noise-free ground truth of a simulated platform (docs/simulator.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "commands.h"
#include "parvis/runtime/simulator.h"

namespace parvis::cli {
namespace {

struct RtmPlatformArgs {
  std::string simulated = "xeon-phi";
  std::string platform_file;
  std::optional<int> cores;
  std::optional<double> freq_mhz;
  bool calibration = false;
  bool list = false;
  bool json = false;
};

std::string Mhz(int freq_khz) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", freq_khz / 1000.0);
  return buf;
}

// A level in MHz for JSON: an integer when it is a whole number of MHz.
Json MhzJson(int freq_khz) {
  if (freq_khz % 1000 == 0) return freq_khz / 1000;
  return freq_khz / 1000.0;
}

// --freq-mhz F -> one of the model's levels, or an error listing them in MHz.
Result<int> LevelKhz(const rtm::PlatformModel& m, double freq_mhz) {
  const double khz = freq_mhz * 1000.0;
  for (int level : m.freq_khz) {
    if (std::abs(level - khz) < 0.5) return level;
  }
  std::string levels;
  for (int level : m.freq_khz) levels += (levels.empty() ? "" : ", ") + Mhz(level);
  char got[32];
  std::snprintf(got, sizeof(got), "%g", freq_mhz);
  return InvalidArgumentError("--freq-mhz must be one of the levels of " + m.name + " {" + levels +
                              "} MHz, got " + got);
}

Json PointJson(const rtm::PlatformModel& m, int cores, int freq_khz, const rtm::OperatingPoint& p) {
  return {{"platform", m.name},
          {"cores", cores},
          {"freq_mhz", MhzJson(freq_khz)},
          {"volt", rtm::PlatformVolt(m, freq_khz)},
          {"fps", p.fps},
          {"power_w", p.power_w},
          {"latency_ms", p.latency_ms}};
}

int RunList(const rtm::PlatformModel& m, bool json) {
  // The file's levels, not PlatformSpace's knob: a single level is no knob there but still runs.
  rtm::KnobSpace s;
  s.freq_khz = m.freq_khz;
  for (int khz : m.freq_khz) s.volt.push_back(rtm::PlatformVolt(m, khz));
  if (json) {
    Json levels = Json::array();
    for (size_t i = 0; i < s.freq_khz.size(); ++i) {
      levels.push_back({{"freq_mhz", MhzJson(s.freq_khz[i])}, {"volt", s.volt[i]}});
    }
    PrintJson({{"platform", m.name},
               {"description", m.description},
               {"core_count", m.core_count},
               {"usable_cores", m.usable_cores},
               {"levels", levels},
               {"builtin", rtm::BuiltinPlatformNames()}});
    return kExitOk;
  }
  std::printf("%s: %d cores (%d usable), %zu frequency levels\n", m.name.c_str(), m.core_count,
              m.usable_cores, s.freq_khz.size());
  for (size_t i = 0; i < s.freq_khz.size(); ++i) {
    std::printf("  %8s MHz  %.4f V\n", Mhz(s.freq_khz[i]).c_str(), s.volt[i]);
  }
  std::string names;
  for (const std::string& n : rtm::BuiltinPlatformNames()) names += " " + n;
  std::printf("built-in platforms:%s\n", names.c_str());
  return kExitOk;
}

int RunCalibration(const rtm::PlatformModel& m, bool json) {
  Json rows = Json::array();
  double worst = 0;
  for (const rtm::PaperPoint& p : rtm::PaperCalibrationPoints()) {
    Result<rtm::OperatingPoint> o =
        rtm::TruePoint(m, {.cores = p.cores, .freq_khz = p.freq_mhz * 1000});
    if (!o.ok()) {
      return Fail(o.status().WithContext("--calibration (the paper's Xeon Phi points)"));
    }
    const double fps_err = 100.0 * (o->fps / p.fps - 1.0);
    const double pow_err = 100.0 * (o->power_w / p.power_w - 1.0);
    worst = std::max({worst, std::abs(fps_err), std::abs(pow_err)});
    rows.push_back({{"cores", p.cores},
                    {"freq_mhz", p.freq_mhz},
                    {"paper_fps", p.fps},
                    {"model_fps", o->fps},
                    {"fps_error_percent", fps_err},
                    {"paper_power_w", p.power_w},
                    {"model_power_w", o->power_w},
                    {"power_error_percent", pow_err}});
  }
  if (json) {
    PrintJson({{"platform", m.name}, {"calibration", rows}, {"max_abs_error_percent", worst}});
    return kExitOk;
  }
  std::printf("%s vs the paper's Xeon Phi points (noise-free)\n", m.name.c_str());
  std::printf("cores   MHz  paper fps  model fps   err %%  paper W  model W   err %%\n");
  for (const Json& r : rows) {
    std::printf("%5d  %4d  %9.3f  %9.4f  %+6.1f  %7.2f  %7.2f  %+6.1f\n", r["cores"].get<int>(),
                r["freq_mhz"].get<int>(), r["paper_fps"].get<double>(),
                r["model_fps"].get<double>(), r["fps_error_percent"].get<double>(),
                r["paper_power_w"].get<double>(), r["model_power_w"].get<double>(),
                r["power_error_percent"].get<double>());
  }
  std::printf("largest error %.1f%%\n", worst);
  return kExitOk;
}

int RunRtmPlatform(const RtmPlatformArgs& args) {
  Result<rtm::PlatformModel> model = args.platform_file.empty()
                                         ? rtm::BuiltinPlatform(args.simulated)
                                         : rtm::LoadPlatformModel(args.platform_file);
  if (!model.ok()) return Fail(model.status());
  const rtm::PlatformModel& m = *model;
  if (args.list) return RunList(m, args.json);
  if (args.calibration) return RunCalibration(m, args.json);

  if (!args.cores || !args.freq_mhz) {
    return Fail(InvalidArgumentError(
        "--cores and --freq-mhz are required (unless --list or --calibration)"));
  }
  if (*args.cores < 1 || *args.cores > m.usable_cores) {
    return Fail(InvalidArgumentError("--cores must be in [1, " + std::to_string(m.usable_cores) +
                                     "] (usable cores of " + m.name + "), got " +
                                     std::to_string(*args.cores)));
  }
  Result<int> khz = LevelKhz(m, *args.freq_mhz);
  if (!khz.ok()) return Fail(khz.status());
  Result<rtm::OperatingPoint> p = rtm::TruePoint(m, {.cores = *args.cores, .freq_khz = *khz});
  if (!p.ok()) return Fail(p.status());
  if (args.json) {
    PrintJson(PointJson(m, *args.cores, *khz, *p));
    return kExitOk;
  }
  std::printf("%s: %d cores at %s MHz (%.4f V): %.4f fps (%.1f ms/frame), %.2f W\n", m.name.c_str(),
              *args.cores, Mhz(*khz).c_str(), rtm::PlatformVolt(m, *khz), p->fps, p->latency_ms,
              p->power_w);
  return kExitOk;
}

}  // namespace

void AddRtmPlatformCommand(CLI::App& rtm, std::vector<Command>& commands) {
  auto args = std::make_shared<RtmPlatformArgs>();
  CLI::App* cmd = rtm.add_subcommand(
      "platform",
      "Noise-free latency, fps and power of a simulated platform at one operating point "
      "(or its knob space, or its fit to the paper's Xeon Phi points)");
  CLI::Option* simulated = cmd->add_option("--simulated", args->simulated,
                                           "Built-in simulated platform (default xeon-phi)");
  CLI::Option* file = cmd->add_option(
      "--platform", args->platform_file,
      "Platform file (JSON, docs/simulator.md), e.g. data/platforms/desktop-16.json");
  simulated->excludes(file);
  CLI::Option* cores = cmd->add_option("--cores", args->cores, "Active cores, 1..usable cores");
  CLI::Option* freq = cmd->add_option("--freq-mhz", args->freq_mhz,
                                      "Frequency in MHz, one of the platform's levels");
  CLI::Option* calibration =
      cmd->add_flag("--calibration", args->calibration,
                    "Compare with the paper's five Xeon Phi points (relative errors)");
  CLI::Option* list =
      cmd->add_flag("--list", args->list, "Show the platform's cores, levels and voltages");
  calibration->excludes(list)->excludes(cores)->excludes(freq);
  list->excludes(cores)->excludes(freq);
  cmd->add_flag("--json", args->json, "Print JSON");
  commands.push_back({cmd, [args] { return RunRtmPlatform(*args); }});
}

}  // namespace parvis::cli
