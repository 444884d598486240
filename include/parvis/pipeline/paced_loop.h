// The managed real-time loop, push style: the caller hands frames one at a time (a camera
// callback, a file reader, a Python loop) and gets each frame's record back; the loop paces to
// the target frame rate, applies the policy's knobs (rtm::Policy: the run-time manager or a
// baseline), runs the kernel, and measures latency and energy. Contract: docs/pipeline.md.
//
//   auto machine = parvis::Machine::Open({.for_manager = true});
//   parvis::CvfKernel cvf({.num_disparities = 60});
//   parvis::rtm::SteadyClock clock;
//   auto loop = parvis::PacedLoop::Create(cvf, *machine, clock,
//                                         {.policy = {.headroom_percent = 10},
//                                          .target = {.fps = 12.0}});
//   for (...) {
//     auto r = (*loop)->Push(parvis::FrameView::Stereo(left, right));   // Result<PushResult>
//     if (!r.ok()) break;                          // the loop failed (trace, sensor, policy)
//     if (!r->frame_error.ok()) break;             // this frame failed (bad size, kernel error)
//     if (r->record) use(cvf.disparity(), *r->record);
//   }
//   PARVIS_RETURN_IF_ERROR((*loop)->Finish());
//   const parvis::LoopSummary& s = (*loop)->summary();
//
// - The first frame sizes the kernel (Kernel::Prepare) and runs once untimed on every worker
//   (workspace, page faults) before the clock starts; it is then processed as frame 0.
// - Pacing (rtm::Pacer): slot k + 1 starts at max(deadline_k, end_k); a frame is late when its
//   kernel ends after its deadline; energy is the wait before a frame plus the frame.
// - Frames that come faster than the slots (LoopOptions::overflow):
//     kWait        Push blocks until the frame's slot; nothing is dropped (files, a list);
//     kDropOldest  Push never waits: a frame before its slot is copied into one of
//                  queue_frames buffers (allocated once) and processed by a later Push once its
//                  slot has come; a push into a full queue drops the oldest waiting frame,
//                  counted in the next record's `dropped` and in the summary. With
//                  queue_frames = 1 the newest frame always wins (a live camera).
//   Finish() processes what still waits (paced), unless stopped.
// - The clock is injected (rtm::SteadyClock for real runs; rtm::ManualClock in tests, where
//   the kernel moves it). No per-frame history is kept: records go to the trace sink and the
//   summary is kept as running sums, so memory is flat on an endless stream.
// Thread-safety: one caller thread; `stop` may be set from a signal handler.
#pragma once

#include <csignal>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/pipeline/frame.h"
#include "parvis/pipeline/kernel.h"
#include "parvis/pipeline/machine.h"
#include "parvis/pipeline/trace_sink.h"
#include "parvis/runtime/clock.h"
#include "parvis/runtime/policy.h"
#include "parvis/runtime/target.h"

