// parvis run PIPELINE --input PATH [--loop] [--frames N] (--target-fps F | --target-schedule FILE)
//            [--target-from-depth ...] [--power-cap W] [--policy P] [--threads T] [--freq-mhz F]
//            [--headroom PCT] [--deadline-quantile Q]
//            [--trace F.csv] [--plot F.png] [--out DIR] [--json]
// A stream of frames through a kernel at a target frame rate, with the run-time manager (or a
// baseline policy) choosing the knobs. Contract: docs/run.md.
#include <unistd.h>

#include <csignal>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <optional>
#include <filesystem>
#include <set>

#include "commands.h"
#include "parvis/core/simd.h"
#include "parvis/pipeline/machine.h"
#include "parvis/pipeline/paced_loop.h"
#include "parvis/pipeline/trace_sink.h"
#include "parvis/runtime/clock.h"
#include "parvis/runtime/policy.h"
#include "parvis/core/message_text.h"
#include "parvis/io/calibration_file.h"
#include "pipeline.h"
#include "plot.h"
#include "run/frame_source.h"
#include "run/run_command.h"
#include "run/video_input.h"

namespace parvis::cli {
namespace {

namespace fs = std::filesystem;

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

// The input as the user named it, for messages and the JSON.
std::string InputText(const RunArgs& a) {
  return a.input.empty() ? a.input_left + " + " + a.input_right : a.input;
}

// Every check that needs neither the input nor the machine, in one block, before anything runs.
Status CheckArgs(const RunArgs& a) {
  const bool pair = !a.input_left.empty() || !a.input_right.empty();
  if (pair == !a.input.empty() || (pair && (a.input_left.empty() || a.input_right.empty()))) {
    return InvalidArgumentError("give the input once: --input PATH|VIDEO, or --input-left VIDEO "
                                "--input-right VIDEO");
  }
  if (!a.stereo_layout.empty() && pair) {
    return InvalidArgumentError("--stereo-layout splits one --input; --input-left and "
                                "--input-right are two views already");
  }
  if (pair && a.loop) {
    return InvalidArgumentError("--loop repeats a folder; a video plays once");
  }
  if (!a.out_video.empty()) PARVIS_RETURN_IF_ERROR(CheckVideoOutput(a.out_video));
  if (a.out_every_frame && a.out_dir.empty()) {
    return InvalidArgumentError("--out-every-frame needs --out DIR");
  }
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
  if (a.target_fps && !rtm::InTargetFpsRange(*a.target_fps)) {
    return InvalidArgumentError("--target-fps must be in " + rtm::TargetFpsRangeText() + ", got " +
                                NumText(*a.target_fps, 6));
  }
  if (!a.target_from_depth && (a.depth_min_fps || a.depth_ref_disp || a.depth_percentile)) {
    return InvalidArgumentError("--depth-min-fps, --depth-ref-disp and --depth-percentile "
                                "belong to --target-from-depth");
  }
  if (a.freq_mhz && !(std::isfinite(*a.freq_mhz) && *a.freq_mhz > 0)) {
    return InvalidArgumentError("--freq-mhz must be finite and > 0, got " +
                                NumText(*a.freq_mhz, 6));
  }
  if (a.max_disp && *a.max_disp < 1) {
    return InvalidArgumentError("--max-disp must be >= 1, got " + std::to_string(*a.max_disp));
  }
  std::set<std::string> seen;
  const std::string out_video_file = a.out_video.rfind("gst:", 0) == 0 ? "" : a.out_video;
  for (const auto& [option, path] :
       {std::pair<std::string, std::string>{"--trace", a.trace_csv}, {"--plot", a.plot_png},
        {"--out-video", out_video_file}}) {
    if (path.empty()) continue;
    PARVIS_RETURN_IF_ERROR(CheckOutputFile(option, path));
    if (!seen.insert(fs::absolute(path).lexically_normal().string()).second) {
      return InvalidArgumentError(option + " " + path + ": the same file is given twice");
    }
  }
  if (a.deadline_quantile) {
    const double q = *a.deadline_quantile;
    if (!(q >= 0.5 && q <= 0.999)) {
      return InvalidArgumentError("--deadline-quantile must be in [0.5, 0.999], got " +
                                  NumText(q, 6));
    }
    if (a.policy != rtm::PolicyKindName(rtm::PolicyKind::kManager)) {
      return InvalidArgumentError("--deadline-quantile is a mode of the manager (--policy rtm); "
                                  "--policy " + a.policy.substr(0, 64) + " does not use it");
    }
  }
  if (!a.out_dir.empty()) PARVIS_RETURN_IF_ERROR(CheckOutputFolder("--out", a.out_dir));
  return Status::Ok();
}

std::string OptText(const std::optional<double>& v) {
  if (!v) return "-";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g", *v);
  return buf;
}

// The trace as a plot series (fps = 1000 / latency; MHz NaN without a frequency knob).
PlotSeries SeriesFromTrace(const std::string& name, const std::vector<FrameRecord>& frames,
                           bool has_frequency_knob) {
  PlotSeries s;
  s.name = name;
  for (const FrameRecord& r : frames) {
    s.time_s.push_back(r.time_s);
    s.target_fps.push_back(r.target_fps);
    s.fps.push_back(1000.0 / r.latency_ms);
    s.cores.push_back(r.knobs.cores);
    s.freq_mhz.push_back(has_frequency_knob ? r.knobs.freq_khz / 1000.0
                                            : std::numeric_limits<double>::quiet_NaN());
    s.power_w.push_back(r.power_w);
    s.energy_j.push_back(r.energy_j);
  }
  return s;
}

// A live line on stderr: the rate over the last second, the knobs, the power.
class StatusLine {
 public:
  void Show(const FrameRecord& r) {
    recent_.push_back(r.time_s);
    while (recent_.size() > 1 && recent_.front() < r.time_s - 1.0) recent_.pop_front();
    if (r.time_s - last_print_s_ < 0.25 && last_print_s_ >= 0) return;
    last_print_s_ = r.time_s;
    const double span = r.time_s + r.slot_ms / 1000.0 - recent_.front();
    const double fps = span > 0 ? recent_.size() / span : 0;
    std::fprintf(stderr, "\rframe %lld  %6.2f fps (target %.2f)  threads %d  MHz %s  W %s%s   ",
                 static_cast<long long>(r.frame), fps, r.target_fps, r.knobs.cores,
                 r.knobs.freq_khz != 0 ? OptText(r.knobs.freq_khz / 1000.0).c_str() : "-",
                 OptText(r.power_w).c_str(), r.training ? "  (training)" : "");
    std::fflush(stderr);
    shown_ = true;
  }
  ~StatusLine() {
    if (shown_) std::fprintf(stderr, "\r%*s\r", 100, "");
  }

