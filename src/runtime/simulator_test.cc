// Tests of the simulated platforms: calibration against the paper, shape of the ground truth,
// noise, energy accounting, the knob and sensor views, and the file validation.
#include "parvis/runtime/simulator.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "parvis/runtime/scenario.h"
#include "test_util.h"

namespace parvis::rtm {
namespace {

using parvis::testing::TempDir;
using parvis::testing::WriteText;

// The tolerance for the five calibration points.
constexpr double kCalibrationTolerance = 0.20;

std::string SimPlatformPath(const std::string& name) {
  return std::string(PARVIS_SOURCE_DIR) + "/data/platforms/" + name + ".json";
}

std::string SimReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

PlatformModel SimXeonPhi() {
  Result<PlatformModel> m = BuiltinPlatform("xeon-phi");
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return *m;
}

OperatingPoint SimTruth(const PlatformModel& m, int cores, int freq_khz) {
  Result<OperatingPoint> p = TruePoint(m, {.cores = cores, .freq_khz = freq_khz});
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return p.ok() ? *p : OperatingPoint{};
}

// The Figure 3 sweep: cores 4..60 in steps of 4, every frequency level.
std::vector<OperatingPoint> SimFigure3Grid(const PlatformModel& m) {
  std::vector<OperatingPoint> g;
  for (int khz : m.freq_khz) {
    for (int c = 4; c <= 60; c += 4) g.push_back(SimTruth(m, c, khz));
  }
  return g;
}

// ---- calibration to the paper ----

TEST(SimCalibration, PaperPointsWithinTwentyPercent) {
  const PlatformModel m = SimXeonPhi();
  std::printf("cores  MHz  paper_fps model_fps  err%%  paper_W model_W  err%%\n");
  for (const PaperPoint& p : PaperCalibrationPoints()) {
    const OperatingPoint o = SimTruth(m, p.cores, p.freq_mhz * 1000);
    const double fps_err = o.fps / p.fps - 1.0;
    const double pow_err = o.power_w / p.power_w - 1.0;
    std::printf("%5d %4d %9.3f %9.4f %+5.1f %8.2f %7.2f %+5.1f\n", p.cores, p.freq_mhz, p.fps,
                o.fps, 100 * fps_err, p.power_w, o.power_w, 100 * pow_err);
    EXPECT_LE(std::abs(fps_err), kCalibrationTolerance) << p.cores << " cores, " << p.freq_mhz;
    EXPECT_LE(std::abs(pow_err), kCalibrationTolerance) << p.cores << " cores, " << p.freq_mhz;
  }
  EXPECT_EQ(PaperCalibrationPoints().size(), 5u);
}

// Table II p1 and p3 (1238 MHz) have no core count in the text; 8 and 4 cores (the Figure 3
// sweep steps by 4) fit their fps best. Soft check: 25%.
TEST(SimCalibration, TableTwoSoftPoints) {
  const PlatformModel m = SimXeonPhi();
  const OperatingPoint p1 = SimTruth(m, 8, 1238000);
  const OperatingPoint p3 = SimTruth(m, 4, 1238000);
  std::printf("p1 (8, 1238): %.4f fps (paper 0.287), %.2f W (30.10)\n", p1.fps, p1.power_w);
  std::printf("p3 (4, 1238): %.4f fps (paper 0.149), %.2f W (24.93)\n", p3.fps, p3.power_w);
  EXPECT_NEAR(p1.fps / 0.287, 1.0, 0.25);
  EXPECT_NEAR(p1.power_w / 30.10, 1.0, 0.25);
  EXPECT_NEAR(p3.fps / 0.149, 1.0, 0.25);
  EXPECT_NEAR(p3.power_w / 24.93, 1.0, 0.25);
  // "moving from p3 to p4 can yield a 3.1 times improvement in performance at approximately the
  // same power consumption"
  const OperatingPoint p4 = SimTruth(m, 32, 667000);
  EXPECT_GT(p4.fps / p3.fps, 2.5);
  EXPECT_NEAR(p4.power_w / p3.power_w, 1.0, 0.1);
}

TEST(SimCalibration, PerformanceAndPowerRanges) {
  const PlatformModel m = SimXeonPhi();
  const std::vector<OperatingPoint> g = SimFigure3Grid(m);
  auto [fmin, fmax] =
      std::minmax_element(g.begin(), g.end(), [](auto& a, auto& b) { return a.fps < b.fps; });
  auto [pmin, pmax] = std::minmax_element(g.begin(), g.end(),
                                          [](auto& a, auto& b) { return a.power_w < b.power_w; });
  const double perf_range = fmax->fps / fmin->fps;
  const double power_range = pmax->power_w - pmin->power_w;
  std::printf(
      "Figure 3 grid: performance range %.1fx (paper: over 15x), power range %.1f W "
      "(paper: 46 W)\n",
      perf_range, power_range);
  EXPECT_GE(perf_range, 10.0);
  EXPECT_NEAR(power_range, 46.0, 46.0 * 0.25);
  // "60 cores at 1238 MHz does not yield the highest performance, yet it does consume the
  // highest power"
  const OperatingPoint top = SimTruth(m, 60, 1238000);
  EXPECT_DOUBLE_EQ(top.power_w, pmax->power_w);
  EXPECT_LT(top.fps, fmax->fps * 0.95);
}

TEST(SimCalibration, LatencyStopsImprovingPast32Cores) {
  const PlatformModel m = SimXeonPhi();
  for (int khz : m.freq_khz) {
    std::vector<double> t(61);
    for (int c = 1; c <= 60; ++c) t[c] = SimTruth(m, c, khz).latency_ms;
    const double best_past_32 = *std::min_element(t.begin() + 32, t.end());
    const int best_c = static_cast<int>(std::min_element(t.begin() + 1, t.end()) - t.begin());
    // Ideal scaling would make 60 cores 1.875x faster than 32; the model gains < 20%.
    EXPECT_GT(best_past_32, t[32] / 1.2) << khz;
    // Absolute performance drops towards 60 cores.
    EXPECT_GT(t[60], best_past_32 * 1.05) << khz;
    EXPECT_GE(best_c, 32) << khz;
    EXPECT_LE(best_c, 52) << khz;
    // Below 32 cores it still scales well.
    EXPECT_GT(t[8] / t[32], 3.0) << khz;
  }
}

TEST(SimCalibration, VoltageCurveAndKnobSpace) {
  const PlatformModel m = SimXeonPhi();
  EXPECT_EQ(m.core_count, 61);
  EXPECT_EQ(m.usable_cores, 60);
  const KnobSpace s = PlatformSpace(m);
  EXPECT_EQ(s.max_cores, 60);
  ASSERT_EQ(s.freq_khz.size(), 10u);
  ASSERT_EQ(s.volt.size(), 10u);
  EXPECT_EQ(s.freq_khz.front(), 619000);
  EXPECT_EQ(s.freq_khz.back(), 1238000);
  for (size_t i = 0; i < s.freq_khz.size(); ++i) {
    if (i > 0) {
      EXPECT_GT(s.freq_khz[i], s.freq_khz[i - 1]);
    }
    EXPECT_NEAR(s.volt[i], 0.93 + 0.11 * s.freq_khz[i] * 1e-6, 1e-12);
  }
  // The paper's operating points are levels.
  for (int mhz : {619, 667, 857, 952, 1048, 1238}) {
    EXPECT_NE(std::find(s.freq_khz.begin(), s.freq_khz.end(), mhz * 1000), s.freq_khz.end()) << mhz;
  }
}

TEST(SimCalibration, BuiltinMatchesDataFile) {
  Result<PlatformModel> file = LoadPlatformModel(SimPlatformPath("xeon-phi"));
  ASSERT_TRUE(file.ok()) << file.status().ToString();
  const PlatformModel builtin = SimXeonPhi();
  EXPECT_EQ(file->freq_khz, builtin.freq_khz);
  for (int c : {1, 17, 60}) {
    EXPECT_EQ(SimTruth(*file, c, 857000).latency_ms, SimTruth(builtin, c, 857000).latency_ms);
    EXPECT_EQ(SimTruth(*file, c, 857000).power_w, SimTruth(builtin, c, 857000).power_w);
  }
}

TEST(SimCalibration, UnknownBuiltinListsKnownNames) {
  Result<PlatformModel> m = BuiltinPlatform("xeon-pho");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(m.status().message().find("xeon-pho"), std::string::npos);
  EXPECT_NE(m.status().message().find("xeon-phi"), std::string::npos);
  EXPECT_EQ(BuiltinPlatformNames(), std::vector<std::string>{"xeon-phi"});
}

// ---- the other platforms ----

// Monotone in frequency at every core count; power within [lo, hi] W.
void SimExpectSane(const PlatformModel& m, double lo_w, double hi_w) {
  for (int c = 1; c <= m.usable_cores; ++c) {
    double prev_fps = 0, prev_w = 0;
    for (int khz : m.freq_khz) {
      const OperatingPoint p = SimTruth(m, c, khz);
      EXPECT_GT(p.fps, prev_fps) << m.name << " " << c << " " << khz;
      EXPECT_GT(p.power_w, prev_w) << m.name << " " << c << " " << khz;
      EXPECT_GE(p.power_w, lo_w) << m.name << " " << c << " " << khz;
      EXPECT_LE(p.power_w, hi_w) << m.name << " " << c << " " << khz;
      EXPECT_NEAR(p.fps * p.latency_ms, 1000.0, 1e-9);
      prev_fps = p.fps;
      prev_w = p.power_w;
    }
  }
}

TEST(SimPlatforms, DesktopSixteen) {
  Result<PlatformModel> m = LoadPlatformModel(SimPlatformPath("desktop-16"));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->name, "desktop-16");
  EXPECT_EQ(m->usable_cores, 16);
  EXPECT_EQ(m->freq_khz.front(), 800000);
  EXPECT_EQ(m->freq_khz.back(), 4800000);
  SimExpectSane(*m, 15, 150);
  const int top = m->freq_khz.back();
  const OperatingPoint c1 = SimTruth(*m, 1, top), c12 = SimTruth(*m, 12, top),
                       c16 = SimTruth(*m, 16, top);
  std::printf(
      "desktop-16 at 4800 MHz: 1 core %.2f fps, 12 cores %.2f fps, 16 cores %.2f fps, "
      "%.1f W; 1 core at 800 MHz %.1f W\n",
      c1.fps, c12.fps, c16.fps, c16.power_w, SimTruth(*m, 1, m->freq_khz.front()).power_w);
  EXPECT_GT(c12.fps / c1.fps, 7.0);    // scales well to 12 cores
  EXPECT_LT(c16.fps / c12.fps, 1.15);  // then flat
  EXPECT_NEAR(c16.power_w, 140, 15);
  EXPECT_NEAR(SimTruth(*m, 1, m->freq_khz.front()).power_w, 20, 3);
}

TEST(SimPlatforms, BigLittleEight) {
  Result<PlatformModel> m = LoadPlatformModel(SimPlatformPath("biglittle-8"));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->usable_cores, 8);
  ASSERT_EQ(m->core_types.size(), 2u);
  SimExpectSane(*m, 1.5, 10.5);
  for (int khz : m->freq_khz) {
    const double f1 = SimTruth(*m, 1, khz).fps, f4 = SimTruth(*m, 4, khz).fps,
                 f8 = SimTruth(*m, 8, khz).fps;
    EXPECT_GT(f8, f4) << khz;
    EXPECT_LT((f8 - f4) / 4, 0.5 * (f4 - f1) / 3) << khz;  // a little core adds < half a big
  }
  const OperatingPoint lo = SimTruth(*m, 1, m->freq_khz.front());
  const OperatingPoint hi = SimTruth(*m, 8, m->freq_khz.back());
  std::printf("biglittle-8: %.2f W .. %.2f W, %.3f fps .. %.3f fps\n", lo.power_w, hi.power_w,
              lo.fps, hi.fps);
  EXPECT_NEAR(lo.power_w, 2, 0.5);
  EXPECT_NEAR(hi.power_w, 10, 1);
}

