// Tests of the platform file's "events": parsing and its errors, the state they give the
// simulated machine (workload scale, thermal cap, the knob's report), the ground truth at a
// time, and the oracle following them in RunScenario.
#include <gtest/gtest.h>

#include <string>

#include "parvis/runtime/scenario.h"
#include "parvis/runtime/simulator.h"

namespace parvis::rtm {
namespace {

// A noise-free 4-core part, levels 1000/2000/3000 MHz, with `events` spliced in.
std::string EventsJson(const std::string& events) {
  return R"({"name": "ev", "core_count": 4, "usable_cores": 4,
    "freq_mhz": [1000, 2000, 3000], "voltage_coefficients": [0.7, 0.1],
    "latency": {"fixed_s": 0, "serial_gcycles": 0, "parallel_gcycles": 1.0,
                "memory_floor_s": 0, "roofline_sharpness": 4, "contention_mcycles_per_pair": 0},
    "power": {"static_w": 1, "leakage_w_per_v2": 0, "uncore_w_per_ghz_v2": 0,
              "core_w_per_ghz_v2": 1, "stall_activity": 0.5},
    "noise": {"latency_sigma": 0, "power_sigma": 0, "seed": 1})" +
         (events.empty() ? std::string() : ", \"events\": " + events) + "}";
}

PlatformModel EventsModel(const std::string& events) {
  Result<PlatformModel> m = ParsePlatformModel(EventsJson(events), "ev.json");
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return m.ok() ? *m : PlatformModel{};
}

void ExpectRefused(const std::string& events, const std::string& text) {
  Result<PlatformModel> m = ParsePlatformModel(EventsJson(events), "ev.json");
  ASSERT_FALSE(m.ok()) << events;
  EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument) << m.status().ToString();
  EXPECT_NE(m.status().message().find(text), std::string::npos) << m.status().message();
}

TEST(SimEvents, ParsesBothKindsAndNoEvents) {
  EXPECT_TRUE(EventsModel("").events.empty());
  EXPECT_TRUE(EventsModel("[]").events.empty());
  const PlatformModel m = EventsModel(
      R"([{"time_s": 10, "parallel_gcycles_scale": 1.4},
          {"time_s": 20, "max_freq_mhz": 2500},
          {"time_s": 30, "parallel_gcycles_scale": 1, "max_freq_mhz": 3000}])");
  ASSERT_EQ(m.events.size(), 3u);
  EXPECT_EQ(m.events[0].time_s, 10);
  EXPECT_EQ(*m.events[0].parallel_gcycles_scale, 1.4);
  EXPECT_FALSE(m.events[0].max_freq_khz);
  EXPECT_EQ(*m.events[1].max_freq_khz, 2500000);
  EXPECT_FALSE(m.events[1].parallel_gcycles_scale);
  EXPECT_TRUE(m.events[2].parallel_gcycles_scale && m.events[2].max_freq_khz);
}

TEST(SimEvents, ErrorsNameTheKeyTheRuleAndTheValue) {
  ExpectRefused(R"({"time_s": 1})", "key 'events' must be an array");
  ExpectRefused(R"([3])", "key 'events[0]' must be an object");
  ExpectRefused(R"([{"time_s": 1, "scale": 2}])", "unknown key \"events[0].scale\"");
  ExpectRefused(R"([{"parallel_gcycles_scale": 2}])", "missing key 'events[0].time_s'");
  ExpectRefused(R"([{"time_s": 5}])",
                "key 'events[0]' must set parallel_gcycles_scale or max_freq_mhz");
  ExpectRefused(R"([{"time_s": -1, "parallel_gcycles_scale": 2}])",
                "key 'events[0].time_s' must be in [0, 1000000], got -1");
  ExpectRefused(R"([{"time_s": 5, "parallel_gcycles_scale": 2},
                    {"time_s": 5, "parallel_gcycles_scale": 3}])",
                "key 'events[1].time_s' must be strictly greater than events[0].time_s = 5, got 5");
  ExpectRefused(R"([{"time_s": 5, "parallel_gcycles_scale": 0}])",
                "key 'events[0].parallel_gcycles_scale' must be in [0.01, 100], got 0");
  ExpectRefused(R"([{"time_s": 5, "parallel_gcycles_scale": "big"}])",
                "key 'events[0].parallel_gcycles_scale' must be a number");
  ExpectRefused(R"([{"time_s": 5, "max_freq_mhz": 500}])",
                "key 'events[0].max_freq_mhz' must be in [1000, 100000], got 500");
  ExpectRefused(R"([{"time_s": 5, "max_freq_mhz": 1e300}])",
                "key 'events[0].max_freq_mhz' must be in (0, 100000] MHz");
  std::string many = "[";
  for (int i = 0; i < 65; ++i) {
    many += (i ? "," : "") + std::string("{\"time_s\": ") + std::to_string(i) +
            ", \"parallel_gcycles_scale\": 1}";
  }
  ExpectRefused(many + "]", "key 'events' must hold 0..64 events, got 65");
}