namespace parvis {

// Exactly one source of the target: fps (constant), schedule (time -> fps), or fps with depth
// (content: rtm::DepthTarget of the kernel's NearDisparityPx, fps being its max_fps).
struct TargetSpec {
  std::optional<double> fps;
  rtm::TargetSchedule schedule;
  std::optional<rtm::DepthTargetRule> depth;
};
// InvalidArgument naming the option (--target-fps, --target-schedule, --target-from-depth,
// --depth-min-fps, ...) whose rule is broken.
PARVIS_API Status CheckTargetSpec(const TargetSpec& target);

enum class Overflow { kWait, kDropOldest };

struct LoopOptions {
  rtm::PolicyOptions policy;            // kind, manager options, headroom, cap, fixed knobs
  TargetSpec target;
  Overflow overflow = Overflow::kWait;
  int queue_frames = 1;                 // kDropOldest: frames that may wait, [1, 64]
  TraceSink* trace = nullptr;           // not owned; may be null
  // Called after every processed frame with its record and the kernel (its typed result is
  // readable there). An error ends the loop (Push returns it).
  std::function<Status(const FrameRecord&, const Kernel&)> on_frame;
  const volatile std::sig_atomic_t* stop = nullptr;  // set asynchronously to stop
};

struct PushResult {
  std::optional<FrameRecord> record;  // the frame processed by this push (this or a queued one)
  bool queued = false;                // the frame waits for its slot (kDropOldest)
  bool stopped = false;               // *stop was set: nothing was processed
  Status frame_error;                 // the frame could not be processed (size, kernel error)
};

// Over the frames after the manager's first training (every frame where none ended it, and for
// the baselines).
struct LoopSummary {
  int width = 0, height = 0;   // of the first frame
  int64_t frames = 0;          // processed
  int64_t dropped_frames = 0;  // kDropOldest, and the sources' (FrameView::dropped)
  int64_t late_frames = 0;     // all frames
  int train_frames = 0;        // frames of the first training
  int64_t stream_frames = 0;
  double achieved_fps = 0;           // stream_frames / (last slot end - first slot start)
  double mean_target_fps = 0;        // stream_frames / sum of 1 / target
  double deadline_miss_percent = 0;
  double mean_threads = 0;
  double mean_latency_ms = 0;
  std::optional<double> mean_freq_mhz;       // empty without a frequency knob
  std::optional<double> mean_power_w;        // empty unless every stream frame had power
  std::optional<double> energy_per_frame_j;  // likewise energy
  double duration_s = 0;                     // first slot start to last slot end
};

class PARVIS_API PacedLoop {
 public:
  // Validates everything before any frame: the target (CheckTargetSpec), the policy
  // (rtm::Policy::Create over machine.Space()), a power cap without a sensor or whose model
  // cannot be fitted, queue_frames. kernel, machine, clock and the trace sink must outlive it.
  static Result<std::unique_ptr<PacedLoop>> Create(Kernel& kernel, Machine& machine,
                                                   rtm::Clock& clock, LoopOptions options);
  ~PacedLoop();

  Result<PushResult> Push(const FrameView& frame);
  // Waits until the next frame's slot has come (at once before the first frame, or when it
  // already has): a live source takes its newest frame after this, so the frame does not age
  // waiting inside Push. Ends early when *stop is set.
  Status WaitForSlot();
  // Processes the frames still queued (kDropOldest), then finishes the trace sink. Idempotent.
  Status Finish();

  const LoopSummary& summary() const { return summary_; }
  const rtm::Policy& policy() const { return *policy_; }
  bool has_frequency_knob() const { return machine_.knob != nullptr; }

 private:
  struct Owned;
  struct Sums {
    int64_t n = 0, late = 0, power_n = 0, energy_n = 0;
    double first_time_s = 0, threads = 0, mhz = 0, inv_target = 0, latency = 0, power = 0,
           energy = 0;
    void Add(const FrameRecord& r);
  };
  PacedLoop(Kernel& kernel, Machine& machine, rtm::Clock& clock, LoopOptions options,
            std::unique_ptr<rtm::Policy> policy);
  bool Stopped() const { return options_.stop != nullptr && *options_.stop != 0; }
  Status Start(const FrameView& frame);                   // Prepare + warm-up
  Result<PushResult> Process(const FrameView& frame);     // wait for the slot, run, record
  double CurrentTarget();
  void Summarise();

  Kernel& kernel_;
  Machine& machine_;
  rtm::Clock& clock_;
  LoopOptions options_;
  std::unique_ptr<rtm::Policy> policy_;
  std::unique_ptr<rtm::Pacer> pacer_;
  KnobApplier applier_;
  bool started_ = false, finished_ = false;
  std::optional<double> near_disp_;
  int64_t dropped_pending_ = 0;
  std::unique_ptr<Owned> queue_;  // kDropOldest buffers
  Sums all_, stream_;
  bool in_stream_ = false;
  double last_slot_end_s_ = 0;
  LoopSummary summary_;
};

}  // namespace parvis
