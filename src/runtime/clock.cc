#include "parvis/runtime/clock.h"

#include <chrono>
#include <cmath>
#include <thread>

namespace parvis::rtm {
namespace {

double SteadyNowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

SteadyClock::SteadyClock() : origin_s_(SteadyNowS()) {}

double SteadyClock::NowS() { return SteadyNowS() - origin_s_; }

Result<std::optional<double>> SteadyClock::SleepUntilS(double t_s,
                                                       const volatile std::sig_atomic_t* stop) {
  for (;;) {
    const double left_s = t_s - NowS();
    if (!(left_s > 0)) break;  // also ends the wait for a NaN target
    if (stop != nullptr && *stop != 0) break;
    std::this_thread::sleep_for(std::chrono::duration<double>(std::min(left_s, 0.010)));
  }
  return std::optional<double>();
}

ManualClock::ManualClock(double start_s, IdleEnergyFn idle_energy)
    : now_s_(std::isfinite(start_s) ? start_s : 0), idle_energy_(std::move(idle_energy)) {}

Result<std::optional<double>> ManualClock::SleepUntilS(double t_s,
                                                       const volatile std::sig_atomic_t*) {
  if (!(t_s > now_s_) || !std::isfinite(t_s)) return std::optional<double>();
  const double seconds = t_s - now_s_;
  ++sleeps_;
  std::optional<double> energy;
  if (idle_energy_) {
    auto e = idle_energy_(seconds);
    if (!e.ok()) return e.status();
    energy = *e;
  }
  now_s_ = t_s;
  return energy;
}

void ManualClock::AdvanceS(double seconds) {
  if (std::isfinite(seconds) && seconds > 0) now_s_ += seconds;
}

}  // namespace parvis::rtm