TEST(SimEvents, ValidateRefusesEventsBuiltInCode) {
  PlatformModel m = EventsModel("");
  m.events.push_back({.time_s = 3, .parallel_gcycles_scale = 2.0});
  m.events.push_back({.time_s = 2, .parallel_gcycles_scale = 2.0});
  Status st = ValidatePlatformModel(m);
  EXPECT_NE(st.message().find("events[1].time_s"), std::string::npos) << st.message();
  m.events = {{.time_s = 1}};
  st = ValidatePlatformModel(m);
  EXPECT_NE(st.message().find("events[0]"), std::string::npos) << st.message();
}

TEST(SimEvents, TruePointFollowsTheEventsAtTheirTime) {
  const PlatformModel m = EventsModel(
      R"([{"time_s": 10, "parallel_gcycles_scale": 1.5}, {"time_s": 20, "max_freq_mhz": 2500}])");
  const Knobs top{4, 3000000};
  const double fps0 = TruePoint(m, top)->fps;
  EXPECT_DOUBLE_EQ(TruePoint(m, top, 9.999)->fps, fps0);
  EXPECT_NEAR(TruePoint(m, top, 10)->fps, fps0 / 1.5, 1e-9);  // pure parallel work
  // Capped at 2500 MHz: 3000 runs 2000, the highest level <= the cap.
  EXPECT_DOUBLE_EQ(TruePoint(m, top, 20)->fps, TruePoint(m, {4, 2000000}, 20)->fps);
  EXPECT_DOUBLE_EQ(TruePoint(m, top, 20)->power_w, TruePoint(m, {4, 2000000}, 20)->power_w);
  EXPECT_NEAR(TruePoint(m, top, 20)->fps, fps0 / 1.5 * 2 / 3, 1e-9);
  EXPECT_DOUBLE_EQ(TruePoint(m, {4, 1000000}, 20)->fps, TruePoint(m, {4, 1000000}, 10)->fps);
  EXPECT_FALSE(TruePoint(m, top, -1).ok());
  // Worst state: time 20, best = 4 cores at 2000 MHz with the 1.5x workload.
  EXPECT_NEAR(*WorstCaseBestFps(m), TruePoint(m, {4, 2000000}, 20)->fps, 1e-12);
  EXPECT_NEAR(*WorstCaseBestFps(EventsModel("")), fps0, 1e-12);
}

TEST(SimEvents, MachineAppliesEventsWhenItsClockReachesThem) {
  // 1 Gcycle on 4 cores at 1 GHz: 0.25 s a frame.
  const PlatformModel m = EventsModel(
      R"([{"time_s": 1, "parallel_gcycles_scale": 2}, {"time_s": 2, "max_freq_mhz": 1000},
          {"time_s": 5, "max_freq_mhz": 3000}])");
  auto sim = SimulatedPlatform::Create(m);
  ASSERT_TRUE(sim.ok());
  SimulatedPlatform& p = **sim;
  const Knobs low{4, 1000000};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(p.RunFrame(low)->latency_ms, 250, 1e-9) << i;
  EXPECT_EQ(p.events_applied(), 1);  // the clock is at 1 s
  EXPECT_NEAR(p.RunFrame(low)->latency_ms, 500, 1e-9);
  EXPECT_NEAR(p.TruePointNow(low)->latency_ms, 500, 1e-9);
  EXPECT_TRUE(p.frequency_knob().SetKhz(3000000).ok());
  EXPECT_EQ(*p.frequency_knob().CurrentKhz(), 3000000);
  EXPECT_NEAR(p.RunFrame({4, 0})->latency_ms, 500.0 / 3, 1e-9);
  ASSERT_TRUE(p.Idle(0.5).ok());  // clock past 2 s: the cap applies during the idle
  EXPECT_EQ(p.events_applied(), 2);
  EXPECT_EQ(*p.frequency_knob().CurrentKhz(), 1000000);  // what runs, not what was set
  EXPECT_NEAR(p.RunFrame({4, 3000000})->latency_ms, 500, 1e-9);
  EXPECT_NEAR(p.TruePointNow({4, 3000000})->latency_ms, 500, 1e-9);
  ASSERT_TRUE(p.Idle(5).ok());  // the cap lifted
  EXPECT_EQ(*p.frequency_knob().CurrentKhz(), 3000000);
  EXPECT_NEAR(p.RunFrame({4, 0})->latency_ms, 500.0 / 3, 1e-9);
}