// ---- noise ----

std::vector<FrameMeasurement> SimRun(const PlatformModel& m, std::optional<uint64_t> seed,
                                     int frames, Knobs k) {
  auto sim = SimulatedPlatform::Create(m, seed);
  EXPECT_TRUE(sim.ok()) << sim.status().ToString();
  std::vector<FrameMeasurement> out;
  for (int i = 0; i < frames; ++i) {
    auto f = (*sim)->RunFrame(k);
    EXPECT_TRUE(f.ok()) << f.status().ToString();
    out.push_back(*f);
  }
  return out;
}

TEST(SimNoise, ReproducibleForASeed) {
  const PlatformModel m = SimXeonPhi();
  const Knobs k{.cores = 16, .freq_khz = 857000};
  const auto a = SimRun(m, 7, 50, k), b = SimRun(m, 7, 50, k);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].latency_ms, b[i].latency_ms);
    EXPECT_EQ(*a[i].power_w, *b[i].power_w);
    EXPECT_EQ(*a[i].energy_j, *b[i].energy_j);
  }
  // No seed given: the model's default seed.
  PlatformModel seeded = m;
  seeded.noise.seed = 7;
  const auto c = SimRun(seeded, std::nullopt, 50, k);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].latency_ms, c[i].latency_ms);
}

