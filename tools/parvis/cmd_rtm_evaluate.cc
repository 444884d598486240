// parvis rtm evaluate FILE... [--seeds A-B] [--deadline-quantile Q] [--json]
// The manager against the oracle on many platform files and seeds: for each file and seed the
// scaled Figure-9 scenario of `rtm simulate` (rtm_scenario.h) under rtm, dvfs-only, dvfs-ideal
// and oracle (and, in deadline mode, rtm in mean mode too), then per file and overall the
// distribution over seeds (docs/runtime-manager.md, "Generalisation").
#include <algorithm>
#include <charconv>
#include <cstdio>
#include <optional>

#include "commands.h"
#include "parvis/core/message_text.h"
#include "rtm_scenario.h"

namespace parvis::cli {
namespace {

constexpr uint64_t kMaxSeeds = 1000;

struct EvaluateArgs {
  std::vector<std::string> files;
  std::string seeds = "1-20";
  double deadline_quantile = 0;  // 0: the manager's mean mode
  bool json = false;
};

// "N" or "A-B" (A <= B, at most kMaxSeeds seeds).
Result<std::pair<uint64_t, uint64_t>> ParseSeeds(const std::string& text) {
  auto bad = [&](const std::string& rule) {
    return InvalidArgumentError("--seeds: must be " + rule + ", got " + QuoteForMessage(text));
  };
  auto number = [](std::string_view s, uint64_t* out) {
    auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
    return ec == std::errc() && end == s.data() + s.size() && !s.empty();
  };
  const size_t dash = text.find('-');
  uint64_t first = 0, last = 0;
  const std::string_view all(text);
  if (dash == std::string::npos) {
    if (!number(all, &first)) return bad("a seed N or a range A-B of unsigned integers");
    last = first;
  } else if (!number(all.substr(0, dash), &first) || !number(all.substr(dash + 1), &last)) {
    return bad("a seed N or a range A-B of unsigned integers");
  }
  if (last < first) return bad("a range A-B with A <= B");
  if (last - first >= kMaxSeeds)
    return bad("a range of at most " + std::to_string(kMaxSeeds) + " seeds");
  return std::pair{first, last};
}

// What one run says of the manager against a baseline B and the oracle: the fraction of the
// oracle's saving the manager achieves, (P_B - P_rtm) / (P_B - P_oracle); empty where the oracle
// saves nothing against B (P_oracle >= P_B), where a ratio has no meaning.
std::optional<double> OracleFraction(double p_base, double p_rtm, double p_oracle) {
  if (!(p_base - p_oracle > 0)) return std::nullopt;
  return (p_base - p_rtm) / (p_base - p_oracle);
}

// The bar "the manager's saving is at least `share` of the oracle's" read as what it says,
// P_B - P_rtm >= share (P_B - P_oracle): the same as fraction >= share where the oracle saves
// something, and still defined where it does not (then the manager must not spend more than B
// by more than share times the oracle's excess).
bool MeetsShare(double p_base, double p_rtm, double p_oracle, double share) {
  return p_base - p_rtm >= share * (p_base - p_oracle);
}

// The manager against one baseline in one run.
struct Versus {
  std::optional<double> fraction;             // OracleFraction
  bool meets_090 = false, meets_080 = false;  // MeetsShare at 0.9 and 0.8
};

Versus Compare(double p_base, double p_rtm, double p_oracle) {
  return {OracleFraction(p_base, p_rtm, p_oracle), MeetsShare(p_base, p_rtm, p_oracle, 0.9),
          MeetsShare(p_base, p_rtm, p_oracle, 0.8)};
}

double SavingPercent(double p_base, double p) { return p_base > 0 ? 100.0 * (1 - p / p_base) : 0; }

// Recovery after a platform event: the time from the event to the start of the first window of
// kRecoveryFrames scenario frames, none of them training, whose mean of fps / target is at
// least kRecoveredShare; the rest of the run when no window qualifies (not recovered).
constexpr int kRecoveryFrames = 8;
constexpr double kRecoveredShare = 0.98;

struct Recovery {
  double seconds = 0;
  bool recovered = true;
};

Recovery RecoveryAfter(const std::vector<rtm::SlotRecord>& trace, int first_scenario_frame,
                       double event_s) {
  const size_t n = trace.size();
  size_t i = static_cast<size_t>(std::max(0, first_scenario_frame));
  while (i < n && trace[i].time_s < event_s) ++i;
  for (; i + kRecoveryFrames <= n; ++i) {
    double share = 0;
    bool training = false;
    for (size_t k = i; k < i + kRecoveryFrames; ++k) {
      training = training || trace[k].training;
      share += (1000.0 / trace[k].latency_ms) / trace[k].target_fps;
    }
    if (!training && share / kRecoveryFrames >= kRecoveredShare) {
      return {std::max(0.0, trace[i].time_s - event_s), true};
    }
  }
  return {n > 0 ? std::max(0.0, trace.back().time_s - event_s) : 0.0, false};
}

struct SeedResult {
  uint64_t seed = 0;
  // Against dvfs-ideal (the equal-performance baseline: it meets every target) and against
  // dvfs-only (an ondemand-like governor, which may miss targets).
  Versus ideal, dvfs;
  double saving_vs_ideal_percent = 0, saving_vs_dvfs_percent = 0;
  double oracle_saving_vs_ideal_percent = 0, oracle_saving_vs_dvfs_percent = 0;
  // P_rtm / P_oracle - 1: what the manager spends over the noise-free optimum. Unlike the
  // fractions it stays well defined where the oracle saves little against a baseline.
  double over_oracle_percent = 0;
  double tracking_error_excl_overshoot_percent = 0;
  double deadline_miss_percent = 0;
  double latency_p95_ms = 0;
  // Deadline mode: the mean mode's misses and what the deadline mode's power costs over it.
  std::optional<double> mean_mode_miss_percent, deadline_power_cost_percent;
  std::vector<Recovery> recoveries;  // one per platform event
};

struct Spread {
  double min = 0, median = 0, max = 0;
};

Spread SpreadOf(const std::vector<double>& v) {
  if (v.empty()) return {};
  return {*std::min_element(v.begin(), v.end()), Median(v), *std::max_element(v.begin(), v.end())};
}

struct FractionSummary {
  Spread fraction;
  int undefined = 0;                    // runs whose oracle saves nothing against the baseline
  double share_090 = 0, share_080 = 0;  // of all runs meeting MeetsShare at 0.9 and 0.8
  Spread oracle_saving;                 // % vs the baseline: a small one makes the fraction noisy
};

struct Summary {
  std::string name;
  int runs = 0;
  FractionSummary ideal, dvfs;
  Spread over_oracle, tracking, miss;
  std::optional<Spread> mean_mode_miss, deadline_power_cost;
  std::optional<Spread> recovery_s;  // the slowest recovery of each run with events
  int not_recovered = 0;             // events after which no window qualified
};

FractionSummary SummariseFraction(const std::vector<Versus>& runs,
                                  const std::vector<double>& oracle_saving) {
  FractionSummary f;
  std::vector<double> defined;
  int at_090 = 0, at_080 = 0;
  for (const Versus& v : runs) {
    at_090 += v.meets_090;
    at_080 += v.meets_080;
    if (!v.fraction) {
      ++f.undefined;
      continue;
    }
    defined.push_back(*v.fraction);
  }
  f.fraction = SpreadOf(defined);
  f.oracle_saving = SpreadOf(oracle_saving);
  if (!runs.empty()) {
    f.share_090 = static_cast<double>(at_090) / static_cast<double>(runs.size());
    f.share_080 = static_cast<double>(at_080) / static_cast<double>(runs.size());
  }
  return f;
}

Summary Summarise(const std::string& name, const std::vector<SeedResult>& rs) {
  Summary s;
  s.name = name;
  s.runs = static_cast<int>(rs.size());
  std::vector<Versus> ideal, dvfs;
  std::vector<double> ideal_saving, dvfs_saving, over_oracle, tracking, miss, mean_miss, cost,
      recovery;
  for (const SeedResult& r : rs) {
    ideal.push_back(r.ideal), dvfs.push_back(r.dvfs);
    ideal_saving.push_back(r.oracle_saving_vs_ideal_percent);
    dvfs_saving.push_back(r.oracle_saving_vs_dvfs_percent);
    over_oracle.push_back(r.over_oracle_percent);
    tracking.push_back(r.tracking_error_excl_overshoot_percent);
    miss.push_back(r.deadline_miss_percent);
    if (r.mean_mode_miss_percent) mean_miss.push_back(*r.mean_mode_miss_percent);
    if (r.deadline_power_cost_percent) cost.push_back(*r.deadline_power_cost_percent);
    if (!r.recoveries.empty()) {
      double slowest = 0;
      for (const Recovery& e : r.recoveries) {
        slowest = std::max(slowest, e.seconds);
        s.not_recovered += !e.recovered;
      }
      recovery.push_back(slowest);
    }
  }
  s.ideal = SummariseFraction(ideal, ideal_saving);
  s.dvfs = SummariseFraction(dvfs, dvfs_saving);
  s.over_oracle = SpreadOf(over_oracle);
  s.tracking = SpreadOf(tracking);
  s.miss = SpreadOf(miss);
  if (!mean_miss.empty()) s.mean_mode_miss = SpreadOf(mean_miss);
  if (!cost.empty()) s.deadline_power_cost = SpreadOf(cost);
  if (!recovery.empty()) s.recovery_s = SpreadOf(recovery);
  return s;
}

Result<SeedResult> EvaluateSeed(const rtm::PlatformModel& m, uint64_t seed,
                                double deadline_quantile) {
  auto scaled = PlatformFig9Scenario(m, seed);
  if (!scaled.ok()) return scaled.status();
  rtm::ManagerOptions options;
  options.deadline_quantile = deadline_quantile;
  std::vector<rtm::RunResult> runs;
  for (rtm::PolicyKind policy : {rtm::PolicyKind::kManager, rtm::PolicyKind::kDvfsOnly,
                                 rtm::PolicyKind::kDvfsIdeal, rtm::PolicyKind::kOracle}) {
    auto r = RunOnPlatform(m, seed, scaled->scenario, policy, options);
    if (!r.ok()) return r.status();
    runs.push_back(std::move(*r));
  }
  const rtm::RunResult& rtm_run = runs[0];
  const double p_rtm = rtm_run.mean_power_w, p_dvfs = runs[1].mean_power_w,
               p_ideal = runs[2].mean_power_w, p_oracle = runs[3].mean_power_w;
  SeedResult s;
  s.seed = seed;
  s.ideal = Compare(p_ideal, p_rtm, p_oracle);
  s.dvfs = Compare(p_dvfs, p_rtm, p_oracle);
  s.saving_vs_ideal_percent = SavingPercent(p_ideal, p_rtm);
  s.saving_vs_dvfs_percent = SavingPercent(p_dvfs, p_rtm);
  s.oracle_saving_vs_ideal_percent = SavingPercent(p_ideal, p_oracle);
  s.oracle_saving_vs_dvfs_percent = SavingPercent(p_dvfs, p_oracle);
  if (p_oracle > 0) s.over_oracle_percent = 100.0 * (p_rtm / p_oracle - 1);
  s.tracking_error_excl_overshoot_percent = rtm_run.tracking_error_excl_overshoot_percent;
  s.deadline_miss_percent = rtm_run.deadline_miss_percent;
  s.latency_p95_ms = rtm_run.latency_p95_ms;
  if (deadline_quantile > 0) {
    auto mean_mode =
        RunOnPlatform(m, seed, scaled->scenario, rtm::PolicyKind::kManager, rtm::ManagerOptions{});
    if (!mean_mode.ok()) return mean_mode.status();
    s.mean_mode_miss_percent = mean_mode->deadline_miss_percent;
    if (mean_mode->mean_power_w > 0) {
      s.deadline_power_cost_percent = 100.0 * (p_rtm / mean_mode->mean_power_w - 1);
    }
  }
  for (const rtm::PlatformEvent& e : m.events) {
    s.recoveries.push_back(RecoveryAfter(rtm_run.trace, rtm_run.train_frames, e.time_s));
  }
  return s;
}

Json SpreadJson(const Spread& s) { return {{"min", s.min}, {"median", s.median}, {"max", s.max}}; }
Json SpreadJson(const std::optional<Spread>& s) { return s ? SpreadJson(*s) : Json(); }
Json OptionalJson(const std::optional<double>& v) { return v ? Json(*v) : Json(); }

Json FractionJson(const FractionSummary& f) {
  return {{"oracle_fraction", SpreadJson(f.fraction)},
          {"share_oracle_fraction_ge_0_9", f.share_090},
          {"share_oracle_fraction_ge_0_8", f.share_080},
          {"runs_without_oracle_saving", f.undefined},
          {"oracle_power_saving_percent", SpreadJson(f.oracle_saving)}};
}

Json SummaryJson(const Summary& s) {
  return {{"platform", s.name},
          {"runs", s.runs},
          {"vs_dvfs_ideal", FractionJson(s.ideal)},
          {"vs_dvfs_only", FractionJson(s.dvfs)},
          {"power_over_oracle_percent", SpreadJson(s.over_oracle)},
          {"tracking_error_excl_overshoot_percent", SpreadJson(s.tracking)},
          {"deadline_miss_percent", SpreadJson(s.miss)},
          {"mean_mode_deadline_miss_percent", SpreadJson(s.mean_mode_miss)},
          {"deadline_power_cost_percent", SpreadJson(s.deadline_power_cost)},
          {"recovery_s", SpreadJson(s.recovery_s)},
          {"events_not_recovered", s.not_recovered}};
}

Json SeedJson(const SeedResult& r) {
  Json recoveries = Json::array();
  for (const Recovery& e : r.recoveries) {
    recoveries.push_back({{"seconds", e.seconds}, {"recovered", e.recovered}});
  }
  return {{"seed", r.seed},
          {"oracle_fraction_vs_dvfs_ideal", OptionalJson(r.ideal.fraction)},
          {"oracle_fraction_vs_dvfs_only", OptionalJson(r.dvfs.fraction)},
          {"meets_0_9_vs_dvfs_ideal", r.ideal.meets_090},
          {"meets_0_8_vs_dvfs_ideal", r.ideal.meets_080},
          {"meets_0_9_vs_dvfs_only", r.dvfs.meets_090},
          {"meets_0_8_vs_dvfs_only", r.dvfs.meets_080},
          {"power_saving_vs_dvfs_ideal_percent", r.saving_vs_ideal_percent},
          {"power_saving_vs_dvfs_only_percent", r.saving_vs_dvfs_percent},
          {"oracle_power_saving_vs_dvfs_ideal_percent", r.oracle_saving_vs_ideal_percent},
          {"oracle_power_saving_vs_dvfs_only_percent", r.oracle_saving_vs_dvfs_percent},
          {"power_over_oracle_percent", r.over_oracle_percent},
          {"tracking_error_excl_overshoot_percent", r.tracking_error_excl_overshoot_percent},
          {"deadline_miss_percent", r.deadline_miss_percent},
          {"latency_p95_ms", r.latency_p95_ms},
          {"mean_mode_deadline_miss_percent", OptionalJson(r.mean_mode_miss_percent)},
          {"deadline_power_cost_percent", OptionalJson(r.deadline_power_cost_percent)},
          {"recoveries", recoveries}};
}

std::string SpreadText(const Spread& s, int digits) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.*f / %.*f / %.*f", digits, s.min, digits, s.median, digits,
                s.max);
  return buf;
}
std::string SpreadText(const std::optional<Spread>& s, int digits) {
  return s ? SpreadText(*s, digits) : std::string("-");
}

