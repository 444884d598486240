#include "run/run_loop.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <limits>
#include <sstream>
#include <thread>

#include "parvis/runtime/manager.h"
#include "parvis/runtime/model.h"

namespace parvis::cli {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string OptNum(const std::optional<double>& v) {
  if (!v) return "";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g", *v);
  return buf;
}

// The knobs of every policy. The baselines mirror rtm::RunSchedule's (scenario.cc), so a real
// run compares against the same rules as `parvis rtm simulate`.
class Controller {
 public:
  Controller(RunPolicy policy, const rtm::KnobSpace& space, int fixed_freq_khz,
             double headroom_percent, std::optional<double> power_cap_w)
      : policy_(policy), space_(space), headroom_(headroom_percent), cap_(power_cap_w) {
    levels_ = space.freq_khz.empty() ? std::vector<int>{0} : space.freq_khz;
    dvfs_level_ = static_cast<int>(levels_.size()) - 1;  // ondemand starts fast
    fixed_ = {space.max_cores, fixed_freq_khz != 0 ? fixed_freq_khz : levels_.back()};
    if (policy == RunPolicy::kRtm) manager_.emplace(space);
    feed_power_ = ManagerCanFitPower(space);
  }

  Status SetTarget(double fps) {
    target_ = fps;
    if (!manager_) return Status::Ok();
    return manager_->SetConstraint({.target_fps = fps * (1 + headroom_ / 100),
                                    .power_cap_w = cap_});
  }

  rtm::Knobs Next() const {
    switch (policy_) {
      case RunPolicy::kRtm: return manager_->NextKnobs();
      case RunPolicy::kDvfsOnly: return {space_.max_cores, levels_[dvfs_level_]};
      case RunPolicy::kPerformance: return {space_.max_cores, levels_.back()};
      case RunPolicy::kPowersave: return {space_.max_cores, levels_.front()};
      case RunPolicy::kFixed: return fixed_;
    }
    return fixed_;
  }

  bool Training() const { return manager_ && manager_->training(); }
  const rtm::Manager* manager() const { return manager_ ? &*manager_ : nullptr; }

  Status Observe(const rtm::Knobs& ran, const rtm::FrameMeasurement& m) {
    if (manager_) {
      if (feed_power_) return manager_->Observe(ran, m);
      // The power model cannot be fitted here (see ManagerCanFitPower): the manager gets the
      // latency only and minimises its c f proxy; the trace still has the measured power.
      return manager_->Observe(ran, {.latency_ms = m.latency_ms});
    }
    if (policy_ == RunPolicy::kDvfsOnly && !space_.freq_khz.empty()) {
      // ondemand-like: a frame slower than the target raises the frequency one level; slack the
      // next lower level would still cover (fps roughly proportional to f, 5 % margin) lowers it.
      const double fps = 1000.0 / m.latency_ms;
      if (fps < target_) {
        dvfs_level_ = std::min(dvfs_level_ + 1, static_cast<int>(levels_.size()) - 1);
      } else if (dvfs_level_ > 0 &&
                 fps * levels_[dvfs_level_ - 1] / levels_[dvfs_level_] >= target_ * 1.05) {
        --dvfs_level_;
      }
    }
    return Status::Ok();
  }

 private:
  RunPolicy policy_;
  rtm::KnobSpace space_;
  double headroom_;
  std::optional<double> cap_;
  std::vector<int> levels_;
  int dvfs_level_ = 0;
  rtm::Knobs fixed_;
  double target_ = 0;
  std::optional<rtm::Manager> manager_;
  bool feed_power_ = true;
};

// Trace rows go to <path>.partial, flushed after every frame, and the file is renamed to <path>
// when the stream ends (normally or at a bad frame): the final name never holds a half-written
// trace, and a run killed outright still leaves every finished frame in the .partial file.
class TraceFile {
 public:
  // An early error return still renames what was written, so the frames before it are kept.
  ~TraceFile() { (void)Finish(); }
  Status Open(const std::string& path) {
    path_ = path;
    partial_ = path + ".partial";
    file_ = std::fopen(partial_.c_str(), "w");
    if (file_ == nullptr) return IoError("--trace " + partial_ + ": cannot create the file");
    return Write(TraceCsvHeader());
  }
  Status Write(const std::string& text) {
    if (file_ == nullptr) return Status::Ok();
    if (std::fputs(text.c_str(), file_) < 0 || std::fflush(file_) != 0) {
      return IoError("--trace " + partial_ + ": write failed");
    }
    return Status::Ok();
  }
  // A stream that failed before its first frame leaves no trace file: nothing to keep.
  void Discard() {
    if (file_ == nullptr) return;
    std::fclose(file_);
    file_ = nullptr;
    std::error_code ec;
    std::filesystem::remove(partial_, ec);
  }
  Status Finish() {
    if (file_ == nullptr) return Status::Ok();
    const bool closed = std::fclose(file_) == 0;
    file_ = nullptr;
    if (!closed) return IoError("--trace " + partial_ + ": write failed");
    std::error_code ec;
    std::filesystem::rename(partial_, path_, ec);
    if (ec) return IoError("--trace " + path_ + ": cannot rename " + partial_ + ": " + ec.message());
    return Status::Ok();
  }

