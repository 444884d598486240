// parvis run PIPELINE --input PATH [--loop] [--frames N] (--target-fps F | --target-schedule FILE)
//            [--target-from-depth ...] [--power-cap W] [--policy P] [--threads T] [--freq-mhz F]
//            [--trace F.csv] [--plot F.png] [--out DIR] [--json]
// A stream of frames through a kernel at a target frame rate, with the run-time manager (or a
// baseline policy) choosing the knobs. Contract: docs/run.md.
#include <csignal>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>

#include "commands.h"
#include "parvis/core/simd.h"
#include "parvis/runtime/cpufreq.h"
#include "parvis/runtime/power_sensor.h"
#include "pipeline.h"
#include "plot.h"
#include "run/frame_source.h"
#include "run/run_command.h"
#include "run/run_loop.h"

namespace parvis::cli {
namespace {

namespace fs = std::filesystem;

std::string Num(double v, int digits = 4) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*g", digits, v);
  return buf;
}

Json OptJson(const std::optional<double>& v) { return v ? Json(*v) : Json(); }

// SIGINT and SIGTERM end the stream after the current frame (a wait for the next slot ends at
// once); the trace, outputs, plot and summary are still written, and a run ended by SIGTERM
// then exits with 143 (128 + 15), as if the signal had killed it. The handler then puts the
// previous dispositions back, so a second signal acts as before: the cpufreq knob's
// restore-and-exit handler where one is installed, else the default.
volatile std::sig_atomic_t g_stop = 0;  // 0, or the signal that stopped the stream
struct sigaction g_previous_sigint;
struct sigaction g_previous_sigterm;

extern "C" void OnStopSignal(int sig) {
  g_stop = sig;
  sigaction(SIGINT, &g_previous_sigint, nullptr);  // async-signal-safe
  sigaction(SIGTERM, &g_previous_sigterm, nullptr);
}

class StopOnSignals {
 public:
  StopOnSignals() {
    g_stop = 0;
    struct sigaction sa {};
    sa.sa_handler = OnStopSignal;
    sigemptyset(&sa.sa_mask);
    sigaddset(&sa.sa_mask, SIGINT);
    sigaddset(&sa.sa_mask, SIGTERM);
    installed_int_ = sigaction(SIGINT, &sa, &g_previous_sigint) == 0;
    installed_term_ = sigaction(SIGTERM, &sa, &g_previous_sigterm) == 0;
  }
  ~StopOnSignals() {
    // Only while ours is still there: after a signal the handler has put the previous back.
    if (installed_int_ && g_stop == 0) sigaction(SIGINT, &g_previous_sigint, nullptr);
    if (installed_term_ && g_stop == 0) sigaction(SIGTERM, &g_previous_sigterm, nullptr);
  }
  StopOnSignals(const StopOnSignals&) = delete;
  StopOnSignals& operator=(const StopOnSignals&) = delete;