// Event times count from ScheduleStarts (the first call), from Create before it: a policy
// that trains before the schedule (the manager) meets an event at the same point of the
// schedule as one that does not. In RunScenario the manager's slow first training would
// otherwise use up the time before the event.
TEST(SimEvents, EventTimesCountFromTheStartOfTheSchedule) {
  const PlatformModel m = EventsModel(R"([{"time_s": 1, "parallel_gcycles_scale": 2}])");
  auto sim = SimulatedPlatform::Create(m);
  ASSERT_TRUE(sim.ok());
  SimulatedPlatform& p = **sim;
  const Knobs low{4, 1000000};  // 0.25 s a frame
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(p.RunFrame(low).ok());
  p.ScheduleStarts();  // at 0.75 s: the event is due at 1.75 s
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(p.RunFrame(low)->latency_ms, 250, 1e-9) << i;
  EXPECT_EQ(p.events_applied(), 0);  // 1.5 s since Create, 0.75 s of schedule
  p.ScheduleStarts();                // only the first call counts
  EXPECT_NEAR(p.RunFrame(low)->latency_ms, 250, 1e-9);
  EXPECT_EQ(p.events_applied(), 1);  // 1.0 s of schedule
  EXPECT_NEAR(p.RunFrame(low)->latency_ms, 500, 1e-9);

  // RunScenario starts the schedule after the manager's first training, which runs unpaced
  // for seconds of the platform's clock (1-core frames of 1 s): the first frame that runs in
  // the doubled state is still the one in the slot at 10 s of schedule.
  const PlatformModel later = EventsModel(R"([{"time_s": 10, "parallel_gcycles_scale": 2}])");
  auto run_sim = SimulatedPlatform::Create(later);
  ASSERT_TRUE(run_sim.ok());
  const Scenario scenario{.schedule = {{0, 1.0}}, .duration_s = 20};
  auto r = RunScenario(**run_sim, scenario, {.kind = PolicyKind::kManager});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_GT(r->train_frames, 0);
  double first_slow_s = -1;
  for (size_t i = static_cast<size_t>(r->train_frames); i < r->trace.size(); ++i) {
    const SlotRecord& slot = r->trace[i];
    auto before = TruePoint(later, slot.knobs, 0);  // noise-free: the state a frame ran in
    ASSERT_TRUE(before.ok());
    if (slot.latency_ms > 1.5 * before->latency_ms) {
      first_slow_s = slot.time_s;
      break;
    }
  }
  EXPECT_GE(first_slow_s, 10.0);
  EXPECT_LT(first_slow_s, 11.0);
}

TEST(SimEvents, OracleFollowsTheTruthAtTheTimeOfTheFrame) {
  // One target for the whole run; the workload doubles at 20 s: the oracle must re-choose.
  const PlatformModel m = EventsModel(R"([{"time_s": 20, "parallel_gcycles_scale": 2}])");
  auto sim = SimulatedPlatform::Create(m);
  ASSERT_TRUE(sim.ok());
  SimulatedPlatform* p = sim->get();
  const Scenario scenario{.schedule = {{0, 1.5}}, .duration_s = 40};
  PolicyOptions o{.kind = PolicyKind::kOracle};
  o.truth = [p](const Knobs& k) -> Result<TruePerf> {
    auto t = p->TruePointNow(k);
    if (!t.ok()) return t.status();
    return TruePerf{t->fps, t->power_w};
  };
  o.truth_version = [p] { return p->events_applied(); };
  auto r = RunScenario(*p, scenario, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->deadline_miss_percent, 0);  // noise-free, and the cap-free truth is followed
  bool changed = false;
  for (const SlotRecord& s : r->trace) {
    if (s.time_s > 21)
      changed = changed || !(s.knobs.cores == r->trace.front().knobs.cores &&
                             s.knobs.freq_khz == r->trace.front().knobs.freq_khz);
  }
  EXPECT_TRUE(changed);
  // Without the version the cached choice goes stale and misses after 20 s.
  auto stale_sim = SimulatedPlatform::Create(m);
  o.truth_version = nullptr;
  SimulatedPlatform* q = stale_sim->get();
  o.truth = [q](const Knobs& k) -> Result<TruePerf> {
    auto t = q->TruePointNow(k);
    if (!t.ok()) return t.status();
    return TruePerf{t->fps, t->power_w};
  };
  auto stale = RunScenario(*q, scenario, o);
  ASSERT_TRUE(stale.ok());
  EXPECT_GT(stale->deadline_miss_percent, 20);
}

}  // namespace
}  // namespace parvis::rtm
