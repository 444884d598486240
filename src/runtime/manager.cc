#include "parvis/runtime/manager.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <string>

#include "quantile.h"

namespace parvis::rtm {
namespace {

// Pooled degrees of freedom below which the frame-to-frame spread is too uncertain to lean on
// (noise allowance, probes).
constexpr int kMinPooledDof = 10;

// Deadline mode: steady frames a point needs in its window before its own latency quantile is
// used instead of the pooled one. With fewer, the empirical Q-quantile (Q >= 0.5) of a point
// is its largest frame or two, whose spread is as wide as the noise itself; the pooled
// residuals rest on many more frames.
constexpr int kMinPointResidualFrames = 8;
// Deadline mode: how many of the last steady frames' residuals the pooled quantile is taken
// over. Enough that a 0.99 quantile rests on a few frames beyond it; bounded so that the
// residuals of models refitted long ago fade and each refit sorts a fixed amount.
constexpr size_t kPooledResidualFrames = 256;

// Settling: a first frame after a knob change is compared with the mean of the next
// kSettleSteadyFrames steady frames at the same point; the differences (the last
// kSettleSamples per kind of change) estimate what a change costs. An estimate (the median
// difference, ms) is used once it rests on kMinSettleSamples differences and the median of the
// relative differences exceeds kSettleZ standard errors of frame noise alone (the pooled
// frame-to-frame spread, x sqrt(1 + 1/kSettleSteadyFrames) for the steady mean, x 1.25 for a
// median, over sqrt(n)). The manager checks it at every refit, hence z = 3, not 2: a rule
// tested hundreds of times a run must rarely pass on noise.
constexpr int kSettleSteadyFrames = 4;
constexpr size_t kSettleSamples = 32;
constexpr size_t kMinSettleSamples = 4;
constexpr double kSettleZ = 3;

// The kind of a knob change, as the settling estimates are kept: 0 the core count only, 1 the
// frequency only, 2 both; -1 no change.
int ChangeKind(const Knobs& from, const Knobs& to) {
  const bool cores = from.cores != to.cores, freq = from.freq_khz != to.freq_khz;
  return cores && freq ? 2 : cores ? 0 : freq ? 1 : -1;
}

double MicrosSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
}

// Mean power of a frame from what the sensor gave, if anything.
std::optional<double> FramePowerW(const FrameMeasurement& m) {
  if (m.power_w) return m.power_w;
  if (m.energy_j && m.latency_ms > 0) return *m.energy_j / (m.latency_ms / 1000.0);
  return std::nullopt;
}

}  // namespace

Status CheckManagerOptions(const ManagerOptions& o) {
  auto out = [](const char* key, const char* range, double v) {
    std::ostringstream s;
    s << "manager option " << key << " must be in " << range << ", got " << v;
    return InvalidArgumentError(s.str());
  };
  auto count = [](const char* key, int v, int lo, int hi) -> Status {
    if (v >= lo && v <= hi) return Status::Ok();
    std::ostringstream s;
    s << "manager option " << key << " must be in [" << lo << ", " << hi << "], got " << v;
    return InvalidArgumentError(s.str());
  };
  PARVIS_RETURN_IF_ERROR(count("core_train_points", o.core_train_points, 1, 64));
  PARVIS_RETURN_IF_ERROR(count("freq_train_points", o.freq_train_points, 1, 64));
  PARVIS_RETURN_IF_ERROR(count("relearn_frames", o.relearn_frames, 1, 1000000));
  PARVIS_RETURN_IF_ERROR(count("probes_per_target", o.probes_per_target, 0, 1000));
  PARVIS_RETURN_IF_ERROR(count("settle_frames", o.settle_frames, 0, 1000000));
  PARVIS_RETURN_IF_ERROR(count("probe_frames", o.probe_frames, 1, 1000000));
  PARVIS_RETURN_IF_ERROR(count("window_frames", o.window_frames, 1, 1000000));
  if (!(o.relearn_error > 0 && o.relearn_error <= 10)) {
    return out("relearn_error", "(0, 10]", o.relearn_error);
  }
  if (!(o.hysteresis >= 0 && o.hysteresis <= 1)) return out("hysteresis", "[0, 1]", o.hysteresis);
  if (!(o.fps_tolerance_z >= 0 && o.fps_tolerance_z <= 10)) {
    return out("fps_tolerance_z", "[0, 10]", o.fps_tolerance_z);
  }
  if (!(o.deadline_quantile == 0 || (o.deadline_quantile >= 0.5 && o.deadline_quantile <= 0.999))) {
    return out("deadline_quantile", "{0} (mean mode) or [0.5, 0.999]", o.deadline_quantile);
  }
  return Status::Ok();
}