TEST(SimNoise, DiffersAcrossSeeds) {
  const PlatformModel m = SimXeonPhi();
  const Knobs k{.cores = 16, .freq_khz = 857000};
  const auto a = SimRun(m, 1, 20, k), b = SimRun(m, 2, 20, k);
  int same = 0;
  for (size_t i = 0; i < a.size(); ++i) same += a[i].latency_ms == b[i].latency_ms;
  EXPECT_EQ(same, 0);
}

// Box-Muller on the first two draws of mt19937_64 (whose output the C++ standard fixes: the
// 10000th draw of the default seed is 9981545732273789042), so this value holds everywhere.
TEST(SimNoise, FirstDrawIsFixedByTheStandard) {
  std::mt19937_64 rng;
  rng.discard(9999);
  EXPECT_EQ(rng(), 9981545732273789042ull);
  PlatformModel m = SimXeonPhi();
  m.noise.latency_sigma = 0.1;
  std::mt19937_64 r(5489);
  const double u1 = (static_cast<double>(r() >> 11) + 1.0) / 9007199254740992.0;
  const double u2 = static_cast<double>(r() >> 11) / 9007199254740992.0;
  const double z = std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  const double truth = SimTruth(m, 8, 619000).latency_ms;
  const auto f = SimRun(m, 5489, 1, {.cores = 8, .freq_khz = 619000});
  EXPECT_NEAR(f[0].latency_ms, truth * (1 + 0.1 * std::clamp(z, -4.0, 4.0)), 1e-9 * truth);
}

TEST(SimNoise, UnbiasedWithTheConfiguredSigma) {
  PlatformModel m = SimXeonPhi();
  m.noise.latency_sigma = 0.05;
  m.noise.power_sigma = 0.03;
  const Knobs k{.cores = 32, .freq_khz = 667000};
  const OperatingPoint truth = SimTruth(m, k.cores, k.freq_khz);
  constexpr int kFrames = 20000;
  const auto f = SimRun(m, 11, kFrames, k);
  double sl = 0, sl2 = 0, sp = 0, sp2 = 0;
  for (const auto& x : f) {
    const double rl = x.latency_ms / truth.latency_ms - 1, rp = *x.power_w / truth.power_w - 1;
    sl += rl;
    sl2 += rl * rl;
    sp += rp;
    sp2 += rp * rp;
  }
  const double ml = sl / kFrames, mp = sp / kFrames;
  const double sdl = std::sqrt(sl2 / kFrames - ml * ml), sdp = std::sqrt(sp2 / kFrames - mp * mp);
  std::printf(
      "relative noise: latency mean %+.5f sd %.4f (0.05), power mean %+.5f sd %.4f (0.03)\n", ml,
      sdl, mp, sdp);
  // 5 standard errors: 0.05 / sqrt(20000) * 5 = 0.0018.
  EXPECT_NEAR(ml, 0.0, 0.0018);
  EXPECT_NEAR(mp, 0.0, 0.0011);
  EXPECT_NEAR(sdl, 0.05, 0.0025);
  EXPECT_NEAR(sdp, 0.03, 0.0015);
}

TEST(SimNoise, ZeroSigmaGivesTheTruth) {
  PlatformModel m = SimXeonPhi();
  m.noise.latency_sigma = 0;
  m.noise.power_sigma = 0;
  const OperatingPoint truth = SimTruth(m, 41, 1238000);
  for (const auto& x : SimRun(m, 3, 5, {.cores = 41, .freq_khz = 1238000})) {
    EXPECT_DOUBLE_EQ(x.latency_ms, truth.latency_ms);
    EXPECT_DOUBLE_EQ(*x.power_w, truth.power_w);
  }
}

// ---- the machine: energy, clock, knob, sensor ----