 private:
  std::deque<double> recent_;
  double last_print_s_ = -1;
  bool shown_ = false;
};

// Everything a run needs, built from the arguments before any frame.
// --calib: the stereo pipelines rectify every frame inside the kernel (RectifyingKernel).
Status SetCalibration(const std::vector<std::string>& files, const PipelineInfo& info,
                      PipelineConfig& config) {
  if (files.empty()) return Status::Ok();
  if (info.input != PipelineInput::kStereo) {
    return InvalidArgumentError("--calib: pipeline " + info.name + " is not a stereo pipeline");
  }
  auto calib = ReadStereoCalibration(files);
  if (!calib.ok()) return calib.status();
  config.calibration = *calib;
  for (const std::string& f : files) {
    config.calibration_source += (config.calibration_source.empty() ? "" : ", ") + f;
  }
  return Status::Ok();
}

struct RunSetup {
  const PipelineInfo* info = nullptr;
  InputLayout input;                    // folders
  std::unique_ptr<FrameSource> video;   // or a video input, opened (its first frame is there)
  VideoInputInfo video_info;
  std::string input_kind;
  std::unique_ptr<::parvis::Kernel> kernel;
  Machine machine;
  LoopOptions loop;  // without trace and callback
};

Result<TargetSpec> TargetOf(const RunArgs& a) {
  TargetSpec target;
  target.fps = a.target_fps;
  if (a.target_schedule_file.empty()) {
    target.schedule = a.target_schedule;
    return target;
  }
  auto s = rtm::ReadTargetSchedule(a.target_schedule_file);
  if (!s.ok()) return s.status();
  target.schedule = std::move(*s);
  return target;
}

// The input must suit the pipeline: stereo for stereo, a scene repeated only with --loop.
Status CheckInput(const RunArgs& a, const PipelineInfo& info, const InputLayout& input) {
  if (info.input == PipelineInput::kStereo && !input.stereo()) {
    return InvalidArgumentError("--input " + a.input + ": " + a.pipeline +
                                " needs stereo input (a scene folder with left/right images, or "
                                "left/ and right/ subfolders), but it holds " +
                                InputKindName(input.kind));
  }
  if (a.target_from_depth && info.input != PipelineInput::kStereo) {
    return InvalidArgumentError("--target-from-depth needs a stereo pipeline; " + a.pipeline +
                                " measures no depth");
  }
  if (a.realtime || !a.stereo_layout.empty()) {
    return InvalidArgumentError(std::string(a.realtime ? "--realtime" : "--stereo-layout") +
                                " is for video inputs; --input " + a.input + " is a folder");
  }
  if (input.kind == InputKind::kScene && !a.loop && a.frames.value_or(1) > 1) {
    return InvalidArgumentError("--frames " + std::to_string(*a.frames) +
                                ": a scene folder is one frame; add --loop to repeat it");
  }
  return Status::Ok();
}

// A video input must suit the pipeline: stereo (a pair or a layout) for stereo, mono for mono.
Status CheckVideoInput(const RunArgs& a, const PipelineInfo& info, const VideoInputInfo& v) {
  if (info.input == PipelineInput::kStereo && !v.stereo) {
    return InvalidArgumentError("--input " + a.input + ": " + a.pipeline +
                                " needs stereo input: --stereo-layout side-by-side|top-bottom "
                                "for one video holding both views, or --input-left and "
                                "--input-right");
  }
  if (info.input == PipelineInput::kMono && v.stereo) {
    return InvalidArgumentError(a.pipeline + " takes one view; drop --stereo-layout / "
                                "--input-left --input-right");
  }
  if (a.target_from_depth && info.input != PipelineInput::kStereo) {
    return InvalidArgumentError("--target-from-depth needs a stereo pipeline; " + a.pipeline +
                                " measures no depth");
  }
  if (a.loop) return InvalidArgumentError("--loop repeats a folder; a video plays once");
  return Status::Ok();
}

// A video (file, URI, gst:) rather than a folder: by its form, or a regular file.
bool IsVideoInput(const RunArgs& a) {
  if (!a.input_left.empty()) return true;
  std::error_code ec;
  return HasVideoScheme(a.input) || fs::is_regular_file(a.input, ec);
}

Result<RunSetup> SetUp(const RunArgs& a) {
  RunSetup s;
  auto policy = rtm::ParsePolicyKind(a.policy);
  if (!policy.ok()) return policy.status();
  auto info = FindPipeline(a.pipeline);
  if (!info.ok()) return info.status();
  s.info = *info;
  auto target = TargetOf(a);
  if (!target.ok()) return target.status();
  if (IsVideoInput(a)) {
    auto video = OpenVideoInput({.input = a.input,
                                 .input_left = a.input_left,
                                 .input_right = a.input_right,
                                 .stereo_layout = a.stereo_layout,
                                 .realtime = a.realtime},
                                &s.video_info);
    if (!video.ok()) return video.status();
    s.video = std::move(*video);
    s.input_kind = s.video_info.kind;
    PARVIS_RETURN_IF_ERROR(CheckVideoInput(a, *s.info, s.video_info));
  } else {
    auto input = DiscoverInput(a.input);
    if (!input.ok()) return input.status();
    s.input = std::move(*input);
    s.input_kind = InputKindName(s.input.kind);
    PARVIS_RETURN_IF_ERROR(CheckInput(a, *s.info, s.input));
  }
  PipelineConfig config;
  if (s.info->input == PipelineInput::kStereo) {
    if (!a.max_disp && !s.input.meta_max_disp) {
      return InvalidArgumentError("--max-disp is needed: " + InputText(a) +
                                  " has no meta.json with max_disp");
    }
    config.max_disp = a.max_disp ? *a.max_disp : *s.input.meta_max_disp;
  }
  PARVIS_RETURN_IF_ERROR(SetCalibration(a.calib, *s.info, config));
  auto kernel = s.info->make(config);
  if (!kernel.ok()) return kernel.status();
  s.kernel = std::move(*kernel);
  if (a.target_from_depth) {
    const double max_fps = a.target_fps.value_or(0);
    target->depth = rtm::DepthTargetRule{
        .max_fps = max_fps,
        .min_fps = a.depth_min_fps.value_or(max_fps / 4),
        .ref_disp_px = a.depth_ref_disp.value_or(s.kernel->MaxDisparityPx()),
        .percentile = a.depth_percentile.value_or(95)};
  }
  // fixed without --freq-mhz never touches cpufreq.
  auto machine = Machine::Open(
      {.sysfs_root = a.sysfs_root,
       .threads = a.threads,
       .want_frequency_knob = *policy != rtm::PolicyKind::kFixed || a.freq_mhz.has_value(),
       .for_manager = *policy == rtm::PolicyKind::kManager});
  if (!machine.ok()) return machine.status();
  s.machine = std::move(*machine);
  if (!a.out_dir.empty()) {
    std::error_code ec;
    fs::create_directories(a.out_dir, ec);
    if (ec) return IoError("--out " + a.out_dir + ": cannot create: " + ec.message());
  }
  s.loop.policy = {
      .kind = *policy,
      .manager = {.deadline_quantile = a.deadline_quantile.value_or(0)},
      .headroom_percent = a.headroom_percent,
      .power_cap_w = a.power_cap_w,
      .fixed = {0, a.freq_mhz ? static_cast<int>(std::lround(*a.freq_mhz * 1000)) : 0}};
  s.loop.target = std::move(*target);
  s.loop.stop = &g_stop;
  return s;
}

struct StreamOutcome {
  LoopSummary summary;
  Status frame_error;                // a frame that could not be read or processed
  bool interrupted = false;
  bool any_frame = false;            // the input held at least one frame
  bool video_written = false;        // --out-video finished
  std::vector<FrameRecord> plotted;  // only with --plot: the loop itself keeps no history
};

// The FrameReader's frames pushed into the library's PacedLoop until the input ends, a frame
// fails or a signal stops the stream. Errors of the loop itself are returned.
Result<StreamOutcome> Stream(const RunArgs& a, RunSetup& s) {
  StreamOutcome out;
  std::optional<CsvTraceSink> trace;
  if (!a.trace_csv.empty()) trace.emplace(a.trace_csv, "--trace");
  const bool show = !a.json && isatty(STDERR_FILENO) == 1;
  StatusLine status_line;
  LoopOptions options = s.loop;
  options.trace = trace ? &*trace : nullptr;
  // --out-video: opened at the first frame (its size is the rendered one), so a stream that
  // fails before it leaves no file.
  std::unique_ptr<VideoOutput> video_out;
  Image<Rgb8> rendered;
  std::optional<int64_t> pts_ns;  // of the frame being pushed
  const double out_fps =
      s.video_info.fps > 0 ? s.video_info.fps : std::clamp(a.target_fps.value_or(30.0), 1.0, 1000.0);
  options.on_frame = [&](const FrameRecord& r, const ::parvis::Kernel& kernel) {
    if (!a.plot_png.empty()) out.plotted.push_back(r);
    if (show) status_line.Show(r);
    if (a.out_every_frame) {
      char name[32];
      std::snprintf(name, sizeof(name), "frame-%06lld", static_cast<long long>(r.frame));
      const std::string dir = (fs::path(a.out_dir) / name).string();
      std::error_code ec;
      fs::create_directories(dir, ec);
      if (ec) return IoError("--out " + dir + ": cannot create: " + ec.message());
      auto files = kernel.WriteOutputs(dir);
      if (!files.ok()) return files.status();
    }
    if (!a.out_video.empty()) {
      PARVIS_RETURN_IF_ERROR(kernel.Render(rendered));
      if (!video_out) {
        auto v = OpenVideoOutput(a.out_video, rendered.width(), rendered.height(), out_fps);
        if (!v.ok()) return v.status();
        video_out = std::move(*v);
      }
      // The input's own timestamps where it has them (a video), else the slot start.
      const int64_t t = pts_ns ? *pts_ns : static_cast<int64_t>(std::llround(r.time_s * 1e9));
      PARVIS_RETURN_IF_ERROR(video_out->Write(rendered.cview(), t));
    }
    return Status::Ok();
  };
  rtm::SteadyClock clock;
  auto loop = PacedLoop::Create(*s.kernel, s.machine, clock, options);
  if (!loop.ok()) return loop.status();
  std::unique_ptr<FrameSource> source =
      s.video ? std::move(s.video)
              : std::make_unique<FolderSource>(
                    s.input, FrameReaderOptions{.loop = a.loop, .max_frames = a.frames.value_or(0)});
  source->UseClock(clock);
  StopOnSignals stop;
  for (int64_t pushed = 0;; ++pushed) {
    if (a.frames && pushed >= *a.frames) break;
    // A live source's newest frame is taken once its slot has come: it does not age in Push.
    if (source->live()) {
      PARVIS_RETURN_IF_ERROR((*loop)->WaitForSlot());
      if (g_stop != 0) {
        out.interrupted = true;
        break;
      }
    }
    auto f = source->Next();
    if (!f.ok()) {
      out.frame_error = f.status();
      break;
    }
    if (!*f) break;
    out.any_frame = true;
    pts_ns = (*f)->pts_ns;
    auto r = (*loop)->Push((*f)->view);
    if (!r.ok()) return r.status();
    if (r->stopped) {
      out.interrupted = true;
      break;
    }
    if (!r->frame_error.ok()) {
      out.frame_error = r->frame_error;
      break;
    }
  }
  source->Stop();
  PARVIS_RETURN_IF_ERROR((*loop)->Finish());
  out.summary = (*loop)->summary();
  // The video of the frames processed, also after a bad frame or a signal (like the trace).
  if (video_out) {
    PARVIS_RETURN_IF_ERROR(video_out->Finish());
    out.video_written = true;
  }
  return out;
}

// The last frame's results (--out), then the plot (--plot); the trace is already written.
Result<std::vector<std::string>> WriteRunOutputs(const RunArgs& a, const RunSetup& s,
                                                 const StreamOutcome& o) {
  std::vector<std::string> written;
  if (!a.trace_csv.empty()) written.push_back(a.trace_csv);
  if (o.video_written) written.push_back(a.out_video);
  if (o.summary.frames == 0) return written;
  if (!a.out_dir.empty()) {
    auto files = s.kernel->WriteOutputs(a.out_dir);
    if (!files.ok()) return files.status();
    written.insert(written.end(), files->begin(), files->end());
  }
  if (!a.plot_png.empty()) {
    const Machine& m = s.machine;
    const std::string title =
        (a.title.empty() ? "parvis run " + a.pipeline : a.title) + " (" + InputText(a) + ", policy " +
        a.policy + ", " + std::to_string(m.executor->NumWorkers()) + " workers, " +
        (m.knob ? "cpufreq" : "no frequency knob") + ", " +
        (m.sensor ? m.sensor->Name() : std::string("no power sensor")) + ")";
    PARVIS_RETURN_IF_ERROR(WriteTimeSeriesPlot(
        a.plot_png, title, {SeriesFromTrace(a.policy, o.plotted, m.knob != nullptr)}));
    written.push_back(a.plot_png);
  }
  return written;
}

Json RunJson(const RunArgs& a, const RunSetup& s, const StreamOutcome& o,
             const std::vector<std::string>& written) {
  const LoopSummary& r = o.summary;
  const Machine& m = s.machine;
  return {{"frames", r.frames},
          {"achieved_fps", r.achieved_fps},
          {"deadline_miss_percent", r.deadline_miss_percent},
          {"mean_threads", r.mean_threads},
          {"mean_freq_mhz", OptJson(r.mean_freq_mhz)},
          {"mean_power_w", OptJson(r.mean_power_w)},
          {"energy_per_frame_j", OptJson(r.energy_per_frame_j)},
          {"pipeline", a.pipeline},
          {"input", InputText(a)},
          {"input_kind", s.input_kind},
          {"width", r.width},
          {"height", r.height},
          {"policy", a.policy},
          {"target_fps", r.mean_target_fps},
          {"headroom_percent", a.headroom_percent},
          {"deadline_quantile", OptJson(a.deadline_quantile)},
          {"train_frames", r.train_frames},
          {"stream_frames", r.stream_frames},
          {"late_frames", r.late_frames},
          {"dropped_frames", r.dropped_frames},
          {"mean_latency_ms", r.mean_latency_ms},
          {"duration_s", r.duration_s},
          {"workers", m.executor->NumWorkers()},
          {"simd_target", SimdTargetName()},
          {"kernel_targets", KernelTargetsJson(s.info->kernels)},
          {"frequency_knob", m.knob ? Json("cpufreq") : Json()},
          {"frequency_knob_note", m.knob ? Json() : Json(m.knob_note)},
          {"power_sensor", m.sensor ? Json(m.sensor->Name()) : Json()},
          {"power_sensor_note", m.sensor ? Json() : Json(m.sensor_note)},
          {"notes", m.notes},
          {"outputs", written},
          {"interrupted", o.interrupted},
          {"error", o.frame_error.ok() ? Json() : Json(o.frame_error.message())}};
}

void PrintRunLine(const RunArgs& a, const RunSetup& s, const StreamOutcome& o,
                  const std::vector<std::string>& written) {
  const LoopSummary& r = o.summary;
  for (const std::string& n : s.machine.notes) {
    std::fprintf(stderr, "parvis: note: %s\n", n.c_str());
  }
  std::string wrote;
  for (const std::string& f : written) wrote += " " + f;
  const std::string title = a.title.empty() ? "parvis run " + a.pipeline : a.title;
  std::printf(
      "%s: %lld frames of %dx%d (%d training), policy %s, %d workers: achieved %.2f fps for a "
      "target of %.2f, %.1f %% deadlines missed, mean %.2f threads, %.1f ms per frame; "
      "frequency %s; power %s%s%s%s\n",
      title.c_str(), static_cast<long long>(r.frames), r.width, r.height, r.train_frames,
      a.policy.c_str(), s.machine.executor->NumWorkers(), r.achieved_fps, r.mean_target_fps,
      r.deadline_miss_percent, r.mean_threads, r.mean_latency_ms,
      r.mean_freq_mhz ? (NumText(*r.mean_freq_mhz, 4) + " MHz mean").c_str() : "not controlled",
      r.mean_power_w ? (NumText(*r.mean_power_w, 4) + " W mean, " +
                        NumText(*r.energy_per_frame_j, 4) + " J per frame")
                           .c_str()
                     : "not measured (no sensor)",
      o.interrupted ? "; interrupted" : "", written.empty() ? "" : "; wrote", wrote.c_str());
}

// The CLI layer: arguments -> setup -> stream -> outputs and report.
int RunMain(const RunArgs& a, Json* summary_out) {
  if (Status st = CheckArgs(a); !st.ok()) return Fail(st);
  auto setup = SetUp(a);
  if (!setup.ok()) return Fail(setup.status());
  auto outcome = Stream(a, *setup);
  if (!outcome.ok()) return Fail(outcome.status());
  const StreamOutcome& o = *outcome;
  // Nothing ran (the first frame could not be read or processed): the error alone.
  if (o.summary.frames == 0 && !o.frame_error.ok()) return Fail(o.frame_error);
  if (!o.any_frame) return Fail(InvalidArgumentError("the input holds no frames"));
  // A stream that ended at a bad frame still writes the outputs of the frames it processed.
  auto written = WriteRunOutputs(a, *setup, o);
  if (!written.ok()) return Fail(written.status());
  const Json j = RunJson(a, *setup, o, *written);
  if (summary_out != nullptr) *summary_out = j;
  if (a.json) {
    PrintJson(j);
  } else {
    PrintRunLine(a, *setup, o, *written);
  }
  if (!o.frame_error.ok()) {
    return Fail(o.frame_error.WithContext("after " + std::to_string(o.summary.frames) +
                                          " frames (kept in the trace)"));
  }
  return g_stop == SIGTERM ? 128 + SIGTERM : kExitOk;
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
                  "subfolders of stereo frames, a folder of mono frames, or a video: a file, "
                  "v4l2:///dev/videoN, rtsp://..., gst:DESCRIPTION (docs/video.md)");
  cmd->add_option("--input-left", a->input_left,
                  "Stereo from two videos: the left one (with --input-right; paired by "
                  "timestamp)");
  cmd->add_option("--input-right", a->input_right, "Stereo from two videos: the right one");
  cmd->add_option("--stereo-layout", a->stereo_layout,
                  "--input VIDEO holds both views: side-by-side (left half = left) or "
                  "top-bottom (top half = left)");
  cmd->add_flag("--realtime", a->realtime,
                "Play a video file at its own frame rate, as a camera: the newest frame wins, "
                "frames not taken are dropped and counted");
  cmd->add_option("--out-video", a->out_video,
                  "Write what the kernel shows (colour disparity, corners, boxes, registration) "
                  "as F.mkv (FFV1, lossless), F.webm (VP8), F.mp4 (MPEG-4) or gst:DESCRIPTION");
  cmd->add_flag("--out-every-frame", a->out_every_frame,
                "With --out DIR: every frame's results into DIR/frame-NNNNNN/ (written inside "
                "the loop: they count in the next frame's wait)");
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
  CLI::Option* headroom =
      cmd->add_option("--headroom", a->headroom_percent,
                      "The manager aims this many percent above the target (0..100; default "
                      "10, 0 with --deadline-quantile)")
          ->default_val(10);
  cmd->add_option("--deadline-quantile", a->deadline_quantile,
                  "Deadline mode: the manager picks the cheapest point whose Q-quantile frame "
                  "latency meets the slot, Q in [0.5, 0.999] (e.g. 0.95: at most 5 % late)");
  cmd->add_option("--max-disp", a->max_disp,
                  "Stereo: disparities searched, 0..N-1 (default: max_disp of meta.json)");
  cmd->add_option("--calib", a->calib,
                  "Stereo: rectify every frame inside the kernel (timed with it): one OpenCV "
                  "calibration file, or --calib LEFT.yaml --calib RIGHT.yaml (ROS camera_info); "
                  "docs/calibration.md")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  cmd->add_option("--trace", a->trace_csv, "Write every frame (CSV)");
  cmd->add_option("--plot", a->plot_png, "Write a Figure-9-style PNG (gnuplot)");
  cmd->add_option("--out", a->out_dir, "Write the last frame's results into this folder");
  cmd->add_option("--sysfs-root", a->sysfs_root,
                  "Where cpufreq and power sensors are looked for (default /sys)")
      ->default_val("/sys");
  cmd->add_flag("--json", a->json, "Print JSON instead of the summary line");
  commands.push_back({cmd, [a, headroom] {
    // In deadline mode the learned quantile is the margin over frame-to-frame jitter that the
    // default headroom stands in for; an explicit --headroom still adds to it.
    if (a->deadline_quantile && headroom->count() == 0) {
      RunArgs args = *a;
      args.headroom_percent = 0;
      return ExecuteRun(args);
    }
    return ExecuteRun(*a);
  }});
}

}  // namespace parvis::cli