 private:
  std::string path_, partial_;
  std::FILE* file_ = nullptr;
};

Status CheckConfig(const RunConfig& c, const rtm::KnobSpace& space, bool has_sensor) {
  if (space.max_cores < 1) {
    return InvalidArgumentError("the workload offers " + std::to_string(space.max_cores) +
                                " cores; it needs >= 1");
  }
  const int sources = (c.target.fps ? 1 : 0) + (c.target.schedule.empty() ? 0 : 1);
  if (sources != 1) {
    return InvalidArgumentError("give the target once: --target-fps F (optionally with "
                                "--target-from-depth) or --target-schedule FILE");
  }
  if (c.target.fps && !InTargetFpsRange(*c.target.fps)) {
    return InvalidArgumentError("--target-fps must be in " + TargetFpsRangeText() + ", got " +
                                Num(*c.target.fps));
  }
  for (const TargetPoint& p : c.target.schedule) {
    if (!InTargetFpsRange(p.target_fps)) {
      return InvalidArgumentError("--target-schedule: every target must be in " +
                                  TargetFpsRangeText() + ", got " + Num(p.target_fps));
    }
  }
  if (c.target.depth) {
    if (!c.target.fps) {
      return InvalidArgumentError("--target-from-depth needs --target-fps (the rate for the "
                                  "nearest objects), not --target-schedule");
    }
    PARVIS_RETURN_IF_ERROR(rtm::CheckDepthTargetRule(*c.target.depth));
    if (!InTargetFpsRange(c.target.depth->min_fps)) {
      return InvalidArgumentError("--depth-min-fps must be in " + TargetFpsRangeText() +
                                  ", got " + Num(c.target.depth->min_fps));
    }
  }
  if (!std::isfinite(c.headroom_percent) || c.headroom_percent < 0 || c.headroom_percent > 100) {
    return InvalidArgumentError("--headroom must be in [0, 100] percent, got " +
                                Num(c.headroom_percent));
  }
  if (c.power_cap_w) {
    if (!(std::isfinite(*c.power_cap_w) && *c.power_cap_w > 0)) {
      return InvalidArgumentError("--power-cap must be finite and > 0 W, got " +
                                  Num(*c.power_cap_w));
    }
    if (c.policy != RunPolicy::kRtm) {
      return InvalidArgumentError(std::string("--power-cap is a constraint of the manager; "
                                              "--policy ") +
                                  RunPolicyName(c.policy) + " does not use it");
    }
    if (!has_sensor) {
      return InvalidArgumentError("--power-cap needs a power sensor (RAPL or hwmon) and this "
                                  "machine has none, so the cap could not be enforced");
    }
    if (!ManagerCanFitPower(space)) {
      return InvalidArgumentError("--power-cap needs the manager's power model, which cannot be "
                                  "fitted from this machine's training plan, so the cap could "
                                  "not be enforced");
    }
  }
  if (c.fixed_freq_khz != 0) {
    if (c.policy != RunPolicy::kFixed) {
      return InvalidArgumentError("--freq-mhz is only for --policy fixed");
    }
    if (space.freq_khz.empty()) {
      return InvalidArgumentError("--freq-mhz needs a cpufreq frequency knob and this machine "
                                  "has none");
    }
    if (std::find(space.freq_khz.begin(), space.freq_khz.end(), c.fixed_freq_khz) ==
        space.freq_khz.end()) {
      std::string offered;
      for (int f : space.freq_khz) offered += " " + std::to_string(f / 1000);
      return InvalidArgumentError("--freq-mhz " + Num(c.fixed_freq_khz / 1000.0) +
                                  " is not offered by cpufreq; offered (MHz):" + offered);
    }
  }
  return Status::Ok();
}

void Summarise(RunReport& r, bool has_freq) {
  const auto& f = r.frames;
  if (f.empty()) return;
  const FrameRecord& last = f.back();
  auto slot_end = [](const FrameRecord& x) {
    return x.time_s + std::max(x.slot_ms, x.wait_ms + x.latency_ms) / 1000.0;
  };
  r.duration_s = slot_end(last);
  // The stream starts after the manager's first training; without any non-training frame
  // (a run shorter than the plan) every frame counts.
  size_t start = 0;
  while (start < f.size() && f[start].training) ++start;
  if (start == f.size()) start = 0;
  r.train_frames = static_cast<int>(start);
  r.stream_frames = static_cast<int>(f.size() - start);
  double threads = 0, mhz = 0, target = 0, latency = 0, power = 0, energy = 0;
  int late = 0, power_frames = 0, energy_frames = 0;
  for (size_t i = start; i < f.size(); ++i) {
    threads += f[i].knobs.cores;
    mhz += f[i].knobs.freq_khz / 1000.0;
    target += 1.0 / f[i].target_fps;
    latency += f[i].latency_ms;
    late += f[i].late ? 1 : 0;
    if (f[i].power_w) power += *f[i].power_w, ++power_frames;
    if (f[i].energy_j) energy += *f[i].energy_j, ++energy_frames;
  }
  const double n = r.stream_frames;
  const double span_s = slot_end(last) - f[start].time_s;
  r.achieved_fps = span_s > 0 ? n / span_s : 0;
  // The rate with every deadline met exactly: frames over the sum of their slots (a plain
  // mean over frames would overweight the high-target parts of a schedule).
  r.mean_target_fps = n / target;
  r.deadline_miss_percent = 100.0 * late / n;
  r.mean_threads = threads / n;
  r.mean_latency_ms = latency / n;
  if (has_freq) r.mean_freq_mhz = mhz / n;
  // Power and energy only where every frame of the stream has them: a mean over some frames
  // would be a different quantity.
  if (power_frames == r.stream_frames) r.mean_power_w = power / n;
  if (energy_frames == r.stream_frames) r.energy_per_frame_j = energy / n;
}

}  // namespace