TEST(SimMachine, EnergyAccountingAndClock) {
  auto sim = SimulatedPlatform::Create(SimXeonPhi(), 42);
  ASSERT_TRUE(sim.ok());
  SimulatedPlatform& p = **sim;
  PowerSensor& sensor = p.power_sensor();
  EXPECT_NE(sensor.Name().find("xeon-phi"), std::string::npos);
  ASSERT_TRUE(sensor.EnergyJ().ok());
  EXPECT_EQ(*sensor.EnergyJ(), 0.0);
  EXPECT_EQ(p.NowS(), 0.0);
  // A first batch, then the difference over a second one.
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(p.RunFrame({.cores = 4, .freq_khz = 619000}).ok());
  const double e0 = *sensor.EnergyJ();
  const double t0 = p.NowS();
  double sum_e = 0, sum_t = 0;
  const std::vector<Knobs> ks = {{.cores = 1, .freq_khz = 619000},
                                 {.cores = 60, .freq_khz = 1238000},
                                 {.cores = 16, .freq_khz = 857000},
                                 {.cores = 32, .freq_khz = 0}};
  for (int rep = 0; rep < 5; ++rep) {
    for (const Knobs& k : ks) {
      auto f = p.RunFrame(k);
      ASSERT_TRUE(f.ok()) << f.status().ToString();
      ASSERT_TRUE(f->energy_j && f->power_w);
      EXPECT_NEAR(*f->energy_j, *f->power_w * f->latency_ms / 1000, 1e-12 * *f->energy_j);
      sum_e += *f->energy_j;
      sum_t += f->latency_ms / 1000;
    }
  }
  EXPECT_NEAR(*sensor.EnergyJ() - e0, sum_e, 1e-9 * sum_e);
  EXPECT_NEAR(p.NowS() - t0, sum_t, 1e-9 * sum_t);
  EXPECT_EQ(p.frames(), 23);
}

TEST(SimMachine, FrequencyKnobView) {
  auto sim = SimulatedPlatform::Create(SimXeonPhi(), 1);
  ASSERT_TRUE(sim.ok());
  SimulatedPlatform& p = **sim;
  FrequencyKnob& knob = p.frequency_knob();
  EXPECT_EQ(knob.AvailableKhz(), p.Space().freq_khz);
  EXPECT_EQ(*knob.CurrentKhz(), 1238000);  // boots at the highest level
  EXPECT_TRUE(knob.SetKhz(857000).ok());
  EXPECT_EQ(*knob.CurrentKhz(), 857000);
  Status bad = knob.SetKhz(800000);
  EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("800000"), std::string::npos) << bad.message();
  EXPECT_NE(bad.message().find("619000"), std::string::npos) << bad.message();
  EXPECT_EQ(*knob.CurrentKhz(), 857000);

  // freq_khz = 0: the knob's setting; non-zero: sets the knob.
  PlatformModel quiet = p.model();
  quiet.noise.latency_sigma = 0;
  auto q = SimulatedPlatform::Create(quiet, 1);
  ASSERT_TRUE(q.ok());
  ASSERT_TRUE((*q)->frequency_knob().SetKhz(857000).ok());
  auto f = (*q)->RunFrame({.cores = 16, .freq_khz = 0});
  ASSERT_TRUE(f.ok());
  EXPECT_DOUBLE_EQ(f->latency_ms, SimTruth(quiet, 16, 857000).latency_ms);
  ASSERT_TRUE((*q)->RunFrame({.cores = 16, .freq_khz = 667000}).ok());
  EXPECT_EQ(*(*q)->frequency_knob().CurrentKhz(), 667000);

  EXPECT_TRUE(knob.Restore().ok());
  EXPECT_EQ(*knob.CurrentKhz(), 1238000);
  const KnobSpace s = p.Space();
  EXPECT_EQ(s.max_cores, 60);
  EXPECT_EQ(s.volt.size(), s.freq_khz.size());
}

TEST(SimMachine, SettlingCostOnKnobChanges) {
  PlatformModel m = SimXeonPhi();
  m.noise.latency_sigma = 0;
  m.noise.power_sigma = 0;
  m.transition.freq_change_ms = 5;
  m.transition.cores_change_ms = 2;
  auto sim = SimulatedPlatform::Create(m, 1);
  ASSERT_TRUE(sim.ok());
  SimulatedPlatform& p = **sim;
  const double t16 = SimTruth(m, 16, 1238000).latency_ms;
  // First frame at the boot level: nothing changed.
  EXPECT_DOUBLE_EQ(p.RunFrame({.cores = 16, .freq_khz = 1238000})->latency_ms, t16);
  EXPECT_DOUBLE_EQ(p.RunFrame({.cores = 16, .freq_khz = 1238000})->latency_ms, t16);
  const double t8 = SimTruth(m, 8, 857000).latency_ms;
  auto f = p.RunFrame({.cores = 8, .freq_khz = 857000});
  EXPECT_NEAR(f->latency_ms, t8 + 7, 1e-9);
  EXPECT_NEAR(*f->energy_j, *f->power_w * (t8 + 7) / 1000, 1e-12);
  EXPECT_DOUBLE_EQ(p.RunFrame({.cores = 8, .freq_khz = 857000})->latency_ms, t8);
  // Through the knob view too.
  ASSERT_TRUE(p.frequency_knob().SetKhz(619000).ok());
  EXPECT_NEAR(p.RunFrame({.cores = 8})->latency_ms, SimTruth(m, 8, 619000).latency_ms + 5, 1e-9);
  // Default: no cost.
  EXPECT_EQ(SimXeonPhi().transition.freq_change_ms, 0.0);
  EXPECT_EQ(SimXeonPhi().transition.cores_change_ms, 0.0);
}

