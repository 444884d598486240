// What every parvis element does with a frame: runs its kernel on it, either directly on an
// executor, or, when the element's target-fps is set, inside the library's paced loop
// (pipeline::PacedLoop) so the run-time manager picks threads (and the CPU frequency where
// cpufreq is writable) to meet the target at the least power.
//
//   parvis::gst::FrameRunner runner(std::make_unique<parvis::HarrisKernel>());
//   PARVIS_RETURN_IF_ERROR(runner.Run(frame, {.threads = 0, .target_fps = 30}));
//   const auto& corners = static_cast<parvis::HarrisKernel&>(runner.kernel()).corners();
//
// The first frame sizes the kernel; a frame of another size restarts the runner (a caps change).
// Thread-safety: one streaming thread.
#pragma once

#include <glib-object.h>

#include <memory>
#include <optional>

#include "parvis/core/status.h"
#include "parvis/pipeline/frame.h"
#include "parvis/pipeline/kernel.h"
#include "parvis/pipeline/machine.h"
#include "parvis/pipeline/paced_loop.h"
#include "parvis/runtime/clock.h"

namespace parvis::gst {

struct RunnerOptions {
  int threads = 0;          // 0 = every CPU
  double target_fps = 0;    // 0 = unmanaged: as fast as the kernel runs
};

// Installs the RunnerOptions as the element properties `target-fps` (double, 0..1000, default 0)
// and `threads` (int, 0..1024, default 0) under the ids given; both changeable while playing.
void InstallRunnerProperties(GObjectClass* klass, guint prop_target_fps, guint prop_threads);

class FrameRunner {
 public:
  explicit FrameRunner(std::unique_ptr<Kernel> kernel) : kernel_(std::move(kernel)) {}
  ~FrameRunner() { Stop(); }

  // Runs the kernel on `frame`; latency_ms (optional) receives the kernel's time.
  Status Run(const FrameView& frame, const RunnerOptions& options, double* latency_ms = nullptr);
  // Finishes a paced loop and releases the machine (the knobs are restored); the next Run
  // starts afresh.
  void Stop();

  Kernel& kernel() { return *kernel_; }

 private:
  Status Start(const FrameView& frame, const RunnerOptions& options);

  std::unique_ptr<Kernel> kernel_;
  std::optional<Machine> machine_;
  rtm::SteadyClock clock_;
  std::unique_ptr<PacedLoop> loop_;
  RunnerOptions started_with_;
  int width_ = 0, height_ = 0;
};

}  // namespace parvis::gst
