// Run-time manager overheads, warm (the `parvis rtm simulate` figures `learn_us` / `adapt_us`
// time single cold calls inside a run): fitting the Table III models on the 12 training frames,
// one exact optimisation over the Xeon Phi grid with corrections, and one manager adaptation
// (SetConstraint to a new target, as at every step of the Figure 9 schedule).
// No OpenCV counterpart exists; the reference is the paper's 2 ms (fit) and 2.4 ms (adaptation).
#include <benchmark/benchmark.h>

#include <vector>

#include "parvis/runtime/manager.h"
#include "parvis/runtime/model.h"
#include "parvis/runtime/simulator.h"

namespace {

using namespace parvis::rtm;

PlatformModel Phi() { return *BuiltinPlatform("xeon-phi"); }

std::vector<TrainingSample> TrainingSamples(const PlatformModel& pm) {
  const KnobSpace space = PlatformSpace(pm);
  std::vector<TrainingSample> out;
  for (const Knobs& k : TrainingPlan(space)) {
    const OperatingPoint p = *TruePoint(pm, k);
    out.push_back({k, VoltAt(space, k.freq_khz), 1000.0 / p.fps, p.power_w});
  }
  return out;
}

void BM_FitPerformanceAndPower(benchmark::State& state) {
  const PlatformModel pm = Phi();
  const KnobSpace space = PlatformSpace(pm);
  const std::vector<TrainingSample> samples = TrainingSamples(pm);
  for (auto _ : state) {
    auto perf = PerformanceModel::Fit(samples, space);
    auto power = PowerModel::Fit(samples, space);
    benchmark::DoNotOptimize(perf);
    benchmark::DoNotOptimize(power);
  }
}
BENCHMARK(BM_FitPerformanceAndPower)->Unit(benchmark::kMicrosecond)->UseRealTime();

// A manager after training and 120 frames of a 0.5 fps target on the simulated Xeon Phi (so its
// corrections hold the grid and the measured points), then alternating targets: each iteration
// is one adaptation.
void BM_ManagerAdaptation(benchmark::State& state) {
  const PlatformModel pm = Phi();
  auto sim = SimulatedPlatform::Create(pm, 1);
  Manager rtm((*sim)->Space());
  (void)rtm.SetConstraint({.target_fps = 0.5});
  for (int i = 0; i < 12 + 120; ++i) {
    const Knobs k = rtm.NextKnobs();
    auto m = (*sim)->RunFrame(k);
    (void)rtm.Observe(k, *m);
  }
  bool high = false;
  for (auto _ : state) {
    high = !high;
    benchmark::DoNotOptimize(rtm.SetConstraint({.target_fps = high ? 0.62 : 0.37}));
  }
  state.counters["corrected_points"] = static_cast<double>(rtm.correction().size());
}
BENCHMARK(BM_ManagerAdaptation)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