Manager::Manager(KnobSpace space, ManagerOptions options)
    : space_(std::move(space)), opt_(options) {
  opt_.core_train_points = std::max(1, opt_.core_train_points);
  opt_.freq_train_points = std::max(1, opt_.freq_train_points);
  opt_.relearn_frames = std::max(1, opt_.relearn_frames);
  StartTraining();
  WarmFits();
}

void Manager::WarmFits() const {
  // The first fit of a process pays for cold code, first-touch pages and the solvers' first
  // allocations (26-160 us measured, against 2 us warm: docs/runtime-manager.md). Paying it
  // here, on made-up samples of the plan's points, keeps it out of the frame loop. The fits
  // are discarded; a failure here means nothing (the real samples decide).
  std::vector<TrainingSample> samples;
  for (const Knobs& k : plan_) {
    const double ghz = k.freq_khz > 0 ? k.freq_khz / 1e6 : 1.0;
    const double volt = VoltAt(space_, k.freq_khz);
    samples.push_back({k, volt, 1000.0 / (k.cores * ghz), k.cores * ghz * volt * volt + 1.0});
  }
  (void)PerformanceModel::Fit(samples, space_);
  (void)PowerModel::Fit(samples, space_);
}

void Manager::StartTraining() {
  plan_ = TrainingPlan(space_, opt_.core_train_points, opt_.freq_train_points);
  plan_index_ = 0;
  samples_.clear();
  sample_change_.clear();
  pending_settle_.reset();
  observed_.clear();
  pooled_rel_var_ = 0, pooled_dof_ = 0, pooled_power_rel_var_ = 0;
  residuals_.clear(), residual_next_ = 0, pooled_margin_ = 0;
  probe_frames_left_ = 0, settled_frames_ = 0;
  training_ = true;
  bad_frames_ = 0;
}

Status Manager::SetConstraint(const Constraint& c) {
  if (space_.max_cores < 1) {
    return InvalidArgumentError("Manager: the knob space has max_cores " +
                                std::to_string(space_.max_cores) + "; it must be >= 1");
  }
  if (!std::isfinite(c.target_fps) || c.target_fps <= 0) {
    return InvalidArgumentError("Manager::SetConstraint: target_fps must be finite and > 0, got " +
                                std::to_string(c.target_fps));
  }
  if (c.power_cap_w && !(std::isfinite(*c.power_cap_w) && *c.power_cap_w > 0)) {
    return InvalidArgumentError("Manager::SetConstraint: power_cap_w must be finite and > 0, got " +
                                std::to_string(*c.power_cap_w));
  }
  const bool changed = !constraint_ || constraint_->target_fps != c.target_fps ||
                       constraint_->power_cap_w != c.power_cap_w;
  constraint_ = c;
  if (changed) probes_left_ = opt_.probes_per_target, probe_frames_left_ = 0, settled_frames_ = 0;
  if (!training_ && changed) return Adapt();
  return Status::Ok();
}

Knobs Manager::NextKnobs() const {
  if (training_ && plan_index_ < plan_.size()) return plan_[plan_index_];
  if (choice_) return choice_->knobs;
  // No target yet after training: the fastest-trained point is as good a guess as any.
  return plan_.empty() ? Knobs{.cores = space_.max_cores} : plan_.back();
}

