// The run-time manager: learns latency and power models of the running workload from a short
// training plan, then picks, for every frame, the cores and frequency that meet the target
// frame rate at the lowest predicted power; re-learns when the workload changes.
//
//   parvis::rtm::Manager rtm(workload.Space(), {});
//   PARVIS_RETURN_IF_ERROR(rtm.SetConstraint({.target_fps = 0.3}));
//   for (;;) {
//     const parvis::rtm::Knobs k = rtm.NextKnobs();       // apply k to the executor/cpufreq
//     auto m = workload.RunFrame(k);
//     if (!m.ok()) return m.status();
//     rtm.Observe(k, *m);
//   }
//
// Decide -> apply -> observe: the caller applies NextKnobs() before the frame and reports what
// the frame measured with the knobs it ran. The first frame after a knob change is not used to
// judge the models (a change being applied disturbs it: caches, frequency ramps). Without a
// power sensor (no power_w/energy_j in the measurements) only the latency model is learned and
// power is reported as unavailable, never invented.
//
// Thread-safety: none by design: one owner calls it from the frame loop.
#pragma once

#include <array>
#include <optional>
#include <utility>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/runtime/model.h"
#include "parvis/runtime/platform.h"

namespace parvis::rtm {

struct ManagerOptions {
  int core_train_points = 4;  // the paper's 4 core counts x 3 frequencies
  int freq_train_points = 3;
  bool use_gradient = false;  // Algorithm 2 instead of the exact grid search
  // Re-learning: the models are judged wrong when |measured - predicted| / predicted latency
  // exceeds relearn_error on relearn_frames consecutive steady frames.
  double relearn_error = 0.25;
  int relearn_frames = 8;
  // Hysteresis: after a target change, keep the current point if it still meets the target and
  // its predicted power is within this fraction of the new optimum's, so close targets do not
  // make it flap between equivalent points. The band is narrow because, with the local
  // corrections, the predictions at measured points are their measured means.
  double hysteresis = 0.01;
  // Online refinement: every steady frame at a chosen point joins the regression (one sample
  // per point: the running mean of its frames) and the models are refitted, so they sharpen
  // where the workload actually runs; the point is re-chosen when its measured frame rate falls
  // short of the target.
  bool refine_online = true;
  // Local corrections (ResidualCorrection in model.h) of the models at every measured point,
  // used by the optimiser; with refine_online, every refinement also re-optimises so the
  // manager moves to a cheaper point the sharper predictions reveal (hysteresis applies).
  bool local_correction = true;
  // Noise-aware "meets the target": a measured point (the one being run or any other) whose
  // mean frame rate is short of the target by less than fps_tolerance_z standard errors of
  // that mean (the frame-to-frame spread pooled over every measured point, over sqrt(frames))
  // still counts as meeting it, so the true optimum, often within a fraction of a percent of
  // the target, is neither abandoned on a run of slow frames nor passed over once left.
  // 0: a mean below the target is short at once.
  double fps_tolerance_z = 2.0;
  // Probes: the models are smooth, the platform need not be, and a training point is one
  // noisy frame; so once a choice has run settle_frames steady frames, the manager may run,
  // for probe_frames steady frames, the unmeasured point that could beat it within one
  // standard deviation of the frame noise (fps and power, pooled over what it has measured),
  // then choose again with what the probe measured. At most probes_per_target per target.
  int probes_per_target = 1;
  int settle_frames = 3;
  int probe_frames = 4;
  // A point's means are over its last window_frames steady frames, so they follow a workload
  // that drifts by less than the re-learning threshold (relearn_error), and the noise allowance
  // above never falls below z sigma / sqrt(window_frames).
  int window_frames = 32;
  // Deadline mode. 0: the mean mode above (a point meets the target when its predicted mean
  // frame rate does). Q in [0.5, 0.999]: a point meets the target when its predicted Q-quantile
  // frame latency is at most 1 / target, i.e. at most a share 1 - Q of its frames is late. The
  // quantile is the predicted mean latency times 1 + q, q the Q-quantile of the relative
  // residuals (measured / predicted - 1) of the latency model: those of the point itself once
  // it has run kMinPointResidualFrames (manager.cc) steady frames in its window, else those of
  // every steady frame the manager has measured (its last kPooledResidualFrames); each learning
  // seeds those with its training frames' residuals against the new fit, so the first choice
  // already carries a margin. Probes must meet the same rule (no one-sigma optimism). The
  // fps_tolerance_z allowance does not apply in this mode. Re-learning starts the residuals
  // afresh.
  double deadline_quantile = 0;
};

struct ManagerStats {
  int train_frames = 0;     // frames spent in the training plan(s), all learnings
  int learnings = 0;        // model fits (1 + re-learnings)
  double learn_us = 0;      // duration of the last learning: the fits and their corrections
  double adapt_us = 0;      // duration of the last optimisation
  double adapt_us_max = 0;
  double adapt_us_total = 0;
  // Every optimisation's duration, the first 4096: a median is robust where a mean is not
  // (one preempted call on a loaded machine costs milliseconds).
  std::vector<double> adapt_us_history;
  int adaptations = 0;
  int probes = 0;  // unmeasured points tried (ManagerOptions::probes_per_target)
  // The settling estimate of the last refit, ms, for a change of both knobs (from its own
  // differences once it has 4, else from every kind's); 0 while not significant.
  double settle_ms = 0;
  bool has_power_model = false;
};

// InvalidArgument naming the field, its range and the value for options out of range:
// core/freq_train_points [1, 64], relearn_error (0, 10], relearn_frames, settle_frames,
// probe_frames, window_frames [1, 1e6] (settle_frames from 0), hysteresis [0, 1],
// fps_tolerance_z [0, 10], probes_per_target [0, 1000], deadline_quantile 0 or [0.5, 0.999].
// Policy::Create (policy.h) runs it.
PARVIS_API Status CheckManagerOptions(const ManagerOptions& options);

class PARVIS_API Manager {
 public:
  // Fails later (in SetConstraint) on an empty space. Options should pass CheckManagerOptions
  // (Policy::Create refuses those that do not); here, out-of-range counts are raised to their
  // minimum (1 point, 1 frame) so a Manager is always usable.
  Manager(KnobSpace space, ManagerOptions options = {});

