#include "parvis/pipeline/paced_loop.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <sstream>
#include <vector>

#include "parvis/runtime/model.h"
#include "parvis/core/message_text.h"

namespace parvis {
namespace {

double SlotEndS(const FrameRecord& r) {
  return r.time_s + std::max(r.slot_ms, r.wait_ms + r.latency_ms) / 1000.0;
}

// A frame copied out of the caller's buffers, for kDropOldest's queue. Its images are
// reallocated only when the size or format changes.
struct OwnedFrame {
  int64_t index = 0, capture_ns = 0, dropped = 0;
  std::string name;
  PixelFormat format = PixelFormat::kNone;
  bool stereo = false;
  Image<uint8_t> grey[2];
  Image<Rgb8> rgb[2];

  template <typename T>
  static Status CopyPlane(ImageView<const T> from, Image<T>& to) {
    if (to.width() != from.width() || to.height() != from.height()) {
      auto img = Image<T>::Create(from.width(), from.height());
      if (!img.ok()) return img.status();
      to = std::move(*img);
    }
    for (int y = 0; y < from.height(); ++y) {
      std::copy(from.Row(y), from.Row(y) + from.width(), to.Row(y));
    }
    return Status::Ok();
  }

  Status CopyFrom(const FrameView& f) {
    index = f.index, capture_ns = f.capture_ns, dropped = f.dropped, name = std::string(f.name);
    format = f.left.format, stereo = f.stereo();
    const PlaneView* planes[2] = {&f.left, &f.right};
    for (int i = 0; i < (stereo ? 2 : 1); ++i) {
      if (planes[i]->format == PixelFormat::kGrey8) {
        PARVIS_RETURN_IF_ERROR(CopyPlane(planes[i]->grey, grey[i]));
      } else {
        PARVIS_RETURN_IF_ERROR(CopyPlane(planes[i]->rgb, rgb[i]));
      }
    }
    return Status::Ok();
  }