PipelineWorkload::PipelineWorkload(Pipeline& pipeline, Executor& executor,
                                   rtm::FrequencyKnob* knob, rtm::PowerSensor* sensor,
                                   int max_cores)
    : pipeline_(pipeline),
      executor_(executor),
      knob_(knob),
      sensor_(sensor),
      max_cores_(max_cores > 0 ? std::min(max_cores, executor.NumWorkers())
                               : executor.NumWorkers()) {}

rtm::KnobSpace PipelineWorkload::Space() const {
  rtm::KnobSpace s;
  s.max_cores = max_cores_;
  if (knob_ != nullptr) s.freq_khz = knob_->AvailableKhz();
  return s;
}

Result<rtm::FrameMeasurement> PipelineWorkload::RunFrame(const rtm::Knobs& k) {
  if (frame_ == nullptr) return InvalidArgumentError("PipelineWorkload::RunFrame: no frame set");
  if (k.cores < 1 || k.cores > max_cores_) {
    return InvalidArgumentError("PipelineWorkload::RunFrame: cores must be in [1, " +
                                std::to_string(max_cores_) + "], got " + std::to_string(k.cores));
  }
  if (knob_ == nullptr && k.freq_khz != 0) {
    return InvalidArgumentError("PipelineWorkload::RunFrame: freq_khz must be 0 without a "
                                "frequency knob, got " + std::to_string(k.freq_khz));
  }
  PARVIS_RETURN_IF_ERROR(executor_.SetActiveWorkers(k.cores));
  if (knob_ != nullptr && k.freq_khz != applied_khz_) {
    // Only on a change: a sysfs write and read-back per frame would cost more than the knob.
    PARVIS_RETURN_IF_ERROR(knob_->SetKhz(k.freq_khz));
    applied_khz_ = k.freq_khz;
  }
  std::optional<double> e0;
  if (sensor_ != nullptr) {
    auto e = sensor_->EnergyJ();
    if (!e.ok()) return e.status();
    e0 = *e;
  }
  const auto t0 = Clock::now();
  PARVIS_RETURN_IF_ERROR(pipeline_.Process(*frame_, executor_));
  const auto t1 = Clock::now();
  rtm::FrameMeasurement m;
  // A kernel faster than the clock's resolution still has a positive latency for the models.
  m.latency_ms = std::max(1000.0 * Seconds(t1 - t0), 1e-6);
  if (sensor_ != nullptr) {
    auto e = sensor_->EnergyJ();
    if (!e.ok()) return e.status();
    m.energy_j = std::max(*e - *e0, 0.0);
    m.power_w = *m.energy_j / (m.latency_ms / 1000.0);
  }
  return m;
}