Status Manager::Observe(const Knobs& ran, const FrameMeasurement& m) {
  if (!std::isfinite(m.latency_ms) || m.latency_ms <= 0) {
    return InvalidArgumentError("Manager::Observe: latency_ms must be finite and > 0, got " +
                                std::to_string(m.latency_ms));
  }
  const bool steady = last_ran_ && *last_ran_ == ran;
  const int change = last_ran_ ? ChangeKind(*last_ran_, ran) : -1;
  last_ran_ = ran;
  if (training_) {
    if (plan_index_ < plan_.size() && ran == plan_[plan_index_]) {
      samples_.push_back({ran, VoltAt(space_, ran.freq_khz), m.latency_ms, FramePowerW(m)});
      sample_change_.push_back(change);
      ++plan_index_;
      ++stats_.train_frames;
    }
    if (plan_index_ == plan_.size()) {
      Status s = Learn();
      if (!s.ok()) {
        StartTraining();
        return s;
      }
    }
    return Status::Ok();
  }
  ObserveSettling(ran, steady, change, m.latency_ms);
  // Judge the latency model (with its local correction) on steady frames only.
  if (steady && perf_) {
    const double predicted = perf_->LatencyMs(ran) * corr_.LatencyFactor(ran);
    const double err = std::fabs(m.latency_ms - predicted) / predicted;
    if (deadline_mode()) AddResidual(m.latency_ms / predicted - 1);
    bad_frames_ = err > opt_.relearn_error ? bad_frames_ + 1 : 0;
    if (bad_frames_ >= opt_.relearn_frames) {
      StartTraining();  // the workload changed
      return Status::Ok();
    }
    // Only frames the models still explain refine them; the others count towards re-learning.
    if (opt_.refine_online && err <= opt_.relearn_error) {
      auto it = std::find_if(observed_.begin(), observed_.end(),
                             [&](const PointSums& p) { return p.knobs == ran; });
      if (it == observed_.end()) it = observed_.insert(observed_.end(), PointSums{ran});
      it->Add(m.latency_ms, FramePowerW(m), opt_.window_frames);
      PARVIS_RETURN_IF_ERROR(Refit());
      if (probe_frames_left_ > 0) {
        // A probe runs its frames out, then the choice is made again with what it measured.
        if (--probe_frames_left_ > 0 || !constraint_) return Status::Ok();
        choice_.reset();
        settled_frames_ = 0;
        return Adapt();
      }
      settled_frames_ = choice_ && choice_->knobs == ran ? settled_frames_ + 1 : 0;
      // Measured short of the target on average (deadline mode: its latency quantile past the
      // slot): choose again with the sharper models.
      const bool short_of_target =
          constraint_ &&
          (deadline_mode()
               ? QuantileLatencyMs(*it) * constraint_->target_fps > 1000.0
               : 1000.0 / it->MeanLatencyMs() * (1 + FpsTolerance(it->frames())) <
                     constraint_->target_fps);
      if (short_of_target) {
        choice_.reset();  // no hysteresis: the current point is known to be too slow
        return Adapt();
      }
      // Faster than needed: the sharper predictions may know a cheaper point (hysteresis
      // applies), or, once the choice has settled, a probe may be due (Adapt decides).
      if (constraint_ && opt_.local_correction) return Adapt();
    }
  }
  return Status::Ok();
}

Status Manager::Refit() {
  std::vector<TrainingSample> all;
  const std::vector<TrainingSample> trained = SettledSamples(&stats_.settle_ms);
  for (const TrainingSample& t : trained) {
    const bool seen = std::any_of(observed_.begin(), observed_.end(),
                                  [&](const PointSums& p) { return p.knobs == t.knobs; });
    if (!seen) all.push_back(t);
  }
  std::vector<int> frames(all.size(), 1);
  // The frame-to-frame spread, pooled over every point run for 2 frames or more.
  double ss = 0, ss_w = 0;
  int dof_w = 0;
  pooled_dof_ = 0;
  for (const PointSums& p : observed_) {
    if (p.frames() < 2) continue;
    ss += p.RelSsLatency();
    pooled_dof_ += p.frames() - 1;
    if (auto w = p.RelSsPower()) ss_w += *w, dof_w += p.frames() - 1;
  }
  pooled_rel_var_ = pooled_dof_ > 0 ? ss / pooled_dof_ : 0;
  pooled_power_rel_var_ = dof_w > 0 ? ss_w / dof_w : 0;
  std::vector<double> tolerance(all.size(), 0.0);  // training points: none
  for (const PointSums& p : observed_) {
    all.push_back({p.knobs, VoltAt(space_, p.knobs.freq_khz), p.MeanLatencyMs(), p.MeanPowerW()});
    frames.push_back(p.frames());
    // Every measured point gets the same benefit of the doubt, not only the point being run: a
    // point whose true rate meets the target by less than the noise is otherwise lost for good
    // once a probe or a target change has moved the manager off it (its mean must then meet
    // the target outright), for a dearer one.
    tolerance.push_back(deadline_mode() ? 0.0 : FpsTolerance(p.frames()));
  }
  auto perf = PerformanceModel::Fit(all, space_);
  if (!perf.ok()) return Status::Ok();  // keep the current models
  perf_ = *perf;
  std::vector<double> factors(all.size(), 1.0);
  if (deadline_mode()) {
    // The optimiser asks every point for target x (1 + pooled margin); a point with its own
    // quantile is asked for target x (1 + its own margin) instead, through its fps factor.
    const size_t first = all.size() - observed_.size();
    for (size_t i = 0; i < observed_.size(); ++i) {
      const PointSums& p = observed_[i];
      if (p.frames() < kMinPointResidualFrames) continue;
      const double own = QuantileLatencyMs(p) / PredictedLatencyMs(p);  // 1 + its margin
      factors[first + i] = (1 + pooled_margin_) / own;
    }
  }
  if (power_) {
    auto pw = PowerModel::Fit(all, space_);
    if (pw.ok()) power_ = *pw;
  }
  Correct(all, frames, tolerance, factors);
  return Status::Ok();
}