TEST(SimMachine, BadKnobsAreInvalidArgument) {
  const PlatformModel m = SimXeonPhi();
  auto sim = SimulatedPlatform::Create(m, 1);
  ASSERT_TRUE(sim.ok());
  struct Case {
    Knobs k;
    const char* value;
    const char* range;
  };
  for (const Case& c : {Case{{.cores = 0, .freq_khz = 619000}, "got 0", "[1, 60]"},
                        Case{{.cores = 61, .freq_khz = 619000}, "got 61", "[1, 60]"},
                        Case{{.cores = -3, .freq_khz = 619000}, "got -3", "[1, 60]"},
                        Case{{.cores = 8, .freq_khz = 620000}, "got 620000", "619000, 667000"}}) {
    Result<OperatingPoint> t = TruePoint(m, c.k);
    ASSERT_FALSE(t.ok());
    EXPECT_EQ(t.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(t.status().message().find(c.value), std::string::npos) << t.status().message();
    EXPECT_NE(t.status().message().find(c.range), std::string::npos) << t.status().message();
    Result<FrameMeasurement> f = (*sim)->RunFrame(c.k);
    ASSERT_FALSE(f.ok());
    EXPECT_EQ(f.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(f.status().message().find(c.value), std::string::npos) << f.status().message();
  }
  EXPECT_EQ((*sim)->NowS(), 0.0);  // nothing ran
  EXPECT_EQ(*(*sim)->power_sensor().EnergyJ(), 0.0);
  // TruePoint has no knob to fall back on: 0 is not a level.
  EXPECT_FALSE(TruePoint(m, {.cores = 8, .freq_khz = 0}).ok());
}

TEST(SimMachine, CreateRejectsAnInvalidModel) {
  PlatformModel m = SimXeonPhi();
  m.latency.parallel_gcycles = -1;
  auto sim = SimulatedPlatform::Create(m);
  ASSERT_FALSE(sim.ok());
  EXPECT_NE(sim.status().message().find("latency.parallel_gcycles"), std::string::npos);
  m = SimXeonPhi();
  m.power.stall_activity = std::nan("");
  EXPECT_FALSE(ValidatePlatformModel(m).ok());
  EXPECT_FALSE(TruePoint(m, {.cores = 1, .freq_khz = 619000}).ok());
}

// ---- file validation ----

// The xeon-phi file with `from` replaced by `to` (which must occur once), written to a temp file.
struct SimBadFile {
  TempDir dir;
  std::string path;
};

void SimWriteVariant(SimBadFile* f, const std::string& from, const std::string& to) {
  std::string text = SimReadText(SimPlatformPath("xeon-phi"));
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  ASSERT_EQ(text.find(from, at + 1), std::string::npos) << from;
  text.replace(at, from.size(), to);
  f->path = f->dir.File("bad-platform.json");
  WriteText(f->path, text);
}

void SimExpectLoadError(const std::string& from, const std::string& to, StatusCode code,
                        std::vector<std::string> needles) {
  SimBadFile f;
  SimWriteVariant(&f, from, to);
  Result<PlatformModel> m = LoadPlatformModel(f.path);
  ASSERT_FALSE(m.ok()) << "accepted: " << to;
  EXPECT_EQ(m.status().code(), code) << m.status().ToString();
  needles.push_back(f.path);
  for (const std::string& n : needles) {
    EXPECT_NE(m.status().message().find(n), std::string::npos)
        << "'" << n << "' not in: " << m.status().message();
  }
}

TEST(SimLoad, MissingKey) {
  SimExpectLoadError("\"parallel_gcycles\": 37.4,", "", StatusCode::kInvalidArgument,
                     {"missing key 'latency.parallel_gcycles'"});
  SimExpectLoadError("\"usable_cores\": 60,", "", StatusCode::kInvalidArgument,
                     {"missing key 'usable_cores'"});
}

TEST(SimLoad, WrongType) {
  SimExpectLoadError("\"static_w\": 1.0", "\"static_w\": \"one\"", StatusCode::kInvalidArgument,
                     {"'power.static_w'", "must be a number", "\"one\""});
  SimExpectLoadError("\"core_count\": 61", "\"core_count\": 61.5", StatusCode::kInvalidArgument,
                     {"'core_count'", "an integer", "61.5"});
  SimExpectLoadError("\"seed\": 1", "\"seed\": -1", StatusCode::kInvalidArgument,
                     {"'noise.seed'", "-1"});
  SimExpectLoadError("\"freq_mhz\": [619,", "\"freq_mhz\": [\"619\",", StatusCode::kInvalidArgument,
                     {"'freq_mhz[0]'", "a number"});
}

TEST(SimLoad, NegativeAndOutOfRange) {
  SimExpectLoadError("\"parallel_gcycles\": 37.4", "\"parallel_gcycles\": -3",
                     StatusCode::kInvalidArgument,
                     {"'latency.parallel_gcycles'", "(0, ", "got -3"});
  SimExpectLoadError("\"static_w\": 1.0", "\"static_w\": -0.5", StatusCode::kInvalidArgument,
                     {"'power.static_w'", "got -0.5"});
  SimExpectLoadError("\"stall_activity\": 0.5", "\"stall_activity\": 1.5",
                     StatusCode::kInvalidArgument, {"'power.stall_activity'", "[0, 1]", "1.5"});
  SimExpectLoadError("\"latency_sigma\": 0.03", "\"latency_sigma\": 0.5",
                     StatusCode::kInvalidArgument, {"'noise.latency_sigma'", "0.5"});
  SimExpectLoadError("\"freq_change_ms\": 0", "\"freq_change_ms\": -1",
                     StatusCode::kInvalidArgument, {"'transition.freq_change_ms'", "-1"});
  SimExpectLoadError("[0.93, 0.11]", "[-2, 0.11]", StatusCode::kInvalidArgument,
                     {"'voltage_coefficients'", "V at freq_mhz[0]"});
}

TEST(SimLoad, NonMonotonicLevels) {
  SimExpectLoadError("857, 952, 1048", "952, 857, 1048", StatusCode::kInvalidArgument,
                     {"'freq_mhz'", "strictly ascending", "857 after 952"});
  SimExpectLoadError("857, 952, 1048", "857, 857, 1048", StatusCode::kInvalidArgument,
                     {"'freq_mhz'", "strictly ascending"});
  SimExpectLoadError("[619, 667,", "[0, 667,", StatusCode::kInvalidArgument,
                     {"'freq_mhz[0]'", "got 0"});
  SimExpectLoadError("[0.93, 0.11]", "[1.2, -0.2]", StatusCode::kInvalidArgument,
                     {"'voltage_coefficients'", "non-decreasing"});
}

TEST(SimLoad, CoreCounts) {
  SimExpectLoadError("\"core_count\": 61", "\"core_count\": 0", StatusCode::kInvalidArgument,
                     {"'core_count'", "got 0"});
  SimExpectLoadError("\"usable_cores\": 60", "\"usable_cores\": 0", StatusCode::kInvalidArgument,
                     {"'usable_cores'", "got 0"});
  SimExpectLoadError("\"usable_cores\": 60", "\"usable_cores\": 62", StatusCode::kInvalidArgument,
                     {"'usable_cores'", "core_count = 61", "got 62"});
  SimExpectLoadError("\"usable_cores\": 60,",
                     "\"usable_cores\": 60, \"core_types\": [{\"count\": 50, \"speed\": 1, "
                     "\"power\": 1}],",
                     StatusCode::kInvalidArgument, {"'core_types'", "usable_cores = 60", "50"});
  SimExpectLoadError("\"usable_cores\": 60,",
                     "\"usable_cores\": 60, \"core_types\": [{\"count\": 60, \"speed\": 0, "
                     "\"power\": 1}],",
                     StatusCode::kInvalidArgument, {"'core_types[0].speed'", "got 0"});
}

TEST(SimLoad, UnknownKeyAndBadJson) {
  SimExpectLoadError("\"fixed_s\": 0.0,", "\"fixed_s\": 0.0, \"fixed_ms\": 1,",
                     StatusCode::kInvalidArgument, {"unknown key \"latency.fixed_ms\""});
  SimExpectLoadError("\"roofline_sharpness\": 4,", "\"roofline_sharpness\": 4,,",
                     StatusCode::kDataLoss, {"not valid JSON"});
  TempDir dir;
  WriteText(dir.File("array.json"), "[1, 2]");
  Result<PlatformModel> a = LoadPlatformModel(dir.File("array.json"));
  EXPECT_EQ(a.status().code(), StatusCode::kDataLoss);
  Result<PlatformModel> missing = LoadPlatformModel(dir.File("nope.json"));
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("nope.json"), std::string::npos);
}

// Issue 14: a number no double holds used to escape as nlohmann::out_of_range (std::terminate).
TEST(SimLoad, HugeNumbersAreErrorsNotExceptions) {
  SimExpectLoadError("\"static_w\": 1.0", "\"static_w\": 1e400", StatusCode::kDataLoss,
                     {"not valid JSON", "1e400"});
  SimExpectLoadError("\"static_w\": 1.0", "\"static_w\": -1e400", StatusCode::kDataLoss,
                     {"not valid JSON"});
  // Integers beyond int range are refused before any conversion, the file's value echoed.
  SimExpectLoadError("\"core_count\": 61", "\"core_count\": 4294967357",
                     StatusCode::kInvalidArgument, {"'core_count'", "[1, 4096]", "4294967357"});
  SimExpectLoadError("\"core_count\": 61", "\"core_count\": 18446744073709551615",
                     StatusCode::kInvalidArgument, {"'core_count'", "18446744073709551615"});
  SimExpectLoadError("\"core_count\": 61", "\"core_count\": -9223372036854775808",
                     StatusCode::kInvalidArgument, {"'core_count'", "-9223372036854775808"});
  SimExpectLoadError("\"core_count\": 61", "\"core_count\": 1e300", StatusCode::kInvalidArgument,
                     {"'core_count'", "an integer"});
  SimExpectLoadError("\"seed\": 1", "\"seed\": 18446744073709551616", StatusCode::kInvalidArgument,
                     {"'noise.seed'"});
}

TEST(SimLoad, DuplicateKeysAreRefused) {
  SimExpectLoadError("\"static_w\": 1.0", "\"static_w\": 1.0, \"static_w\": 2.0",
                     StatusCode::kDataLoss, {"\"static_w\"", "twice"});
  SimExpectLoadError("\"usable_cores\": 60,", "\"usable_cores\": 60, \"usable_cores\": 60,",
                     StatusCode::kDataLoss, {"\"usable_cores\"", "twice"});
  // The same key in two different objects is fine: core_types entries each have "count".
  SimBadFile f;
  SimWriteVariant(&f, "\"usable_cores\": 60,",
                  "\"usable_cores\": 60, \"core_types\": [{\"count\": 30, \"speed\": 1, "
                  "\"power\": 1}, {\"count\": 30, \"speed\": 1, \"power\": 1}],");
  Result<PlatformModel> m = LoadPlatformModel(f.path);
  EXPECT_TRUE(m.ok()) << m.status().ToString();
}

TEST(SimLoad, DeepNestingAndLongStringsAreRefusedBeforeParsing) {
  // 100k levels used to overflow the stack in the error message's dump().
  const std::string deep =
      "{\"name\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
  Result<PlatformModel> m = ParsePlatformModel(deep, "deep.json");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(m.status().message().find("deep.json"), std::string::npos);
  EXPECT_LT(m.status().message().size(), 300u) << m.status().message();
  const std::string long_string = "{\"name\": \"" + std::string(5 << 20, 'x') + "\"}";
  m = ParsePlatformModel(long_string, "long.json");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kDataLoss);
  EXPECT_LT(m.status().message().size(), 300u);
}

