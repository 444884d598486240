// The tables of `parvis bench`: each cell times one library call (warm-up, then medians over
// repetitions with a time cap) on the synthetic inputs of bench_inputs.h. The operation counts
// behind GFLOPS are those of bench/harris_bench.cc and bench/stereo_ssd_bench.cc (the
// arithmetic of the kernels as written, loads and stores not counted).
#include "bench/bench_tables.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "bench/bench_inputs.h"
#include "bench/paper_figures.h"
#include "parvis/detect/hog.h"
#include "parvis/features/harris.h"
#include "parvis/geometry/homography.h"
#include "parvis/stereo/cvf.h"
#include "parvis/stereo/ssd.h"

namespace parvis::cli::bench {
namespace {

using Clock = std::chrono::steady_clock;

// Harris operations per pixel (bench/harris_bench.cc): HCD_3x3 46, HCD_5x5 64.
int HarrisOpsPerPixel(int window) { return window == 3 ? 46 : 64; }
// SSD integer operations per pixel-disparity (bench/stereo_ssd_bench.cc): 9, 19, 18.
int SsdOpsPerPd(const std::string& algorithm) {
  return algorithm == "ssd" ? 9 : algorithm == "ssd-mw5" ? 19 : 18;
}
constexpr int kSsdWindow = 9;      // the window of bench/stereo_ssd_bench.cc's Table 3 layout
constexpr int kTrueDisparity = 7;  // of the synthetic pairs

std::string Size(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }
Json OrNull(double v) { return v >= 0 ? Json(v) : Json(nullptr); }

Json NewTable(const char* name, const char* title, const char* source,
              std::vector<std::string> columns) {
  return {{"name", name},       {"title", title},        {"source", source},
          {"columns", columns}, {"rows", Json::array()}, {"notes", Json::array()}};
}

SsdOptions SsdOptionsFor(const std::string& algorithm, int disparities) {
  return {.num_disparities = disparities,
          .window = kSsdWindow,
          .multi_window = algorithm == "ssd-mw5",
          .lr_check = algorithm == "ssd-lr"};
}

// One SSD cell: latency, fps, GOPS and MPDs of `algorithm` at w x h, D disparities.
Result<Json> SsdCell(const BenchConfig& c, Executor& ex, const paper::SsdRow& p, int di) {
  const int D = di == 0 ? 16 : 32;
  const Image<uint8_t> left = GreyTexture(p.width, p.height, 3);
  const Image<uint8_t> right = ShiftLeft(left, kTrueDisparity);
  Image<float> disp = std::move(*Image<float>::Create(p.width, p.height));
  SsdWorkspace ws;
  const SsdOptions o = SsdOptionsFor(p.algorithm, D);
  auto ms = MedianMs(BudgetFor(c, {21, 3.0}, {7, 0.6}), [&] {
    return StereoSsd(left.cview(), right.cview(), o, ex, disp.view(), ws);
  });
  if (!ms.ok()) return ms.status();
  const double fps = 1e3 / *ms, pd = double(p.width) * p.height * D;
  return Json{{"size", Size(p.width, p.height)},
              {"algorithm", p.algorithm},
              {"disparities", D},
              {"paper_latency_ms", p.latency_ms[di]},
              {"paper_fps", p.fps[di]},
              {"paper_gflops", p.gflops[di]},
              {"latency_ms", *ms},
              {"fps", fps},
              {"gops", pd * SsdOpsPerPd(p.algorithm) * fps / 1e9},
              {"mpds", pd * fps / 1e6},
              {"speedup_vs_paper", p.latency_ms[di] / *ms}};
}

}  // namespace

Budget BudgetFor(const BenchConfig& c, Budget full, Budget quick) {
  Budget b = c.quick ? quick : full;
  if (c.reps > 0) b.reps = c.reps;
  return b;
}

Result<double> MedianMs(const Budget& b, const std::function<Status()>& run, int* count) {
  // Warm-up (sizes the workspaces, faults their pages in) unless one call is all that was asked
  // for, as `--repeat` of the other commands (cli_common.h TimedRuns).
  if (b.reps > 1) PARVIS_RETURN_IF_ERROR(run());
  std::vector<double> ms;
  const auto start = Clock::now();
  while (static_cast<int>(ms.size()) < b.reps) {
    const auto t0 = Clock::now();
    PARVIS_RETURN_IF_ERROR(run());
    const auto t1 = Clock::now();
    ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    if (std::chrono::duration<double>(t1 - start).count() >= b.cap_s) break;
  }
  if (count) *count = static_cast<int>(ms.size());
  std::sort(ms.begin(), ms.end());
  const size_t n = ms.size();
  return n % 2 ? ms[n / 2] : 0.5 * (ms[n / 2 - 1] + ms[n / 2]);
}

Result<Json> HarrisTable(const BenchConfig& c, Executor& ex) {
  Json t = NewTable("harris", "Harris corners HCD_3x3 / HCD_5x5 (paper 001 Table 1)",
                    "001_a959ee7f8a395dd1.txt Table 1, CSX700",
                    {"size", "window", "paper_latency_ms", "paper_fps", "paper_gflops",
                     "latency_ms", "fps", "gflops", "corners", "speedup_vs_paper"});
  for (const paper::HarrisRow& p : paper::kTable1) {
    const Image<uint8_t> img = GreyTexture(p.width, p.height, 1);
    for (int wi = 0; wi < 2; ++wi) {
      const int window = wi == 0 ? 3 : 5;
      const HarrisOptions o{.window = window};
      HarrisWorkspace ws;
      std::vector<HarrisCorner> corners;
      auto ms = MedianMs(BudgetFor(c, {51, 2.0}, {21, 0.5}),
                         [&] { return HarrisCorners(img.cview(), o, ex, corners, ws); });
      if (!ms.ok()) return ms.status();
      const double fps = 1e3 / *ms;
      t["rows"].push_back(
          {{"size", Size(p.width, p.height)},
           {"window", window},
           {"paper_latency_ms", p.latency_ms[wi]},
           {"paper_fps", p.fps[wi]},
           {"paper_gflops", p.gflops[wi]},
           {"latency_ms", *ms},
           {"fps", fps},
           {"gflops", double(p.width) * p.height * HarrisOpsPerPixel(window) * fps / 1e9},
           {"corners", corners.size()},
           {"speedup_vs_paper", p.latency_ms[wi] / *ms}});
    }
  }
  t["notes"].push_back(
      "k 0.04, relative threshold 0.01, NMS radius 1; 6x6-px random block "
      "texture; GFLOPS = 46 (HCD_3x3) or 64 (HCD_5x5) operations per pixel "
      "x W x H x fps");
  return t;
}

Result<Json> SsdTable(const BenchConfig& c, Executor& ex) {
  Json t = NewTable("ssd", "SSD stereo family (paper 001 Table 3)",
                    "001_a959ee7f8a395dd1.txt Table 3, CSX700",
                    {"size", "algorithm", "disparities", "paper_latency_ms", "paper_fps",
                     "paper_gflops", "latency_ms", "fps", "gops", "mpds", "speedup_vs_paper"});
  for (const paper::SsdRow& p : paper::kTable3) {
    for (int di = 0; di < 2; ++di) {
      auto cell = SsdCell(c, ex, p, di);
      if (!cell.ok()) return cell.status();
      t["rows"].push_back(std::move(*cell));
    }
  }
  t["notes"].push_back(
      "window 9x9; grey 6x6-px block texture, right = left shifted by 7 px; "
      "GOPS = integer operations per pixel-disparity (ssd 9, ssd-mw5 19, "
      "ssd-lr 18) x W x H x D x fps (the paper counts GFLOPS)");
  return t;
}

Result<Json> MpdsTable(const BenchConfig& c, Executor& ex, const Json* table3) {
  Json t =
      NewTable("mpds", "SSD mega pixel-disparities per second (paper 001 Table 4)",
               "001_a959ee7f8a395dd1.txt Table 4: [3] SSE on a CPU, [25] = CSX700",
               {"algorithm", "paper_sse_mpds", "paper_csx_mpds", "mpds", "ratio_vs_paper_csx"});
  for (const paper::MpdsRow& p : paper::kTable4) {
    double mpds = -1;
    if (table3) {
      for (const Json& r : (*table3)["rows"]) {
        if (r["size"] == "1280x720" && r["algorithm"] == p.algorithm && r["disparities"] == 32) {
          mpds = r["mpds"].get<double>();
        }
      }
    }
    if (mpds < 0) {
      for (const paper::SsdRow& row : paper::kTable3) {
        if (row.width != 1280 || std::string(row.algorithm) != p.algorithm) continue;
        auto cell = SsdCell(c, ex, row, 1);
        if (!cell.ok()) return cell.status();
        mpds = (*cell)["mpds"].get<double>();
      }
    }
    t["rows"].push_back({{"algorithm", p.algorithm},
                         {"paper_sse_mpds", p.sse_mpds},
                         {"paper_csx_mpds", p.csx_mpds},
                         {"mpds", mpds},
                         {"ratio_vs_paper_csx", mpds / p.csx_mpds}});
  }
  t["notes"].push_back(
      "this machine: 1280x720, 32 disparities, window 9 (the CSX column is "
      "Table 3's 1280x720, beta = 32 row)");
  return t;
}

Result<Json> RansacTable(const BenchConfig& c, Executor& ex) {
  Json t = NewTable("ransac", "P-RANSAC homography, one stage (paper 001 Table 5)",
                    "001_a959ee7f8a395dd1.txt Table 5, CSX700, 1024 data, 192 models",
                    {"step", "paper_latency_ms", "paper_gflops", "latency_ms"});
  const PointCorrespondences data = RansacData(2024);
  const RansacOptions o{.threshold_px = 3.0, .confidence = 0.995, .seed = 1};
  HomographyWorkspace ws;
  HomographyEstimate est;
  std::vector<double> gen, ver, fin;
  int count = 0;
  auto total = MedianMs(
      BudgetFor(c, {51, 2.0}, {21, 0.5}),
      [&] {
        PARVIS_RETURN_IF_ERROR(EstimateHomography(data, o, ex, est, ws));
        const double stages = std::max(1, est.stages);
        gen.push_back(est.generation_ms / stages), ver.push_back(est.verification_ms / stages);
        fin.push_back(est.refinement_ms);
        return Status::Ok();
      },
      &count);
  if (!total.ok()) return total.status();
  auto median = [&](std::vector<double> v) {  // of the timed calls: the last `count`
    v.erase(v.begin(), v.end() - count);
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  };
  const double g = median(gen), v = median(ver);
  const double measured[] = {g, v, -1, g + v};
  for (size_t i = 0; i < std::size(paper::kTable5); ++i) {
    const paper::RansacRow& p = paper::kTable5[i];
    t["rows"].push_back({{"step", p.step},
                         {"paper_latency_ms", p.latency_ms},
                         {"paper_gflops", OrNull(p.gflops)},
                         {"latency_ms", OrNull(measured[i])}});
  }
  t["rows"].push_back({{"step", "whole estimate (refit included)"},
                       {"paper_latency_ms", nullptr},
                       {"paper_gflops", nullptr},
                       {"latency_ms", *total}});
  char refit_ms[32];
  std::snprintf(refit_ms, sizeof refit_ms, "%.3f", median(fin));
  t["notes"].push_back(
      "1024 correspondences in 640x480 (50 % outliers, 0.5 px noise), threshold "
      "3 px, confidence 0.995, seed 1: stages run " +
      std::to_string(est.stages) + " (192 hypotheses each), " + std::to_string(est.inliers) +
      " inliers; per stage = the estimate's "
      "generation and verification times / stages; the refit (not a stage "
      "step) took " +
      refit_ms +
      " ms; a CPU has no separate memory-transfer "
      "step");
  return t;
}

Result<Json> HogTable(const BenchConfig& c) {
  Json t = NewTable("hog", "HOG people detection, 1 and 2 workers (paper 001 Table 6)",
                    "001_a959ee7f8a395dd1.txt Table 6, CSX700 1 and 2 cores",
                    {"workers", "paper_latency_ms", "paper_fps", "paper_gflops", "latency_ms",
                     "fps", "detections", "speedup_vs_paper"});
  const Image<Rgb8> img = RgbTexture(640, 480, 5);
  for (const paper::HogRow& p : paper::kTable6) {
    auto ex = Executor::Create({.num_workers = p.cores});
    if (!ex.ok()) return ex.status();
    HogWorkspace ws;
    std::vector<HogDetection> found;
    const HogDetectOptions o{.scale_step = 1.05};
    auto ms = MedianMs(BudgetFor(c, {11, 3.0}, {5, 1.5}), [&] {
      return HogDetect(img.cview(), DefaultPeopleHogModel(), o, **ex, found, ws);
    });
    if (!ms.ok()) return ms.status();
    t["rows"].push_back({{"workers", p.cores},
                         {"paper_latency_ms", p.latency_ms},
                         {"paper_fps", p.fps},
                         {"paper_gflops", p.gflops},
                         {"latency_ms", *ms},
                         {"fps", 1e3 / *ms},
                         {"detections", found.size()},
                         {"speedup_vs_paper", p.latency_ms / *ms}});
  }
  t["notes"].push_back(
      "640x480 RGB block texture, the embedded INRIA people SVM, scale step "
      "1.05, stride 8; workers fixed at 1 and 2 (the paper's cores), not "
      "--threads");
  return t;
}

Result<Json> CoresTable(const BenchConfig& c, Executor& ex) {
  Json t = NewTable("cores", "CVF stereo fps over active cores (paper 000 Figure 3)",
                    "000_721d96b6e0c644d7.txt Figure 3 / Table II, Xeon Phi, maxDis = 64",
                    {"cores", "latency_ms", "fps", "speedup_vs_1_core"});
  const Image<Rgb8> left = RgbTexture(450, 375, 7);
  const Image<Rgb8> right = ShiftLeft(left, kTrueDisparity);
  Image<float> disp = std::move(*Image<float>::Create(left.width(), left.height()));
  CvfWorkspace ws;
  const CvfOptions o{.num_disparities = paper::kCvfDisparities};
  double one_ms = 0;
  for (int cores = 1; cores <= ex.NumWorkers(); ++cores) {
    PARVIS_RETURN_IF_ERROR(ex.SetActiveWorkers(cores));
    auto ms = MedianMs(BudgetFor(c, {9, 5.0}, {5, 2.5}), [&] {
      return StereoCvf(left.cview(), right.cview(), o, ex, disp.view(), ws);
    });
    if (!ms.ok()) return ms.status();
    if (cores == 1) one_ms = *ms;
    t["rows"].push_back({{"cores", cores},
                         {"latency_ms", *ms},
                         {"fps", 1e3 / *ms},
                         {"speedup_vs_1_core", one_ms / *ms}});
  }
  PARVIS_RETURN_IF_ERROR(ex.SetActiveWorkers(ex.NumWorkers()));
  Json points = Json::array();
  for (const paper::OperatingPoint& p : paper::kTableII) {
    points.push_back({{"point", p.name},
                      {"cores", p.cores > 0 ? Json(p.cores) : Json(nullptr)},
                      {"mhz", p.mhz},
                      {"fps", p.fps},
                      {"watts", p.watts}});
  }
  t["paper_points"] = points;
  t["notes"].push_back(
      "450x375 (Middlebury Teddy's size) RGB block texture, right = left "
      "shifted by 7 px, CVF defaults (guided filter r 9, left-right check, "
      "weighted median), one executor with 1 .. N active workers at the "
      "frequency the OS sets; Figure 3's points are not in the paper's text, "
      "Table II's operating points are (paper_points)");
  return t;
}

}  // namespace parvis::cli::bench