 private:
  bool installed_int_ = false;
  bool installed_term_ = false;
};

// Every check that needs neither the input nor the machine, in one block, before anything runs.
Status CheckArgs(const RunArgs& a) {
  if (a.frames && *a.frames < 1) {
    return InvalidArgumentError("--frames must be >= 1 (or left out: all frames), got " +
                                std::to_string(*a.frames));
  }
  if (a.threads < 0) {
    return InvalidArgumentError("--threads must be >= 0 (0 = all CPUs), got " +
                                std::to_string(a.threads));
  }
  const bool has_schedule = !a.target_schedule_file.empty() || !a.target_schedule.empty();
  if (a.target_fps.has_value() == has_schedule) {
    return InvalidArgumentError("give the target once: --target-fps F (optionally with "
                                "--target-from-depth) or --target-schedule FILE");
  }
  if (a.target_fps && !InTargetFpsRange(*a.target_fps)) {
    return InvalidArgumentError("--target-fps must be in " + TargetFpsRangeText() + ", got " +
                                Num(*a.target_fps, 6));
  }
  if (!a.target_from_depth && (a.depth_min_fps || a.depth_ref_disp || a.depth_percentile)) {
    return InvalidArgumentError("--depth-min-fps, --depth-ref-disp and --depth-percentile "
                                "belong to --target-from-depth");
  }
  if (a.freq_mhz && !(std::isfinite(*a.freq_mhz) && *a.freq_mhz > 0)) {
    return InvalidArgumentError("--freq-mhz must be finite and > 0, got " + Num(*a.freq_mhz, 6));
  }
  if (a.max_disp && *a.max_disp < 1) {
    return InvalidArgumentError("--max-disp must be >= 1, got " + std::to_string(*a.max_disp));
  }
  std::set<std::string> seen;
  for (const auto& [option, path] :
       {std::pair<std::string, std::string>{"--trace", a.trace_csv}, {"--plot", a.plot_png}}) {
    if (path.empty()) continue;
    PARVIS_RETURN_IF_ERROR(CheckOutputFile(option, path));
    if (!seen.insert(fs::absolute(path).lexically_normal().string()).second) {
      return InvalidArgumentError(option + " " + path + ": the same file is given twice");
    }
  }
  if (!a.out_dir.empty()) PARVIS_RETURN_IF_ERROR(CheckOutputFolder("--out", a.out_dir));
  return Status::Ok();
}

struct Machine {
  std::unique_ptr<rtm::SysfsCpufreq> knob;
  std::string knob_note;  // why there is none
  std::unique_ptr<rtm::PowerSensor> sensor;
  std::string sensor_note;
};

// The real cpufreq knob and power sensor under `sysfs_root`, where they exist. A knob that
// cannot be written (not root) is dropped with its reason, before any frame: installing the
// restore-on-signal handlers opens every file the knob writes, so it fails exactly then.
Machine OpenMachine(const std::string& sysfs_root, bool want_knob) {
  Machine m;
  if (want_knob) {
    auto knob = rtm::SysfsCpufreq::Open({.sysfs_root = sysfs_root});
    if (!knob.ok()) {
      m.knob_note = knob.status().message();
    } else if (Status st = (*knob)->InstallRestoreOnSignal(); !st.ok()) {
      m.knob_note = "cpufreq found but not writable: " + st.message();
    } else {
      m.knob = std::move(*knob);
    }
  } else {
    m.knob_note = "--policy fixed without --freq-mhz leaves the frequency alone";
  }
  auto sensor = rtm::DiscoverPowerSensor(sysfs_root);
  if (sensor.ok()) {
    m.sensor = std::move(*sensor);
  } else {
    m.sensor_note = sensor.status().message();
  }
  return m;
}

int RunMain(const RunArgs& a, Json* summary_out) {
  if (Status st = CheckArgs(a); !st.ok()) return Fail(st);
  auto policy = ParseRunPolicy(a.policy);
  if (!policy.ok()) return Fail(policy.status());
  auto info = FindPipeline(a.pipeline);
  if (!info.ok()) return Fail(info.status());
  std::error_code ec;
  if (!fs::is_directory(a.sysfs_root, ec)) {
    return Fail(NotFoundError("--sysfs-root " + a.sysfs_root + ": is not a folder"));
  }

  TargetSpec target;
  target.fps = a.target_fps;
  if (!a.target_schedule_file.empty()) {
    auto s = rtm::ReadTargetSchedule(a.target_schedule_file);
    if (!s.ok()) return Fail(s.status());
    target.schedule = std::move(*s);
  } else {
    target.schedule = a.target_schedule;
  }

  auto input = DiscoverInput(a.input);
  if (!input.ok()) return Fail(input.status());
  if ((*info)->input == PipelineInput::kStereo && !input->stereo()) {
    return Fail(InvalidArgumentError("--input " + a.input + ": " + a.pipeline +
                                     " needs stereo input (a scene folder with left/right "
                                     "images, or left/ and right/ subfolders), but it holds " +
                                     InputKindName(input->kind)));
  }
  if (a.target_from_depth && (*info)->input != PipelineInput::kStereo) {
    return Fail(InvalidArgumentError("--target-from-depth needs a stereo pipeline; " +
                                     a.pipeline + " measures no depth"));
  }
  if (input->kind == InputKind::kScene && !a.loop && a.frames.value_or(1) > 1) {
    return Fail(InvalidArgumentError("--frames " + std::to_string(*a.frames) + ": a scene folder "
                                     "is one frame; add --loop to repeat it"));
  }
  PipelineConfig config;
  if ((*info)->input == PipelineInput::kStereo) {
    if (a.max_disp) {
      config.max_disp = *a.max_disp;
    } else if (input->meta_max_disp) {
      config.max_disp = *input->meta_max_disp;
    } else {
      return Fail(InvalidArgumentError("--max-disp is needed: " + a.input +
                                       " has no meta.json with max_disp"));
    }
  }
  auto pipeline = (*info)->make(config);
  if (!pipeline.ok()) return Fail(pipeline.status());

  // Where the knobs come from. fixed without --freq-mhz never touches cpufreq.
  const bool want_knob = *policy != RunPolicy::kFixed || a.freq_mhz.has_value();
  Machine machine = OpenMachine(a.sysfs_root, want_knob);
  std::vector<int> freq_khz;
  if (machine.knob) freq_khz = machine.knob->AvailableKhz();

  const int cpus = a.threads == 0 ? AvailableCpuCount() : a.threads;
  int workers = cpus;
  std::vector<std::string> notes;
  if (*policy == RunPolicy::kRtm) {
    auto needed = ManagerCoresNeeded(cpus, freq_khz);
    if (!needed.ok()) return Fail(needed.status());
    if (*needed > cpus && a.threads != 0) {
      // An explicit --threads is an upper bound the user chose: refuse rather than exceed it.
      return Fail(InvalidArgumentError(
          "--threads " + std::to_string(a.threads) + ": the manager's latency model needs " +
          std::to_string(*needed) + " core counts" +
          (freq_khz.empty() ? " without a frequency knob" : "") + "; give --threads " +
          std::to_string(*needed) + " or more, leave --threads out, or use --policy fixed"));
    }
    if (*needed > cpus) {
      workers = *needed;
      notes.push_back("the manager's latency model needs " + std::to_string(workers) +
                      " core counts; this machine has " +
                      std::to_string(cpus) + " CPUs, so the executor has " +
                      std::to_string(workers) + " workers (" + std::to_string(workers - cpus) +
                      " oversubscribing; measured like any other point)");
    }
  }
  if (*policy == RunPolicy::kRtm && machine.sensor &&
      !ManagerCanFitPower({.max_cores = workers, .freq_khz = freq_khz})) {
    notes.push_back("the manager's power model cannot be fitted from this machine's training "
                    "plan: it learns latency only and minimises cores x frequency; "
                    "power and energy are still measured and reported");
  }
  auto executor = MakeExecutor(workers);
  if (!executor.ok()) return Fail(executor.status());
  if (!a.out_dir.empty()) {
    fs::create_directories(a.out_dir, ec);
    if (ec) return Fail(IoError("--out " + a.out_dir + ": cannot create: " + ec.message()));
  }

  RunConfig rc;
  rc.policy = *policy;
  rc.target = target;
  if (a.target_from_depth) {
    const double max_fps = a.target_fps.value_or(0);
    rc.target.depth = DepthTargetRule{
        .max_fps = max_fps,
        .min_fps = a.depth_min_fps.value_or(max_fps / 4),
        .ref_disp_px = a.depth_ref_disp.value_or((*pipeline)->MaxDisparityPx()),
        .percentile = a.depth_percentile.value_or(95)};
  }
  rc.power_cap_w = a.power_cap_w;
  rc.headroom_percent = a.headroom_percent;
  rc.fixed_freq_khz = a.freq_mhz ? static_cast<int>(std::lround(*a.freq_mhz * 1000)) : 0;
  rc.trace_path = a.trace_csv;
  rc.status_line = !a.json;
  rc.stop = &g_stop;

  PipelineWorkload workload(**pipeline, **executor, machine.knob.get(), machine.sensor.get());
  FrameReader reader(*input, {.loop = a.loop, .max_frames = a.frames.value_or(0)});
  Result<RunReport> report = [&] {
    StopOnSignals stop;
    return RunStream(workload, reader, rc);
  }();
  if (!report.ok()) return Fail(report.status());
  const RunReport& r = *report;
  // Nothing ran (the first frame could not be read or processed): the error alone, no summary
  // of zero frames.
  if (r.frames.empty() && !r.error.ok()) return Fail(r.error);
  const int exit_ok = g_stop == SIGTERM ? 128 + SIGTERM : kExitOk;

  // Outputs: the last frame's results, then the plot. A stream that ended at a bad frame still
  // writes them for the frames it processed.
  std::vector<std::string> written;
  if (!a.trace_csv.empty()) written.push_back(a.trace_csv);
  if (!a.out_dir.empty() && !r.frames.empty()) {
    auto files = (*pipeline)->WriteOutputs(a.out_dir);
    if (!files.ok()) return Fail(files.status());
    written.insert(written.end(), files->begin(), files->end());
  }
  const std::string title = a.title.empty() ? "parvis run " + a.pipeline : a.title;
  if (!a.plot_png.empty() && !r.frames.empty()) {
    const std::string plot_title =
        title + " (" + a.input + ", policy " + a.policy + ", " +
        std::to_string((*executor)->NumWorkers()) + " workers, " +
        (machine.knob ? "cpufreq" : "no frequency knob") + ", " +
        (machine.sensor ? machine.sensor->Name() : std::string("no power sensor")) + ")";
    if (Status st = WriteTimeSeriesPlot(
            a.plot_png, plot_title,
            {SeriesFromTrace(a.policy, r.frames, machine.knob != nullptr)});
        !st.ok()) {
      return Fail(st);
    }
    written.push_back(a.plot_png);
  }

  int late = 0;
  for (const FrameRecord& f : r.frames) late += f.late ? 1 : 0;
  Json j = {{"frames", r.frames.size()},
            {"achieved_fps", r.achieved_fps},
            {"deadline_miss_percent", r.deadline_miss_percent},
            {"mean_threads", r.mean_threads},
            {"mean_freq_mhz", OptJson(r.mean_freq_mhz)},
            {"mean_power_w", OptJson(r.mean_power_w)},
            {"energy_per_frame_j", OptJson(r.energy_per_frame_j)},
            {"pipeline", a.pipeline},
            {"input", a.input},
            {"input_kind", InputKindName(input->kind)},
            {"width", r.width},
            {"height", r.height},
            {"policy", a.policy},
            {"target_fps", r.mean_target_fps},
            {"headroom_percent", a.headroom_percent},
            {"train_frames", r.train_frames},
            {"stream_frames", r.stream_frames},
            {"late_frames", late},
            {"mean_latency_ms", r.mean_latency_ms},
            {"duration_s", r.duration_s},
            {"workers", (*executor)->NumWorkers()},
            {"simd_target", SimdTargetName()},
            {"kernel_targets", KernelTargetsJson((*info)->kernels)},
            {"frequency_knob", machine.knob ? Json("cpufreq") : Json()},
            {"frequency_knob_note", machine.knob ? Json() : Json(machine.knob_note)},
            {"power_sensor", machine.sensor ? Json(machine.sensor->Name()) : Json()},
            {"power_sensor_note", machine.sensor ? Json() : Json(machine.sensor_note)},
            {"notes", notes},
            {"outputs", written},
            {"interrupted", r.interrupted},
            {"error", r.error.ok() ? Json() : Json(r.error.message())}};
  if (r.frames.empty() && !r.error.ok()) j["achieved_fps"] = Json();
  if (summary_out != nullptr) *summary_out = j;
  if (a.json) {
    PrintJson(j);
  } else {
    for (const std::string& n : notes) std::fprintf(stderr, "parvis: note: %s\n", n.c_str());
    std::string wrote;
    for (const std::string& f : written) wrote += " " + f;
    std::printf(
        "%s: %zu frames of %dx%d (%d training), policy %s, %d workers: achieved %.2f fps for a "
        "target of %.2f, %.1f %% deadlines missed, mean %.2f threads, %.1f ms per frame; "
        "frequency %s; power %s%s%s%s\n",
        title.c_str(), r.frames.size(), r.width, r.height, r.train_frames, a.policy.c_str(),
        (*executor)->NumWorkers(), r.achieved_fps, r.mean_target_fps, r.deadline_miss_percent,
        r.mean_threads, r.mean_latency_ms,
        r.mean_freq_mhz ? (Num(*r.mean_freq_mhz) + " MHz mean").c_str() : "not controlled",
        r.mean_power_w ? (Num(*r.mean_power_w) + " W mean, " + Num(*r.energy_per_frame_j) +
                          " J per frame")
                             .c_str()
                       : "not measured (no sensor)",
        r.interrupted ? "; interrupted" : "", written.empty() ? "" : "; wrote", wrote.c_str());
  }
  if (!r.error.ok()) {
    return Fail(r.error.WithContext("after " + std::to_string(r.frames.size()) +
                                    " frames (kept in the trace)"));
  }
  return exit_ok;
}

}  // namespace