  FrameView View() const {
    FrameView v;
    v.index = index, v.capture_ns = capture_ns, v.dropped = dropped, v.name = name;
    auto plane = [&](int i) {
      return format == PixelFormat::kGrey8 ? PlaneView::Grey(grey[i].cview())
                                           : PlaneView::Rgb(rgb[i].cview());
    };
    v.left = plane(0);
    if (stereo) v.right = plane(1);
    return v;
  }
};

}  // namespace

struct PacedLoop::Owned {
  std::vector<OwnedFrame> buffers;
  std::deque<int> waiting;  // indices into buffers, oldest first
  std::vector<int> free;
};

Status CheckTargetSpec(const TargetSpec& t) {
  const int sources = (t.fps ? 1 : 0) + (t.schedule.empty() ? 0 : 1);
  if (sources != 1) {
    return InvalidArgumentError("give the target once: --target-fps F (optionally with "
                                "--target-from-depth) or --target-schedule FILE");
  }
  if (t.fps && !rtm::InTargetFpsRange(*t.fps)) {
    return InvalidArgumentError("--target-fps must be in " + rtm::TargetFpsRangeText() +
                                ", got " + NumText(*t.fps));
  }
  if (!t.schedule.empty()) {
    PARVIS_RETURN_IF_ERROR(rtm::CheckTargetSchedule(t.schedule, "--target-schedule"));
  }
  if (t.depth) {
    if (!t.fps) {
      return InvalidArgumentError("--target-from-depth needs --target-fps (the rate for the "
                                  "nearest objects), not --target-schedule");
    }
    PARVIS_RETURN_IF_ERROR(rtm::CheckDepthTargetRule(*t.depth));
    if (!rtm::InTargetFpsRange(t.depth->min_fps)) {
      return InvalidArgumentError("--depth-min-fps must be in " + rtm::TargetFpsRangeText() +
                                  ", got " + NumText(t.depth->min_fps));
    }
  }
  return Status::Ok();
}

void PacedLoop::Sums::Add(const FrameRecord& r) {
  if (n == 0) first_time_s = r.time_s;
  ++n;
  threads += r.knobs.cores;
  mhz += r.knobs.freq_khz / 1000.0;
  inv_target += 1.0 / r.target_fps;
  latency += r.latency_ms;
  late += r.late ? 1 : 0;
  if (r.power_w) power += *r.power_w, ++power_n;
  if (r.energy_j) energy += *r.energy_j, ++energy_n;
}

Result<std::unique_ptr<PacedLoop>> PacedLoop::Create(Kernel& kernel, Machine& machine,
                                                     rtm::Clock& clock, LoopOptions options) {
  if (!machine.executor) return InvalidArgumentError("PacedLoop: the machine has no executor");
  PARVIS_RETURN_IF_ERROR(CheckTargetSpec(options.target));
  if (kernel.stereo() == false && options.target.depth) {
    return InvalidArgumentError(std::string("--target-from-depth needs a stereo kernel; ") +
                                kernel.name() + " measures no depth");
  }
  if (options.queue_frames < 1 || options.queue_frames > 64) {
    return InvalidArgumentError("queue_frames must be in [1, 64], got " +
                                std::to_string(options.queue_frames));
  }
  const rtm::KnobSpace space = machine.Space();
  if (options.policy.power_cap_w && options.policy.kind == rtm::PolicyKind::kManager) {
    if (!machine.sensor) {
      return InvalidArgumentError("--power-cap needs a power sensor (RAPL or hwmon) and this "
                                  "machine has none, so the cap could not be enforced");
    }
    if (!rtm::ManagerCanFitPower(space)) {
      return InvalidArgumentError("--power-cap needs the manager's power model, which cannot be "
                                  "fitted from this machine's training plan, so the cap could "
                                  "not be enforced");
    }
  }
  auto policy = rtm::Policy::Create(space, options.policy);
  if (!policy.ok()) return policy.status();
  return std::unique_ptr<PacedLoop>(
      new PacedLoop(kernel, machine, clock, std::move(options), std::move(*policy)));
}

PacedLoop::PacedLoop(Kernel& kernel, Machine& machine, rtm::Clock& clock, LoopOptions options,
                     std::unique_ptr<rtm::Policy> policy)
    : kernel_(kernel),
      machine_(machine),
      clock_(clock),
      options_(std::move(options)),
      policy_(std::move(policy)),
      pacer_(std::make_unique<rtm::Pacer>(clock, *policy_, machine.sensor.get())),
      applier_(*machine.executor, machine.knob.get()) {
  if (options_.overflow == Overflow::kDropOldest) {
    queue_ = std::make_unique<Owned>();
    queue_->buffers.resize(options_.queue_frames);
    for (int i = options_.queue_frames - 1; i >= 0; --i) queue_->free.push_back(i);
  }
}

PacedLoop::~PacedLoop() = default;

Status PacedLoop::Start(const FrameView& frame) {
  if (frame.left.empty()) {
    return InvalidArgumentError(std::string(kernel_.name()) + ": frame has no image");
  }
  PARVIS_RETURN_IF_ERROR(kernel_.Prepare(frame.left.width(), frame.left.height()));
  // Untimed warm-up on all workers: the first frame sizes the workspace and faults in its
  // pages, which would otherwise make the first training point look several times slower.
  const rtm::KnobSpace space = machine_.Space();
  PARVIS_RETURN_IF_ERROR(
      applier_.Apply({space.max_cores, space.freq_khz.empty() ? 0 : space.freq_khz.back()}));
  PARVIS_RETURN_IF_ERROR(kernel_.Run(frame, *machine_.executor));
  summary_.width = frame.left.width();
  summary_.height = frame.left.height();
  started_ = true;
  return Status::Ok();
}

double PacedLoop::CurrentTarget() {
  const TargetSpec& t = options_.target;
  if (!t.schedule.empty()) return rtm::TargetAt(t.schedule, pacer_->NextSlotS());
  if (t.depth) return rtm::DepthTarget(*t.depth, near_disp_);
  return *t.fps;
}

Result<PushResult> PacedLoop::Push(const FrameView& frame) {
  if (finished_) return InvalidArgumentError("PacedLoop::Push after Finish");
  PushResult out;
  if (Stopped()) {
    out.stopped = true;
    return out;
  }
  if (!started_) {
    if (Status st = Start(frame); !st.ok()) {
      out.frame_error = st;
      return out;
    }
    return Process(frame);
  }
  if (options_.overflow == Overflow::kWait) return Process(frame);

  Owned& q = *queue_;
  const bool slot_open = clock_.NowS() >= pacer_->NextSlotClockS();
  if (slot_open && q.waiting.empty()) return Process(frame);  // no copy
  if (q.free.empty()) {
    // Full: the oldest waiting frame gives way (and what its source dropped before it is
    // carried to the next record).
    q.free.push_back(q.waiting.front());
    dropped_pending_ += 1 + q.buffers[q.waiting.front()].dropped;
    summary_.dropped_frames += 1 + q.buffers[q.waiting.front()].dropped;
    q.waiting.pop_front();
  }
  const int slot = q.free.back();
  q.free.pop_back();
  if (Status st = q.buffers[slot].CopyFrom(frame); !st.ok()) {
    q.free.push_back(slot);
    out.frame_error = st;
    return out;
  }
  q.waiting.push_back(slot);
  if (!slot_open) {
    out.queued = true;
    return out;
  }
  const int oldest = q.waiting.front();
  q.waiting.pop_front();
  auto r = Process(q.buffers[oldest].View());
  q.free.push_back(oldest);
  return r;
}

Status PacedLoop::WaitForSlot() {
  if (!started_ || finished_) return Status::Ok();
  return pacer_->WaitForNextSlot(options_.stop);
}

Result<PushResult> PacedLoop::Process(const FrameView& frame) {
  PushResult out;
  PARVIS_RETURN_IF_ERROR(pacer_->WaitForNextSlot(options_.stop));
  if (Stopped()) {
    out.stopped = true;
    return out;
  }
  auto knobs = pacer_->Begin(CurrentTarget());
  if (!knobs.ok()) return knobs.status();
  if (Status st = applier_.Apply(*knobs); !st.ok()) {
    pacer_->Cancel();
    return st;
  }
  rtm::PowerSensor* sensor = machine_.sensor.get();
  std::optional<double> e0;
  if (sensor != nullptr) {
    auto e = sensor->EnergyJ();
    if (!e.ok()) {
      pacer_->Cancel();
      return e.status();
    }
    e0 = *e;
  }
  pacer_->KernelStarted();
  const double t0 = clock_.NowS();
  std::optional<double> age_ms;
  if (frame.capture_ns != 0) age_ms = (t0 * 1e9 - static_cast<double>(frame.capture_ns)) / 1e6;
  const Status run = kernel_.Run(frame, *machine_.executor);
  const double t1 = clock_.NowS();
  if (!run.ok()) {
    pacer_->Cancel();
    out.frame_error = run;
    return out;
  }
  rtm::FrameMeasurement m;
  std::optional<double> e1;
  // A kernel faster than the clock's resolution still has a positive latency for the models.
  m.latency_ms = std::max(1000.0 * (t1 - t0), 1e-6);
  if (sensor != nullptr) {
    auto e = sensor->EnergyJ();
    if (!e.ok()) {
      pacer_->Cancel();
      return e.status();
    }
    e1 = *e;
    m.energy_j = std::max(*e1 - *e0, 0.0);
    m.power_w = *m.energy_j / (m.latency_ms / 1000.0);
  }
  auto slot = pacer_->End(m, e1);  // the same reading: one sensor read less per frame
  if (!slot.ok()) return slot.status();
  FrameRecord rec;
  static_cast<rtm::SlotRecord&>(rec) = *slot;
  rec.frame = frame.index;
  rec.file = std::string(frame.name);
  rec.dropped = dropped_pending_ + frame.dropped;
  rec.age_ms = age_ms;
  summary_.dropped_frames += frame.dropped;
  dropped_pending_ = 0;
  if (options_.target.depth) {
    near_disp_ = kernel_.NearDisparityPx(options_.target.depth->percentile);
    rec.near_disp_px = near_disp_;
  }
  all_.Add(rec);
  if (!in_stream_ && !rec.training) {
    in_stream_ = true;
    summary_.train_frames = static_cast<int>(all_.n - 1);
  }
  if (in_stream_) stream_.Add(rec);
  last_slot_end_s_ = SlotEndS(rec);
  Summarise();
  if (options_.trace != nullptr) PARVIS_RETURN_IF_ERROR(options_.trace->Write(rec));
  if (options_.on_frame) PARVIS_RETURN_IF_ERROR(options_.on_frame(rec, kernel_));
  out.record = std::move(rec);
  return out;
}

void PacedLoop::Summarise() {
  LoopSummary& s = summary_;
  const Sums& x = in_stream_ ? stream_ : all_;
  s.frames = all_.n;
  s.late_frames = all_.late;
  if (!in_stream_) s.train_frames = 0;
  s.stream_frames = x.n;
  if (x.n == 0) return;
  const double n = static_cast<double>(x.n);
  const double span_s = last_slot_end_s_ - x.first_time_s;
  s.achieved_fps = span_s > 0 ? n / span_s : 0;
  // The rate with every deadline met exactly: frames over the sum of their slots (a plain
  // mean over frames would overweight the high-target parts of a schedule).
  s.mean_target_fps = n / x.inv_target;
  s.deadline_miss_percent = 100.0 * x.late / n;
  s.mean_threads = x.threads / n;
  s.mean_latency_ms = x.latency / n;
  s.mean_freq_mhz.reset();
  if (machine_.knob) s.mean_freq_mhz = x.mhz / n;
  // Power and energy only where every frame of the stream has them: a mean over some frames
  // would be a different quantity.
  s.mean_power_w.reset();
  s.energy_per_frame_j.reset();
  if (x.power_n == x.n) s.mean_power_w = x.power / n;
  if (x.energy_n == x.n) s.energy_per_frame_j = x.energy / n;
  s.duration_s = last_slot_end_s_;
}

Status PacedLoop::Finish() {
  if (finished_) return Status::Ok();
  Status first;
  if (queue_ && started_) {
    while (!queue_->waiting.empty() && !Stopped()) {
      const int oldest = queue_->waiting.front();
      queue_->waiting.pop_front();
      auto r = Process(queue_->buffers[oldest].View());
      queue_->free.push_back(oldest);
      if (!r.ok()) {
        first = r.status();
        break;
      }
      if (!r->frame_error.ok()) {
        first = r->frame_error;
        break;
      }
    }
  }
  finished_ = true;
  if (options_.trace != nullptr) {
    Status st = options_.trace->Finish();
    if (first.ok()) first = st;
  }
  return first;
}

}  // namespace parvis
