#include "parvis/runtime/policy.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "parvis/runtime/model.h"
#include "parvis/core/message_text.h"
#include "text_util.h"

namespace parvis::rtm {
namespace {

constexpr PolicyKind kAllKinds[] = {PolicyKind::kManager,     PolicyKind::kDvfsOnly,
                                    PolicyKind::kPerformance, PolicyKind::kPowersave,
                                    PolicyKind::kFixed,       PolicyKind::kOracle,
                                    PolicyKind::kDvfsIdeal};

// The cheapest true point meeting the target (the fastest if none does). Cost: the true power,
// or c f where the platform has no sensor.
Result<Knobs> OracleChoice(const KnobSpace& space, const std::vector<int>& levels,
                           const TruthFn& truth, double target) {
  std::optional<Knobs> best, fastest;
  double best_cost = 0, fastest_fps = -1;
  for (int f : levels) {
    for (int c = 1; c <= space.max_cores; ++c) {
      const Knobs k{c, f};
      auto t = truth(k);
      if (!t.ok()) return t.status();
      const double cost = t->power_w ? *t->power_w : c * (f > 0 ? f / 1e6 : 1.0);
      if (t->fps >= target && (!best || cost < best_cost)) best = k, best_cost = cost;
      if (t->fps > fastest_fps) fastest = k, fastest_fps = t->fps;
    }
  }
  return best ? *best : *fastest;
}

// All cores at the lowest level whose true frame rate meets the target (the highest if none
// does). Only the frequency moves, as under any DVFS governor, but chosen with hindsight.
Result<Knobs> DvfsIdealChoice(const KnobSpace& space, const std::vector<int>& levels,
                              const TruthFn& truth, double target) {
  for (int f : levels) {
    const Knobs k{space.max_cores, f};
    auto t = truth(k);
    if (!t.ok()) return t.status();
    if (t->fps >= target) return k;
  }
  return Knobs{space.max_cores, levels.back()};
}

}  // namespace

const char* PolicyKindName(PolicyKind kind) {
  switch (kind) {
    case PolicyKind::kManager: return "rtm";
    case PolicyKind::kDvfsOnly: return "dvfs-only";
    case PolicyKind::kPerformance: return "performance";
    case PolicyKind::kPowersave: return "powersave";
    case PolicyKind::kFixed: return "fixed";
    case PolicyKind::kOracle: return "oracle";
    case PolicyKind::kDvfsIdeal: return "dvfs-ideal";
  }
  return "?";
}

Result<PolicyKind> ParsePolicyKind(const std::string& name) {
  std::string known;
  for (PolicyKind k : kAllKinds) {
    if (name == PolicyKindName(k)) return k;
    known += std::string(known.empty() ? "" : ", ") + PolicyKindName(k);
  }
  return InvalidArgumentError("--policy: unknown policy \"" + name.substr(0, 64) + "\" (known: " +
                              known + ")");
}

Result<std::unique_ptr<Policy>> Policy::Create(const KnobSpace& space, PolicyOptions o) {
  if (space.max_cores < 1) {
    return InvalidArgumentError("policy: the space offers " + std::to_string(space.max_cores) +
                                " cores; it needs >= 1");
  }
  if (o.kind == PolicyKind::kManager) PARVIS_RETURN_IF_ERROR(CheckManagerOptions(o.manager));
  if (!std::isfinite(o.headroom_percent) || o.headroom_percent < 0 || o.headroom_percent > 100) {
    return InvalidArgumentError("--headroom must be in [0, 100] percent, got " +
                                NumText(o.headroom_percent));
  }
  if (o.power_cap_w) {
    if (!(std::isfinite(*o.power_cap_w) && *o.power_cap_w > 0)) {
      return InvalidArgumentError("--power-cap must be finite and > 0 W, got " +
                                  NumText(*o.power_cap_w));
    }
    if (o.kind != PolicyKind::kManager) {
      return InvalidArgumentError(std::string("--power-cap is a constraint of the manager; "
                                              "--policy ") +
                                  PolicyKindName(o.kind) + " does not use it");
    }
  }
  const bool fixed_given = o.fixed.cores != 0 || o.fixed.freq_khz != 0;
  if (fixed_given && o.kind != PolicyKind::kFixed) {
    return InvalidArgumentError(std::string("fixed knobs (--freq-mhz) are only for --policy "
                                            "fixed, not ") + PolicyKindName(o.kind));
  }
  if (o.kind == PolicyKind::kFixed) {
    if (o.fixed.cores < 0 || o.fixed.cores > space.max_cores) {
      return InvalidArgumentError("fixed cores must be in [0, " + std::to_string(space.max_cores) +
                                  "] (0 = all), got " + std::to_string(o.fixed.cores));
    }
    if (o.fixed.freq_khz != 0) {
      if (space.freq_khz.empty()) {
        return InvalidArgumentError("--freq-mhz needs a cpufreq frequency knob and this "
                                    "machine has none");
      }
      if (std::find(space.freq_khz.begin(), space.freq_khz.end(), o.fixed.freq_khz) ==
          space.freq_khz.end()) {
        std::string offered;
        for (int f : space.freq_khz) offered += " " + std::to_string(f / 1000);
        return InvalidArgumentError("--freq-mhz " + NumText(o.fixed.freq_khz / 1000.0) +
                                    " is not offered by cpufreq; offered (MHz):" + offered);
      }
    }
  }
  if ((o.kind == PolicyKind::kOracle || o.kind == PolicyKind::kDvfsIdeal) && !o.truth) {
    return InvalidArgumentError(std::string("policy: --policy ") + PolicyKindName(o.kind) +
                                " needs the platform's truth (a simulated platform)");
  }
  return std::unique_ptr<Policy>(new Policy(space, std::move(o)));
}

Policy::Policy(const KnobSpace& space, PolicyOptions options)
    : space_(space), options_(std::move(options)) {
  levels_ = space_.freq_khz.empty() ? std::vector<int>{0} : space_.freq_khz;
  dvfs_level_ = static_cast<int>(levels_.size()) - 1;  // ondemand starts fast
  if (options_.fixed.cores == 0) options_.fixed.cores = space_.max_cores;
  if (options_.fixed.freq_khz == 0) options_.fixed.freq_khz = levels_.back();
  oracle_ = {space_.max_cores, levels_.back()};
  if (options_.kind == PolicyKind::kManager) {
    manager_.emplace(space_, options_.manager);
    feed_power_ = ManagerCanFitPower(space_);
  }
}

Status Policy::SetTarget(double fps) {
  if (!(std::isfinite(fps) && fps > 0)) {
    return InvalidArgumentError("policy: the target must be finite and > 0 fps, got " +
                                NumText(fps));
  }
  target_fps_ = fps;
  if (manager_) {
    return manager_->SetConstraint({.target_fps = fps * (1 + options_.headroom_percent / 100),
                                    .power_cap_w = options_.power_cap_w});
  }
  if (options_.kind == PolicyKind::kOracle || options_.kind == PolicyKind::kDvfsIdeal) {
    auto it = oracle_cache_.find(fps);
    if (it == oracle_cache_.end()) {
      auto c = options_.kind == PolicyKind::kOracle
                   ? OracleChoice(space_, levels_, options_.truth, fps)
                   : DvfsIdealChoice(space_, levels_, options_.truth, fps);
      if (!c.ok()) return c.status();
      it = oracle_cache_.emplace(fps, *c).first;
    }
    oracle_ = it->second;
  }
  return Status::Ok();
}

Status Policy::RefreshTruth() {
  if (options_.kind != PolicyKind::kOracle && options_.kind != PolicyKind::kDvfsIdeal) {
    return Status::Ok();
  }
  oracle_cache_.clear();
  if (target_fps_ > 0) return SetTarget(target_fps_);
  return Status::Ok();
}

Knobs Policy::Next() const {
  switch (options_.kind) {
    case PolicyKind::kManager: return manager_->NextKnobs();
    case PolicyKind::kDvfsOnly: return {space_.max_cores, levels_[dvfs_level_]};
    case PolicyKind::kPerformance: return {space_.max_cores, levels_.back()};
    case PolicyKind::kPowersave: return {space_.max_cores, levels_.front()};
    case PolicyKind::kFixed: return options_.fixed;
    case PolicyKind::kOracle: return oracle_;
    case PolicyKind::kDvfsIdeal: return oracle_;
  }
  return options_.fixed;
}

Status Policy::Observe(const Knobs& ran, const FrameMeasurement& m) {
  if (manager_) {
    if (feed_power_) return manager_->Observe(ran, m);
    // The power model cannot be fitted from this space's plan (ManagerCanFitPower): the manager
    // gets the latency only and minimises its c f proxy; the trace still has the measured power.
    return manager_->Observe(ran, {.latency_ms = m.latency_ms});
  }
  if (options_.kind == PolicyKind::kDvfsOnly && !space_.freq_khz.empty()) {
    const double fps = 1000.0 / m.latency_ms;
    if (fps < target_fps_) {
      dvfs_level_ = std::min(dvfs_level_ + 1, static_cast<int>(levels_.size()) - 1);
    } else if (dvfs_level_ > 0 &&
               fps * levels_[dvfs_level_ - 1] / levels_[dvfs_level_] >= target_fps_ * 1.05) {
      --dvfs_level_;
    }
  }
  return Status::Ok();
}

}  // namespace parvis::rtm
