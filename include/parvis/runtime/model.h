// Learned latency and power models of one workload on one machine (Table III of the reference
// paper) and the optimiser that picks the cheapest operating point meeting a frame-rate target.
//
//   std::vector<parvis::rtm::Knobs> plan = parvis::rtm::TrainingPlan(space);   // 12 points
//   ... run one frame at each, collect TrainingSample{knobs, volt, latency_ms, power_w} ...
//   auto perf = parvis::rtm::PerformanceModel::Fit(samples, space);
//   auto power = parvis::rtm::PowerModel::Fit(samples, space);     // needs power_w everywhere
//   auto best = parvis::rtm::OptimizeExact(space, *perf, &*power, {.target_fps = 0.3});
//
// Units: frequency in GHz inside the models (knobs carry kHz), latency in ms, power in W.
// Thread-safety: the models are immutable values; the functions are pure.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/runtime/platform.h"

namespace parvis::rtm {

struct TrainingSample {
  Knobs knobs;
  double volt = 1.0;  // supply voltage at knobs.freq_khz (1 where unknown)
  double latency_ms = 0;
  std::optional<double> power_w;
};

// 4 core counts x 3 frequencies spread over the space (fewer where the space is smaller):
// core counts geometrically spaced from max_cores/16 (at least 1) to max_cores,
// frequencies the lowest, middle and highest levels. Without a frequency knob: cores only.
PARVIS_API std::vector<Knobs> TrainingPlan(const KnobSpace& space, int core_points = 4,
                                           int freq_points = 3);

// Voltage at a knob setting (KnobSpace::volt of that level; 1 where unknown).
PARVIS_API double VoltAt(const KnobSpace& space, int freq_khz);

// Latency t = a0 + a1 / f + a2 / (f s) + a3 c (f in GHz, t in ms), s the effective cores: c, or
// with KnobSpace::core_capacity the sum of the first c capacities (the parallel work spreads
// over what the cores can do; the contention term counts cores). Without a frequency knob the
// f terms collapse: t = a0 + a2 / s + a3 c; with, in addition, only 2 cores: t = a0 + a2 / s.
class PARVIS_API PerformanceModel {
 public:
  // Relative least squares over the samples (each residual divided by its measured latency).
  // Fails (InvalidArgument) with fewer distinct points than coefficients, non-finite or
  // non-positive latencies, a rank-deficient plan, or a core_capacity that breaks its rule
  // (platform.h).
  static Result<PerformanceModel> Fit(std::span<const TrainingSample> samples,
                                      const KnobSpace& space);
  double LatencyMs(const Knobs& k) const;
  double Fps(const Knobs& k) const;  // 1000 / LatencyMs, 0 where the model predicts <= 0
  const std::array<double, 4>& coefficients() const { return a_; }
  // s for a core count in [1, max_cores], linear between whole counts (OptimizeGradient's
  // continuous search); c itself where the cores are alike.
  double EffectiveCores(double cores) const;

 private:
  std::array<double, 4> a_{};
  bool has_freq_ = false;
  std::vector<double> effective_cores_;  // s for 1..max_cores cores; empty: alike
};

// Current i = b0 + b1 v + b2 v f c, power P = v i (the sensor's power is turned into current
// by i = P / v). Without a frequency knob (v, f fixed): i = b0 + b2 c. With unknown voltages
// (v = 1 everywhere, as from cpufreq) or one voltage for all samples: i = b0 + b2 v f c.
class PARVIS_API PowerModel {
 public:
  // Relative least squares of the current (each residual divided by its measured current).
  // Fails (InvalidArgument) unless every sample has a finite power_w >= 0, or with too few
  // distinct points.
  static Result<PowerModel> Fit(std::span<const TrainingSample> samples, const KnobSpace& space);
  double PowerW(const Knobs& k, double volt) const;
  const std::array<double, 3>& coefficients() const { return b_; }

