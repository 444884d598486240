// Simulated platforms: the range rules of a platform model, the ground-truth model, the noisy
// machine. Reading platform files: platform_file.cc.
#include "parvis/runtime/simulator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>

#include "parvis/core/message_text.h"
#include "platform_limits.h"

namespace parvis::rtm {
namespace {

using namespace platform_limits;

std::string LevelsText(const std::vector<int>& khz) {
  std::string s = "{";
  for (size_t i = 0; i < khz.size(); ++i) s += (i ? ", " : "") + std::to_string(khz[i]);
  return s + "}";
}

// ---- the ground truth ----

struct Truth {
  double latency_s = 0;
  double power_w = 0;
};

double Volt(const std::vector<double>& coefficients, double f_ghz) {
  double v = 0;
  for (size_t i = coefficients.size(); i-- > 0;) v = v * f_ghz + coefficients[i];
  return v;
}

// (a^p + b^p)^(1/p) without overflow for large p.
double SmoothMax(double a, double b, double p) {
  const double hi = std::max(a, b);
  const double lo = std::min(a, b);
  if (hi <= 0) return 0;
  return hi * std::pow(1.0 + std::pow(lo / hi, p), 1.0 / p);
}

// The model of docs/simulator.md. Preconditions: a valid model, 1 <= cores <= usable_cores.
// gcycles_scale: the events' parallel_gcycles_scale in force.
Truth Evaluate(const PlatformModel& m, int cores, int freq_khz, double gcycles_scale = 1.0) {
  const double f = freq_khz * 1e-6;  // GHz
  const double v = Volt(m.voltage_coefficients, f);
  const double v2 = v * v;
  double sum_speed = 0, sum_power = 0;
  int left = cores;
  for (const CoreType& t : m.core_types) {
    const int n = std::min(left, t.count);
    sum_speed += n * t.speed;
    sum_power += n * t.power;
    left -= n;
    if (left == 0) break;
  }
  const CoreType& first = m.core_types.front();
  const LatencyParams& l = m.latency;
  const double t_serial = l.serial_gcycles / (f * first.speed);
  const double t_compute = l.parallel_gcycles * gcycles_scale / (f * sum_speed);
  const double t_parallel = SmoothMax(t_compute, l.memory_floor_s, l.roofline_sharpness);
  const double t_contention =
      l.contention_mcycles_per_pair * 1e-3 * static_cast<double>(cores) * (cores - 1) / f;
  const double t = l.fixed_s + t_serial + t_parallel + t_contention;

  const double busy = first.power * t_serial + sum_power * t_compute;
  const double stalled = sum_power * (t_parallel - t_compute + t_contention);
  const PowerParams& p = m.power;
  const double power = p.static_w + p.leakage_w_per_v2 * v2 + p.uncore_w_per_ghz_v2 * v2 * f +
                       p.core_w_per_ghz_v2 * v2 * f * (busy + p.stall_activity * stalled) / t;
  return {t, power};
}

// freq_khz 0 on a single-level model (PlatformSpace: no frequency knob) is its only level.
int LevelIndex(const PlatformModel& m, int freq_khz) {
  if (freq_khz == 0 && m.freq_khz.size() == 1) return 0;
  auto it = std::find(m.freq_khz.begin(), m.freq_khz.end(), freq_khz);
  return it == m.freq_khz.end() ? -1 : static_cast<int>(it - m.freq_khz.begin());
}

Status CheckCores(const PlatformModel& m, int cores, const char* who) {
  if (cores < 1 || cores > m.usable_cores) {
    return InvalidArgumentError(std::string(who) + ": cores must be in [1, " +
                                std::to_string(m.usable_cores) + "] (usable cores of " + m.name +
                                "), got " + std::to_string(cores));
  }
  return Status::Ok();
}

Status LevelError(const PlatformModel& m, int freq_khz, const char* who) {
  return InvalidArgumentError(std::string(who) + ": freq_khz must be one of the levels of " +
                              m.name + " " + LevelsText(m.freq_khz) + " kHz, got " +
                              std::to_string(freq_khz));
}

// Standard normal pair by Box-Muller from two 64-bit draws: u1 in (0, 1], u2 in [0, 1).
std::pair<double, double> NormalPair(std::mt19937_64& rng) {
  constexpr double kTwoPow53 = 9007199254740992.0;
  const double u1 = (static_cast<double>(rng() >> 11) + 1.0) / kTwoPow53;
  const double u2 = static_cast<double>(rng() >> 11) / kTwoPow53;
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double a = 6.283185307179586476925 * u2;
  return {r * std::cos(a), r * std::sin(a)};
}

double Clamp(double z) { return std::clamp(z, -kNoiseClamp, kNoiseClamp); }

// The state after the events with time_s <= t.
struct EventState {
  double gcycles_scale = 1.0;
  int cap_level = 0;  // highest level allowed
};

// Index of the highest level <= khz; 0 if none (validation keeps caps >= the lowest level).
int CapLevel(const PlatformModel& m, int khz) {
  int level = 0;
  for (size_t i = 0; i < m.freq_khz.size(); ++i) {
    if (m.freq_khz[i] <= khz) level = static_cast<int>(i);
  }
  return level;
}

void ApplyEvent(const PlatformModel& m, const PlatformEvent& e, EventState* s) {
  if (e.parallel_gcycles_scale) s->gcycles_scale = *e.parallel_gcycles_scale;
  if (e.max_freq_khz) s->cap_level = CapLevel(m, *e.max_freq_khz);
}

EventState StateAt(const PlatformModel& m, double time_s) {
  EventState s{1.0, static_cast<int>(m.freq_khz.size()) - 1};
  for (const PlatformEvent& e : m.events) {
    if (e.time_s > time_s) break;
    ApplyEvent(m, e, &s);
  }
  return s;
}

double BestFps(const PlatformModel& m, const EventState& s) {
  double best = 0;
  for (int level = 0; level <= s.cap_level; ++level) {
    for (int c = 1; c <= m.usable_cores; ++c) {
      best = std::max(best, 1.0 / Evaluate(m, c, m.freq_khz[level], s.gcycles_scale).latency_s);
    }
  }
  return best;
}

}  // namespace

// ---- validation ----

Status ValidatePlatformModel(const PlatformModel& m, const std::string& source) {
  auto fail = [&](const std::string& key, const std::string& rule, const std::string& got) {
    return InvalidArgumentError(source + ": key '" + key + "' must be " + rule + ", got " + got);
  };
  // Every number is checked with !(in range) so NaN fails too.
  auto in_range = [&](const std::string& key, double v, double lo, double hi, bool lo_open) {
    const bool ok = (lo_open ? v > lo : v >= lo) && v <= hi;
    if (ok) return Status::Ok();
    return fail(
        key,
        "in " + std::string(lo_open ? "(" : "[") + NumText(lo, 10) + ", " + NumText(hi, 10) + "]",
        NumText(v, 10));
  };

  if (m.name.empty() || m.name.size() > kMaxNameBytes || HasControlByte(m.name)) {
    return fail("name", "1.." + std::to_string(kMaxNameBytes) + " bytes without control characters",
                QuoteForMessage(m.name));
  }
  if (m.core_count < 1 || m.core_count > kMaxCores) {
    return fail("core_count", "an integer in [1, " + std::to_string(kMaxCores) + "]",
                std::to_string(m.core_count));
  }
  if (m.usable_cores < 1 || m.usable_cores > m.core_count) {
    return fail("usable_cores",
                "an integer in [1, core_count = " + std::to_string(m.core_count) + "]",
                std::to_string(m.usable_cores));
  }

  if (m.freq_khz.empty() || m.freq_khz.size() > static_cast<size_t>(kMaxLevels)) {
    return fail("freq_mhz", "1.." + std::to_string(kMaxLevels) + " levels",
                std::to_string(m.freq_khz.size()) + " levels");
  }
  for (size_t i = 0; i < m.freq_khz.size(); ++i) {
    const std::string key = "freq_mhz[" + std::to_string(i) + "]";
    if (m.freq_khz[i] <= 0 || m.freq_khz[i] > kMaxFreqMhz * 1000) {
      return fail(key, "in (0, " + NumText(kMaxFreqMhz, 10) + "] MHz",
                  NumText(m.freq_khz[i] / 1000.0, 10));
    }
    if (i > 0 && m.freq_khz[i] <= m.freq_khz[i - 1]) {
      return fail("freq_mhz", "strictly ascending (to the kHz)",
                  NumText(m.freq_khz[i] / 1000.0, 10) + " after " +
                      NumText(m.freq_khz[i - 1] / 1000.0, 10) + " at index " + std::to_string(i));
    }
  }

  if (m.voltage_coefficients.empty() ||
      m.voltage_coefficients.size() > static_cast<size_t>(kMaxVoltCoefficients)) {
    return fail("voltage_coefficients",
                "1.." + std::to_string(kMaxVoltCoefficients) + " polynomial coefficients",
                std::to_string(m.voltage_coefficients.size()));
  }
  for (size_t i = 0; i < m.voltage_coefficients.size(); ++i) {
    if (!std::isfinite(m.voltage_coefficients[i])) {
      return fail("voltage_coefficients[" + std::to_string(i) + "]", "finite",
                  NumText(m.voltage_coefficients[i], 10));
    }
  }
  double prev_v = 0;
  for (size_t i = 0; i < m.freq_khz.size(); ++i) {
    const double v = Volt(m.voltage_coefficients, m.freq_khz[i] * 1e-6);
    const std::string at =
        " at freq_mhz[" + std::to_string(i) + "] = " + NumText(m.freq_khz[i] / 1000.0, 10);
    if (!(v > 0 && v <= kMaxVolt)) {
      return fail("voltage_coefficients", "a curve giving (0, " + NumText(kMaxVolt, 10) + "] V",
                  NumText(v, 10) + " V" + at);
    }
    if (i > 0 && v < prev_v) {
      return fail("voltage_coefficients", "a curve non-decreasing over the levels",
                  NumText(v, 10) + " V" + at + " after " + NumText(prev_v, 10) + " V");
    }
    prev_v = v;
  }

  if (m.core_types.empty() || m.core_types.size() > static_cast<size_t>(kMaxCoreTypes)) {
    return fail("core_types", "1.." + std::to_string(kMaxCoreTypes) + " groups",
                std::to_string(m.core_types.size()));
  }
  int64_t total = 0;
  for (size_t i = 0; i < m.core_types.size(); ++i) {
    const std::string prefix = "core_types[" + std::to_string(i) + "].";
    const CoreType& t = m.core_types[i];
    if (t.count < 1 || t.count > kMaxCores) {
      return fail(prefix + "count", "an integer in [1, " + std::to_string(kMaxCores) + "]",
                  std::to_string(t.count));
    }
    PARVIS_RETURN_IF_ERROR(in_range(prefix + "speed", t.speed, 0, 100, true));
    PARVIS_RETURN_IF_ERROR(in_range(prefix + "power", t.power, 0, 100, false));
    total += t.count;
  }
  if (total != m.usable_cores) {
    return fail("core_types",
                "groups whose counts sum to usable_cores = " + std::to_string(m.usable_cores),
                "a sum of " + std::to_string(total));
  }

  const LatencyParams& l = m.latency;
  PARVIS_RETURN_IF_ERROR(in_range("latency.fixed_s", l.fixed_s, 0, kMaxSeconds, false));
  PARVIS_RETURN_IF_ERROR(
      in_range("latency.serial_gcycles", l.serial_gcycles, 0, kMaxGcycles, false));
  PARVIS_RETURN_IF_ERROR(
      in_range("latency.parallel_gcycles", l.parallel_gcycles, 0, kMaxGcycles, true));
  PARVIS_RETURN_IF_ERROR(
      in_range("latency.memory_floor_s", l.memory_floor_s, 0, kMaxSeconds, false));
  PARVIS_RETURN_IF_ERROR(
      in_range("latency.roofline_sharpness", l.roofline_sharpness, 1, 64, false));
  PARVIS_RETURN_IF_ERROR(in_range("latency.contention_mcycles_per_pair",
                                  l.contention_mcycles_per_pair, 0, kMaxGcycles, false));

  const PowerParams& p = m.power;
  PARVIS_RETURN_IF_ERROR(in_range("power.static_w", p.static_w, 0, kMaxWatts, false));
  PARVIS_RETURN_IF_ERROR(
      in_range("power.leakage_w_per_v2", p.leakage_w_per_v2, 0, kMaxWatts, false));
  PARVIS_RETURN_IF_ERROR(
      in_range("power.uncore_w_per_ghz_v2", p.uncore_w_per_ghz_v2, 0, kMaxWatts, false));
  PARVIS_RETURN_IF_ERROR(
      in_range("power.core_w_per_ghz_v2", p.core_w_per_ghz_v2, 0, kMaxWatts, false));
  PARVIS_RETURN_IF_ERROR(in_range("power.stall_activity", p.stall_activity, 0, 1, false));
  // All-zero power would make every point cost nothing: no sensor could measure it.
  if (!(Evaluate(m, 1, m.freq_khz.front()).power_w > 0)) {
    return fail("power", "parameters giving positive power", "0 W at 1 core, lowest level");
  }

  PARVIS_RETURN_IF_ERROR(
      in_range("noise.latency_sigma", m.noise.latency_sigma, 0, kMaxSigma, false));
  PARVIS_RETURN_IF_ERROR(in_range("noise.power_sigma", m.noise.power_sigma, 0, kMaxSigma, false));

  PARVIS_RETURN_IF_ERROR(
      in_range("transition.freq_change_ms", m.transition.freq_change_ms, 0, kMaxSettleMs, false));
  PARVIS_RETURN_IF_ERROR(
      in_range("transition.cores_change_ms", m.transition.cores_change_ms, 0, kMaxSettleMs, false));

  if (m.events.size() > static_cast<size_t>(kMaxEvents)) {
    return fail("events", "0.." + std::to_string(kMaxEvents) + " events",
                std::to_string(m.events.size()));
  }
  for (size_t i = 0; i < m.events.size(); ++i) {
    const std::string prefix = "events[" + std::to_string(i) + "].";
    const PlatformEvent& e = m.events[i];
    PARVIS_RETURN_IF_ERROR(in_range(prefix + "time_s", e.time_s, 0, kMaxEventTimeS, false));
    if (i > 0 && !(e.time_s > m.events[i - 1].time_s)) {
      return fail(prefix + "time_s",
                  "strictly greater than events[" + std::to_string(i - 1) +
                      "].time_s = " + NumText(m.events[i - 1].time_s, 10),
                  NumText(e.time_s, 10));
    }
    if (!e.parallel_gcycles_scale && !e.max_freq_khz) {
      return fail(prefix.substr(0, prefix.size() - 1),
                  "an event setting parallel_gcycles_scale or max_freq_mhz", "neither");
    }
    if (e.parallel_gcycles_scale) {
      PARVIS_RETURN_IF_ERROR(in_range(prefix + "parallel_gcycles_scale", *e.parallel_gcycles_scale,
                                      kMinGcyclesScale, kMaxGcyclesScale, false));
    }
    if (e.max_freq_khz) {
      PARVIS_RETURN_IF_ERROR(in_range(prefix + "max_freq_mhz", *e.max_freq_khz / 1000.0,
                                      m.freq_khz.front() / 1000.0, kMaxFreqMhz, false));
    }
  }
  return Status::Ok();
}

// ---- the noise-free model ----

KnobSpace PlatformSpace(const PlatformModel& m) {
  KnobSpace s;
  s.max_cores = m.usable_cores;
  // The cores' speeds in activation order, where they differ (the file's core_types).
  std::vector<double> speed;
  for (const CoreType& t : m.core_types) speed.insert(speed.end(), t.count, t.speed);
  speed.resize(std::min(speed.size(), static_cast<size_t>(std::max(0, m.usable_cores))));
  if (std::adjacent_find(speed.begin(), speed.end(), std::not_equal_to<>()) != speed.end()) {
    s.core_capacity = std::move(speed);
  }
  // One level is no knob: the manager then models cores alone (as on a machine without cpufreq).
  if (m.freq_khz.size() == 1) return s;
  s.freq_khz = m.freq_khz;
  for (int khz : m.freq_khz) s.volt.push_back(PlatformVolt(m, khz));
  return s;
}

double PlatformVolt(const PlatformModel& m, int freq_khz) {
  return Volt(m.voltage_coefficients, freq_khz * 1e-6);
}

Result<OperatingPoint> TruePoint(const PlatformModel& model, const Knobs& knobs, double time_s) {
  PARVIS_RETURN_IF_ERROR(ValidatePlatformModel(model));
  if (!(std::isfinite(time_s) && time_s >= 0)) {
    return InvalidArgumentError("TruePoint: time_s must be finite and >= 0, got " +
                                NumText(time_s, 10));
  }
  PARVIS_RETURN_IF_ERROR(CheckCores(model, knobs.cores, "TruePoint"));
  const int level = LevelIndex(model, knobs.freq_khz);
  if (level < 0) return LevelError(model, knobs.freq_khz, "TruePoint");
  const EventState s = StateAt(model, time_s);
  const Truth t =
      Evaluate(model, knobs.cores, model.freq_khz[std::min(level, s.cap_level)], s.gcycles_scale);
  return OperatingPoint{
      .fps = 1.0 / t.latency_s, .power_w = t.power_w, .latency_ms = t.latency_s * 1000.0};
}

Result<double> WorstCaseBestFps(const PlatformModel& model) {
  PARVIS_RETURN_IF_ERROR(ValidatePlatformModel(model));
  double worst = BestFps(model, StateAt(model, 0));
  for (const PlatformEvent& e : model.events) {
    worst = std::min(worst, BestFps(model, StateAt(model, e.time_s)));
  }
  return worst;
}

std::vector<PaperPoint> PaperCalibrationPoints() {
  // Section 5.2 (Figure 8a search path) and Table II (p2, p4).
  return {{.cores = 1, .freq_mhz = 619, .fps = 0.017, .power_w = 11.0},
          {.cores = 8, .freq_mhz = 619, .fps = 0.12, .power_w = 13.0},
          {.cores = 16, .freq_mhz = 857, .fps = 0.327, .power_w = 23.35},
          {.cores = 32, .freq_mhz = 667, .fps = 0.456, .power_w = 23.01},
          {.cores = 41, .freq_mhz = 1238, .fps = 0.99, .power_w = 57.0}};
}

// ---- the simulated machine ----

class SimulatedPlatform::Knob final : public FrequencyKnob {
 public:
  explicit Knob(SimulatedPlatform& p) : p_(p) {}
  std::vector<int> AvailableKhz() const override { return p_.model_.freq_khz; }
  Status SetKhz(int freq_khz) override { return p_.SetLevel(freq_khz); }
  Result<int> CurrentKhz() const override { return p_.model_.freq_khz[p_.RunningLevel()]; }
  Status Restore() override { return p_.SetLevel(p_.model_.freq_khz.back()); }