TEST(SimLoad, NamesAndEchoedValuesAreCappedAndPrintable) {
  SimExpectLoadError("\"name\": \"xeon-phi\"", "\"name\": \"a\\nsystem \\\"touch PWNED\\\"\"",
                     StatusCode::kInvalidArgument, {"'name'", "control characters", "\\n"});
  SimExpectLoadError("\"name\": \"xeon-phi\"", "\"name\": \"" + std::string(65, 'n') + "\"",
                     StatusCode::kInvalidArgument, {"'name'", "1..64 bytes", "(65 bytes)"});
  SimExpectLoadError("\"name\": \"xeon-phi\"", "\"name\": \"\"", StatusCode::kInvalidArgument,
                     {"'name'"});
  // A 4000-byte bad value and key are cut in the message, not echoed whole.
  const std::string big(4000, 'v');
  SimBadFile f;
  SimWriteVariant(&f, "\"static_w\": 1.0", "\"static_w\": \"" + big + "\"");
  Result<PlatformModel> m = LoadPlatformModel(f.path);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("(4002 bytes)"), std::string::npos) << m.status().message();
  EXPECT_LT(m.status().message().size(), 400u);
  SimWriteVariant(&f, "\"static_w\": 1.0", "\"static_w\": 1.0, \"" + big + "\": 1");
  m = LoadPlatformModel(f.path);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("unknown key"), std::string::npos);
  EXPECT_LT(m.status().message().size(), 400u);
  // Invalid UTF-8 in a string: a parse error (DataLoss), not an exception out of dump().
  SimWriteVariant(&f, "\"static_w\": 1.0", "\"static_w\": \"\xff\xfe\"");
  m = LoadPlatformModel(f.path);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kDataLoss) << m.status().ToString();
  EXPECT_NE(m.status().message().find("UTF-8"), std::string::npos) << m.status().message();
  EXPECT_EQ(m.status().message().find('\n'), std::string::npos);
}

