// The time a paced loop runs on, injected so the same loop runs on the wall clock (real runs),
// on simulated time (the simulator's scenarios) and on a hand-driven clock (pacing tests).
//
//   parvis::rtm::SteadyClock wall;                  // std::chrono::steady_clock
//   parvis::rtm::ManualClock fake;                  // time moves only when told
//   fake.AdvanceS(0.040);                           // a 40 ms "kernel"
//   PARVIS_RETURN_IF_ERROR(fake.SleepUntilS(0.1, nullptr));   // now 0.1 s
//
// Thread-safety: SteadyClock is thread-safe; a ManualClock has one owner.
#pragma once

#include <csignal>
#include <functional>
#include <optional>

#include "parvis/core/export.h"
#include "parvis/core/status.h"

namespace parvis::rtm {

class PARVIS_API Clock {
 public:
  virtual ~Clock() = default;
  // Seconds since a fixed origin of this clock; never decreases.
  virtual double NowS() = 0;
  // Waits until NowS() >= t_s (returns at once when it already is). `stop` (may be null) is
  // set asynchronously (a signal handler) to end the wait early. Returns the energy the wait
  // cost where this clock knows it (a simulated platform's idle power), else nullopt; errors
  // come from that energy's source.
  virtual Result<std::optional<double>> SleepUntilS(double t_s,
                                                    const volatile std::sig_atomic_t* stop) = 0;
};

// std::chrono::steady_clock from construction. Sleeps in steps of at most 10 ms so a stop
// request ends a long wait (a 0.1 fps slot is 10 s) at once.
class PARVIS_API SteadyClock final : public Clock {
 public:
  SteadyClock();
  double NowS() override;
  Result<std::optional<double>> SleepUntilS(double t_s,
                                            const volatile std::sig_atomic_t* stop) override;

 private:
  double origin_s_ = 0;
};

// A clock that moves only when told: AdvanceS (the caller's "work") and SleepUntilS (a wait,
// which jumps there at once). `idle_energy` (optional) is asked for the energy of every wait,
// with its length in seconds: a simulated workload charges its idle power there.
class PARVIS_API ManualClock final : public Clock {
 public:
  using IdleEnergyFn = std::function<Result<std::optional<double>>(double seconds)>;
  explicit ManualClock(double start_s = 0, IdleEnergyFn idle_energy = nullptr);
  double NowS() override { return now_s_; }
  // Jumps to max(now, t_s); `stop` is ignored (the wait takes no real time).
  Result<std::optional<double>> SleepUntilS(double t_s,
                                            const volatile std::sig_atomic_t* stop) override;
  // Moves time forward by `seconds` (finite, >= 0; anything else is ignored: time never goes
  // back and never becomes NaN).
  void AdvanceS(double seconds);
  int sleeps() const { return sleeps_; }  // SleepUntilS calls that waited (t_s > now)

 private:
  double now_s_;
  IdleEnergyFn idle_energy_;
  int sleeps_ = 0;
};

}  // namespace parvis::rtm