 private:
  SimulatedPlatform& p_;
};

class SimulatedPlatform::Sensor final : public PowerSensor {
 public:
  explicit Sensor(const SimulatedPlatform& p) : p_(p) {}
  std::string Name() const override { return "simulated " + p_.model_.name; }
  Result<double> EnergyJ() override { return p_.energy_j_; }

 private:
  const SimulatedPlatform& p_;
};

Result<std::unique_ptr<SimulatedPlatform>> SimulatedPlatform::Create(PlatformModel model,
                                                                     std::optional<uint64_t> seed) {
  PARVIS_RETURN_IF_ERROR(ValidatePlatformModel(model));
  const uint64_t s = seed.value_or(model.noise.seed);
  return std::unique_ptr<SimulatedPlatform>(new SimulatedPlatform(std::move(model), s));
}

SimulatedPlatform::SimulatedPlatform(PlatformModel model, uint64_t seed)
    : model_(std::move(model)),
      rng_(seed),
      knob_(std::make_unique<Knob>(*this)),
      sensor_(std::make_unique<Sensor>(*this)),
      level_(static_cast<int>(model_.freq_khz.size()) - 1),
      cap_level_(level_) {
  ApplyEvents();  // events at time 0
}

void SimulatedPlatform::ApplyEvents() {
  while (next_event_ < static_cast<int64_t>(model_.events.size()) &&
         model_.events[next_event_].time_s <= now_s_ - schedule_start_s_.value_or(0.0)) {
    EventState s{gcycles_scale_, cap_level_};
    ApplyEvent(model_, model_.events[next_event_], &s);
    gcycles_scale_ = s.gcycles_scale;
    cap_level_ = s.cap_level;
    ++next_event_;
  }
}

void SimulatedPlatform::ScheduleStarts() {
  if (!schedule_start_s_) schedule_start_s_ = now_s_;
}

Result<OperatingPoint> SimulatedPlatform::TruePointNow(const Knobs& knobs) const {
  PARVIS_RETURN_IF_ERROR(CheckCores(model_, knobs.cores, "TruePointNow"));
  const int level = LevelIndex(model_, knobs.freq_khz);
  if (level < 0) return LevelError(model_, knobs.freq_khz, "TruePointNow");
  const Truth t =
      Evaluate(model_, knobs.cores, model_.freq_khz[std::min(level, cap_level_)], gcycles_scale_);
  return OperatingPoint{
      .fps = 1.0 / t.latency_s, .power_w = t.power_w, .latency_ms = t.latency_s * 1000.0};
}

SimulatedPlatform::~SimulatedPlatform() = default;

FrequencyKnob& SimulatedPlatform::frequency_knob() { return *knob_; }
PowerSensor& SimulatedPlatform::power_sensor() { return *sensor_; }

KnobSpace SimulatedPlatform::Space() const { return PlatformSpace(model_); }

Status SimulatedPlatform::SetLevel(int freq_khz) {
  const int level = LevelIndex(model_, freq_khz);
  if (level < 0) return LevelError(model_, freq_khz, "SetKhz");
  if (level != level_) pending_settle_s_ += model_.transition.freq_change_ms * 1e-3;
  level_ = level;
  return Status::Ok();
}

Result<FrameMeasurement> SimulatedPlatform::RunFrame(const Knobs& knobs) {
  PARVIS_RETURN_IF_ERROR(CheckCores(model_, knobs.cores, "RunFrame"));
  if (knobs.freq_khz != 0) {
    if (LevelIndex(model_, knobs.freq_khz) < 0) {
      return LevelError(model_, knobs.freq_khz, "RunFrame");
    }
    PARVIS_RETURN_IF_ERROR(SetLevel(knobs.freq_khz));
  }
  if (last_cores_ != 0 && knobs.cores != last_cores_) {
    pending_settle_s_ += model_.transition.cores_change_ms * 1e-3;
  }
  last_cores_ = knobs.cores;

  const Truth truth =
      Evaluate(model_, knobs.cores, model_.freq_khz[RunningLevel()], gcycles_scale_);
  // Always two draws per frame, whatever the sigmas, so a seed gives the same stream.
  const auto [z_latency, z_power] = NormalPair(rng_);
  const double latency_s =
      truth.latency_s * (1.0 + model_.noise.latency_sigma * Clamp(z_latency)) + pending_settle_s_;
  const double power_w = truth.power_w * (1.0 + model_.noise.power_sigma * Clamp(z_power));
  pending_settle_s_ = 0;

  const double energy_j = power_w * latency_s;
  now_s_ += latency_s;
  energy_j_ += energy_j;
  ++frames_;
  ApplyEvents();
  FrameMeasurement m;
  m.latency_ms = latency_s * 1000.0;
  m.energy_j = energy_j;
  m.power_w = power_w;
  return m;
}

Result<std::optional<double>> SimulatedPlatform::Idle(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) {
    return InvalidArgumentError("SimulatedPlatform::Idle: seconds must be finite and >= 0, got " +
                                std::to_string(seconds));
  }
  const double f = model_.freq_khz[RunningLevel()] / 1e6;
  const double v = PlatformVolt(model_, model_.freq_khz[RunningLevel()]);
  const PowerParams& p = model_.power;
  const double idle_w = p.static_w + p.leakage_w_per_v2 * v * v + p.uncore_w_per_ghz_v2 * v * v * f;
  const double energy_j = idle_w * seconds;
  now_s_ += seconds;
  energy_j_ += energy_j;
  ApplyEvents();
  return std::optional<double>(energy_j);
}

}  // namespace parvis::rtm