#include "parvis/runtime/pacer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "parvis/runtime/target.h"
#include "parvis/core/message_text.h"
#include "text_util.h"

namespace parvis::rtm {
namespace {

std::optional<double> PowerOf(const FrameMeasurement& m) {
  if (m.power_w) return m.power_w;
  if (m.energy_j && m.latency_ms > 0) return *m.energy_j / (m.latency_ms / 1000.0);
  return std::nullopt;
}

std::optional<double> EnergyOf(const FrameMeasurement& m) {
  if (m.energy_j) return m.energy_j;
  if (m.power_w) return *m.power_w * m.latency_ms / 1000.0;
  return std::nullopt;
}

}  // namespace

Pacer::Pacer(Clock& clock, Policy& policy, PowerSensor* sensor, PacerOptions options)
    : clock_(clock), policy_(policy), sensor_(sensor), options_(options) {}

Result<Knobs> Pacer::Begin(double target_fps) {
  if (in_slot_) return InvalidArgumentError("Pacer::Begin: the previous slot has not ended");
  if (!InTargetFpsRange(target_fps)) {
    return InvalidArgumentError("Pacer::Begin: the target must be in " + TargetFpsRangeText() +
                                ", got " + NumText(target_fps));
  }
  if (!started_) {
    origin_s_ = clock_.NowS();
    next_slot_s_ = 0;
    if (sensor_ != nullptr) {
      auto e = sensor_->EnergyJ();
      if (!e.ok()) return e.status();
      sensor_mark_j_ = *e;
    }
    started_ = true;
    unpaced_ = options_.first_training_unpaced && policy_.training();
  }
  if (target_fps != current_target_) {
    PARVIS_RETURN_IF_ERROR(policy_.SetTarget(target_fps));
    current_target_ = target_fps;
  }
  slot_start_s_ = unpaced_ ? RelNow() : next_slot_s_;
  target_fps_ = target_fps;
  knobs_ = policy_.Next();
  training_ = policy_.training();
  kernel_start_s_ = -1;
  in_slot_ = true;
  return knobs_;
}

double Pacer::NextSlotClockS() const {
  return started_ ? origin_s_ + next_slot_s_ : -std::numeric_limits<double>::infinity();
}

void Pacer::KernelStarted() {
  if (in_slot_) kernel_start_s_ = RelNow();
}

Result<SlotRecord> Pacer::End(const FrameMeasurement& m, std::optional<double> sensor_j) {
  if (!in_slot_) return InvalidArgumentError("Pacer::End: no slot was begun");
  if (!(std::isfinite(m.latency_ms) && m.latency_ms > 0)) {
    return InvalidArgumentError("Pacer::End: latency_ms must be finite and > 0, got " +
                                NumText(m.latency_ms));
  }
  in_slot_ = false;
  const double end_s = RelNow();
  PARVIS_RETURN_IF_ERROR(policy_.Observe(knobs_, m));
  SlotRecord r;
  r.slot = slots_++;
  r.time_s = unpaced_ ? 0 : slot_start_s_;
  r.target_fps = target_fps_;
  r.slot_ms = 1000.0 / target_fps_;
  r.latency_ms = m.latency_ms;
  if (!unpaced_) {
    r.wait_ms = kernel_start_s_ >= 0
                    ? std::max(0.0, 1000.0 * (kernel_start_s_ - slot_start_s_))
                    : std::max(0.0, 1000.0 * (end_s - slot_start_s_) - m.latency_ms);
  }
  const double deadline_s = slot_start_s_ + 1.0 / target_fps_;
  r.late = end_s > deadline_s;
  r.knobs = knobs_;
  r.power_w = PowerOf(m);
  r.training = training_;
  if (sensor_ != nullptr) {
    if (!sensor_j) {
      auto e = sensor_->EnergyJ();
      if (!e.ok()) return e.status();
      sensor_j = *e;
    }
    r.energy_j = std::max(*sensor_j - *sensor_mark_j_, 0.0);
    sensor_mark_j_ = *sensor_j;
  } else if (const auto frame_j = EnergyOf(m)) {
    r.energy_j = *frame_j + idle_energy_j_;
  }
  idle_energy_j_ = 0.0;
  if (unpaced_) {
    if (!policy_.training()) {
      // The first training is over: time 0 of the run is now.
      unpaced_ = false;
      origin_s_ = clock_.NowS();
      next_slot_s_ = 0;
    } else {
      next_slot_s_ = 0;  // still before time 0; Begin starts the next one at once
    }
  } else {
    next_slot_s_ = std::max(deadline_s, end_s);
  }
  return r;
}

void Pacer::Cancel() {
  if (!in_slot_) return;
  in_slot_ = false;
  if (!unpaced_) next_slot_s_ = std::max(next_slot_s_, RelNow());
}

Status Pacer::WaitForNextSlot(const volatile std::sig_atomic_t* stop) {
  if (in_slot_) return InvalidArgumentError("Pacer::WaitForNextSlot: the slot has not ended");
  if (!started_) return Status::Ok();
  auto e = clock_.SleepUntilS(origin_s_ + next_slot_s_, stop);
  if (!e.ok()) return e.status();
  if (*e) idle_energy_j_ += **e;
  // Stopped early: the next slot starts when the wait ended.
  if (stop != nullptr && *stop != 0) next_slot_s_ = std::min(next_slot_s_, RelNow());
  return Status::Ok();
}

}  // namespace parvis::rtm