const char* RunPolicyName(RunPolicy p) {
  switch (p) {
    case RunPolicy::kRtm: return "rtm";
    case RunPolicy::kDvfsOnly: return "dvfs-only";
    case RunPolicy::kPerformance: return "performance";
    case RunPolicy::kPowersave: return "powersave";
    case RunPolicy::kFixed: return "fixed";
  }
  return "?";
}

Result<RunPolicy> ParseRunPolicy(const std::string& name) {
  for (RunPolicy p : {RunPolicy::kRtm, RunPolicy::kDvfsOnly, RunPolicy::kPerformance,
                      RunPolicy::kPowersave, RunPolicy::kFixed}) {
    if (name == RunPolicyName(p)) return p;
  }
  return InvalidArgumentError("--policy: unknown policy \"" + name +
                              "\" (known: rtm, dvfs-only, performance, powersave, fixed)");
}

std::string TraceCsvHeader() {
  return "frame,file,time_s,target_fps,slot_ms,latency_ms,wait_ms,fps,late,cores,freq_mhz,"
         "power_w,energy_j,training,near_disp_px\n";
}

std::string TraceCsvLine(const FrameRecord& r) {
  // File names are quoted only when they need it (RFC 4180).
  std::string file = r.file;
  if (file.find_first_of(",\"\n") != std::string::npos) {
    std::string q = "\"";
    for (char c : file) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    file = q + "\"";
  }
  char buf[512];
  std::snprintf(buf, sizeof(buf), "%lld,%s,%.6f,%.6g,%.4f,%.4f,%.4f,%.4f,%d,%d,%s,%s,%s,%d,%s\n",
                static_cast<long long>(r.frame), file.c_str(), r.time_s, r.target_fps, r.slot_ms,
                r.latency_ms, r.wait_ms, 1000.0 / r.latency_ms, r.late ? 1 : 0, r.knobs.cores,
                r.knobs.freq_khz != 0 ? OptNum(r.knobs.freq_khz / 1000.0).c_str() : "",
                OptNum(r.power_w).c_str(), OptNum(r.energy_j).c_str(), r.training ? 1 : 0,
                OptNum(r.near_disp_px).c_str());
  return buf;
}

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