TEST(SimLoad, NotARegularFileIsInvalidArgument) {
  TempDir dir;
  Result<PlatformModel> d = LoadPlatformModel(dir.path().string());
  EXPECT_EQ(d.status().code(), StatusCode::kInvalidArgument) << d.status().ToString();
  EXPECT_NE(d.status().message().find("directory"), std::string::npos);
  // A FIFO with no writer: refused at once instead of blocking forever.
  const std::string fifo = dir.File("fifo.json");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  Result<PlatformModel> p = LoadPlatformModel(fifo);
  EXPECT_EQ(p.status().code(), StatusCode::kInvalidArgument) << p.status().ToString();
  EXPECT_NE(p.status().message().find("FIFO"), std::string::npos);
  // A character device that never ends.
  Result<PlatformModel> z = LoadPlatformModel("/dev/zero");
  EXPECT_EQ(z.status().code(), StatusCode::kInvalidArgument) << z.status().ToString();
}

TEST(SimLoad, OptionalKeysDefault) {
  SimBadFile f;
  SimWriteVariant(&f,
                  ",\n  \"transition\": {\n    \"freq_change_ms\": 0,\n    \"cores_change_ms\": 0\n"
                  "  }",
                  "");
  Result<PlatformModel> m = LoadPlatformModel(f.path);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->transition.freq_change_ms, 0.0);
  ASSERT_EQ(m->core_types.size(), 1u);
  EXPECT_EQ(m->core_types[0].count, 60);
  EXPECT_EQ(m->core_types[0].speed, 1.0);
}

}  // namespace
}  // namespace parvis::rtm