void Manager::ObserveSettling(const Knobs& ran, bool steady, int change, double latency_ms) {
  if (!steady) {
    pending_settle_.reset();
    if (change >= 0) pending_settle_ = PendingSettle{ran, change, latency_ms, 0, 0};
    return;
  }
  if (!pending_settle_ || !(pending_settle_->knobs == ran)) return;
  PendingSettle& p = *pending_settle_;
  p.steady_sum_ms += latency_ms;
  if (++p.steady_frames < kSettleSteadyFrames) return;
  std::vector<std::pair<double, double>>& d = settle_ms_[p.kind];
  const double steady_ms = p.steady_sum_ms / p.steady_frames;
  const std::pair<double, double> delta{p.first_ms - steady_ms, p.first_ms / steady_ms - 1};
  if (d.size() < kSettleSamples) {
    d.push_back(delta);
  } else {
    d[settle_next_[p.kind]] = delta;
  }
  settle_next_[p.kind] = (settle_next_[p.kind] + 1) % kSettleSamples;
  pending_settle_.reset();
}

double Manager::SettleMs(int kind) const {
  if (kind < 0 || pooled_dof_ < kMinPooledDof) return 0;
  std::vector<std::pair<double, double>> d = settle_ms_[kind];
  if (d.size() < kMinSettleSamples) {  // too few of this kind: every kind together
    d.clear();
    for (const auto& k : settle_ms_) d.insert(d.end(), k.begin(), k.end());
  }
  if (d.size() < kMinSettleSamples) return 0;
  std::vector<double> ms, rel;
  for (const auto& [a, b] : d) ms.push_back(a), rel.push_back(b);
  const double n = static_cast<double>(d.size());
  const double se_rel = 1.25 * std::sqrt(pooled_rel_var_ * (1 + 1.0 / kSettleSteadyFrames) / n);
  if (!(internal::EmpiricalQuantile(rel, 0.5) > kSettleZ * se_rel)) return 0;
  return std::max(0.0, internal::EmpiricalQuantile(ms, 0.5));
}

std::vector<TrainingSample> Manager::SettledSamples(double* both_ms) const {
  // One estimate per kind of change, not one per training frame: each sorts the differences.
  const std::array<double, 3> settle = {SettleMs(0), SettleMs(1), SettleMs(2)};
  if (both_ms) *both_ms = settle[2];
  std::vector<TrainingSample> out = samples_;
  for (size_t i = 0; i < out.size() && i < sample_change_.size(); ++i) {
    if (sample_change_[i] < 0) continue;
    // Never more than half a frame: a settling estimate is a median of differences, and a frame
    // is at least its own work.
    out[i].latency_ms -= std::min(settle[sample_change_[i]], 0.5 * out[i].latency_ms);
  }
  return out;
}

void Manager::PointSums::Add(double latency, std::optional<double> power, int window) {
  const double w = power ? *power : std::nan("");
  if (frames() < std::max(1, window)) {
    latency_ms.push_back(latency), power_w.push_back(w);
  } else {
    latency_ms[next] = latency, power_w[next] = w;
  }
  next = (next + 1) % static_cast<size_t>(std::max(1, window));
}

double Manager::PointSums::MeanLatencyMs() const {
  double sum = 0;
  for (double l : latency_ms) sum += l;
  return sum / frames();
}

std::optional<double> Manager::PointSums::MeanPowerW() const {
  double sum = 0;
  for (double w : power_w) {
    if (std::isnan(w)) return std::nullopt;
    sum += w;
  }
  return sum / frames();
}

double Manager::PointSums::RelSsLatency() const {
  const double mean = MeanLatencyMs();
  double ss = 0;
  for (double l : latency_ms) ss += (l - mean) * (l - mean);
  return ss / (mean * mean);
}

std::optional<double> Manager::PointSums::RelSsPower() const {
  const std::optional<double> mean = MeanPowerW();
  if (!mean || !(*mean > 0)) return std::nullopt;
  double ss = 0;
  for (double w : power_w) ss += (w - *mean) * (w - *mean);
  return ss / (*mean * *mean);
}

