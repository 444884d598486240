// libFuzzer target: platform files (ParsePlatformModel, include/parvis/runtime/simulator.h).
// A parsed model must pass ValidatePlatformModel, and the simulator built from it must give a
// finite, positive operating point at both corners of its knob space and run a frame.
// docs/fuzzing.md.
#include <cmath>
#include <string>

#include "fuzz_util.h"
#include "parvis/runtime/simulator.h"

namespace {

using parvis::fuzz::CheckError;

void CheckPoint(const parvis::rtm::PlatformModel& m, parvis::rtm::Knobs k) {
  auto p = parvis::rtm::TruePoint(m, k);
  FUZZ_CHECK(p.ok(), "TruePoint refused valid knobs of a valid model: " + p.status().message());
  FUZZ_CHECK(std::isfinite(p->fps) && p->fps > 0 && std::isfinite(p->latency_ms) &&
                 p->latency_ms > 0 && std::isfinite(p->power_w) && p->power_w >= 0,
             "operating point not finite/positive: fps " + std::to_string(p->fps) + " latency " +
                 std::to_string(p->latency_ms) + " ms, power " + std::to_string(p->power_w) +
                 " W");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string kSource = "fuzz-platform.json";
  const std::string text(parvis::fuzz::AsText(data, size));
  auto model = parvis::rtm::ParsePlatformModel(text, kSource);
  if (!model.ok()) {
    CheckError(model.status(), kSource);
    return 0;
  }
  const parvis::rtm::PlatformModel& m = *model;
  const parvis::Status valid = parvis::rtm::ValidatePlatformModel(m, kSource);
  FUZZ_CHECK(valid.ok(), "a parsed model fails validation: " + valid.message());
  const parvis::rtm::KnobSpace space = parvis::rtm::PlatformSpace(m);
  // One level is no knob (PlatformSpace); otherwise every level is in the space.
  FUZZ_CHECK(space.max_cores == m.usable_cores &&
                 space.freq_khz.size() == (m.freq_khz.size() == 1 ? 0 : m.freq_khz.size()) &&
                 space.volt.size() == space.freq_khz.size() &&
                 (space.core_capacity.empty() ||
                  space.core_capacity.size() == static_cast<size_t>(space.max_cores)),
             "PlatformSpace disagrees with the model");
  CheckPoint(m, {.cores = 1, .freq_khz = m.freq_khz.front()});
  CheckPoint(m, {.cores = space.max_cores, .freq_khz = m.freq_khz.back()});
  // The events' states: the last event's time gives the final state.
  if (!m.events.empty()) {
    auto p = parvis::rtm::TruePoint(m, {.cores = space.max_cores, .freq_khz = m.freq_khz.back()},
                                    m.events.back().time_s);
    FUZZ_CHECK(p.ok() && std::isfinite(p->fps) && p->fps > 0,
               "TruePoint after the events not finite/positive");
    auto best = parvis::rtm::WorstCaseBestFps(m);
    FUZZ_CHECK(best.ok() && std::isfinite(*best) && *best > 0, "WorstCaseBestFps not positive");
  }

  auto sim = parvis::rtm::SimulatedPlatform::Create(m);
  FUZZ_CHECK(sim.ok(), "Create refused a valid model: " + sim.status().message());
  auto frame = (*sim)->RunFrame({.cores = space.max_cores, .freq_khz = 0});
  FUZZ_CHECK(frame.ok(), "RunFrame failed: " + frame.status().message());
  FUZZ_CHECK(std::isfinite(frame->latency_ms) && frame->latency_ms > 0,
             "frame latency " + std::to_string(frame->latency_ms));
  FUZZ_CHECK(frame->energy_j.has_value() && std::isfinite(*frame->energy_j) &&
                 *frame->energy_j >= 0,
             "frame energy not finite/non-negative");
  return 0;
}
