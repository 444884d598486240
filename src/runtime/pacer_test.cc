#include "parvis/runtime/pacer.h"

#include <gtest/gtest.h>

#include <csignal>
#include <vector>

#include "parvis/runtime/model.h"

namespace parvis::rtm {
namespace {

std::unique_ptr<Policy> Fixed(int cores = 2) {
  auto p = Policy::Create({.max_cores = 4}, {.kind = PolicyKind::kFixed, .fixed = {cores, 0}});
  EXPECT_TRUE(p.ok());
  return std::move(*p);
}

// One frame of `latency_s` on the manual clock.
SlotRecord Frame(Pacer& pacer, ManualClock& clock, double target_fps, double latency_s,
                 FrameMeasurement m = {}) {
  auto k = pacer.Begin(target_fps);
  EXPECT_TRUE(k.ok()) << k.status().ToString();
  pacer.KernelStarted();
  clock.AdvanceS(latency_s);
  m.latency_ms = latency_s * 1000;
  auto r = pacer.End(m);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(pacer.WaitForNextSlot(nullptr).ok());
  return *r;
}

TEST(Pacer, AnEarlyFrameWaitsForItsDeadlineAndIsNotLate) {
  ManualClock clock(5.0);
  auto policy = Fixed();
  Pacer pacer(clock, *policy, nullptr);
  const SlotRecord a = Frame(pacer, clock, 10, 0.040);
  EXPECT_EQ(a.slot, 0);
  EXPECT_DOUBLE_EQ(a.time_s, 0);
  EXPECT_DOUBLE_EQ(a.slot_ms, 100);
  EXPECT_FALSE(a.late);
  EXPECT_EQ(a.knobs, (Knobs{2, 0}));
  EXPECT_DOUBLE_EQ(clock.NowS(), 5.1);  // waited for the deadline
  const SlotRecord b = Frame(pacer, clock, 10, 0.040);
  EXPECT_DOUBLE_EQ(b.time_s, 0.1);
  EXPECT_EQ(clock.sleeps(), 2);
}

TEST(Pacer, AFrameEndingAfterItsDeadlineIsLateAndTheNextSlotStartsAtOnce) {
  ManualClock clock;
  auto policy = Fixed();
  Pacer pacer(clock, *policy, nullptr);
  const SlotRecord a = Frame(pacer, clock, 10, 0.150);
  EXPECT_TRUE(a.late);
  EXPECT_DOUBLE_EQ(pacer.NextSlotS(), 0.150);  // no catching up
  EXPECT_EQ(clock.sleeps(), 0);
  const SlotRecord b = Frame(pacer, clock, 10, 0.099);
  EXPECT_DOUBLE_EQ(b.time_s, 0.150);
  EXPECT_FALSE(b.late);
  // Exactly at the deadline is in time; a hair after is late.
  const SlotRecord c = Frame(pacer, clock, 4, 0.25);
  EXPECT_FALSE(c.late);
}

TEST(Pacer, WaitIsFromTheSlotStartToTheKernelStart) {
  ManualClock clock;
  auto policy = Fixed();
  Pacer pacer(clock, *policy, nullptr);
  ASSERT_TRUE(pacer.Begin(10).ok());
  clock.AdvanceS(0.030);  // the frame came 30 ms into its slot
  pacer.KernelStarted();
  clock.AdvanceS(0.080);
  auto r = pacer.End({.latency_ms = 80});
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->wait_ms, 30, 1e-9);
  EXPECT_TRUE(r->late);  // 30 + 80 > 100 ms
}

TEST(Pacer, EnergyIsTheWaitBeforeTheFramePlusTheFrame) {
  // 2 W while idle, as the clock reports; each frame measures 1 J.
  ManualClock clock(0, [](double s) -> Result<std::optional<double>> {
    return std::optional<double>(2.0 * s);
  });
  auto policy = Fixed();
  Pacer pacer(clock, *policy, nullptr);
  const SlotRecord a = Frame(pacer, clock, 10, 0.040, {.energy_j = 1.0});
  const SlotRecord b = Frame(pacer, clock, 10, 0.040, {.energy_j = 1.0});
  ASSERT_TRUE(a.energy_j && b.energy_j && a.power_w);
  EXPECT_DOUBLE_EQ(*a.energy_j, 1.0);          // nothing before the first frame
  EXPECT_NEAR(*b.energy_j, 1.0 + 0.12, 1e-12);  // 60 ms idle at 2 W before it
  EXPECT_NEAR(*a.power_w, 25.0, 1e-12);          // 1 J over 40 ms
}

class CountingSensor final : public PowerSensor {
 public:
  std::string Name() const override { return "fake"; }
  Result<double> EnergyJ() override { return joules += 0.5; }
  double joules = 0;
};

TEST(Pacer, WithASensorEnergyIsItsReadingBetweenKernelEnds) {
  ManualClock clock;
  auto policy = Fixed();
  CountingSensor sensor;
  Pacer pacer(clock, *policy, &sensor);
  const SlotRecord a = Frame(pacer, clock, 10, 0.040, {.energy_j = 7.0});
  EXPECT_DOUBLE_EQ(*a.energy_j, 0.5);  // the sensor's, not the measurement's
}

TEST(Pacer, TheFirstTrainingCanRunUnpacedBeforeTimeZero) {
  const KnobSpace space{.max_cores = 4, .freq_khz = {1000000, 2000000}};
  auto policy = Policy::Create(space, {.kind = PolicyKind::kManager});
  ASSERT_TRUE(policy.ok());
  ManualClock clock;
  Pacer pacer(clock, **policy, nullptr, {.first_training_unpaced = true});
  const size_t plan = TrainingPlan(space).size();
  for (size_t i = 0; i < plan; ++i) {
    const SlotRecord r = Frame(pacer, clock, 100, 0.001 * (1 + i));  // fast: would wait if paced
    EXPECT_TRUE(r.training);
    EXPECT_DOUBLE_EQ(r.time_s, 0);
  }
  EXPECT_EQ(clock.sleeps(), 0);
  EXPECT_FALSE((*policy)->training());
  EXPECT_DOUBLE_EQ(pacer.NextSlotS(), 0);
  const SlotRecord first = Frame(pacer, clock, 100, 0.001);
  EXPECT_FALSE(first.training);
  EXPECT_DOUBLE_EQ(first.time_s, 0);
  EXPECT_EQ(clock.sleeps(), 1);
}

TEST(Pacer, AStopRequestEndsALongWaitAtOnce) {
  SteadyClock clock;
  auto policy = Fixed();
  Pacer pacer(clock, *policy, nullptr);
  ASSERT_TRUE(pacer.Begin(0.01).ok());  // a 100 s slot
  ASSERT_TRUE(pacer.End({.latency_ms = 1}).ok());
  volatile std::sig_atomic_t stop = 1;
  ASSERT_TRUE(pacer.WaitForNextSlot(&stop).ok());
  EXPECT_LT(pacer.NextSlotS(), 100.0);
}

TEST(Pacer, MisuseIsAnError) {
  ManualClock clock;
  auto policy = Fixed();
  Pacer pacer(clock, *policy, nullptr);
  EXPECT_EQ(pacer.End({.latency_ms = 1}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(pacer.Begin(0).ok());
  EXPECT_FALSE(pacer.Begin(2e6).ok());
  ASSERT_TRUE(pacer.Begin(10).ok());
  EXPECT_FALSE(pacer.Begin(10).ok());
  EXPECT_FALSE(pacer.WaitForNextSlot(nullptr).ok());
  EXPECT_FALSE(pacer.End({.latency_ms = 0}).ok());
  EXPECT_TRUE(pacer.End({.latency_ms = 1}).ok());
}

}  // namespace
}  // namespace parvis::rtm