Result<RunReport> RunStream(PipelineWorkload& w, FrameReader& reader, const RunConfig& cfg) {
  const rtm::KnobSpace space = w.Space();
  PARVIS_RETURN_IF_ERROR(CheckConfig(cfg, space, w.sensor() != nullptr));
  RunReport report;
  TraceFile trace;
  if (!cfg.trace_path.empty()) PARVIS_RETURN_IF_ERROR(trace.Open(cfg.trace_path));

  auto first = reader.Next();
  if (!first.ok()) {
    report.error = first.status();
    trace.Discard();
    return report;
  }
  if (!*first) return InvalidArgumentError("the input holds no frames");
  std::shared_ptr<const Frame> frame = *first;
  report.width = frame->left.width();
  report.height = frame->left.height();
  PARVIS_RETURN_IF_ERROR(w.pipeline().Prepare(report.width, report.height));
  {
    // Untimed warm-up on all workers: the first frame sizes the workspace and faults in its
    // pages, which would otherwise make the first training point look several times slower.
    w.SetFrame(frame.get());
    auto warm = w.RunFrame({space.max_cores, space.freq_khz.empty() ? 0 : space.freq_khz.back()});
    if (!warm.ok()) {
      report.error = warm.status();
      trace.Discard();
      return report;
    }
  }

  Controller ctrl(cfg.policy, space, cfg.fixed_freq_khz, cfg.headroom_percent, cfg.power_cap_w);
  const bool show = cfg.status_line && isatty(STDERR_FILENO) == 1;
  rtm::PowerSensor* sensor = w.sensor();
  std::optional<double> near_disp;
  double current_target = -1;
  std::deque<double> recent_starts_s;  // slot starts of the last second, for the status line
  double last_print_s = -1;

  const auto run_start = Clock::now();
  auto slot_start = run_start;
  std::optional<double> slot_energy0;
  if (sensor != nullptr) {
    auto e = sensor->EnergyJ();
    if (!e.ok()) return e.status();
    slot_energy0 = *e;
  }
  while (frame) {
    if (cfg.stop != nullptr && *cfg.stop != 0) {
      report.interrupted = true;
      break;
    }
    const double time_s = Seconds(slot_start - run_start);
    double target = 0;
    if (!cfg.target.schedule.empty()) {
      target = rtm::TargetAt(cfg.target.schedule, time_s);
    } else if (cfg.target.depth) {
      target = rtm::DepthTarget(*cfg.target.depth, near_disp);
    } else {
      target = *cfg.target.fps;
    }
    if (target != current_target) {
      PARVIS_RETURN_IF_ERROR(ctrl.SetTarget(target));
      current_target = target;
    }
    const rtm::Knobs knobs = ctrl.Next();
    const bool training = ctrl.Training();
    w.SetFrame(frame.get());
    auto m = w.RunFrame(knobs);
    const auto end = Clock::now();
    if (!m.ok()) {
      report.error = m.status();
      break;
    }
    PARVIS_RETURN_IF_ERROR(ctrl.Observe(knobs, *m));
    FrameRecord rec;
    rec.frame = frame->index;
    rec.file = frame->name;
    rec.time_s = time_s;
    rec.target_fps = target;
    rec.slot_ms = 1000.0 / target;
    rec.latency_ms = m->latency_ms;
    rec.wait_ms = std::max(0.0, 1000.0 * Seconds(end - slot_start) - m->latency_ms);
    const auto deadline =
        slot_start + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double, std::milli>(rec.slot_ms));
    rec.late = end > deadline;
    rec.knobs = knobs;
    rec.power_w = m->power_w;
    rec.training = training;
    if (cfg.target.depth) {
      near_disp = w.pipeline().NearDisparityPx(cfg.target.depth->percentile);
      rec.near_disp_px = near_disp;
    }

    if (sensor != nullptr) {
      // From the previous kernel's end (or the run's start) to this one's: the idle wait before
      // this frame plus its kernel. Read now, not at the slot's end, so the row can be written
      // the moment the frame is done and a process killed during the wait loses no frame.
      auto e = sensor->EnergyJ();
      if (!e.ok()) return e.status();
      rec.energy_j = std::max(*e - *slot_energy0, 0.0);
      slot_energy0 = *e;
    }
    PARVIS_RETURN_IF_ERROR(trace.Write(TraceCsvLine(rec)));
    report.frames.push_back(rec);

    // The next frame is handed over (normally already decoded) before this slot ends; a late
    // reader shows up as wait_ms of the next frame.
    auto next = reader.Next();
    auto next_slot = std::max(deadline, end);
    // The wait ends early when the stream is stopped (Ctrl-C, SIGTERM): at 0.1 fps a slot is
    // 10 s, too long to make a user wait for nothing.
    for (;;) {
      const auto now = Clock::now();
      if (now >= next_slot) break;
      if (cfg.stop != nullptr && *cfg.stop != 0) {
        next_slot = now;
        break;
      }
      std::this_thread::sleep_for(
          std::min<Clock::duration>(next_slot - now, std::chrono::milliseconds(10)));
    }

    if (show) {
      recent_starts_s.push_back(time_s);
      while (recent_starts_s.size() > 1 && recent_starts_s.front() < time_s - 1.0) {
        recent_starts_s.pop_front();
      }
      const double now_s = Seconds(Clock::now() - run_start);
      if (now_s - last_print_s >= 0.25) {
        last_print_s = now_s;
        const double span = Seconds(next_slot - run_start) - recent_starts_s.front();
        const double fps = span > 0 ? recent_starts_s.size() / span : 0;
        std::fprintf(stderr, "\rframe %lld  %6.2f fps (target %.2f)  threads %d  MHz %s  W %s%s   ",
                     static_cast<long long>(rec.frame), fps, target, knobs.cores,
                     knobs.freq_khz != 0 ? OptNum(knobs.freq_khz / 1000.0).c_str() : "-",
                     rec.power_w ? OptNum(rec.power_w).c_str() : "-",
                     training ? "  (training)" : "");
        std::fflush(stderr);
      }
    }

    slot_start = next_slot;
    if (!next.ok()) {
      report.error = next.status();
      break;
    }
    frame = *next;
  }
  if (show) std::fprintf(stderr, "\r%*s\r", 100, "");
  reader.Stop();
  PARVIS_RETURN_IF_ERROR(trace.Finish());
  Summarise(report, !space.freq_khz.empty());
  return report;
}

}  // namespace parvis::cli
