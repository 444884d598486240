// Simulated platforms: a ground-truth latency and power model of a multi-core machine running
// the disparity-estimation workload, with seeded measurement noise and a simulated clock, so the
// run-time manager can be tested and the paper's experiments reproduced without the hardware.
//
// The built-in platform "xeon-phi" is calibrated to the 61-core Intel Xeon Phi of the paper
// (docs/simulator.md has the equations, every parameter and the calibration table); other
// platforms are JSON files of the same format (data/platforms/*.json).
//
//   auto model = parvis::rtm::BuiltinPlatform("xeon-phi");          // Result<PlatformModel>
//   auto truth = parvis::rtm::TruePoint(*model, {.cores = 41, .freq_khz = 1238000});
//   // truth->fps ~ 0.9, truth->power_w ~ 53 (noise-free)
//   auto sim = parvis::rtm::SimulatedPlatform::Create(*model);     // seeded from the model
//   auto m = (*sim)->RunFrame({.cores = 16, .freq_khz = 857000});   // noisy, advances the clock
//   double joules = *(*sim)->power_sensor().EnergyJ();
//
// Nothing here is thread-safe: a SimulatedPlatform has one owner (the manager's loop).
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/runtime/platform.h"

namespace parvis::rtm {

// A group of identical cores. Cores are activated in file order: Knobs::cores = c uses the first
// c cores of the concatenated groups (big cores first on a big.LITTLE part).
struct CoreType {
  int count = 1;       // >= 1
  double speed = 1.0;  // throughput relative to a reference core, (0, 100]
  double power = 1.0;  // dynamic power relative to a reference core at the same v and f, [0, 100]
};

// Latency of one frame (seconds), f in GHz, c active cores; see docs/simulator.md.
//   t = fixed_s + serial_gcycles / (f * speed_0)
//       + smoothmax_p(parallel_gcycles / (f * S(c)), memory_floor_s)
//       + contention_mcycles_per_pair * 1e-3 * c * (c - 1) / f
// S(c) = sum of the speeds of the first c cores; smoothmax_p(a, b) = (a^p + b^p)^(1/p).
struct LatencyParams {
  double fixed_s = 0.0;                      // per-frame time independent of knobs, >= 0
  double serial_gcycles = 0.0;               // single-threaded work, >= 0
  double parallel_gcycles = 1.0;             // work split over the active cores, > 0
  double memory_floor_s = 0.0;               // memory-bandwidth bound of the parallel part, >= 0
  double roofline_sharpness = 4.0;           // p of the smooth max, [1, 64]
  double contention_mcycles_per_pair = 0.0;  // ring/coherence cost per pair of cores, >= 0
};

// Power (watts), v the voltage at f:
//   P = static_w + leakage_w_per_v2 * v^2 + uncore_w_per_ghz_v2 * v^2 * f
//       + core_w_per_ghz_v2 * v^2 * f * (busy + stall_activity * stalled) / t
// busy / stalled: power-weighted core-seconds per frame spent computing / waiting on memory.
struct PowerParams {
  double static_w = 0.0;             // board, memory: constant, >= 0
  double leakage_w_per_v2 = 0.0;     // leakage of the whole chip, >= 0
  double uncore_w_per_ghz_v2 = 0.0;  // ring, memory controllers, clock tree of the island, >= 0
  double core_w_per_ghz_v2 = 1.0;    // dynamic power of one busy reference core, >= 0
  double stall_activity = 0.5;       // share of busy power a memory-stalled core draws, [0, 1]
};

// Relative Gaussian noise on every measured frame: latency * (1 + latency_sigma * z1),
// power * (1 + power_sigma * z2), z standard normal clamped to [-4, 4] (unbiased).
struct NoiseParams {
  double latency_sigma = 0.0;  // [0, 0.2]
  double power_sigma = 0.0;    // [0, 0.2]
  uint64_t seed = 1;           // default seed of SimulatedPlatform::Create
};

// Settling cost of knob changes, added to the next frame (its latency and its energy).
struct TransitionParams {
  double freq_change_ms = 0.0;   // per frequency change, [0, 10000]
  double cores_change_ms = 0.0;  // per change of the active core count, [0, 10000]
};

// A change of the platform at a simulated time (the file's "events" array). Each field left
// empty keeps its current value. Values are relative to the file, not to the previous event:
// two events of scale 1.4 make the workload 40 % harder, not 96 %.
struct PlatformEvent {
  double time_s = 0;  // simulated seconds since SimulatedPlatform::Create, [0, 1e6]
  // From then on latency.parallel_gcycles is the file's value times this, [0.01, 100].
  std::optional<double> parallel_gcycles_scale;
  // A thermal cap: from then on a level above it runs at the highest level <= it (silently, as
  // throttling hardware does). [lowest level, 100000 MHz]; the highest level lifts the cap.
  std::optional<int> max_freq_khz;
};

// A parsed platform file (format: docs/simulator.md). freq_khz are the file's freq_mhz levels
// rounded to whole kHz.
struct PlatformModel {
  std::string name;
  std::string description;
  int core_count = 1;                        // physical cores, [1, 4096]
  int usable_cores = 1;                      // cores the workload may use, [1, core_count]
  std::vector<int> freq_khz;                 // ascending, 1..64 levels
  std::vector<double> voltage_coefficients;  // v(V) = sum_i a_i * f_GHz^i, 1..4 coefficients
  std::vector<CoreType> core_types;          // counts sum to usable_cores
  LatencyParams latency;
  PowerParams power;
  NoiseParams noise;
  TransitionParams transition;
  std::vector<PlatformEvent> events;  // time_s strictly ascending, 0..64 events
};

// Reads and validates a platform file: ReadFileBounded(path, kMaxJsonFileBytes), then
// ParsePlatformModel. NotFound (missing file), InvalidArgument (not a regular file: a folder,
// a FIFO; larger than 4 MiB), IoError (unreadable), then ParsePlatformModel's errors.
PARVIS_API Result<PlatformModel> LoadPlatformModel(const std::string& path);

// Parses platform JSON text; `source` names it in error messages (a path, "built-in ...").
// DataLoss: not JSON, nested deeper than 32 or a string longer than 4096 bytes
// (CheckJsonLimits), a number a double cannot hold (1e400), a key given twice in one object, or
// not an object. InvalidArgument: missing or unknown key, wrong type, value out of range;
// messages name the source, the key, the rule and the value (values and keys cut at 64 bytes),
// e.g. "p.json: key 'latency.parallel_gcycles' must be in (0, 1e+06], got -3". `name` must be
// 1..64 bytes and `description` at most 1024, both without control characters (they end up in
// messages, plots and JSON output). Never throws; thread-safe.
PARVIS_API Result<PlatformModel> ParsePlatformModel(std::string_view json_text,
                                                    const std::string& source);

// A platform compiled into the library: "xeon-phi" (data/platforms/xeon-phi.json). Unknown
// names: InvalidArgument listing the known ones.
PARVIS_API Result<PlatformModel> BuiltinPlatform(const std::string& name);
PARVIS_API std::vector<std::string> BuiltinPlatformNames();

// Range checks of a model built or edited in code (the loaders run them too). Messages use the
// JSON key names, prefixed by `source`.
PARVIS_API Status ValidatePlatformModel(const PlatformModel& model,
                                        const std::string& source = "platform model");

// The knobs of a model: max_cores = usable_cores, its frequency levels, volt per level. A model
// with one level has no frequency knob (freq_khz and volt empty); TruePoint, TruePointNow and
// RunFrame then take freq_khz 0 for that level.
PARVIS_API KnobSpace PlatformSpace(const PlatformModel& model);

// Voltage at a frequency (any positive kHz, not only a level).
PARVIS_API double PlatformVolt(const PlatformModel& model, int freq_khz);

struct OperatingPoint {
  double fps = 0;         // 1000 / latency_ms
  double power_w = 0;     // mean power over the frame
  double latency_ms = 0;  // one frame
};

// The noise-free ground truth at `knobs` at simulated time `time_s` (>= 0, finite): the events
// with time_s <= it applied (a capped level gives the truth of the level that runs).
// TruePoint(model, knobs) is the state at time 0. InvalidArgument for an invalid model, a bad
// time, cores outside [1, usable_cores] or a freq_khz that is not one of the levels (the message
// lists them).
PARVIS_API Result<OperatingPoint> TruePoint(const PlatformModel& model, const Knobs& knobs,
                                            double time_s = 0);

// The best true fps over every knob setting, in the worst state of the run: the minimum over
// time 0 and every event's time of the maximum over the knob space. A target at or under it can
// be met by some setting throughout the run. InvalidArgument for an invalid model.
PARVIS_API Result<double> WorstCaseBestFps(const PlatformModel& model);

// A point the paper reports for the Xeon Phi (section 5.2 / Figure 8a and Table II).
struct PaperPoint {
  int cores = 0;
  int freq_mhz = 0;
  double fps = 0;
  double power_w = 0;
};
// The five calibration points: (1, 619), (8, 619), (16, 857), (32, 667), (41, 1238).
PARVIS_API std::vector<PaperPoint> PaperCalibrationPoints();

// A machine that runs frames of the simulated workload. Owns the model, a noise generator
// (std::mt19937_64 seeded once, explicit Box-Muller: the same numbers with every standard
// library) and a simulated clock that advances by each frame's latency.
//
// Frequency: the platform starts at its highest level. RunFrame with knobs.freq_khz = 0 runs
// at the frequency_knob() setting; a non-zero freq_khz (one of the levels) sets the knob first,
// as if the manager had called SetKhz. A change of frequency or of the active core count adds
// the model's transition cost to the next frame (0 by default).
//
// Events (PlatformModel::events) are applied when the clock reaches their time_s, counted from
// ScheduleStarts() once it has been called (from Create before): a frame that
// starts before an event runs wholly in the old state. A thermal cap makes SetKhz of a level
// above it run the highest level <= the cap (no error, no settling cost: hardware throttling);
// frequency_knob().CurrentKhz() reports the level that runs. TruePointNow gives the ground
// truth of the current state, for the oracle.
//
// Energy: each frame's energy is its noisy power times its latency (settling included);
// power_sensor().EnergyJ() is the sum over all frames run so far.
class PARVIS_API SimulatedPlatform final : public Workload {
 public:
  // Validates the model; seed overrides model.noise.seed.
  static Result<std::unique_ptr<SimulatedPlatform>> Create(
      PlatformModel model, std::optional<uint64_t> seed = std::nullopt);
  ~SimulatedPlatform() override;
  SimulatedPlatform(const SimulatedPlatform&) = delete;
  SimulatedPlatform& operator=(const SimulatedPlatform&) = delete;

