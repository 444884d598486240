#include "parvis/runtime/model.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>
#include <string>

namespace parvis::rtm {
namespace {

bool HasFreq(const KnobSpace& s) { return !s.freq_khz.empty(); }
double Ghz(const Knobs& k) { return k.freq_khz / 1e6; }

// Least squares with a rank check (column-pivoting QR): the plan must pin every coefficient.
Result<Eigen::VectorXd> Solve(Eigen::MatrixXd x, Eigen::VectorXd y, const char* what) {
  // Relative least squares: each row is divided by its measurement, so the fit minimises the
  // relative error (the error the manager is judged by, and the shape of sensor and timing
  // noise, which grows with the value) instead of letting the slowest, most power-hungry
  // points dominate.
  for (Eigen::Index i = 0; i < y.size(); ++i) {
    if (y(i) > 0) {
      x.row(i) /= y(i);
      y(i) = 1.0;
    }
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(x);
  if (qr.rank() < x.cols()) {
    return InvalidArgumentError(std::string(what) + ": the training samples determine only " +
                                std::to_string(qr.rank()) + " of " + std::to_string(x.cols()) +
                                " coefficients; use more distinct core counts and frequencies");
  }
  return Eigen::VectorXd(qr.solve(y));
}

Status CheckCoreCapacity(const KnobSpace& space, const char* what) {
  if (space.core_capacity.empty()) return Status::Ok();
  if (space.core_capacity.size() != static_cast<size_t>(std::max(0, space.max_cores))) {
    return InvalidArgumentError(std::string(what) + ": core_capacity must be empty or have " +
                                "max_cores (" + std::to_string(space.max_cores) + ") values, got " +
                                std::to_string(space.core_capacity.size()));
  }
  for (size_t i = 0; i < space.core_capacity.size(); ++i) {
    const double c = space.core_capacity[i];
    if (!(std::isfinite(c) && c > 0 && c <= 1e6)) {
      return InvalidArgumentError(std::string(what) + ": core_capacity[" + std::to_string(i) +
                                  "] must be finite and in (0, 1e6], got " + std::to_string(c));
    }
  }
  return Status::Ok();
}

Status CheckSamples(std::span<const TrainingSample> samples, const KnobSpace& space,
                    size_t needed, const char* what) {
  PARVIS_RETURN_IF_ERROR(CheckCoreCapacity(space, what));
  std::set<std::pair<int, int>> distinct;
  for (const TrainingSample& s : samples) {
    if (s.knobs.cores < 1 || s.knobs.cores > space.max_cores) {
      return InvalidArgumentError(std::string(what) + ": sample cores must be in [1, " +
                                  std::to_string(space.max_cores) + "], got " +
                                  std::to_string(s.knobs.cores));
    }
    if (HasFreq(space) && !(s.knobs.freq_khz > 0)) {
      return InvalidArgumentError(std::string(what) + ": sample freq_khz must be > 0, got " +
                                  std::to_string(s.knobs.freq_khz));
    }
    if (!std::isfinite(s.latency_ms) || s.latency_ms <= 0) {
      return InvalidArgumentError(std::string(what) + ": sample latency_ms must be finite and > 0, got " +
                                  std::to_string(s.latency_ms));
    }
    distinct.insert({s.knobs.cores, s.knobs.freq_khz});
  }
  if (distinct.size() < needed) {
    return InvalidArgumentError(std::string(what) + ": needs at least " + std::to_string(needed) +
                                " distinct operating points, got " +
                                std::to_string(distinct.size()));
  }
  return Status::Ok();
}

}  // namespace

double VoltAt(const KnobSpace& space, int freq_khz) {
  if (space.volt.size() != space.freq_khz.size()) return 1.0;
  for (size_t i = 0; i < space.freq_khz.size(); ++i) {
    if (space.freq_khz[i] == freq_khz) return space.volt[i];
  }
  return 1.0;
}

std::vector<Knobs> TrainingPlan(const KnobSpace& space, int core_points, int freq_points) {
  std::vector<int> cores;
  const int n = std::max(1, space.max_cores);
  const int cp = std::max(1, std::min(core_points, n));
  // Geometric spacing from n/16 (at least 1) to n: the 1/c term needs small counts, but a
  // single core on a 60-core part runs a frame 50x slower than the useful points (Xeon Phi:
  // 0.017 fps), so the plan starts at n/16.
  const double lo = std::max(1.0, std::round(n / 16.0));
  for (int i = 0; i < cp; ++i) {
    const double t = cp == 1 ? 1.0 : static_cast<double>(i) / (cp - 1);
    int c = static_cast<int>(std::lround(lo * std::pow(n / lo, t)));
    if (!cores.empty()) c = std::max(c, cores.back() + 1);
    cores.push_back(std::min(c, n - (cp - 1 - i)));
  }
  std::vector<int> freqs;
  const int levels = static_cast<int>(space.freq_khz.size());
  if (levels == 0) {
    freqs.push_back(0);
  } else {
    const int fp = std::max(1, std::min(freq_points, levels));
    for (int i = 0; i < fp; ++i) {
      const int idx = fp == 1 ? levels - 1 : static_cast<int>(std::lround(double(i) * (levels - 1) / (fp - 1)));
      freqs.push_back(space.freq_khz[idx]);
    }
  }
  std::vector<Knobs> plan;
  for (int f : freqs)
    for (int c : cores) plan.push_back({.cores = c, .freq_khz = f});
  return plan;
}

Result<PerformanceModel> PerformanceModel::Fit(std::span<const TrainingSample> samples,
                                               const KnobSpace& space) {
  const bool f_knob = HasFreq(space);
  // A part with 2 cores and no frequency knob offers only 2 core counts: the contention term
  // a3 c then goes (t = a0 + a2 / c), which is all 2 points can pin down.
  const bool c_term = f_knob || space.max_cores >= 3;
  const int cols = f_knob ? 4 : (c_term ? 3 : 2);
  PARVIS_RETURN_IF_ERROR(CheckSamples(samples, space, cols, "PerformanceModel::Fit"));
  PerformanceModel m;
  // Alike capacities are a scale that a2 absorbs: the model stays the plain one (same digits).
  const std::vector<double>& cap = space.core_capacity;
  if (std::any_of(cap.begin(), cap.end(), [&](double v) { return v != cap.front(); })) {
    double sum = 0;
    for (double v : cap) m.effective_cores_.push_back(sum += v);
  }
  Eigen::MatrixXd x(samples.size(), cols);
  Eigen::VectorXd y(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    const double c = samples[i].knobs.cores;
    const double s = m.EffectiveCores(c);
    if (f_knob) {
      const double f = Ghz(samples[i].knobs);
      x.row(i) << 1.0, 1.0 / f, 1.0 / (f * s), c;
    } else if (c_term) {
      x.row(i) << 1.0, 1.0 / s, c;
    } else {
      x.row(i) << 1.0, 1.0 / s;
    }
    y(i) = samples[i].latency_ms;
  }
  auto theta = Solve(x, y, "PerformanceModel::Fit");
  if (!theta.ok()) return theta.status();
  m.has_freq_ = f_knob;
  if (f_knob) {
    m.a_ = {(*theta)(0), (*theta)(1), (*theta)(2), (*theta)(3)};
  } else {
    m.a_ = {(*theta)(0), 0.0, (*theta)(1), c_term ? (*theta)(2) : 0.0};
  }
  return m;
}

double PerformanceModel::EffectiveCores(double cores) const {
  const size_t n = effective_cores_.size();
  if (n == 0 || !(cores >= 1)) return cores;
  if (cores >= static_cast<double>(n)) return effective_cores_.back();
  const size_t lo = static_cast<size_t>(cores);  // whole cores, 1..n-1
  const double frac = cores - static_cast<double>(lo);
  return effective_cores_[lo - 1] + frac * (effective_cores_[lo] - effective_cores_[lo - 1]);
}

double PerformanceModel::LatencyMs(const Knobs& k) const {
  const double c = k.cores;
  const double s = EffectiveCores(c);
  if (!has_freq_) return a_[0] + a_[2] / s + a_[3] * c;
  const double f = Ghz(k);
  return a_[0] + a_[1] / f + a_[2] / (f * s) + a_[3] * c;
}

double PerformanceModel::Fps(const Knobs& k) const {
  const double t = LatencyMs(k);
  return t > 0 ? 1000.0 / t : 0.0;
}

Result<PowerModel> PowerModel::Fit(std::span<const TrainingSample> samples,
                                   const KnobSpace& space) {
  const bool f_knob = HasFreq(space);
  // Unknown voltages (cpufreq does not give them; VoltAt says 1) or one voltage for every
  // sample make the b1 v column a copy of b0's: the model is then i = b0 + b2 v f c.
  const bool v_term =
      f_knob && std::any_of(samples.begin(), samples.end(), [&](const TrainingSample& t) {
        return t.volt != samples.front().volt;
      });
  const int cols = v_term ? 3 : 2;
  PARVIS_RETURN_IF_ERROR(CheckSamples(samples, space, cols, "PowerModel::Fit"));
  Eigen::MatrixXd x(samples.size(), cols);
  Eigen::VectorXd y(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    const TrainingSample& s = samples[i];
    if (!s.power_w || !std::isfinite(*s.power_w) || *s.power_w < 0) {
      return InvalidArgumentError("PowerModel::Fit: every sample needs a finite power_w >= 0 "
                                  "(sample " + std::to_string(i) + " has " +
                                  (s.power_w ? std::to_string(*s.power_w) : "none") + ")");
    }
    const double v = f_knob ? s.volt : 1.0;
    if (!(v > 0)) return InvalidArgumentError("PowerModel::Fit: volt must be > 0");
    const double c = s.knobs.cores;
    if (v_term) {
      x.row(i) << 1.0, v, v * Ghz(s.knobs) * c;
    } else if (f_knob) {
      x.row(i) << 1.0, v * Ghz(s.knobs) * c;
    } else {
      x.row(i) << 1.0, c;
    }
    y(i) = *s.power_w / v;  // the sensor gives power; the model is of current
  }
  auto theta = Solve(x, y, "PowerModel::Fit");
  if (!theta.ok()) return theta.status();
  PowerModel m;
  m.has_freq_ = f_knob;
  m.b_ = v_term ? std::array<double, 3>{(*theta)(0), (*theta)(1), (*theta)(2)}
                : std::array<double, 3>{(*theta)(0), 0.0, (*theta)(1)};
  return m;
}

double PowerModel::PowerW(const Knobs& k, double volt) const {
  const double c = k.cores;
  if (!has_freq_) return b_[0] + b_[2] * c;
  const double v = volt;
  return v * (b_[0] + b_[1] * v + b_[2] * v * Ghz(k) * c);
}

std::pair<double, double> ResidualCorrection::Coordinates(const Knobs& k) const {
  const double x = space_.max_cores > 1
                       ? std::log(static_cast<double>(k.cores)) / std::log(double(space_.max_cores))
                       : 0.0;
  double y = 0;
  if (space_.freq_khz.size() > 1) {
    y = double(k.freq_khz - space_.freq_khz.front()) /
        double(space_.freq_khz.back() - space_.freq_khz.front());
  }
  return {x, y};
}

void ResidualCorrection::Set(const Knobs& k, double latency_ratio,
                             std::optional<double> power_ratio, int frames,
                             double fps_tolerance, double fps_factor) {
  if (!(std::isfinite(latency_ratio) && latency_ratio > 0)) return;
  if (!(std::isfinite(fps_tolerance) && fps_tolerance > 0)) fps_tolerance = 0;
  if (!(std::isfinite(fps_factor) && fps_factor > 0)) fps_factor = 1;
  if (power_ratio && !(std::isfinite(*power_ratio) && *power_ratio > 0)) power_ratio.reset();
  auto it = std::find_if(points_.begin(), points_.end(),
                         [&](const Point& p) { return p.knobs == k; });
  const bool added = it == points_.end();
  if (added) it = points_.insert(points_.end(), Point{k});
  std::tie(it->x, it->y) = Coordinates(k);
  it->log_latency = std::log(latency_ratio);
  it->log_power = power_ratio ? std::optional<double>(std::log(*power_ratio)) : std::nullopt;
  it->weight = std::max(1, frames);
  it->fps_tolerance = fps_tolerance;
  it->fps_factor = fps_factor;
  if (added && grid_cores_.empty()) {
    // A new point without a grid changes nothing else: its residual is its ratio and the bounds
    // take it in (the power bound may stay looser than a full Refresh's, which is still a bound).
    // So setting n points costs O(n), not O(n^2); SetGrid afterwards refreshes everything once.
    it->res_latency = it->log_latency;
    it->res_power = it->log_power;
    const double factor = (1 + fps_tolerance) * fps_factor;
    factor_max_ = std::max(factor_max_, factor);
    any_factor_ = any_factor_ || factor != 1;
    lat_log_lo_ = points_.size() == 1 ? it->log_latency : std::min(lat_log_lo_, it->log_latency);
    if (it->log_power) pow_log_lo_ = std::min(pow_log_lo_, *it->log_power);
    return;
  }
  Refresh();
}

void ResidualCorrection::SetGrid(std::vector<int> cores, std::vector<int> freq_khz) {
  std::sort(cores.begin(), cores.end());
  cores.erase(std::unique(cores.begin(), cores.end()), cores.end());
  std::sort(freq_khz.begin(), freq_khz.end());
  freq_khz.erase(std::unique(freq_khz.begin(), freq_khz.end()), freq_khz.end());
  grid_cores_ = std::move(cores);
  grid_freq_khz_ = std::move(freq_khz);
  Refresh();
}

void ResidualCorrection::Refresh() {
  factor_max_ = 1, any_factor_ = false;
  for (const Point& p : points_) {
    const double factor = (1 + p.fps_tolerance) * p.fps_factor;
    factor_max_ = std::max(factor_max_, factor);
    any_factor_ = any_factor_ || factor != 1;
  }
  const size_t nc = grid_cores_.size(), nf = grid_freq_khz_.size();
  node_.assign(nc * nf, -1);
  for (size_t n = 0; n < points_.size(); ++n) {
    const auto ci = std::find(grid_cores_.begin(), grid_cores_.end(), points_[n].knobs.cores);
    const auto fi =
        std::find(grid_freq_khz_.begin(), grid_freq_khz_.end(), points_[n].knobs.freq_khz);
    if (ci == grid_cores_.end() || fi == grid_freq_khz_.end()) continue;
    node_[(ci - grid_cores_.begin()) * nf + (fi - grid_freq_khz_.begin())] = static_cast<int>(n);
  }
  const bool complete = !node_.empty() && std::none_of(node_.begin(), node_.end(),
                                                       [](int n) { return n < 0; });
  base_latency_ = complete;
  base_power_ = complete && std::all_of(node_.begin(), node_.end(), [&](int n) {
                  return points_[n].log_power.has_value();
                });
  // Bounds: the surface lies between its smallest and largest node, a Shepard mean between
  // the smallest and largest residual; the sum of the two lower ends bounds every factor.
  double base_lo[2] = {0, 0}, res_lo[2] = {0, 0};
  bool any_base[2] = {false, false}, any_res[2] = {false, false};
  for (Point& p : points_) {
    p.res_latency = p.log_latency - Base(p.knobs, false);
    p.res_power.reset();
    if (p.log_power) p.res_power = *p.log_power - Base(p.knobs, true);
    const std::optional<double> res[2] = {p.res_latency, p.res_power};
    for (int q = 0; q < 2; ++q) {
      if (!res[q]) continue;
      res_lo[q] = any_res[q] ? std::min(res_lo[q], *res[q]) : *res[q], any_res[q] = true;
    }
  }
  for (int n : node_) {
    if (n < 0) continue;
    const std::optional<double> v[2] = {points_[n].log_latency, points_[n].log_power};
    for (int q = 0; q < 2; ++q) {
      if (!v[q]) continue;
      base_lo[q] = any_base[q] ? std::min(base_lo[q], *v[q]) : *v[q], any_base[q] = true;
    }
  }
  lat_log_lo_ = (base_latency_ ? base_lo[0] : 0.0) + res_lo[0];
  pow_log_lo_ = (base_power_ ? base_lo[1] : 0.0) + res_lo[1];
}

double ResidualCorrection::Base(const Knobs& k, bool power) const {
  if (power ? !base_power_ : !base_latency_) return 0.0;
  // Bracketing nodes and the position between them along one axis (clamped at the ends).
  auto bracket = [](const std::vector<int>& axis, int value) {
    if (axis.size() == 1 || value <= axis.front()) return std::tuple<size_t, size_t, double>{0, 0, 0};
    if (value >= axis.back()) {
      return std::tuple<size_t, size_t, double>{axis.size() - 1, axis.size() - 1, 0};
    }
    const size_t hi = std::upper_bound(axis.begin(), axis.end(), value) - axis.begin();
    const double t = double(value - axis[hi - 1]) / double(axis[hi] - axis[hi - 1]);
    return std::tuple<size_t, size_t, double>{hi - 1, hi, t};
  };
  const auto [c0, c1, t] = bracket(grid_cores_, k.cores);
  const auto [f0, f1, u] = bracket(grid_freq_khz_, k.freq_khz);
  const size_t nf = grid_freq_khz_.size();
  auto node = [&](size_t i, size_t j) {
    const Point& p = points_[node_[i * nf + j]];
    return power ? *p.log_power : p.log_latency;
  };
  return (1 - t) * ((1 - u) * node(c0, f0) + u * node(c0, f1)) +
         t * ((1 - u) * node(c1, f0) + u * node(c1, f1));
}

double ResidualCorrection::FpsToleranceFactor(const Knobs& k) const {
  if (!any_factor_) return 1;  // the common case: no point has one
  for (const Point& p : points_) {
    if (p.knobs == k) return (1 + p.fps_tolerance) * p.fps_factor;
  }
  return 1;
}

double ResidualCorrection::Interpolate(const Knobs& k, bool power) const {
  const auto [x, y] = Coordinates(k);
  double sum_w = 0, sum = 0;
  for (const Point& p : points_) {
    if (power && !p.log_power) continue;
    if (p.knobs == k) return std::exp(power ? *p.log_power : p.log_latency);
    const double value = power ? *p.res_power : p.res_latency;
    const double d2 = (x - p.x) * (x - p.x) + (y - p.y) * (y - p.y);
    // Two knob settings can share coordinates only if equal; guard anyway.
    const double w = p.weight / std::max(d2 * d2, 1e-24);
    sum_w += w;
    sum += w * value;
  }
  return std::exp(Base(k, power) + (sum_w > 0 ? sum / sum_w : 0.0));
}

double ResidualCorrection::LatencyFactorMin() const { return std::exp(lat_log_lo_); }
double ResidualCorrection::PowerFactorMin() const { return std::exp(pow_log_lo_); }

double ResidualCorrection::LatencyFactor(const Knobs& k) const { return Interpolate(k, false); }
double ResidualCorrection::PowerFactor(const Knobs& k) const { return Interpolate(k, true); }

namespace {

Status CheckOptimizeArgs(const KnobSpace& space, const Constraint& cons, const char* fn) {
  if (space.max_cores < 1) {
    return InvalidArgumentError(std::string(fn) + ": max_cores must be >= 1, got " +
                                std::to_string(space.max_cores));
  }
  if (!std::isfinite(cons.target_fps) || cons.target_fps <= 0) {
    return InvalidArgumentError(std::string(fn) + ": target_fps must be finite and > 0, got " +
                                std::to_string(cons.target_fps));
  }
  if (cons.power_cap_w && !(*cons.power_cap_w > 0)) {
    return InvalidArgumentError(std::string(fn) + ": power_cap_w must be > 0, got " +
                                std::to_string(*cons.power_cap_w));
  }
  return Status::Ok();
}

struct Eval {
  double fps, cost;
  std::optional<double> power;
  double tolerance = 1;  // the correction's fps tolerance factor at the point
};

Eval Evaluate(const KnobSpace& space, const PerformanceModel& perf, const PowerModel* power,
              const ResidualCorrection* corr, const Knobs& k) {
  const double v = VoltAt(space, k.freq_khz);
  Eval e{perf.Fps(k), 0, std::nullopt};
  if (corr != nullptr) e.fps /= corr->LatencyFactor(k), e.tolerance = corr->FpsToleranceFactor(k);
  if (power != nullptr) {
    e.power = power->PowerW(k, v) * (corr != nullptr ? corr->PowerFactor(k) : 1.0);
    e.cost = *e.power;
  } else {
    const double f = space.freq_khz.empty() ? 1.0 : k.freq_khz / 1e6;
    e.cost = k.cores * f * v * v;  // dynamic-power proxy where no sensor exists
  }
  return e;
}

bool Feasible(const Eval& e, const Constraint& c) {
  return e.fps * e.tolerance >= c.target_fps && (!c.power_cap_w || !e.power || *e.power <= *c.power_cap_w);
}

std::vector<int> FreqLevels(const KnobSpace& s) {
  return s.freq_khz.empty() ? std::vector<int>{0} : s.freq_khz;
}

}  // namespace

Result<Choice> OptimizeExact(const KnobSpace& space, const PerformanceModel& perf,
                             const PowerModel* power, const Constraint& cons,
                             const ResidualCorrection* corr) {
  PARVIS_RETURN_IF_ERROR(CheckOptimizeArgs(space, cons, "OptimizeExact"));
  // Interpolating a correction costs O(measured points) per grid point (Xeon Phi: 600 points x
  // up to ~100 measured ones made one adaptation about 400 us), so the plain prediction is
  // bounded with the smallest factors first: a point that cannot reach the target, or cannot
  // beat the best cost so far, is never interpolated. The bounds only skip points the full
  // evaluation would reject, so the choice is the same. (The 1e-9 slack covers the rounding of
  // exp(mean of logs) against exp(min of logs).)
  const double lat_lo =
      corr != nullptr ? corr->LatencyFactorMin() / corr->FpsToleranceFactorMax() * (1 - 1e-9) : 1.0;
  const double pow_lo = corr != nullptr ? corr->PowerFactorMin() * (1 - 1e-9) : 1.0;
  std::optional<Choice> best;
  double best_cost = 0;
  for (int f : FreqLevels(space)) {
    for (int c = 1; c <= space.max_cores; ++c) {
      const Knobs k{.cores = c, .freq_khz = f};
      if (corr != nullptr) {
        const Eval plain = Evaluate(space, perf, power, nullptr, k);
        if (plain.fps / lat_lo < cons.target_fps) continue;
        if (best && plain.cost * (power != nullptr ? pow_lo : 1.0) >= best_cost) continue;
      }
      const Eval e = Evaluate(space, perf, power, corr, k);
      // Strict comparisons keep the first of equals: fewer cores, then lower frequency
      // (frequencies ascend in the outer loop, so a later equal-cost point never wins).
      if (Feasible(e, cons) && (!best || e.cost < best_cost)) {
        best = Choice{k, e.fps, e.power, true};
        best_cost = e.cost;
      }
    }
  }
  if (best) return *best;
  // Nothing feasible: the fastest point (ties: lower cost).
  std::optional<Choice> fastest;
  double fastest_cost = 0;
  for (int f : FreqLevels(space)) {
    for (int c = 1; c <= space.max_cores; ++c) {
      const Knobs k{.cores = c, .freq_khz = f};
      const Eval e = Evaluate(space, perf, power, corr, k);
      if (!fastest || e.fps > fastest->fps || (e.fps == fastest->fps && e.cost < fastest_cost)) {
        fastest = Choice{k, e.fps, e.power, false};
        fastest_cost = e.cost;
      }
    }
  }
  return *fastest;
}

Result<Choice> OptimizeGradient(const KnobSpace& space, const PerformanceModel& perf,
                                const PowerModel* power, const Constraint& cons,
                                const ResidualCorrection* corr) {
  PARVIS_RETURN_IF_ERROR(CheckOptimizeArgs(space, cons, "OptimizeGradient"));
  const std::vector<int> levels = FreqLevels(space);
  const bool f_knob = !space.freq_khz.empty();
  const double f_lo = f_knob ? levels.front() / 1e6 : 1.0, f_hi = f_knob ? levels.back() / 1e6 : 1.0;
  // The model over continuous (f, c); without a frequency knob a1 is 0 and f is 1.
  const std::array<double, 4>& a = perf.coefficients();
  auto fps_at = [&](double f, double c) {
    const double t = a[0] + a[1] / f + a[2] / (f * perf.EffectiveCores(c)) + a[3] * c;
    return t > 0 ? 1000.0 / t : 0.0;
  };
  // Normalised coordinates u, w in [0, 1] for f and c so one step size fits both.
  auto f_of = [&](double u) { return f_lo + u * (f_hi - f_lo); };
  auto c_of = [&](double w) { return 1.0 + w * (space.max_cores - 1); };
  double u = 0, w = 0, alpha = 1.0;
  const double h = 1e-4;
  for (int iter = 0; iter < 200 && alpha > 1e-4; ++iter) {
    const double p0 = fps_at(f_of(u), c_of(w));
    if (p0 >= cons.target_fps) break;
    const double du = f_knob ? (fps_at(f_of(std::min(1.0, u + h)), c_of(w)) - p0) / h : 0.0;
    const double dw = (fps_at(f_of(u), c_of(std::min(1.0, w + h))) - p0) / h;
    const double norm = std::hypot(du, dw);
    if (!(norm > 0)) break;
    double nu = std::clamp(u + alpha * du / norm, 0.0, 1.0);
    double nw = std::clamp(w + alpha * dw / norm, 0.0, 1.0);
    // Halve the step while it overshoots the target (lines 5-9 of Algorithm 2).
    while (alpha > 1e-4 && fps_at(f_of(nu), c_of(nw)) > cons.target_fps * 1.02) {
      alpha *= 0.5;
      nu = std::clamp(u + alpha * du / norm, 0.0, 1.0);
      nw = std::clamp(w + alpha * dw / norm, 0.0, 1.0);
    }
    if (nu == u && nw == w) break;
    u = nu, w = nw;
  }
  // Snap: the cheapest feasible grid point next to the continuous optimum.
  const double f_star = f_of(u), c_star = c_of(w);
  std::optional<Choice> best;
  double best_cost = 0;
  for (int f : levels) {
    if (f_knob && std::fabs(f / 1e6 - f_star) > (f_hi - f_lo) / std::max<size_t>(1, levels.size() - 1) * 2.01) {
      continue;
    }
    for (int c = std::max(1, static_cast<int>(c_star) - 2);
         c <= std::min(space.max_cores, static_cast<int>(std::ceil(c_star)) + 2); ++c) {
      const Knobs k{.cores = c, .freq_khz = f};
      const Eval e = Evaluate(space, perf, power, corr, k);
      if (Feasible(e, cons) && (!best || e.cost < best_cost)) {
        best = Choice{k, e.fps, e.power, true};
        best_cost = e.cost;
      }
    }
  }
  if (best) return *best;
  return OptimizeExact(space, perf, power, cons, corr);  // nothing near: fall back to the grid
}

Result<int> ManagerCoresNeeded(int cores, const std::vector<int>& freq_khz) {
  if (cores < 1) {
    return InvalidArgumentError("ManagerCoresNeeded: cores must be >= 1, got " +
                                std::to_string(cores));
  }
  // The fit's rank depends only on the operating points, so any positive latencies do.
  for (int c = cores; c < cores + 8; ++c) {
    KnobSpace space{.max_cores = c, .freq_khz = freq_khz};
    std::vector<TrainingSample> samples;
    for (const Knobs& k : TrainingPlan(space)) {
      samples.push_back({k, 1.0, 1.0 + k.cores + 1.0 / k.cores, std::nullopt});
    }
    if (PerformanceModel::Fit(samples, space).ok()) return c;
  }
  return InvalidArgumentError("ManagerCoresNeeded: no core count from " + std::to_string(cores) +
                              " to " + std::to_string(cores + 7) +
                              " gives the manager a plan it can fit");
}

bool ManagerCanFitPower(const KnobSpace& space) {
  std::vector<TrainingSample> samples;
  for (const Knobs& k : TrainingPlan(space)) {
    samples.push_back({k, VoltAt(space, k.freq_khz), 1.0, 1.0 + k.cores});
  }
  return PowerModel::Fit(samples, space).ok();
}

}  // namespace parvis::rtm
