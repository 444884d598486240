// P-RANSAC homography against cv::findHomography (RANSAC and USAC_DEFAULT) in one process, on
// the synthetic case (1024 correspondences, 50 % outliers, 0.5 px Gaussian noise,
// threshold 3 px, confidence 0.995), in the paper's Table 5 layout (stages, hypotheses,
// inliers, generation and verification time; ../shared/papers/001, "RANSAC"). Then the Oxford
// pairs (boat 1->2..6, graf 1->3): parvis RegisterImages against an OpenCV pipeline of ORB
// (2000 features), BFMatcher Hamming knn 2 with ratio 0.8, findHomography RANSAC 3 px; the
// mean corner error of each against the ground truth.
//
//   build/bench/bench_homography --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Both sides get the same correspondences and the same threshold/confidence; OpenCV's
// maxIters is its default 2000, parvis' cap is max_stages = 100 stages of 192. OpenCV runs with
// cv::setNumThreads(threads). Before timing, the fast path is checked against
// ref::EstimateHomography (identical model).
#include <benchmark/benchmark.h>
#include <hwy/targets.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <random>
#include <string>
#include <vector>

#include "bench_util.h"
#include "parvis/core/convert.h"
#include "parvis/geometry/homography.h"
#include "parvis/geometry/matches_csv.h"
#include "parvis/geometry/registration.h"
#include "parvis/geometry/repeatability.h"
#include "parvis/io/image_io.h"

