// SSD block-matching stereo: parvis StereoSsd (ssd, ssd-mw5, ssd-lr) against OpenCV
// cv::StereoBM (same grey image, disparities, window and thread count), in one process; then
// the paper's Table 3 layout (../shared/papers/001, "SSD-Based Stereo Vision").
//
//   build/bench/bench_stereo_ssd --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Inputs (grey, built deterministically from ../shared/data/middlebury2001_2003/teddy):
//  - teddy: the pair as shipped, 450x375.
//  - 640x480 and 1280x720: the Teddy pair tiled (2x2 and 3x2 copies side by side, top-left
//    crop), so the scene's disparities (0..53 px) stay as they are: every pixel-disparity
//    costs the same in SSD, but the matches stay meaningful for D = 64.
// StereoBM is given its lightest settings (uniqueness ratio 0, texture threshold 0, no speckle
// filter, no left-right check); its x-Sobel pre-filter and sub-pixel output cannot be turned
// off. It computes SAD, parvis SSD; both search D disparities with a w x w window.
// Before timing, every parvis variant is checked bit for bit against ref::StereoSsd (on Teddy
// in full for ssd, on a crop for the other two and for the tiled pairs).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "bench_util.h"
#include "parvis/core/convert.h"
#include "parvis/io/image_io.h"
#include "parvis/stereo/ssd.h"