void PrintRow(const Summary& s, bool deadline_mode) {
  std::printf("| %s | %d | %s | %s | %.2f | %.2f | %d | %s | %.2f | %.2f | %s | %s | %s |",
              s.name.c_str(), s.runs, SpreadText(s.ideal.oracle_saving, 1).c_str(),
              SpreadText(s.ideal.fraction, 3).c_str(), s.ideal.share_090, s.ideal.share_080,
              s.ideal.undefined, SpreadText(s.dvfs.fraction, 3).c_str(), s.dvfs.share_090,
              s.dvfs.share_080, SpreadText(s.over_oracle, 1).c_str(),
              SpreadText(s.tracking, 2).c_str(), SpreadText(s.miss, 1).c_str());
  if (deadline_mode) {
    std::printf(" %s | %s |", SpreadText(s.mean_mode_miss, 1).c_str(),
                SpreadText(s.deadline_power_cost, 1).c_str());
  }
  std::string recovery = SpreadText(s.recovery_s, 1);
  if (s.not_recovered > 0) recovery += " (" + std::to_string(s.not_recovered) + " not recovered)";
  std::printf(" %s |\n", recovery.c_str());
}

int RunEvaluate(const EvaluateArgs& a) {
  auto seeds = ParseSeeds(a.seeds);
  if (!seeds.ok()) return Fail(seeds.status());
  if (Status s = CheckDeadlineQuantileFlag(a.deadline_quantile); !s.ok()) return Fail(s);
  std::vector<rtm::PlatformModel> models;
  for (const std::string& f : a.files) {
    auto m = rtm::LoadPlatformModel(f);
    if (!m.ok()) return Fail(m.status());
    models.push_back(std::move(*m));
  }
  std::vector<Summary> summaries;
  std::vector<SeedResult> all;
  Json files = Json::array();
  for (const rtm::PlatformModel& m : models) {
    std::vector<SeedResult> rs;
    for (uint64_t seed = seeds->first;; ++seed) {
      auto r = EvaluateSeed(m, seed, a.deadline_quantile);
      if (!r.ok()) return Fail(r.status());
      rs.push_back(std::move(*r));
      if (seed == seeds->second) break;
    }
    all.insert(all.end(), rs.begin(), rs.end());
    summaries.push_back(Summarise(m.name, rs));
    Json j = SummaryJson(summaries.back());
    Json per_seed = Json::array();
    for (const SeedResult& r : rs) per_seed.push_back(SeedJson(r));
    j["seeds"] = per_seed;
    files.push_back(j);
  }
  const Summary overall = Summarise("all", all);
  const bool deadline_mode = a.deadline_quantile > 0;
  if (a.json) {
    PrintJson({{"seeds", {seeds->first, seeds->second}},
               {"deadline_quantile", a.deadline_quantile},
               {"policies", {"rtm", "dvfs-only", "dvfs-ideal", "oracle"}},
               {"recovery", {{"frames", kRecoveryFrames}, {"share_of_target", kRecoveredShare}}},
               {"files", files},
               {"overall", SummaryJson(overall)}});
    return kExitOk;
  }
  std::printf(
      "| platform | runs | oracle's saving vs dvfs-ideal %%: min / median / max | manager's "
      "saving / oracle's, vs dvfs-ideal: min / median / max | share >= 0.9 | share >= 0.8 | "
      "runs without oracle saving | manager's / oracle's, vs dvfs-only: min / median / max | "
      "share >= 0.9 | share >= 0.8 | power over the oracle's %%: min / median / max | "
      "tracking error excl. overshoot %%: min / median / max | "
      "deadline miss %%: min / median / max |");
  if (deadline_mode) {
    std::printf(
        " mean mode's deadline miss %%: min / median / max | deadline mode's power cost "
        "over mean mode %%: min / median / max |");
  }
  std::printf(" recovery after events s: min / median / max |\n|");
  for (int c = 0; c < (deadline_mode ? 16 : 14); ++c) std::printf("---|");
  std::printf("\n");
  for (const Summary& s : summaries) PrintRow(s, deadline_mode);
  PrintRow(overall, deadline_mode);
  return kExitOk;
}

}  // namespace

void AddRtmEvaluateCommand(CLI::App& rtm, std::vector<Command>& commands) {
  auto args = std::make_shared<EvaluateArgs>();
  CLI::App* cmd = rtm.add_subcommand(
      "evaluate", "The manager vs dvfs-only and the oracle over platform files and seeds");
  cmd->add_option("FILE", args->files, "Platform JSON files")->required();
  cmd->add_option("--seeds", args->seeds, "Seed N or range A-B (at most 1000 seeds)")
      ->default_val("1-20");
  cmd->add_option("--deadline-quantile", args->deadline_quantile,
                  "Deadline mode: Q-quantile frame latency within 1/target (0: mean mode)")
      ->default_val(0);
  cmd->add_flag("--json", args->json, "Print JSON (with every seed's figures)");
  commands.push_back({cmd, [args] { return RunEvaluate(*args); }});
}

}  // namespace parvis::cli