void Manager::AddResidual(double residual) {
  if (!std::isfinite(residual)) return;
  if (residuals_.size() < kPooledResidualFrames) {
    residuals_.push_back(residual);
  } else {
    residuals_[residual_next_] = residual;
  }
  residual_next_ = (residual_next_ + 1) % kPooledResidualFrames;
  std::vector<double> sorted = residuals_;
  pooled_margin_ = internal::EmpiricalQuantile(sorted, opt_.deadline_quantile);
}

double Manager::PredictedLatencyMs(const PointSums& p) const {
  // With the local corrections the prediction at a measured point is its window mean (the
  // correction there is exact); without, the model's.
  return opt_.local_correction || !perf_ ? p.MeanLatencyMs() : perf_->LatencyMs(p.knobs);
}

double Manager::QuantileLatencyMs(const PointSums& p) const {
  const double predicted = PredictedLatencyMs(p);
  if (p.frames() < kMinPointResidualFrames) return predicted * (1 + pooled_margin_);
  std::vector<double> latencies = p.latency_ms;
  return internal::EmpiricalQuantile(latencies, opt_.deadline_quantile);
}

double Manager::OptimiserTargetFps() const {
  if (!deadline_mode()) return constraint_->target_fps;
  return constraint_->target_fps * (1 + pooled_margin_);
}

double Manager::FpsTolerance(int frames) const {
  if (frames < 1 || opt_.fps_tolerance_z <= 0) return 0;
  // Until then a point being run is held unless it is short by more than the models' error
  // that triggers re-learning: one early slow frame says nothing about its mean.
  if (pooled_dof_ < kMinPooledDof) return opt_.relearn_error;
  return opt_.fps_tolerance_z * std::sqrt(pooled_rel_var_ / frames);
}

void Manager::Correct(std::span<const TrainingSample> points, std::span<const int> frames,
                      std::span<const double> tolerance, std::span<const double> factors) {
  corr_ = ResidualCorrection(space_);
  if (!opt_.local_correction || !perf_) return;
  for (size_t i = 0; i < points.size(); ++i) {
    const TrainingSample& p = points[i];
    std::optional<double> power_ratio;
    if (power_ && p.power_w) power_ratio = *p.power_w / power_->PowerW(p.knobs, p.volt);
    corr_.Set(p.knobs, p.latency_ms / perf_->LatencyMs(p.knobs), power_ratio,
              i < frames.size() ? frames[i] : 1, i < tolerance.size() ? tolerance[i] : 0.0,
              i < factors.size() ? factors[i] : 1.0);
  }
  // The grid last: one refresh of the surface and residuals instead of one per point.
  std::vector<int> grid_cores, grid_freqs;
  for (const Knobs& k : plan_) grid_cores.push_back(k.cores), grid_freqs.push_back(k.freq_khz);
  corr_.SetGrid(std::move(grid_cores), std::move(grid_freqs));
}

Status Manager::Learn() {
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<TrainingSample> samples = SettledSamples();
  auto perf = PerformanceModel::Fit(samples, space_);
  if (!perf.ok()) return perf.status();
  const bool have_power = std::all_of(samples.begin(), samples.end(), [](const TrainingSample& s) {
    return s.power_w.has_value();
  });
  std::optional<PowerModel> power;
  if (have_power) {
    auto p = PowerModel::Fit(samples, space_);
    if (!p.ok()) return p.status();
    power = *p;
  }
  perf_ = *perf;
  power_ = power;
  if (deadline_mode()) {
    // Until steady frames bring their own residuals, the training frames' residuals against the
    // fit (noise plus the model's misfit: one frame each, the fit not yet corrected) stand for
    // them; without them the first choice would aim at the mean and miss half its deadlines.
    for (const TrainingSample& t : samples) {
      AddResidual(t.latency_ms / perf_->LatencyMs(t.knobs) - 1);
    }
  }
  Correct(samples, {}, {}, {});
  stats_.learn_us = MicrosSince(t0);  // the fits and their corrections
  stats_.has_power_model = power_.has_value();
  ++stats_.learnings;
  training_ = false;
  probes_left_ = opt_.probes_per_target;
  return constraint_ ? Adapt() : Status::Ok();
}