 private:
  std::array<double, 3> b_{};
  bool has_freq_ = false;
};

// Local corrections learned on top of the regression models. The Table III models are global
// and smooth; a real platform is not (memory contention past some core count, cores of two
// kinds), so near the points where the manager has measured, the measurement knows better.
// Each measured point keeps the log ratio measured / predicted of its latency and power; a
// prediction elsewhere is multiplied by the inverse-distance-weighted mean of those ratios
// (Shepard interpolation, weight frames / d^4) in normalised coordinates (log cores / log max_cores,
// frequency scaled to [0, 1]): exact at measured points, the nearest ones dominating between
// them. Exponent 4 rather than the textbook 2 keeps a correction local to the point measured.
class PARVIS_API ResidualCorrection {
 public:
  ResidualCorrection() = default;
  explicit ResidualCorrection(const KnobSpace& space) : space_(space) {}
  void Clear() { points_.clear(), Refresh(); }
  // The training plan's grid (ascending core counts x ascending frequencies; a frequency of 0
  // where there is no knob). Once every node holds a ratio, the correction between the nodes
  // is their bilinear interpolation (linear in cores and in frequency), and the Shepard
  // interpolation above applies to the other points' residuals from that surface (0 at the
  // nodes), so a point measured off the grid corrects its neighbourhood and fades away from
  // it. Without a grid, or before it is complete, the Shepard interpolation of the ratios.
  void SetGrid(std::vector<int> cores, std::vector<int> freq_khz);
  // The measured/predicted ratios at `k` (replacing any earlier ones there). Ratios must be
  // finite and > 0; others are ignored. power_ratio empty: no power correction at k.
  // `frames`: how many frames the ratios average; a point's weight grows with it (the
  // variance of a mean of n noisy frames falls as 1/n), so a point the manager has run for
  // many frames outweighs a single training frame at a similar distance.
  // `fps_tolerance` (>= 0, relative): how far the measured frame rate at `k` may fall short of
  // a target and still count as meeting it, because the shortfall is within the measurement
  // noise of its mean (the manager sets z sigma / sqrt(frames)); applies at `k` only.
  // `fps_factor` (finite, > 0; others are taken as 1): a further factor on the frame rate that
  // counts at `k` only (the manager's deadline mode: (1 + pooled margin) / (1 + the point's own
  // margin), below 1 where k's own latency quantile is above the pooled one the target was
  // raised by, above 1 where it is below).
  void Set(const Knobs& k, double latency_ratio, std::optional<double> power_ratio,
           int frames = 1, double fps_tolerance = 0, double fps_factor = 1);
  double LatencyFactor(const Knobs& k) const;  // 1 with no points
  // (1 + the fps tolerance) x the fps factor set at `k` (1 elsewhere): the optimiser counts k as
  // meeting a target when corrected fps x this >= target.
  double FpsToleranceFactor(const Knobs& k) const;
  // An upper bound of FpsToleranceFactor anywhere (>= 1).
  double FpsToleranceFactorMax() const { return factor_max_; }
  double PowerFactor(const Knobs& k) const;    // 1 with no power points
  // Lower bounds of the factors anywhere (the smallest measured ratio; 1 with no points).
  double LatencyFactorMin() const;
  double PowerFactorMin() const;
  size_t size() const { return points_.size(); }

 private:
  struct Point {
    Knobs knobs;
    double x = 0, y = 0;
    double log_latency = 0;
    std::optional<double> log_power;
    double weight = 1;
    double fps_tolerance = 0;
    double fps_factor = 1;
    // Residuals from the grid surface (the log ratios themselves without one).
    double res_latency = 0;
    std::optional<double> res_power;
  };
  double Interpolate(const Knobs& k, bool power) const;
  std::pair<double, double> Coordinates(const Knobs& k) const;
  // The grid surface at k (0 without a complete grid).
  double Base(const Knobs& k, bool power) const;
  void Refresh();  // node lookup, residuals and bounds after any change
  KnobSpace space_;
  std::vector<Point> points_;
  double factor_max_ = 1;     // the largest (1 + fps_tolerance) x fps_factor, at least 1
  bool any_factor_ = false;   // some point's factor is not 1
  std::vector<int> grid_cores_, grid_freq_khz_;
  std::vector<int> node_;  // points_ index of node (i, j) at i * freqs + j, -1 if unset
  bool base_latency_ = false, base_power_ = false;
  double lat_log_lo_ = 0, pow_log_lo_ = 0;  // lower bounds of the log factors
};

struct Constraint {
  double target_fps = 0;                // the prediction must reach it
  std::optional<double> power_cap_w;    // and, where given, stay at or under this
};

struct Choice {
  Knobs knobs;
  double fps = 0;                 // predicted
  std::optional<double> power_w;  // predicted; empty without a power model
  bool feasible = false;          // false: nothing met the constraint, this is the fastest
};

// Exact search over the whole knob grid: the lowest predicted power meeting the constraint
// (ties: fewer cores, then lower frequency). Without a power model (no sensor) the cost is the
// dynamic-power proxy c f v^2 (c f where voltage is unknown). Nothing feasible: the fastest
// point (ties: lower cost). Fails on an empty space or a non-positive / non-finite target.
// `correction`, where given, multiplies the models' latency and power at every point.
PARVIS_API Result<Choice> OptimizeExact(const KnobSpace& space, const PerformanceModel& perf,
                                        const PowerModel* power, const Constraint& constraint,
                                        const ResidualCorrection* correction = nullptr);

// The paper's Algorithm 2 heuristic for comparison: gradient steps on (f, c) from the lowest
// point towards the target with a halving step size, then the nearest grid point that meets
// the target (or the fastest). Same contract as OptimizeExact; usually no better.
// `correction` applies to the grid points it snaps to, not to the continuous descent.
PARVIS_API Result<Choice> OptimizeGradient(const KnobSpace& space, const PerformanceModel& perf,
                                           const PowerModel* power, const Constraint& constraint,
                                           const ResidualCorrection* correction = nullptr);

// What the manager's models can be fitted from (their training plans over a space): the
// pieces `parvis run` and the pipeline module's Machine use to size the executor and to say what
// the manager will learn.
//
// The smallest core count >= `cores` whose training plan over `freq_khz` the latency model can be
// fitted from (PerformanceModel drops the terms a small plan cannot pin down, so only a 1-CPU
// machine without cpufreq needs a second, oversubscribing worker). InvalidArgument for
// cores < 1, or when no count up to cores + 7 works.
PARVIS_API Result<int> ManagerCoresNeeded(int cores, const std::vector<int>& freq_khz);

// Whether the power model can be fitted from the training plan over `space` (with cpufreq's
// unknown voltages it drops its b1 v term and still can). Where it cannot, Policy gives the
// manager the latency only and it minimises its dynamic-power proxy c f.
PARVIS_API bool ManagerCanFitPower(const KnobSpace& space);

}  // namespace parvis::rtm
