// The elements' frame runner (contract in runner.h).
#include "runner.h"

#include <gst/gst.h>

#include <chrono>

namespace parvis::gst {

void InstallRunnerProperties(GObjectClass* klass, guint prop_target_fps, guint prop_threads) {
  const auto flags = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS |
                                              GST_PARAM_MUTABLE_PLAYING);
  g_object_class_install_property(
      klass, prop_target_fps,
      g_param_spec_double("target-fps", "Target fps",
                          "Frame-rate target for the run-time manager (0: unmanaged, as fast as "
                          "the kernel runs)",
                          0.0, 1000.0, 0.0, flags));
  g_object_class_install_property(
      klass, prop_threads,
      g_param_spec_int("threads", "Threads", "Worker threads (0: every CPU)", 0, 1024, 0, flags));
}

Status FrameRunner::Start(const FrameView& frame, const RunnerOptions& o) {
  Stop();
  const bool managed = o.target_fps > 0;
  auto machine = Machine::Open(
      {.threads = o.threads, .want_frequency_knob = managed, .for_manager = managed});
  if (!machine.ok()) return machine.status();
  machine_ = std::move(*machine);
  if (managed) {
    auto loop = PacedLoop::Create(*kernel_, *machine_, clock_, {.target = {.fps = o.target_fps}});
    if (!loop.ok()) {
      machine_.reset();
      return loop.status();
    }
    loop_ = std::move(*loop);
  } else {
    PARVIS_RETURN_IF_ERROR(kernel_->Prepare(frame.left.width(), frame.left.height()));
  }
  started_with_ = o;
  width_ = frame.left.width(), height_ = frame.left.height();
  return Status::Ok();
}

void FrameRunner::Stop() {
  if (loop_) (void)loop_->Finish();  // nothing queued (kWait); ends the run cleanly
  loop_.reset();
  machine_.reset();
  width_ = height_ = 0;
}

Status FrameRunner::Run(const FrameView& frame, const RunnerOptions& o, double* latency_ms) {
  if (!machine_ || frame.left.width() != width_ || frame.left.height() != height_ ||
      o.threads != started_with_.threads || o.target_fps != started_with_.target_fps) {
    PARVIS_RETURN_IF_ERROR(Start(frame, o));
  }
  if (loop_) {
    auto r = loop_->Push(frame);
    if (!r.ok()) return r.status();
    PARVIS_RETURN_IF_ERROR(r->frame_error);
    if (latency_ms && r->record) *latency_ms = r->record->latency_ms;
    return Status::Ok();
  }
  const auto t0 = std::chrono::steady_clock::now();
  PARVIS_RETURN_IF_ERROR(kernel_->Run(frame, *machine_->executor));
  if (latency_ms) {
    *latency_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                      .count();
  }
  return Status::Ok();
}

}  // namespace parvis::gst