namespace parvis {
namespace {

[[noreturn]] void Die(const Status& st) {
  std::fprintf(stderr, "bench: %s\n", st.ToString().c_str());
  std::exit(1);
}

constexpr int kWidth = 640, kHeight = 480;

Homography TrueH() {
  const double c = std::cos(0.3) * 0.9, s = std::sin(0.3) * 0.9;
  return {c, -s, 120, s, c, -40, 3e-4, -2e-4, 1};
}

struct Synthetic {
  PointCorrespondences m;
  std::vector<cv::Point2f> src, dst;
};

// 1024 correspondences in a 640x480 image: 50 % map through TrueH plus N(0, 0.5^2) noise per
// coordinate, 50 % are uniform random points of the image (outliers).
Synthetic MakeSynthetic(uint32_t seed) {
  Synthetic s;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0, kWidth), uy(0, kHeight), coin(0, 1);
  std::normal_distribution<double> g(0, 0.5);
  const Homography H = TrueH();
  for (int i = 0; i < 1024; ++i) {
    const double x = ux(rng), y = uy(rng);
    double u, v;
    if (i % 2) {
      u = ux(rng), v = uy(rng);
    } else {
      const double w = H[6] * x + H[7] * y + H[8];
      u = (H[0] * x + H[1] * y + H[2]) / w + g(rng);
      v = (H[3] * x + H[4] * y + H[5]) / w + g(rng);
    }
    s.m.Add(float(x), float(y), float(u), float(v));
    s.src.emplace_back(float(x), float(y));
    s.dst.emplace_back(float(u), float(v));
  }
  return s;
}

const Synthetic& Data() {
  static const Synthetic s = MakeSynthetic(2024);
  return s;
}

Homography FromMat(const cv::Mat& h) {
  Homography H{};
  if (h.empty()) return H;
  for (int i = 0; i < 9; ++i) H[i] = h.at<double>(i / 3, i % 3);
  return H;
}

double CornerError(const Homography& H) {
  auto e = MeanCornerErrorPx(H, TrueH(), kWidth, kHeight);
  return e.ok() ? *e : INFINITY;
}

void BM_Parvis(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  auto ex = Executor::Create({.num_workers = threads});
  if (!ex.ok()) Die(ex.status());
  const RansacOptions o{.threshold_px = 3.0, .confidence = 0.995, .seed = 1};
  HomographyEstimate est;
  HomographyWorkspace ws;  // set up outside the timed loop
  double gen = 0, ver = 0;
  int64_t n = 0;
  for (auto _ : state) {
    if (Status st = EstimateHomography(Data().m, o, **ex, est, ws); !st.ok()) Die(st);
    gen += est.generation_ms, ver += est.verification_ms, ++n;
  }
  state.counters["corner_err_px"] = CornerError(est.H);
  state.counters["inliers"] = est.inliers;
  state.counters["stages"] = est.stages;
  state.counters["hypotheses"] = static_cast<double>(est.hypotheses);
  state.counters["preempted"] = static_cast<double>(est.preempted);
  state.counters["gen_ms"] = gen / n;
  state.counters["ver_ms"] = ver / n;
  state.SetItemsProcessed(state.iterations() * est.hypotheses);
}

void BM_OpenCV(benchmark::State& state, int method) {
  const int threads = static_cast<int>(state.range(0));
  cv::setNumThreads(threads);
  cv::Mat H, mask;
  for (auto _ : state) {
    H = cv::findHomography(Data().src, Data().dst, method, 3.0, mask, 2000, 0.995);
  }
  state.counters["corner_err_px"] = CornerError(FromMat(H));
  state.counters["inliers"] = mask.empty() ? 0 : cv::countNonZero(mask);
}


void CheckAgainstRef() {
  auto ex = Executor::Create({.num_workers = 2});
  if (!ex.ok()) Die(ex.status());
  const RansacOptions o{.seed = 1};
  HomographyEstimate a, b;
  HomographyWorkspace ws;
  if (Status st = EstimateHomography(Data().m, o, **ex, a, ws); !st.ok()) Die(st);
  if (Status st = ref::EstimateHomography(Data().m, o, b); !st.ok()) Die(st);
  if (a.H != b.H || a.inliers != b.inliers || a.stages != b.stages) {
    Die(InternalError("fast path differs from ref::EstimateHomography"));
  }
}

// Table 5 layout: medians over 201 estimates of the generation, verification and refit times.
void Table5() {
  std::printf("\nTable 5 layout, one stage: 1024 data, 192 models (paper, CSX700: generation "
              "2.053 ms, verification 0.2286 ms, total 2.282 ms)\n");
  std::printf("%-8s | %6s %10s %7s | %14s %16s %10s %9s\n", "threads", "stages", "hypotheses",
              "inliers", "generation ms", "verification ms", "refit ms", "total ms");
  for (int threads : {1, 2}) {
    auto ex = Executor::Create({.num_workers = threads});
    if (!ex.ok()) Die(ex.status());
    std::vector<double> gen, ver, fin, tot;
    HomographyEstimate est;
    HomographyWorkspace ws;
    for (int i = 0; i < 201; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      if (Status st = EstimateHomography(Data().m, {.seed = 1}, **ex, est, ws); !st.ok()) Die(st);
      tot.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      gen.push_back(est.generation_ms), ver.push_back(est.verification_ms);
      fin.push_back(est.refinement_ms);
    }
    auto med = [](std::vector<double> v) {
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      return v[v.size() / 2];
    };
    std::printf("%-8d | %6d %10lld %7d | %14.4f %16.4f %10.4f %9.4f\n", threads, est.stages,
                static_cast<long long>(est.hypotheses), est.inliers, med(gen), med(ver), med(fin),
                med(tot));
  }
}

// Accuracy over 20 synthetic draws (seeds 1..20), the mean corner error of each method.
void AccuracyOverDraws() {
  auto ex = Executor::Create({.num_workers = 2});
  if (!ex.ok()) Die(ex.status());
  double sum[3] = {0, 0, 0};
  const int kDraws = 20;
  for (int d = 1; d <= kDraws; ++d) {
    const Synthetic s = MakeSynthetic(d);
    HomographyEstimate est;
    HomographyWorkspace ws;
    if (Status st = EstimateHomography(s.m, {.seed = 1}, **ex, est, ws); !st.ok()) Die(st);
    sum[0] += CornerError(est.H);
    sum[1] += CornerError(FromMat(cv::findHomography(s.src, s.dst, cv::RANSAC, 3.0, cv::noArray(), 2000, 0.995)));
    sum[2] += CornerError(
        FromMat(cv::findHomography(s.src, s.dst, cv::USAC_DEFAULT, 3.0, cv::noArray(), 2000, 0.995)));
  }
  std::printf("\nmean corner error over %d synthetic draws (px): parvis %.4f, OpenCV RANSAC %.4f, "
              "OpenCV USAC_DEFAULT %.4f\n",
              kDraws, sum[0] / kDraws, sum[1] / kDraws, sum[2] / kDraws);
}

Image<uint8_t> ReadGreyAny(const std::string& path) {
  auto rgb = ReadRgb8(path);
  if (!rgb.ok()) Die(rgb.status());
  auto g = Image<uint8_t>::Create(rgb->width(), rgb->height());
  if (!g.ok()) Die(g.status());
  if (Status st = RgbToGrey(rgb->cview(), g->view()); !st.ok()) Die(st);
  return std::move(*g);
}

cv::Mat AsMat(const Image<uint8_t>& img) {
  return cv::Mat(img.height(), img.width(), CV_8UC1, const_cast<uint8_t*>(img.cview().data()),
                 static_cast<size_t>(img.cview().stride_bytes()));
}

void Oxford() {
  const std::string data = std::string(PARVIS_SHARED_DATA_DIR) + "/oxford/";
  struct Pair {
    const char* seq;
    int n;
  };
  const Pair pairs[] = {{"boat", 2}, {"boat", 3}, {"boat", 4}, {"boat", 5}, {"boat", 6}, {"graf", 3}};
  auto ex = Executor::Create({.num_workers = 2});
  if (!ex.ok()) Die(ex.status());
  cv::setNumThreads(2);
  std::printf("\nOxford pairs, mean corner error (px) against H1toNp; parvis RegisterImages "
              "(defaults: 2000 features, ratio 0.8, P-RANSAC 3 px) vs OpenCV ORB 2000 + BF Hamming ratio 0.8 + "
              "findHomography RANSAC 3 px\n");
  std::printf("%-8s | %10s %8s %8s %9s | %10s %8s %8s\n", "pair", "parvis px", "matches",
              "inliers", "ms", "OpenCV px", "matches", "inliers");
  double sum_ours = 0, sum_cv = 0;
  for (const Pair& p : pairs) {
    const std::string dir = data + p.seq;
    const Image<uint8_t> a = ReadGreyAny(dir + "/img1.png");
    const Image<uint8_t> b = ReadGreyAny(dir + "/img" + std::to_string(p.n) + ".png");
    auto H = ReadHomography(dir + "/H1to" + std::to_string(p.n) + "p");
    if (!H.ok()) Die(H.status());
    RegistrationResult r;
    RegistrationWorkspace ws;
    const auto t0 = std::chrono::steady_clock::now();
    if (Status st = RegisterImages(a.cview(), b.cview(), {}, **ex, r, ws); !st.ok()) Die(st);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const double ours = r.estimate.found ? *MeanCornerErrorPx(r.estimate.H, *H, a.width(), a.height()) : INFINITY;

    auto orb = cv::ORB::create(2000);
    std::vector<cv::KeyPoint> ka, kb;
    cv::Mat da, db;
    orb->detectAndCompute(AsMat(a), cv::noArray(), ka, da);
    orb->detectAndCompute(AsMat(b), cv::noArray(), kb, db);
    cv::BFMatcher bf(cv::NORM_HAMMING);
    std::vector<std::vector<cv::DMatch>> knn;
    bf.knnMatch(da, db, knn, 2);
    std::vector<cv::Point2f> src, dst;
    for (const auto& k : knn) {
      if (k.size() == 2 && k[0].distance < 0.8f * k[1].distance) {
        src.push_back(ka[k[0].queryIdx].pt);
        dst.push_back(kb[k[0].trainIdx].pt);
      }
    }
    cv::Mat mask;
    cv::Mat hcv = src.size() >= 4 ? cv::findHomography(src, dst, cv::RANSAC, 3.0, mask) : cv::Mat();
    const double theirs = hcv.empty() ? INFINITY : *MeanCornerErrorPx(FromMat(hcv), *H, a.width(), a.height());
    std::printf("%s 1->%d | %10.3f %8d %8d %9.1f | %10.3f %8zu %8d\n", p.seq, p.n, ours,
                r.matches, r.estimate.inliers, ms, theirs, src.size(),
                mask.empty() ? 0 : cv::countNonZero(mask));
    sum_ours += ours, sum_cv += theirs;
  }
  std::printf("mean     | %10.3f %37s %10.3f\n", sum_ours / 6, "", sum_cv / 6);
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

// CMP homogr pairs (../shared/data/homogr, issue 21): the tentative matches (flag 0) in, the mean
// distance over the validation points (flag 1) out, parvis (defaults: MSAC + LO, no final
// Levenberg-Marquardt; and with it, +LM) against cv::findHomography RANSAC, USAC_DEFAULT and
// USAC_MAGSAC, all at 3 px and confidence 0.995 (OpenCV: maxIters 2000, its default; parvis:
// its cap of 100 stages of 192), medians over seeds 0 .. PARVIS_HOMOGR_SEEDS - 1 (default 100;
// OpenCV is seeded with cv::setRNGSeed(seed) before each call). "lost": runs without a model.
void Homogr() {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(PARVIS_SHARED_DATA_DIR) / "homogr";
  std::error_code ec;
  if (!fs::is_directory(root, ec)) {
    std::printf("\nhomogr: %s not found, table skipped\n", root.string().c_str());
    return;
  }
  const char* env = std::getenv("PARVIS_HOMOGR_SEEDS");
  const int seeds = env ? std::max(1, std::atoi(env)) : 100;
  std::vector<fs::path> dirs;
  for (const auto& e : fs::directory_iterator(root, ec)) {
    if (fs::is_regular_file(e.path() / "matches.txt", ec)) dirs.push_back(e.path());
  }
  std::sort(dirs.begin(), dirs.end());
  auto ex = Executor::Create({.num_workers = 2});
  if (!ex.ok()) Die(ex.status());
  cv::setNumThreads(2);
  std::printf(
      "\nhomogr pairs: median (over seeds 0..%d) validation-point error, px; lost = "
      "runs without a model; 3 px, confidence 0.995, 2 threads\n",
      seeds - 1);
  std::printf("%-14s %5s | %8s %5s %8s %8s | %8s %8s %8s %8s | %8s %8s\n", "pair", "n", "parvis",
              "lost", "+LM", "ms", "RANSAC", "USAC_DEF", "MAGSAC", "best", "margin", "USAC ms");
  HomographyWorkspace ws;
  std::vector<double> med_ours, med_best;
  int64_t lost_total = 0;
  bool all_within = true;
  for (const fs::path& dir : dirs) {
    auto data = ReadHomogrMatches((dir / "matches.txt").string());
    if (!data.ok()) Die(data.status());
    const PointCorrespondences& t = data->tentative;
    std::vector<cv::Point2f> src, dst;
    for (size_t i = 0; i < t.size(); ++i) {
      src.emplace_back(t.x1[i], t.y1[i]);
      dst.emplace_back(t.x2[i], t.y2[i]);
    }
    auto err = [&](const Homography& H) {
      auto e = MeanTransferErrorPx(H, data->validation);
      return e.ok() ? *e : INFINITY;
    };
    std::vector<double> ours, ours_lm, ms, cv_err[3], cv_ms;
    int lost = 0;
    const int methods[3] = {cv::RANSAC, cv::USAC_DEFAULT, cv::USAC_MAGSAC};
    for (int seed = 0; seed < seeds; ++seed) {
      for (bool refine : {false, true}) {
        HomographyEstimate est;
        const auto t0 = std::chrono::steady_clock::now();
        const RansacOptions o{.threshold_px = 3.0,
                              .confidence = 0.995,
                              .seed = static_cast<uint64_t>(seed),
                              .refine = refine};
        if (Status st = EstimateHomography(t, o, **ex, est, ws); !st.ok()) Die(st);
        const double e = est.found ? err(est.H) : INFINITY;
        if (!refine) {  // the defaults
          ms.push_back(
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                  .count());
          lost += !est.found;
          if (est.found) ours.push_back(e);
        } else if (est.found) {
          ours_lm.push_back(e);
        }
      }
      for (int k = 0; k < 3; ++k) {
        cv::setRNGSeed(seed);
        const auto t0 = std::chrono::steady_clock::now();
        const cv::Mat h = cv::findHomography(src, dst, methods[k], 3.0, cv::noArray(), 2000, 0.995);
        if (k == 1) {
          cv_ms.push_back(
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                  .count());
        }
        cv_err[k].push_back(h.empty() ? INFINITY : err(FromMat(h)));
      }
    }
    const double mo = Median(ours);
    const double best = std::min({Median(cv_err[0]), Median(cv_err[1]), Median(cv_err[2])});
    all_within = all_within && lost == 0 && mo <= best + 0.25;
    med_ours.push_back(mo), med_best.push_back(best);
    lost_total += lost;
    std::printf("%-14s %5zu | %8.3f %5d %8.3f %8.3f | %8.3f %8.3f %8.3f %8.3f | %+8.3f %8.3f\n",
                dir.filename().string().c_str(), t.size(), mo, lost, Median(ours_lm), Median(ms),
                Median(cv_err[0]), Median(cv_err[1]), Median(cv_err[2]), best, mo - best,
                Median(cv_ms));
  }
  std::printf(
      "median over pairs: parvis %.3f px, best OpenCV %.3f px; lost %lld of %lld; "
      "every pair within best + 0.25 px and no model lost: %s\n",
      Median(med_ours), Median(med_best), static_cast<long long>(lost_total),
      static_cast<long long>(seeds) * static_cast<long long>(dirs.size()),
      all_within ? "yes" : "NO");
}

}  // namespace
}  // namespace parvis

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
#if HWY_ARCH_X86
  // PARVIS_BENCH_AVX2=1: parvis' kernels at most AVX2 on an AVX-512 machine, for the figures of
  // an AVX2-only part (run OpenCV likewise with OPENCV_CPU_DISABLE=AVX512_SKX).
  if (const char* v = std::getenv("PARVIS_BENCH_AVX2"); v && std::string(v) == "1") {
    hwy::SetSupportedTargetsForTest(HWY_AVX2);
  }