namespace parvis {
namespace {

struct Pair {
  std::string name;
  Image<uint8_t> left, right;
};

cv::Mat AsMat(const Image<uint8_t>& img) {
  return cv::Mat(img.height(), img.width(), CV_8UC1, const_cast<uint8_t*>(img.Row(0)),
                 static_cast<size_t>(img.stride_bytes()));
}

[[noreturn]] void Die(const Status& st) {
  std::fprintf(stderr, "bench: %s\n", st.ToString().c_str());
  std::exit(1);
}

Image<uint8_t> Tile(const Image<uint8_t>& src, int w, int h) {
  Image<uint8_t> out = std::move(*Image<uint8_t>::Create(w, h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) out(x, y) = src(x % src.width(), y % src.height());
  return out;
}

// 0: teddy, 1: 640x480, 2: 1280x720.
const Pair& GetPair(int which) {
  static Pair pairs[3];
  Pair& p = pairs[which];
  if (p.name.empty()) {
    const std::string dir = std::string(PARVIS_SHARED_DATA_DIR) + "/middlebury2001_2003/teddy/";
    // Grey = the CLI's RgbToGrey of the RGB files (what `parvis stereo --method ssd` matches).
    auto grey = [](const std::string& path) {
      auto rgb = ReadRgb8(path);
      if (!rgb.ok()) Die(rgb.status());
      Image<uint8_t> g = std::move(*Image<uint8_t>::Create(rgb->width(), rgb->height()));
      if (Status st = RgbToGrey(rgb->cview(), g.view()); !st.ok()) Die(st);
      return g;
    };
    Image<uint8_t> l = grey(dir + "left.png"), r = grey(dir + "right.png");
    if (which == 0) {
      p = {"teddy", std::move(l), std::move(r)};
    } else {
      const int w = which == 1 ? 640 : 1280, h = which == 1 ? 480 : 720;
      p = {std::to_string(w) + "x" + std::to_string(h), Tile(l, w, h), Tile(r, w, h)};
    }
  }
  return p;
}

enum Variant { kSsd, kMw5, kLr };
const char* kVariantName[] = {"ssd", "ssd-mw5", "ssd-lr"};
// Integer operations per pixel-disparity of each variant as implemented (ssd-inl.h), loads and
// stores not counted: ssd = 2 x (subtract, multiply) for the squared differences entering and
// leaving a column sum, 2 for the column sum, 2 for the running window sum, 1 minimum = 9;
// ssd-mw5 = the 8 of one column-sum engine + 4 (sorted corner pairs) + 4 (two smallest of
// four) + 2 adds + 1 minimum = 19; ssd-lr = two views x 9 = 18 (the check is not counted).
const int kOpsPerPd[] = {9, 19, 18};

SsdOptions Options(Variant v, int D, int window) {
  return {.num_disparities = D, .window = window, .multi_window = v == kMw5, .lr_check = v == kLr};
}

Image<float> NewImage(int w, int h) { return std::move(*Image<float>::Create(w, h)); }

int64_t Differing(const Image<float>& a, const Image<float>& b) {
  int64_t n = 0;
  for (int y = 0; y < a.height(); ++y)
    for (int x = 0; x < a.width(); ++x) n += !(a(x, y) == b(x, y));
  return n;
}

// Fast path (1 and 2 workers) against the reference on `l`, `r`.
void CheckOne(const std::string& what, ImageView<const uint8_t> l, ImageView<const uint8_t> r,
              const SsdOptions& o) {
  const int w = l.width(), h = l.height();
  Image<float> want = NewImage(w, h);
  if (Status st = ref::StereoSsd(l, r, o, want.view()); !st.ok()) Die(st);
  for (int workers : {1, 2}) {
    auto ex = Executor::Create({.num_workers = workers});
    if (!ex.ok()) Die(ex.status());
    Image<float> got = NewImage(w, h);
    if (Status st = StereoSsd(l, r, o, **ex, got.view()); !st.ok()) Die(st);
    const int64_t bad = Differing(want, got);
    if (bad != 0) {
      std::fprintf(stderr, "bench: %s: %lld pixels differ from ref::StereoSsd\n", what.c_str(),
                   static_cast<long long>(bad));
      std::exit(1);
    }
  }
  std::printf("check %-34s %dx%d: identical to ref::StereoSsd (1 and 2 workers)\n", what.c_str(),
              w, h);
}

void CheckAll() {
  const Pair& teddy = GetPair(0);
  CheckOne("teddy ssd d64 w9", teddy.left.cview(), teddy.right.cview(), Options(kSsd, 64, 9));
  for (int which : {0, 1, 2}) {
    const Pair& p = GetPair(which);
    auto l = p.left.cview().SubView(p.left.width() / 2 - 80, p.left.height() / 2 - 48, 160, 96);
    auto r = p.right.cview().SubView(p.left.width() / 2 - 80, p.left.height() / 2 - 48, 160, 96);
    for (Variant v : {kSsd, kMw5, kLr}) {
      CheckOne(p.name + " crop " + kVariantName[v] + " d32 w9", *l, *r, Options(v, 32, 9));
    }
  }
  // Wide enough for ssd-mw5 at D = 64 to work in column tiles (ssd-inl.h, Mw5TileColumns).
  const Pair& p = GetPair(2);
  auto l = p.left.cview().SubView(0, 300, 400, 64);
  auto r = p.right.cview().SubView(0, 300, 400, 64);
  for (Variant v : {kMw5, kLr}) {
    CheckOne(p.name + " 400x64 " + kVariantName[v] + " d64 w9", *l, *r, Options(v, 64, 9));
  }
}

void SetCounters(benchmark::State& state, const Pair& p, int D, Variant v) {
  const double pd = double(p.left.width()) * p.left.height() * D;
  state.counters["MPDs"] =
      benchmark::Counter(pd / 1e6 * state.iterations(), benchmark::Counter::kIsRate);
  state.counters["fps"] = benchmark::Counter(state.iterations(), benchmark::Counter::kIsRate);
  state.counters["GOPS"] = benchmark::Counter(pd * kOpsPerPd[v] / 1e9 * state.iterations(),
                                              benchmark::Counter::kIsRate);
}

void BM_Parvis(benchmark::State& state, int which, Variant v, int D, int window) {
  const Pair& p = GetPair(which);
  const int threads = static_cast<int>(state.range(0));
  auto ex = Executor::Create({.num_workers = threads});
  if (!ex.ok()) Die(ex.status());
  Image<float> disp = NewImage(p.left.width(), p.left.height());
  SsdWorkspace ws;
  const SsdOptions opt = Options(v, D, window);
  // One untimed frame: the first one sizes the workspace (and faults its pages in).
  if (Status st = StereoSsd(p.left.cview(), p.right.cview(), opt, **ex, disp.view(), ws);
      !st.ok()) {
    Die(st);
  }
  for (auto _ : state) {
    Status st = StereoSsd(p.left.cview(), p.right.cview(), opt, **ex, disp.view(), ws);
    if (!st.ok()) state.SkipWithError(st.ToString().c_str());
  }
  SetCounters(state, p, D, v);
}

void BM_StereoBM(benchmark::State& state, int which, int D, int window) {
  const Pair& p = GetPair(which);
  const int threads = static_cast<int>(state.range(0));
  const int saved = cv::getNumThreads();
  cv::setNumThreads(threads);
  cv::Ptr<cv::StereoBM> bm = cv::StereoBM::create(D, window);
  bm->setUniquenessRatio(0);
  bm->setTextureThreshold(0);
  bm->setSpeckleWindowSize(0);
  bm->setDisp12MaxDiff(-1);
  const cv::Mat l = AsMat(p.left), r = AsMat(p.right);
  cv::Mat disp;
  bm->compute(l, r, disp);  // untimed warm-up
  for (auto _ : state) bm->compute(l, r, disp);
  cv::setNumThreads(saved);
  SetCounters(state, p, D, kSsd);
}

std::string Name(const char* fn, int which, int D, int window, const char* variant) {
  return std::string(fn) + "/" + GetPair(which).name + "/d" + std::to_string(D) + "/w" +
         std::to_string(window) + "/" + variant;
}

void Register() {
  const int n = AvailableCpuCount();
  auto setup = [](benchmark::internal::Benchmark* b) {
    b->ArgName("threads")->UseRealTime()->Unit(benchmark::kMillisecond);
  };
  // Against StereoBM: Teddy and 1280x720, D = 64, window 9.
  for (int which : {0, 2}) {
    auto* ours = benchmark::RegisterBenchmark(Name("BM_Parvis", which, 64, 9, "ssd").c_str(),
                                              BM_Parvis, which, kSsd, 64, 9);
    auto* theirs = benchmark::RegisterBenchmark(
        Name("BM_StereoBM", which, 64, 9, "sad").c_str(), BM_StereoBM, which, 64, 9);
    for (auto* b : {ours, theirs}) {
      setup(b);
      b->Arg(1)->Arg(2);
      if (n > 2) b->Arg(n);
    }
  }
  // Table 3 and the StereoBM grid: 640x480 and 1280x720, D = 16, 32 and 64, every variant and
  // StereoBM, 2 workers (1280x720 D = 64 ssd and StereoBM are registered above).
  for (int which : {1, 2}) {
    for (int D : {16, 32, 64}) {
      const bool above = which == 2 && D == 64;
      for (Variant v : {kSsd, kMw5, kLr}) {
        if (above && v == kSsd) continue;
        auto* b = benchmark::RegisterBenchmark(
            Name("BM_Parvis", which, D, 9, kVariantName[v]).c_str(), BM_Parvis, which, v, D, 9);
        setup(b);
        b->Arg(2);
      }
      if (above) continue;
      auto* b = benchmark::RegisterBenchmark(Name("BM_StereoBM", which, D, 9, "sad").c_str(),
                                             BM_StereoBM, which, D, 9);
      setup(b);
      b->Arg(2);
    }
  }
}

}  // namespace
}  // namespace parvis

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  parvis::CheckAll();
  parvis::Register();
  parvis::bench::RecordingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();