int ExecuteRun(const RunArgs& args, Json* summary) { return RunMain(args, summary); }

void AddRunCommand(CLI::App& app, std::vector<Command>& commands) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand(
      "run", "Stream frames through a kernel at a target frame rate, the run-time manager "
             "choosing threads and CPU frequency per frame (docs/run.md)");
  std::string pipelines = "Kernel to run. Known:";
  for (const PipelineInfo& p : Pipelines()) pipelines += "\n  " + p.name + ": " + p.description;
  cmd->add_option("PIPELINE", a->pipeline, pipelines)->required();
  cmd->add_option("--input", a->input,
                  "A scene folder (left.* and right.*), a folder with left/ and right/ "
                  "subfolders of stereo frames, or a folder of mono frames")
      ->required();
  cmd->add_flag("--loop", a->loop, "Repeat the input (a scene: the same pair every frame)");
  cmd->add_option("--frames", a->frames,
                  "Stop after N >= 1 frames (default: all; with --loop: until Ctrl-C)");
  cmd->add_option("--target-fps", a->target_fps, "Target frame rate F > 0");
  cmd->add_option("--target-schedule", a->target_schedule_file,
                  "File of \"TIME_S FPS\" lines: the target from each time on (first time 0)");
  cmd->add_flag("--target-from-depth", a->target_from_depth,
                "Stereo only: target = clamp(F * d_near / d_ref, min, F), d_near the "
                "--depth-percentile of the last frame's disparities (nearer = faster)");
  cmd->add_option("--depth-min-fps", a->depth_min_fps,
                  "Lowest target of --target-from-depth (default F / 4)");
  cmd->add_option("--depth-ref-disp", a->depth_ref_disp,
                  "Disparity (px) that gets the full F (default: the largest searched, D - 1)");
  cmd->add_option("--depth-percentile", a->depth_percentile,
                  "Percentile of the disparities taken as the nearest object (default 95)");
  cmd->add_option("--power-cap", a->power_cap_w, "Power cap W > 0 for the manager (needs a sensor)");
  cmd->add_option("--policy", a->policy,
                  "rtm (the manager), dvfs-only, performance, powersave, fixed")
      ->default_val("rtm");
  cmd->add_option("--threads", a->threads,
                  "Workers (0 = all CPUs): the manager's largest core count, the baselines' "
                  "count")
      ->default_val(0);
  cmd->add_option("--freq-mhz", a->freq_mhz, "--policy fixed: pin this cpufreq level (MHz)");
  cmd->add_option("--headroom", a->headroom_percent,
                  "The manager aims this many percent above the target (0..100)")
      ->default_val(10);
  cmd->add_option("--max-disp", a->max_disp,
                  "Stereo: disparities searched, 0..N-1 (default: max_disp of meta.json)");
  cmd->add_option("--trace", a->trace_csv, "Write every frame (CSV)");
  cmd->add_option("--plot", a->plot_png, "Write a Figure-9-style PNG (gnuplot)");
  cmd->add_option("--out", a->out_dir, "Write the last frame's results into this folder");
  cmd->add_option("--sysfs-root", a->sysfs_root,
                  "Where cpufreq and power sensors are looked for (default /sys)")
      ->default_val("/sys");
  cmd->add_flag("--json", a->json, "Print JSON instead of the summary line");
  commands.push_back({cmd, [a] { return ExecuteRun(*a); }});
}

}  // namespace parvis::cli