#endif
  parvis::CheckAgainstRef();
  for (auto* b : {benchmark::RegisterBenchmark("BM_Parvis/n1024/out50", parvis::BM_Parvis),
                  benchmark::RegisterBenchmark("BM_OpenCV_RANSAC/n1024/out50", parvis::BM_OpenCV,
                                               int(cv::RANSAC)),
                  benchmark::RegisterBenchmark("BM_OpenCV_USAC_DEFAULT/n1024/out50",
                                               parvis::BM_OpenCV, int(cv::USAC_DEFAULT))}) {
    b->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
  }
  parvis::bench::RecordingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  parvis::bench::PrintMachine();
  auto find = [&](const std::string& key) { return reporter.RealTimeS(key); };
  std::printf("\nTable 5 layout (real-time medians), 1024 correspondences, 50 %% outliers, "
              "0.5 px noise, 3 px, confidence 0.995\n");
  for (int threads : {1, 2}) {
    const std::string s = "/threads:" + std::to_string(threads);
    const double ours = find("BM_Parvis/n1024/out50" + s);
    const double ransac = find("BM_OpenCV_RANSAC/n1024/out50" + s);
    const double usac = find("BM_OpenCV_USAC_DEFAULT/n1024/out50" + s);
    std::printf("threads %d: parvis %.4f ms, OpenCV RANSAC %.4f ms, USAC_DEFAULT %.4f ms; "
                "parvis/RANSAC %.3f, parvis/USAC %.3f\n",
                threads, ours * 1e3, ransac * 1e3, usac * 1e3, ours / ransac, ours / usac);
  }
  parvis::Table5();
  parvis::AccuracyOverDraws();
  parvis::Oxford();
  parvis::Homogr();
  return 0;
}