Status Manager::Adapt() {
  const auto t0 = std::chrono::steady_clock::now();
  const PowerModel* power = power_ ? &*power_ : nullptr;
  const ResidualCorrection* corr = corr_.size() > 0 ? &corr_ : nullptr;
  Constraint asked = *constraint_;
  asked.target_fps = OptimiserTargetFps();
  auto next = opt_.use_gradient ? OptimizeGradient(space_, *perf_, power, asked, corr)
                                : OptimizeExact(space_, *perf_, power, asked, corr);
  if (!next.ok()) return next.status();
  // Hysteresis: stay where we are when that still meets the target at about the same cost.
  if (choice_ && next->feasible) {
    const Knobs& cur = choice_->knobs;
    const double v = VoltAt(space_, cur.freq_khz);
    const double fps = perf_->Fps(cur) / corr_.LatencyFactor(cur) * corr_.FpsToleranceFactor(cur);
    const double cur_w = power ? power->PowerW(cur, v) * corr_.PowerFactor(cur) : 0.0;
    const bool cap_ok = !constraint_->power_cap_w || !power || cur_w <= *constraint_->power_cap_w;
    if (fps >= asked.target_fps && cap_ok && power && next->power_w &&
        cur_w <= *next->power_w * (1.0 + opt_.hysteresis)) {
      next = Choice{cur, fps, cur_w, true};
    }
  }
  const bool stayed = choice_ && choice_->knobs == next->knobs;
  choice_ = *next;
  if (stayed && next->feasible && probes_left_ > 0 && settled_frames_ >= opt_.settle_frames) {
    if (auto probe = ProbeCandidate()) {
      choice_ = *probe;
      probe_frames_left_ = std::max(1, opt_.probe_frames);
      settled_frames_ = 0;
      --probes_left_;
      ++stats_.probes;
    }
  }
  stats_.adapt_us = MicrosSince(t0);
  stats_.adapt_us_max = std::max(stats_.adapt_us_max, stats_.adapt_us);
  stats_.adapt_us_total += stats_.adapt_us;
  if (stats_.adapt_us_history.size() < 4096) stats_.adapt_us_history.push_back(stats_.adapt_us);
  ++stats_.adaptations;
  return Status::Ok();
}

std::optional<Choice> Manager::ProbeCandidate() const {
  if (!power_ || !constraint_ || !choice_ || !choice_->power_w || pooled_dof_ < kMinPooledDof) {
    return std::nullopt;
  }
  // In deadline mode a probe must meet the target by its predicted quantile like any other
  // choice: the one-sigma optimism of the mean mode would spend the miss budget on probes.
  const double sd_fps = deadline_mode() ? 0.0 : std::sqrt(pooled_rel_var_);
  const double sd_w = std::sqrt(pooled_power_rel_var_);
  const double target_fps = OptimiserTargetFps();
  const Knobs cur = choice_->knobs;
  const double cur_w = power_->PowerW(cur, VoltAt(space_, cur.freq_khz)) * corr_.PowerFactor(cur);
  const double limit_w = cur_w * (1 - opt_.hysteresis) / (1 - std::min(0.5, sd_w));
  std::optional<Choice> best;
  const std::vector<int> levels = space_.freq_khz.empty() ? std::vector<int>{0} : space_.freq_khz;
  const double pow_lo = corr_.PowerFactorMin() * (1 - 1e-9);
  const double lat_lo = corr_.LatencyFactorMin() * (1 - 1e-9);
  for (int f : levels) {
    const double v = VoltAt(space_, f);
    for (int c = 1; c <= space_.max_cores; ++c) {
      const Knobs k{.cores = c, .freq_khz = f};
      // Cheap bounds first (the plain predictions with the smallest factors), as in
      // OptimizeExact: most of the grid is too slow or too dear to interpolate at all.
      if (k == cur || power_->PowerW(k, v) * pow_lo >= limit_w) continue;
      if (perf_->Fps(k) / lat_lo * (1 + sd_fps) < target_fps) continue;
      if (std::any_of(observed_.begin(), observed_.end(),
                      [&](const PointSums& p) { return p.knobs == k; })) {
        continue;  // run already: its corrections hold its measured means
      }
      const double w = power_->PowerW(k, v) * corr_.PowerFactor(k);
      if (w >= limit_w || (constraint_->power_cap_w && w > *constraint_->power_cap_w)) continue;
      const double fps = perf_->Fps(k) / corr_.LatencyFactor(k);
      if (fps * (1 + sd_fps) < target_fps) continue;
      if (!best || w < *best->power_w) best = Choice{k, fps, w, true};
    }
  }
  return best;
}

}  // namespace parvis::rtm