namespace parvis::rtm {
namespace {

TEST(SimIdle, ChargesThePowerWithoutTheCoreTermAndAdvancesTheClock) {
  const PlatformModel m = *BuiltinPlatform("xeon-phi");
  auto sim = SimulatedPlatform::Create(m, 3);
  ASSERT_TRUE(sim.ok());
  SimulatedPlatform& p = **sim;
  ASSERT_TRUE(p.RunFrame({.cores = 8, .freq_khz = 619000}).ok());
  const double e0 = *p.power_sensor().EnergyJ(), t0 = p.NowS();
  auto idle = p.Idle(2.0);
  ASSERT_TRUE(idle.ok() && idle->has_value());
  const double v = PlatformVolt(m, 619000), f = 0.619;
  const double idle_w = m.power.static_w + m.power.leakage_w_per_v2 * v * v +
                        m.power.uncore_w_per_ghz_v2 * v * v * f;
  EXPECT_NEAR(**idle, 2.0 * idle_w, 1e-12);
  EXPECT_NEAR(*p.power_sensor().EnergyJ() - e0, **idle, 1e-12);
  EXPECT_NEAR(p.NowS() - t0, 2.0, 1e-12);
  // Idle draws less than any frame at the same frequency.
  auto busy = TruePoint(m, {.cores = 1, .freq_khz = 619000});
  ASSERT_TRUE(busy.ok());
  EXPECT_LT(idle_w, busy->power_w);
  EXPECT_EQ(p.Idle(-1.0).status().code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(p.Idle(std::nan("")).ok());
}

// The Table III models cannot bend where the Xeon Phi stops scaling (past about 32 cores); the
// local corrections learned at measured points must buy power back against the plain models.
TEST(SimManager, LocalCorrectionsSavePowerOnTheManyCorePart) {
  auto model = BuiltinPlatform("xeon-phi");
  ASSERT_TRUE(model.ok());
  const Scenario scenario = PaperFig9Scenario(2);
  const PlatformModel pm = *model;
  TruthFn truth = [pm](const Knobs& k) -> Result<TruePerf> {
    auto t = TruePoint(pm, k);
    if (!t.ok()) return t.status();
    return TruePerf{t->fps, t->power_w};
  };
  auto run = [&](PolicyKind p, bool correct) {
    auto sim = SimulatedPlatform::Create(pm, 2);
    EXPECT_TRUE(sim.ok());
    auto r = RunScenario(**sim, scenario,
                         {.kind = p, .manager = {.local_correction = correct}, .truth = truth});
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return std::move(*r);
  };
  const RunResult plain = run(PolicyKind::kManager, false), corrected = run(PolicyKind::kManager, true);
  const RunResult dvfs = run(PolicyKind::kDvfsOnly, true), oracle = run(PolicyKind::kOracle, true);
  const double plain_saving = 1 - plain.mean_power_w / dvfs.mean_power_w;
  const double saving = 1 - corrected.mean_power_w / dvfs.mean_power_w;
  const double oracle_saving = 1 - oracle.mean_power_w / dvfs.mean_power_w;
  EXPECT_GT(saving, plain_saving + 0.02) << saving << " vs " << plain_saving;
  EXPECT_GE(saving, 0.9 * oracle_saving) << saving << " vs oracle " << oracle_saving;
  EXPECT_LT(corrected.tracking_error_percent, plain.tracking_error_percent);
}

// The acceptance figure of the run-time manager: on every platform file and seeds 1-3 of the
// Figure 9 scenario, at least 90 % of the saving an oracle gets against DVFS alone. Targets
// scaled to each platform's best frame rate as `parvis rtm simulate` does.
RunResult RunFig9(const PlatformModel& pm, uint64_t seed, PolicyKind policy,
                  ManagerOptions options) {
  TruthFn truth = [pm](const Knobs& k) -> Result<TruePerf> {
    auto t = TruePoint(pm, k);
    if (!t.ok()) return t.status();
    return TruePerf{t->fps, t->power_w};
  };
  double best_fps = 0;
  const KnobSpace space = PlatformSpace(pm);
  for (int f : space.freq_khz) {
    for (int c = 1; c <= space.max_cores; ++c) best_fps = std::max(best_fps, truth({c, f})->fps);
  }
  const Scenario scenario =
      PaperFig9Scenario(seed, 0.1 * best_fps / 0.99, 0.9 * best_fps / 0.99);
  auto sim = SimulatedPlatform::Create(pm, seed);
  EXPECT_TRUE(sim.ok());
  PolicyOptions po{.kind = policy, .manager = options};
  if (policy == PolicyKind::kOracle || policy == PolicyKind::kDvfsIdeal) po.truth = truth;
  auto r = RunScenario(**sim, scenario, po);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return std::move(*r);
}

double OracleShare(const PlatformModel& pm, uint64_t seed, ManagerOptions options = {}) {
  const double dvfs = RunFig9(pm, seed, PolicyKind::kDvfsOnly, {}).mean_power_w;
  const double rtm = RunFig9(pm, seed, PolicyKind::kManager, options).mean_power_w;
  const double oracle = RunFig9(pm, seed, PolicyKind::kOracle, {}).mean_power_w;
  return (1 - rtm / dvfs) / (1 - oracle / dvfs);
}

TEST(SimManager, AtLeastNinetyPercentOfTheOracleOnEveryPlatformFile) {
  for (const char* name : {"xeon-phi", "desktop-16", "biglittle-8"}) {
    auto pm = LoadPlatformModel(SimPlatformPath(name));
    ASSERT_TRUE(pm.ok()) << pm.status().ToString();
    for (uint64_t seed : {1, 2, 3}) {
      const double share = OracleShare(*pm, seed);
      std::printf("%s seed %d: %.3f of the oracle's saving\n", name, int(seed), share);
      EXPECT_GE(share, 0.9) << name << " seed " << seed;
    }
  }
}

// biglittle-8 is where the Table III models are most wrong (little cores add throughput and
// power at other rates than big ones) and the oracle's saving is small (4-6 %): a training
// frame 5 % off in the wrong place steers the manager away for a whole target. Probes buy that
// back (seeds 1-5: 0.84 of the oracle's saving on average without, 0.99 with, when written).
TEST(SimManager, ProbesHelpWhereTheModelsAreMostWrong) {
  auto pm = LoadPlatformModel(SimPlatformPath("biglittle-8"));
  ASSERT_TRUE(pm.ok());
  double with = 0, without = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    with += OracleShare(*pm, seed) / 5;
    without += OracleShare(*pm, seed, {.probes_per_target = 0}) / 5;
  }
  std::printf("biglittle-8 seeds 1-5: %.3f of the oracle's saving with probes, %.3f without\n",
              with, without);
  EXPECT_GT(with, without + 0.05);
}

// Deadline mode on the built-in Xeon Phi (3 % latency noise), Figure 9 scenario seed 1: the
// mean mode aims at the mean frame rate and misses about half the deadlines; with Q = 0.95 the
// manager misses few, at a power cost quoted in docs/runtime-manager.md.
TEST(SimManager, DeadlineModeMissesFewDeadlinesOnXeonPhiAtAPowerCost) {
  auto pm = BuiltinPlatform("xeon-phi");
  ASSERT_TRUE(pm.ok());
  const RunResult mean = RunFig9(*pm, 1, PolicyKind::kManager, {});
  const RunResult deadline = RunFig9(*pm, 1, PolicyKind::kManager, {.deadline_quantile = 0.95});
  const RunResult ideal = RunFig9(*pm, 1, PolicyKind::kDvfsIdeal, {});
  std::printf("xeon-phi seed 1: mean mode %.1f %% deadlines missed at %.2f W, deadline mode "
              "(0.95) %.1f %% at %.2f W (%+.1f %%); dvfs-ideal %.1f %% at %.2f W\n",
              mean.deadline_miss_percent, mean.mean_power_w, deadline.deadline_miss_percent,
              deadline.mean_power_w, 100 * (deadline.mean_power_w / mean.mean_power_w - 1),
              ideal.deadline_miss_percent, ideal.mean_power_w);
  EXPECT_LE(deadline.deadline_miss_percent, 10.0);
  EXPECT_GE(mean.deadline_miss_percent, 3 * deadline.deadline_miss_percent);
  EXPECT_GT(deadline.mean_power_w, mean.mean_power_w);
  EXPECT_LE(deadline.latency_p50_ms, deadline.latency_p95_ms);
  EXPECT_LE(deadline.latency_p95_ms, deadline.latency_p99_ms);
  // dvfs-ideal moves the frequency only: it never beats the oracle, and the manager in mean
  // mode, which may also move the cores, spends less.
  const RunResult oracle = RunFig9(*pm, 1, PolicyKind::kOracle, {});
  EXPECT_LE(oracle.mean_power_w, ideal.mean_power_w);
  EXPECT_LT(mean.mean_power_w, ideal.mean_power_w);
}

}  // namespace
}  // namespace parvis::rtm
