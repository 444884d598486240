// parvis rtm simulate --scenario paper-fig9 [--seed N] [--simulated NAME | --platform FILE]
//                      [--trace F.csv] [--plot F.png] [--gradient] [--deadline-quantile Q]
//                      [--json]
// (and `parvis rtm platform`, in cmd_rtm_platform.cc)
#include <algorithm>
#include <cstdio>
#include <sstream>

#include "commands.h"
#include "parvis/core/file_write.h"
#include "parvis/core/message_text.h"
#include "parvis/runtime/scenario.h"
#include "parvis/runtime/simulator.h"
#include "plot.h"
#include "rtm_scenario.h"

namespace parvis::cli {
namespace {

struct SimulateArgs {
  std::string scenario = "paper-fig9";
  uint64_t seed = 1;
  std::string simulated = "xeon-phi";
  std::string platform_file;
  std::string trace_csv, plot_png;
  bool gradient = false;
  double deadline_quantile = 0;  // 0: the manager's mean mode
  bool json = false;
};

Result<rtm::PlatformModel> LoadModel(const SimulateArgs& a) {
  if (!a.platform_file.empty()) return rtm::LoadPlatformModel(a.platform_file);
  return rtm::BuiltinPlatform(a.simulated);
}

std::string TraceCsv(const std::vector<rtm::RunResult>& runs) {
  std::ostringstream out;
  out << "policy,time_s,target_fps,fps,cores,freq_mhz,latency_ms,power_w,energy_j,training\n";
  for (const rtm::RunResult& r : runs) {
    for (const rtm::SlotRecord& t : r.trace) {
      out << rtm::PolicyKindName(r.policy) << ',' << t.time_s << ',' << t.target_fps << ','
          << 1000.0 / t.latency_ms
          << ',' << t.knobs.cores << ',' << t.knobs.freq_khz / 1000.0 << ',' << t.latency_ms << ','
          << (t.power_w ? std::to_string(*t.power_w) : "") << ','
          << (t.energy_j ? std::to_string(*t.energy_j) : "") << ',' << (t.training ? 1 : 0)
          << '\n';
    }
  }
  return out.str();
}

PlotSeries Series(const rtm::RunResult& r) {
  PlotSeries s;
  s.name = rtm::PolicyKindName(r.policy);
  for (const rtm::SlotRecord& t : r.trace) {
    s.time_s.push_back(t.time_s);
    s.target_fps.push_back(t.target_fps);
    s.fps.push_back(1000.0 / t.latency_ms);
    s.cores.push_back(t.knobs.cores);
    s.freq_mhz.push_back(t.knobs.freq_khz / 1000.0);
    s.power_w.push_back(t.power_w);
    s.energy_j.push_back(t.energy_j);
  }
  return s;
}

int RunSimulate(const SimulateArgs& a) {
  for (const auto& [option, path] :
       {std::pair<const char*, const std::string&>{"--trace", a.trace_csv}, {"--plot", a.plot_png}}) {
    if (path.empty()) continue;
    if (Status st = CheckOutputFile(option, path); !st.ok()) return Fail(st);
  }
  if (a.scenario != "paper-fig9") {
    return Fail(InvalidArgumentError("--scenario: unknown scenario \"" + a.scenario +
                                     "\" (known: paper-fig9)"));
  }
  auto model = LoadModel(a);
  if (!model.ok()) return Fail(model.status());
  if (Status s = CheckDeadlineQuantileFlag(a.deadline_quantile); !s.ok()) return Fail(s);
  rtm::ManagerOptions options;
  options.use_gradient = a.gradient;
  options.deadline_quantile = a.deadline_quantile;
  const rtm::PlatformModel& m = *model;
  // Time 0's truth, for the held-out model error of the first training.
  rtm::TruthFn truth = [&m](const rtm::Knobs& k) -> Result<rtm::TruePerf> {
    auto p = rtm::TruePoint(m, k);
    if (!p.ok()) return p.status();
    return rtm::TruePerf{p->fps, p->power_w};
  };
  auto scaled = PlatformFig9Scenario(m, a.seed);
  if (!scaled.ok()) return Fail(scaled.status());
  const rtm::Scenario& scenario = scaled->scenario;
  auto run = [&](rtm::PolicyKind policy,
                 const rtm::ManagerOptions& manager) -> Result<rtm::RunResult> {
    return RunOnPlatform(m, a.seed, scenario, policy, manager);
  };
  std::vector<rtm::RunResult> runs;
  std::optional<rtm::ModelError> model_error;
  for (rtm::PolicyKind policy : {rtm::PolicyKind::kManager, rtm::PolicyKind::kDvfsOnly,
                                 rtm::PolicyKind::kPerformance, rtm::PolicyKind::kPowersave,
                                 rtm::PolicyKind::kOracle, rtm::PolicyKind::kDvfsIdeal}) {
    auto r = run(policy, options);
    if (!r.ok()) return Fail(r.status());
    runs.push_back(std::move(*r));
  }
  // Deadline mode: the manager in mean mode too, for what meeting the deadlines costs.
  std::optional<rtm::RunResult> mean_mode;
  if (a.deadline_quantile > 0) {
    rtm::ManagerOptions mean_options = options;
    mean_options.deadline_quantile = 0;
    auto r = run(rtm::PolicyKind::kManager, mean_options);
    if (!r.ok()) return Fail(r.status());
    mean_mode = std::move(*r);
  }
  {
    // Held-out model error of a manager trained exactly as in the run above.
    auto platform = rtm::SimulatedPlatform::Create(m, a.seed);
    if (!platform.ok()) return Fail(platform.status());
    rtm::Manager manager((*platform)->Space(), options);
    if (Status st = manager.SetConstraint({.target_fps = scenario.schedule.front().target_fps}); !st.ok()) {
      return Fail(st);
    }
    while (manager.training()) {
      const rtm::Knobs k = manager.NextKnobs();
      auto fm = (*platform)->RunFrame(k);
      if (!fm.ok()) return Fail(fm.status());
      if (Status st = manager.Observe(k, *fm); !st.ok()) return Fail(st);
    }
    auto e = rtm::HeldOutModelError(manager, truth);
    if (!e.ok()) return Fail(e.status());
    model_error = *e;
  }
  const rtm::RunResult& rtm_run = runs[0];
  const rtm::RunResult& dvfs = runs[1];
  const rtm::RunResult& oracle = runs[4];
  const rtm::RunResult& ideal = runs[5];
  // Savings: 1 - ours / base, in percent. Against the oracle it is <= 0 unless the manager
  // ran points under the target within the noise (docs/runtime-manager.md).
  auto saving = [](double ours, double base) { return base > 0 ? 100.0 * (1 - ours / base) : 0.0; };
  auto gain = [](double ours, double base) { return ours > 0 ? 100.0 * (base / ours - 1) : 0.0; };

  if (!a.trace_csv.empty()) {
    if (Status st = WriteFileAtomic(a.trace_csv, TraceCsv(runs)); !st.ok()) return Fail(st);
  }
  if (!a.plot_png.empty()) {
    std::vector<PlotSeries> series = {Series(rtm_run), Series(dvfs)};
    if (Status st = WriteTimeSeriesPlot(a.plot_png, "parvis rtm simulate: " + m.name + ", " +
                                                        a.scenario + ", seed " +
                                                        std::to_string(a.seed),
                                        series);
        !st.ok()) {
      return Fail(st);
    }
  }

  const rtm::ManagerStats& st = rtm_run.manager;
  Json policies = Json::array();
  for (const rtm::RunResult& r : runs) {
    policies.push_back({{"policy", rtm::PolicyKindName(r.policy)},
                        {"frames", r.frames},
                        {"mean_power_w", r.has_power ? Json(r.mean_power_w) : Json()},
                        {"energy_per_frame_j", r.has_power ? Json(r.mean_energy_j) : Json()},
                        {"tracking_error_percent", r.tracking_error_percent},
                        {"deadline_miss_percent", r.deadline_miss_percent},
                        {"latency_p50_ms", r.latency_p50_ms},
                        {"latency_p95_ms", r.latency_p95_ms},
                        {"latency_p99_ms", r.latency_p99_ms}});
  }
  Json j = {
      {"scenario", a.scenario},
      {"platform", m.name},
      {"seed", a.seed},
      {"optimiser", a.gradient ? "gradient (Algorithm 2)" : "exact grid search"},
      {"target_fps_range", {scaled->min_fps, scaled->max_fps}},
      {"power_saving_percent", saving(rtm_run.mean_power_w, dvfs.mean_power_w)},
      {"energy_saving_percent", saving(rtm_run.mean_energy_j, dvfs.mean_energy_j)},
      // The paper's "increase energy efficiency by 30.04 %": frames per joule, rtm over
      // dvfs-only, minus 1 (E_dvfs / E_rtm - 1), reported beside the saving 1 - E_rtm / E_dvfs.
      {"energy_efficiency_gain_percent", gain(rtm_run.mean_energy_j, dvfs.mean_energy_j)},
      {"oracle_power_saving_percent", saving(oracle.mean_power_w, dvfs.mean_power_w)},
      {"oracle_energy_saving_percent", saving(oracle.mean_energy_j, dvfs.mean_energy_j)},
      // Against dvfs-ideal (all cores at the lowest level that truly meets each target): a
      // baseline that delivers the target, unlike dvfs-only where it misses.
      {"dvfs_ideal_power_saving_percent", saving(rtm_run.mean_power_w, ideal.mean_power_w)},
      {"dvfs_ideal_energy_saving_percent", saving(rtm_run.mean_energy_j, ideal.mean_energy_j)},
      {"oracle_dvfs_ideal_power_saving_percent", saving(oracle.mean_power_w, ideal.mean_power_w)},
      {"oracle_dvfs_ideal_energy_saving_percent",
       saving(oracle.mean_energy_j, ideal.mean_energy_j)},
      {"vs_oracle_power_saving_percent", saving(rtm_run.mean_power_w, oracle.mean_power_w)},
      {"vs_oracle_energy_saving_percent", saving(rtm_run.mean_energy_j, oracle.mean_energy_j)},
      {"deadline_quantile", a.deadline_quantile},
      {"deadline_miss_percent", rtm_run.deadline_miss_percent},
      {"latency_p50_ms", rtm_run.latency_p50_ms},
      {"latency_p95_ms", rtm_run.latency_p95_ms},
      {"latency_p99_ms", rtm_run.latency_p99_ms},
      {"tracking_error_percent", rtm_run.tracking_error_percent},
      {"tracking_error_excl_overshoot_percent", rtm_run.tracking_error_excl_overshoot_percent},
      {"train_frames", rtm_run.train_frames},
      {"model_error_perf_percent", model_error->perf_percent},
      {"model_error_power_percent",
       model_error->power_percent ? Json(*model_error->power_percent) : Json()},
      {"held_out_points", model_error->points},
      {"learn_us", st.learn_us},
      {"adapt_us", st.adaptations > 0 ? st.adapt_us_total / st.adaptations : 0.0},
      {"adapt_us_median", Median(st.adapt_us_history)},
      {"adapt_us_max", st.adapt_us_max},
      {"adaptations", st.adaptations},
      {"learnings", st.learnings},
      {"probes", st.probes},
      {"settle_ms", st.settle_ms},
      {"policies", policies}};
  if (mean_mode) {
    j["mean_mode"] = {{"mean_power_w", mean_mode->mean_power_w},
                        {"energy_per_frame_j", mean_mode->mean_energy_j},
                        {"deadline_miss_percent", mean_mode->deadline_miss_percent},
                        {"latency_p50_ms", mean_mode->latency_p50_ms},
                        {"latency_p95_ms", mean_mode->latency_p95_ms},
                        {"latency_p99_ms", mean_mode->latency_p99_ms}};
    // What the deadlines cost: the deadline mode's mean power over the mean mode's, minus 1.
    j["deadline_power_cost_percent"] =
        mean_mode->mean_power_w > 0 ? 100.0 * (rtm_run.mean_power_w / mean_mode->mean_power_w - 1)
                                    : 0.0;
  }
  if (a.json) {
    PrintJson(j);
    return kExitOk;
  }
  std::printf("%s on %s, seed %llu: power saving %.1f %% (oracle %.1f %%), energy saving %.1f %% "
              "(efficiency +%.1f %%), tracking error %.2f %% (%.2f %% excluding overshoot), %d training frames, model "
              "error %.2f %% perf / %s power\n",
              a.scenario.c_str(), m.name.c_str(), static_cast<unsigned long long>(a.seed),
              saving(rtm_run.mean_power_w, dvfs.mean_power_w),
              saving(oracle.mean_power_w, dvfs.mean_power_w),
              saving(rtm_run.mean_energy_j, dvfs.mean_energy_j),
              gain(rtm_run.mean_energy_j, dvfs.mean_energy_j), rtm_run.tracking_error_percent,
              rtm_run.tracking_error_excl_overshoot_percent, rtm_run.train_frames,
              model_error->perf_percent,
              model_error->power_percent
                  ? (std::to_string(*model_error->power_percent).substr(0, 5) + " %").c_str()
                  : "n/a");
  std::printf("  power saving vs dvfs-ideal %.1f %% (oracle %.1f %%), vs the oracle %.1f %%; "
              "%.1f %% deadlines missed, latency p50/p95/p99 %.0f/%.0f/%.0f ms\n",
              saving(rtm_run.mean_power_w, ideal.mean_power_w),
              saving(oracle.mean_power_w, ideal.mean_power_w),
              saving(rtm_run.mean_power_w, oracle.mean_power_w), rtm_run.deadline_miss_percent,
              rtm_run.latency_p50_ms, rtm_run.latency_p95_ms, rtm_run.latency_p99_ms);
  if (mean_mode) {
    std::printf("  deadline mode (quantile %.3g) against the mean mode: %.1f %% vs %.1f %% "
                "deadlines missed, power %+.1f %%\n",
                a.deadline_quantile, rtm_run.deadline_miss_percent,
                mean_mode->deadline_miss_percent,
                100.0 * (rtm_run.mean_power_w / mean_mode->mean_power_w - 1));
  }
  return kExitOk;
}

}  // namespace

void AddRtmCommands(CLI::App& app, std::vector<Command>& commands) {
  CLI::App* rtm = app.add_subcommand("rtm", "Run-time manager: simulated platforms and scenarios");
  rtm->require_subcommand(1);
  AddRtmPlatformCommand(*rtm, commands);
  AddRtmEvaluateCommand(*rtm, commands);

  auto args = std::make_shared<SimulateArgs>();
  CLI::App* sim = rtm->add_subcommand(
      "simulate", "Run a target-fps schedule under the manager and the baselines on a simulated "
                  "platform");
  sim->add_option("--scenario", args->scenario, "Scenario (paper-fig9)")->default_val("paper-fig9");
  sim->add_option("--seed", args->seed, "Seed of the schedule and of the measurement noise")
      ->default_val(1)
      ->check(UnsignedInteger());
  auto* builtin = sim->add_option("--simulated", args->simulated, "Built-in platform (xeon-phi)")
                      ->default_val("xeon-phi");
  auto* file = sim->add_option("--platform", args->platform_file, "Platform JSON file");
  builtin->excludes(file);
  file->excludes(builtin);
  sim->add_option("--trace", args->trace_csv, "Write every frame of every policy (CSV)");
  sim->add_option("--plot", args->plot_png, "Write a Figure-9-style PNG (needs gnuplot)");
  sim->add_flag("--gradient", args->gradient, "Use the paper's Algorithm 2 instead of the exact search");
  sim->add_option("--deadline-quantile", args->deadline_quantile,
                  "The manager's deadline mode: the cheapest point whose Q-quantile frame "
                  "latency meets the slot, Q in [0.5, 0.999] (0 = mean mode); the mean mode "
                  "runs too, for the cost")
      ->default_val(0);
  sim->add_flag("--json", args->json, "Print JSON");
  commands.push_back({sim, [args] { return RunSimulate(*args); }});
}

}  // namespace parvis::cli
