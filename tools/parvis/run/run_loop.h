// The real-time frame loop of `parvis run` and `parvis demo`: frames from a FrameReader go
// through a Pipeline, paced to a target frame rate, with the knobs (active workers, CPU
// frequency) chosen per frame by a policy: the run-time manager (rtm::Manager) or a baseline.
// Contract (pacing, deadlines, trace columns, metrics): docs/run.md.
//
//   parvis::cli::PipelineWorkload workload(*pipeline, *executor, knob.get(), sensor.get());
//   parvis::cli::RunConfig config{.policy = RunPolicy::kRtm, .target = {.fps = 12.0}};
//   auto report = parvis::cli::RunStream(workload, reader, config);   // Result<RunReport>
//   // report->error: a frame that failed mid-stream; report->frames holds every frame before it.
//
// The manager sees the kernel only through rtm::Workload (PipelineWorkload below); the runtime
// module never includes a kernel header.
// Thread-safety: one loop per workload; RunStream runs on the caller's thread.
#pragma once

#include <csignal>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/core/status.h"
#include "parvis/runtime/model.h"
#include "parvis/runtime/platform.h"
#include "pipeline.h"
#include "plot.h"
#include "run/frame_source.h"
#include "parvis/runtime/target.h"

namespace parvis::cli {

// rtm::Workload over a Pipeline: RunFrame applies the knobs (Executor::SetActiveWorkers, the
// cpufreq knob where there is one), runs the pipeline on the frame set with SetFrame, and
// measures wall-clock latency and, where a sensor exists, energy. Knob and sensor may be null
// (no cpufreq, no sensor): the space then has no frequency levels and energy is empty.
class PipelineWorkload final : public rtm::Workload {
 public:
  // max_cores: the core knob's upper bound, 1..executor.NumWorkers() (0 = NumWorkers()).
  PipelineWorkload(Pipeline& pipeline, Executor& executor, rtm::FrequencyKnob* knob,
                   rtm::PowerSensor* sensor, int max_cores = 0);

  rtm::KnobSpace Space() const override;
  // InvalidArgument for knobs outside Space() or when no frame is set; the knob's and the
  // sensor's errors as they come; the pipeline's error for a bad frame.
  Result<rtm::FrameMeasurement> RunFrame(const rtm::Knobs& knobs) override;
  // The frame the next RunFrame processes (not owned; must outlive that call).
  void SetFrame(const Frame* frame) { frame_ = frame; }
  Pipeline& pipeline() { return pipeline_; }
  rtm::PowerSensor* sensor() { return sensor_; }
  bool has_frequency_knob() const { return knob_ != nullptr; }