  using parvis::GetPair;
  parvis::bench::PrintMachine();
  auto find = [&](const std::string& key) { return reporter.RealTimeS(key); };
  auto mpds = [](int which, int D, double s) {
    return double(GetPair(which).left.width()) * GetPair(which).left.height() * D / s / 1e6;
  };
  std::printf("\nparvis ssd vs OpenCV StereoBM, D = 64, window 9 (real-time medians when "
              "--benchmark_repetitions is given)\n");
  std::printf("%-10s %-8s | %10s %8s %8s | %10s %8s %8s | %s\n", "input", "threads", "parvis ms",
              "fps", "MPDs", "StereoBM ms", "fps", "MPDs", "throughput ratio");
  for (int which : {0, 2}) {
    std::vector<std::string> counts = {"1", "2"};
    if (parvis::AvailableCpuCount() > 2) counts.push_back(std::to_string(parvis::AvailableCpuCount()));
    for (const std::string& threads : counts) {
      const std::string suffix = "/threads:" + threads;
      const double ours = find(parvis::Name("BM_Parvis", which, 64, 9, "ssd") + suffix);
      const double theirs = find(parvis::Name("BM_StereoBM", which, 64, 9, "sad") + suffix);
      if (ours <= 0 || theirs <= 0) continue;
      std::printf("%-10s %-8s | %10.2f %8.1f %8.0f | %10.2f %8.1f %8.0f | %.2fx\n",
                  GetPair(which).name.c_str(), threads.c_str(), ours * 1e3, 1.0 / ours,
                  mpds(which, 64, ours), theirs * 1e3, 1.0 / theirs, mpds(which, 64, theirs),
                  theirs / ours);
    }
  }
  std::printf("\nTable 3 layout (window 9, 2 workers); GOPS = ops per pixel-disparity (ssd 9, "
              "ssd-mw5 19, ssd-lr 18) x W x H x D x fps\n");
  std::printf("%-10s %-8s | %-8s %8s %8s | %8s %8s | %8s %8s | %8s %8s\n", "image", "algorithm",
              "latency", "D=16", "D=32", "fps 16", "fps 32", "GOPS 16", "GOPS 32", "MPDs 16",
              "MPDs 32");
  for (int which : {1, 2}) {
    for (int v : {parvis::kSsd, parvis::kMw5, parvis::kLr}) {
      double s[2];
      for (int k = 0; k < 2; ++k) {
        s[k] = find(parvis::Name("BM_Parvis", which, k == 0 ? 16 : 32, 9, parvis::kVariantName[v]) +
                    "/threads:2");
      }
      if (s[0] <= 0 || s[1] <= 0) continue;
      const double ops = parvis::kOpsPerPd[v];
      std::printf("%-10s %-8s | %-8s %8.2f %8.2f | %8.0f %8.0f | %8.2f %8.2f | %8.0f %8.0f\n",
                  GetPair(which).name.c_str(), parvis::kVariantName[v], "ms", s[0] * 1e3,
                  s[1] * 1e3, 1.0 / s[0], 1.0 / s[1], mpds(which, 16, s[0]) * ops / 1e3,
                  mpds(which, 32, s[1]) * ops / 1e3, mpds(which, 16, s[0]), mpds(which, 32, s[1]));
    }
  }
  std::printf("\nparvis vs OpenCV StereoBM, window 9, 2 workers (ratio = StereoBM time / parvis "
              "time)\n");
  std::printf("%-10s %-4s %-8s | %10s %11s %7s\n", "image", "D", "variant", "parvis ms",
              "StereoBM ms", "ratio");
  for (int which : {1, 2}) {
    for (int D : {16, 32, 64}) {
      const double theirs = find(parvis::Name("BM_StereoBM", which, D, 9, "sad") + "/threads:2");
      for (int v : {parvis::kSsd, parvis::kMw5, parvis::kLr}) {
        const double ours =
            find(parvis::Name("BM_Parvis", which, D, 9, parvis::kVariantName[v]) + "/threads:2");
        if (ours <= 0 || theirs <= 0) continue;
        std::printf("%-10s %-4d %-8s | %10.2f %11.2f %6.2fx\n", GetPair(which).name.c_str(), D,
                    parvis::kVariantName[v], ours * 1e3, theirs * 1e3, theirs / ours);
      }
    }
  }
  return 0;
}