  // Sets or changes the target (fps > 0) and optional power cap (W > 0); re-optimises.
  Status SetConstraint(const Constraint& constraint);
  // Knobs for the next frame: the training plan first, then the chosen point.
  Knobs NextKnobs() const;
  // What the frame run with `ran` measured. Fails (InvalidArgument) on a non-finite or
  // non-positive latency; a failed fit keeps the manager training (it says why).
  Status Observe(const Knobs& ran, const FrameMeasurement& m);

  bool training() const { return training_; }
  const std::optional<PerformanceModel>& performance_model() const { return perf_; }
  const std::optional<PowerModel>& power_model() const { return power_; }
  // The local corrections the optimiser applies on top of the models (empty when disabled).
  const ResidualCorrection& correction() const { return corr_; }
  const std::optional<Choice>& choice() const { return choice_; }
  const ManagerStats& stats() const { return stats_; }
  // Deadline mode: the pooled q (the Q-quantile of the relative latency residuals of every
  // steady frame in the pooled window); 0 in mean mode or before any residual.
  double pooled_deadline_margin() const { return pooled_margin_; }
  const KnobSpace& space() const { return space_; }

 private:
  void StartTraining();
  void WarmFits() const;
  Status Learn();
  Status Adapt();

  KnobSpace space_;
  ManagerOptions opt_;
  std::optional<Constraint> constraint_;
  std::vector<Knobs> plan_;
  size_t plan_index_ = 0;
  std::vector<TrainingSample> samples_;
  // Settling. The training frames are each the first at their point, so each carries what the
  // change into it cost (migration, cache warm-up, a frequency ramp). The manager learns that
  // cost from its own changes after training and takes it off the training frames before
  // fitting (SettledSamples), so a platform with settling costs does not look slower at the
  // training points than it runs. sample_change_: the kind of change into each training frame
  // (ChangeKind in manager.cc; -1 none or unknown).
  std::vector<int> sample_change_;
  struct PendingSettle {
    Knobs knobs;
    int kind = -1;
    double first_ms = 0;
    double steady_sum_ms = 0;
    int steady_frames = 0;
  };
  std::optional<PendingSettle> pending_settle_;
  // Per kind: (first frame - steady mean in ms, the same over the steady mean).
  std::array<std::vector<std::pair<double, double>>, 3> settle_ms_;
  std::array<size_t, 3> settle_next_{};
  void ObserveSettling(const Knobs& ran, bool steady, int change, double latency_ms);
  double SettleMs(int kind) const;  // 0 until the estimate is significant
  // both_ms (optional): the estimate for a change of both knobs (ManagerStats::settle_ms).
  std::vector<TrainingSample> SettledSamples(double* both_ms = nullptr) const;
  // Observed steady frames after training, per operating point: the last window_frames of
  // them (a ring), for its means and spread.
  struct PointSums {
    Knobs knobs;
    std::vector<double> latency_ms, power_w;  // power_w NaN where a frame had none
    size_t next = 0;
    void Add(double latency, std::optional<double> power, int window);
    int frames() const { return static_cast<int>(latency_ms.size()); }
    double MeanLatencyMs() const;
    std::optional<double> MeanPowerW() const;  // empty unless every frame had power
    // Sums of squared deviations over mean^2 (relative), for the pooled spread.
    double RelSsLatency() const;
    std::optional<double> RelSsPower() const;
  };
  std::vector<PointSums> observed_;
  // z x the pooled relative standard error of a mean of `frames` frames (0 until the pooled
  // spread rests on enough frames).
  double FpsTolerance(int frames) const;
  Status Refit();
  void Correct(std::span<const TrainingSample> points, std::span<const int> frames,
               std::span<const double> tolerance, std::span<const double> factors);
  double pooled_rel_var_ = 0;  // frame latency variance / mean^2, pooled over observed_
  int pooled_dof_ = 0;
  double pooled_power_rel_var_ = 0;
  // Deadline mode: the relative latency residuals of the last steady frames (a ring), and
  // their Q-quantile.
  std::vector<double> residuals_;
  size_t residual_next_ = 0;
  double pooled_margin_ = 0;
  bool deadline_mode() const { return opt_.deadline_quantile > 0; }
  void AddResidual(double residual);
  // The latency the optimiser predicts at a measured point (its window mean where the local
  // corrections apply), and, in deadline mode, its Q-quantile.
  double PredictedLatencyMs(const PointSums& p) const;
  double QuantileLatencyMs(const PointSums& p) const;
  // The frame rate the optimiser must predict: the target, raised by the pooled margin in
  // deadline mode (a measured point's own margin enters as its ResidualCorrection fps factor).
  double OptimiserTargetFps() const;
  int probes_left_ = 0, probe_frames_left_ = 0, settled_frames_ = 0;
  std::optional<Choice> ProbeCandidate() const;
  bool training_ = true;
  std::optional<PerformanceModel> perf_;
  std::optional<PowerModel> power_;
  ResidualCorrection corr_;
  std::optional<Choice> choice_;
  std::optional<Knobs> last_ran_;
  int bad_frames_ = 0;
  ManagerStats stats_;
};

}  // namespace parvis::rtm
