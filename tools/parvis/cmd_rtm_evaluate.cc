// parvis rtm evaluate FILE... [--seeds A-B] [--json]
// The manager against the oracle on many platform files and seeds: for each file and seed the
// scaled Figure-9 scenario of `rtm simulate` (rtm_scenario.h) under rtm, dvfs-only and oracle,
// then per file and overall the distribution over seeds (docs/runtime-manager.md,
// "Generalisation").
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

struct SeedResult {
  uint64_t seed = 0;
  // (P_dvfs - P_rtm) / (P_dvfs - P_oracle); empty where the oracle saves nothing (<= 0): there
  // the fraction has no meaning, and such a run counts as below every bar.
  std::optional<double> oracle_fraction;
  double power_saving_percent = 0;         // rtm vs dvfs-only
  double oracle_power_saving_percent = 0;  // oracle vs dvfs-only
  double tracking_error_excl_overshoot_percent = 0;
  double deadline_miss_percent = 0;
};

struct Spread {
  double min = 0, median = 0, max = 0;
};

Spread SpreadOf(const std::vector<double>& v) {
  if (v.empty()) return {};
  return {*std::min_element(v.begin(), v.end()), Median(v), *std::max_element(v.begin(), v.end())};
}

struct Summary {
  std::string name;
  int runs = 0;
  int undefined = 0;  // runs whose oracle saves nothing
  Spread fraction, tracking, miss;
  Spread oracle_saving;                 // % vs dvfs-only: a small one makes the fraction noisy
  double share_090 = 0, share_080 = 0;  // of all runs
};

Summary Summarise(const std::string& name, const std::vector<SeedResult>& rs) {
  Summary s;
  s.name = name;
  s.runs = static_cast<int>(rs.size());
  std::vector<double> fraction, tracking, miss, oracle_saving;
  int at_090 = 0, at_080 = 0;
  for (const SeedResult& r : rs) {
    if (r.oracle_fraction) {
      fraction.push_back(*r.oracle_fraction);
      at_090 += *r.oracle_fraction >= 0.9;
      at_080 += *r.oracle_fraction >= 0.8;
    } else {
      ++s.undefined;
    }
    oracle_saving.push_back(r.oracle_power_saving_percent);
    tracking.push_back(r.tracking_error_excl_overshoot_percent);
    miss.push_back(r.deadline_miss_percent);
  }
  s.fraction = SpreadOf(fraction);
  s.tracking = SpreadOf(tracking);
  s.miss = SpreadOf(miss);
  s.oracle_saving = SpreadOf(oracle_saving);
  if (s.runs > 0) {
    s.share_090 = static_cast<double>(at_090) / s.runs;
    s.share_080 = static_cast<double>(at_080) / s.runs;
  }
  return s;
}

Result<SeedResult> EvaluateSeed(const rtm::PlatformModel& m, uint64_t seed) {
  auto scaled = PlatformFig9Scenario(m, seed);
  if (!scaled.ok()) return scaled.status();
  std::vector<rtm::RunResult> runs;
  for (rtm::PolicyKind policy :
       {rtm::PolicyKind::kManager, rtm::PolicyKind::kDvfsOnly, rtm::PolicyKind::kOracle}) {
    auto r = RunOnPlatform(m, seed, scaled->scenario, policy, rtm::ManagerOptions{});
    if (!r.ok()) return r.status();
    runs.push_back(std::move(*r));
  }
  const double p_rtm = runs[0].mean_power_w, p_dvfs = runs[1].mean_power_w,
               p_oracle = runs[2].mean_power_w;
  SeedResult s;
  s.seed = seed;
  if (p_dvfs > 0) {
    s.power_saving_percent = 100.0 * (1 - p_rtm / p_dvfs);
    s.oracle_power_saving_percent = 100.0 * (1 - p_oracle / p_dvfs);
  }
  if (p_dvfs - p_oracle > 0) s.oracle_fraction = (p_dvfs - p_rtm) / (p_dvfs - p_oracle);
  s.tracking_error_excl_overshoot_percent = runs[0].tracking_error_excl_overshoot_percent;
  s.deadline_miss_percent = runs[0].deadline_miss_percent;
  return s;
}

Json SpreadJson(const Spread& s) { return {{"min", s.min}, {"median", s.median}, {"max", s.max}}; }

Json SummaryJson(const Summary& s) {
  return {{"platform", s.name},
          {"runs", s.runs},
          {"runs_without_oracle_saving", s.undefined},
          {"oracle_fraction", SpreadJson(s.fraction)},
          {"share_oracle_fraction_ge_0_9", s.share_090},
          {"share_oracle_fraction_ge_0_8", s.share_080},
          {"oracle_power_saving_percent", SpreadJson(s.oracle_saving)},
          {"tracking_error_excl_overshoot_percent", SpreadJson(s.tracking)},
          {"deadline_miss_percent", SpreadJson(s.miss)}};
}

void PrintRow(const Summary& s) {
  std::printf(
      "| %s | %d | %.1f / %.1f / %.1f | %.3f / %.3f / %.3f | %.2f | %.2f | %.2f / %.2f / "
      "%.2f | %.1f / %.1f / %.1f | %d |\n",
      s.name.c_str(), s.runs, s.oracle_saving.min, s.oracle_saving.median, s.oracle_saving.max,
      s.fraction.min, s.fraction.median, s.fraction.max, s.share_090, s.share_080, s.tracking.min,
      s.tracking.median, s.tracking.max, s.miss.min, s.miss.median, s.miss.max, s.undefined);
}

int RunEvaluate(const EvaluateArgs& a) {
  auto seeds = ParseSeeds(a.seeds);
  if (!seeds.ok()) return Fail(seeds.status());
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
      auto r = EvaluateSeed(m, seed);
      if (!r.ok()) return Fail(r.status());
      rs.push_back(*r);
      if (seed == seeds->second) break;
    }
    all.insert(all.end(), rs.begin(), rs.end());
    summaries.push_back(Summarise(m.name, rs));
    Json j = SummaryJson(summaries.back());
    Json per_seed = Json::array();
    for (const SeedResult& r : rs) {
      per_seed.push_back(
          {{"seed", r.seed},
           {"oracle_fraction", r.oracle_fraction ? Json(*r.oracle_fraction) : Json()},
           {"power_saving_percent", r.power_saving_percent},
           {"oracle_power_saving_percent", r.oracle_power_saving_percent},
           {"tracking_error_excl_overshoot_percent", r.tracking_error_excl_overshoot_percent},
           {"deadline_miss_percent", r.deadline_miss_percent}});
    }
    j["seeds"] = per_seed;
    files.push_back(j);
  }
  const Summary overall = Summarise("all", all);
  if (a.json) {
    PrintJson({{"seeds", {seeds->first, seeds->second}},
               {"policies", {"rtm", "dvfs-only", "oracle"}},
               {"files", files},
               {"overall", SummaryJson(overall)}});
    return kExitOk;
  }
  std::printf(
      "| platform | runs | oracle's saving vs dvfs-only %%: min / median / max | "
      "manager's saving / oracle's: min / median / max | share >= 0.9 | share >= 0.8 | "
      "tracking error excl. overshoot %%: min / median / max | deadline miss %%: min / "
      "median / max | runs without oracle saving |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const Summary& s : summaries) PrintRow(s);
  PrintRow(overall);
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
  cmd->add_flag("--json", args->json, "Print JSON (with every seed's figures)");
  commands.push_back({cmd, [args] { return RunEvaluate(*args); }});
}

}  // namespace parvis::cli