  KnobSpace Space() const override;
  // Noisy latency, energy_j and power_w of one frame; advances NowS() by latency_ms / 1000.
  // InvalidArgument for bad knobs (nothing is run, the clock does not move).
  Result<FrameMeasurement> RunFrame(const Knobs& knobs) override;
  // Idles `seconds` (>= 0) at the current frequency: the cores draw nothing, the rest of the
  // part draws static + leakage v^2 + uncore v^2 f (the power model without its core term).
  // Advances the clock; returns the energy (noise-free).
  Result<std::optional<double>> Idle(double seconds) override;
  // Event times count from the first call (from Create until then): RunScenario calls it when
  // the schedule starts, after the manager's unpaced first training.
  void ScheduleStarts() override;

  // Views of this platform; valid while it lives.
  FrequencyKnob& frequency_knob();
  PowerSensor& power_sensor();

  // TruePoint(model(), knobs, NowS()): the ground truth in the current state (events applied).
  Result<OperatingPoint> TruePointNow(const Knobs& knobs) const;
  // Events applied so far (0 until the clock reaches the first event's time_s): changes exactly
  // when the ground truth does, so an oracle can cache its choices between changes.
  int64_t events_applied() const { return next_event_; }

  double NowS() const { return now_s_; }  // simulated seconds since Create
  int64_t frames() const { return frames_; }
  const PlatformModel& model() const { return model_; }

 private:
  class Knob;
  class Sensor;
  SimulatedPlatform(PlatformModel model, uint64_t seed);
  Status SetLevel(int freq_khz);  // InvalidArgument unless a level; settle cost on change
  void ApplyEvents();             // the events with time_s <= the schedule's time not yet applied
  int RunningLevel() const { return std::min(level_, cap_level_); }

  PlatformModel model_;
  std::mt19937_64 rng_;
  std::unique_ptr<Knob> knob_;
  std::unique_ptr<Sensor> sensor_;
  int level_ = 0;             // index into model_.freq_khz: the level set
  int cap_level_ = 0;         // the highest level the thermal cap allows
  double gcycles_scale_ = 1;  // the applied events' parallel_gcycles_scale
  int64_t next_event_ = 0;
  int last_cores_ = 0;  // 0 until the first frame
  double pending_settle_s_ = 0;
  double now_s_ = 0;
  std::optional<double> schedule_start_s_;  // NowS() at the first ScheduleStarts
  double energy_j_ = 0;
  int64_t frames_ = 0;
};

}  // namespace parvis::rtm