 private:
  Pipeline& pipeline_;
  Executor& executor_;
  rtm::FrequencyKnob* knob_;
  rtm::PowerSensor* sensor_;
  int max_cores_;
  int applied_khz_ = 0;  // the frequency last set through the knob; 0 = not yet
  const Frame* frame_ = nullptr;
};

enum class RunPolicy { kRtm, kDvfsOnly, kPerformance, kPowersave, kFixed };
const char* RunPolicyName(RunPolicy p);
// "rtm", "dvfs-only", "performance", "powersave", "fixed"; InvalidArgument otherwise.
Result<RunPolicy> ParseRunPolicy(const std::string& name);

using rtm::DepthTargetRule;
using rtm::InTargetFpsRange;
using rtm::TargetFpsRangeText;
using rtm::TargetPoint;
using rtm::TargetSchedule;

// Exactly one source of the target: fps (constant), schedule (time -> fps) or depth (content).
struct TargetSpec {
  std::optional<double> fps;
  TargetSchedule schedule;
  std::optional<DepthTargetRule> depth;
};

struct RunConfig {
  RunPolicy policy = RunPolicy::kRtm;
  TargetSpec target;
  std::optional<double> power_cap_w;  // rtm only; needs a sensor
  // The manager is asked for target * (1 + headroom_percent / 100): a frame is late as soon as
  // its latency exceeds its slot, so a point predicted to just meet the target would miss about
  // half its deadlines on frame-to-frame jitter alone.
  double headroom_percent = 10;
  int fixed_freq_khz = 0;   // kFixed with a frequency knob: one of its levels
  std::string trace_path;   // CSV, empty = none; written to <path>.partial, renamed at the end
  bool status_line = false;  // a live line on stderr (only where stderr is a terminal)
  // Set asynchronously (SIGINT, SIGTERM) to end the stream after the current frame; a wait
  // for the next slot ends at once. May be null.
  const volatile std::sig_atomic_t* stop = nullptr;
};

// One frame of the trace (docs/run.md: trace CSV).
struct FrameRecord {
  int64_t frame = 0;
  std::string file;
  double time_s = 0;      // slot start, from the start of the run
  double target_fps = 0;  // the user's target for this slot
  double slot_ms = 0;     // 1000 / target_fps: the deadline is time_s + slot_ms
  double latency_ms = 0;  // the kernel's wall time
  double wait_ms = 0;     // from the slot start to the kernel's start (frame hand-over, knobs)
  bool late = false;      // the kernel ended after the deadline
  rtm::Knobs knobs;
  std::optional<double> power_w;   // mean power while processing
  std::optional<double> energy_j;  // energy of the whole slot (processing + wait)
  bool training = false;           // the manager was running its training plan
  std::optional<double> near_disp_px;  // --target-from-depth: the percentile disparity measured
};

struct RunReport {
  std::vector<FrameRecord> frames;  // every frame processed, in order
  Status error;                     // why the stream ended early (Ok: it ended normally)
  bool interrupted = false;         // stopped by RunConfig::stop
  int width = 0, height = 0;        // frame size (of the first frame)
  int train_frames = 0;             // frames of the manager's first training plan
  // Over the stream after the first training (all frames for the baselines):
  int stream_frames = 0;
  double achieved_fps = 0;           // stream_frames / (last slot end - first slot start)
  double mean_target_fps = 0;        // stream_frames / sum of 1 / target: achieved_fps when
                                     // every frame meets its deadline
  double deadline_miss_percent = 0;  // late frames / stream_frames
  double mean_threads = 0;
  double mean_latency_ms = 0;
  std::optional<double> mean_freq_mhz;        // empty without a frequency knob
  std::optional<double> mean_power_w;         // empty without a sensor
  std::optional<double> energy_per_frame_j;   // empty without a sensor
  double duration_s = 0;                      // whole run, first slot start to last slot end
};

// Runs the stream to its end (or to the first frame that fails, or to *stop). Validates the
// config first (InvalidArgument: no target or two, a target <= 0, a cap without a sensor or
// with a baseline, kFixed's frequency not offered). The first frame also sizes the pipeline
// (Pipeline::Prepare) and runs once untimed, untraced, on all workers (workspace allocation,
// page faults) before the clock starts. A frame that fails to read or process ends the stream:
// RunReport::error says why and names the file; the trace file then holds every frame before
// it (a stream that fails at its first frame leaves no trace file). Errors of the run itself
// (the trace cannot be written, the manager failed) are returned.
Result<RunReport> RunStream(PipelineWorkload& workload, FrameReader& reader,
                            const RunConfig& config);

using rtm::ManagerCanFitPower;
using rtm::ManagerCoresNeeded;

// The trace as CSV (header + one line per frame); the same text RunStream writes.
std::string TraceCsvHeader();
std::string TraceCsvLine(const FrameRecord& r);

// The trace as a plot series (fps = 1000 / latency; MHz NaN without a frequency knob).
PlotSeries SeriesFromTrace(const std::string& name, const std::vector<FrameRecord>& frames,
                           bool has_frequency_knob);

}  // namespace parvis::cli
