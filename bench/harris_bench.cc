// Harris corners: parvis HarrisCorners (HCD_3x3, HCD_5x5) against OpenCV in one process, at the
// paper's Table 1 sizes and on Teddy; then corner repeatability on the Oxford sequences for both.
// (../shared/papers/001, "Harris Corner Detector", Tables 1 and 2.)
//
//   build/h7/bench_harris --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// OpenCV pipeline, timed as a whole (the same job as parvis: response, NMS, threshold, a
// sorted corner list): cv::cornerHarris(grey, R, blockSize = 3 | 5, ksize = 3, k = 0.04),
// cv::minMaxLoc, 3x3 cv::dilate and compare (R == dilated) & (R > 0.01 max), cv::findNonZero,
// sort by response. parvis: window 3 | 5, k = 0.04, relative threshold 0.01, NMS radius 1.
// OpenCV's window is a box (blockSize), parvis' a binomial Gaussian of the same size.
// Inputs (grey): ../shared/data/oxford/boat/img1.png (850x680) cropped about its centre to
// 128x128, 352x288, 512x512, 640x480; 1280x720 = the boat image mirror-extended; Teddy left
// (450x375, RgbToGrey). Before timing, parvis is checked against ref::HarrisCorners.
//
// Operation count (per pixel, arithmetic of the algorithm as written, loads/stores not
// counted): Sobel 8 (each of gx, gy: a [1 2 1] pass of 3 and a difference of 1), products 3,
// window 2 separable passes x 3 products x (3 for [1 2 1] | 6 for [1 4 6 4 1]) = 18 | 36,
// response 8 (det 3, trace 1, k trace^2 2, subtract 1, scale 1), NMS 9 (threshold + 8
// comparisons): HCD_3x3 46, HCD_5x5 64 operations per pixel. GFLOPS = ops x W x H x fps.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "bench_util.h"
#include "parvis/core/convert.h"
#include "parvis/io/image_io.h"
#include "parvis/features/harris.h"
#include "parvis/geometry/repeatability.h"

namespace parvis {
namespace {

[[noreturn]] void Die(const Status& st) {
  std::fprintf(stderr, "bench: %s\n", st.ToString().c_str());
  std::exit(1);
}

struct Input {
  std::string name;
  Image<uint8_t> img;
};

cv::Mat AsMat(const Image<uint8_t>& img) {
  return cv::Mat(img.height(), img.width(), CV_8UC1, const_cast<uint8_t*>(img.Row(0)),
                 static_cast<size_t>(img.stride_bytes()));
}

Image<uint8_t> ReadGreyAny(const std::string& path) {
  auto g = ReadGrey8(path);
  if (g.ok()) return std::move(*g);
  auto rgb = ReadRgb8(path);
  if (!rgb.ok()) Die(rgb.status());
  Image<uint8_t> out = std::move(*Image<uint8_t>::Create(rgb->width(), rgb->height()));
  if (Status st = RgbToGrey(rgb->cview(), out.view()); !st.ok()) Die(st);
  return out;
}

int Mirror(int v, int n) {
  const int p = 2 * n - 2;
  v %= p;
  return v < n ? v : p - v;
}

const int kSizes[][2] = {{128, 128}, {352, 288}, {512, 512}, {640, 480}, {1280, 720}};
constexpr int kNumInputs = 6;  // the five sizes, then Teddy

const Input& GetInput(int which) {
  static Input inputs[kNumInputs];
  Input& in = inputs[which];
  if (!in.name.empty()) return in;
  const std::string data = PARVIS_SHARED_DATA_DIR;
  if (which == 5) {
    in = {"teddy", ReadGreyAny(data + "/middlebury2001_2003/teddy/left.png")};
    return in;
  }
  static const Image<uint8_t> boat = ReadGreyAny(data + "/oxford/boat/img1.png");
  const int w = kSizes[which][0], h = kSizes[which][1];
  const int x0 = (boat.width() - w) / 2, y0 = (boat.height() - h) / 2;
  Image<uint8_t> out = std::move(*Image<uint8_t>::Create(w, h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      out(x, y) = boat(Mirror(std::abs(x + x0), boat.width()), Mirror(std::abs(y + y0), boat.height()));
  in = {std::to_string(w) + "x" + std::to_string(h), std::move(out)};
  return in;
}

HarrisOptions Options(int window) { return {.window = window}; }
int OpsPerPixel(int window) { return window == 3 ? 46 : 64; }

void Check(const std::string& what, ImageView<const uint8_t> img, const HarrisOptions& o) {
  std::vector<HarrisCorner> want;
  if (Status st = ref::HarrisCorners(img, o, want); !st.ok()) Die(st);
  for (int workers : {1, 2}) {
    auto ex = Executor::Create({.num_workers = workers});
    if (!ex.ok()) Die(ex.status());
    std::vector<HarrisCorner> got;
    if (Status st = HarrisCorners(img, o, **ex, got); !st.ok()) Die(st);
    bool same = got.size() == want.size();
    for (size_t i = 0; same && i < got.size(); ++i) {
      same = got[i].x == want[i].x && got[i].y == want[i].y && got[i].response == want[i].response;
    }
    if (!same) {
      std::fprintf(stderr, "bench: %s: corners differ from ref::HarrisCorners\n", what.c_str());
      std::exit(1);
    }
  }
  std::printf("check %-26s %4dx%-4d: %zu corners, identical to ref::HarrisCorners (1, 2 workers)\n",
              what.c_str(), img.width(), img.height(), want.size());
}

void CheckAll() {
  for (int window : {3, 5}) {
    Check("teddy w" + std::to_string(window), GetInput(5).img.cview(), Options(window));
    for (int which = 0; which < 5; ++which) {
      const Image<uint8_t>& img = GetInput(which).img;
      auto crop = img.cview().SubView(0, 0, std::min(img.width(), 200), std::min(img.height(), 120));
      Check(GetInput(which).name + " crop w" + std::to_string(window), *crop, Options(window));
    }
  }
}

void SetCounters(benchmark::State& state, const Input& in, int window) {
  const double px = double(in.img.width()) * in.img.height();
  state.counters["fps"] = benchmark::Counter(state.iterations(), benchmark::Counter::kIsRate);
  state.counters["GFLOPS"] = benchmark::Counter(px * OpsPerPixel(window) / 1e9 * state.iterations(),
                                                benchmark::Counter::kIsRate);
}

void BM_Parvis(benchmark::State& state, int which, int window) {
  const Input& in = GetInput(which);
  auto ex = Executor::Create({.num_workers = static_cast<int>(state.range(0))});
  if (!ex.ok()) Die(ex.status());
  HarrisWorkspace ws;
  std::vector<HarrisCorner> corners;
  const HarrisOptions o = Options(window);
  if (Status st = HarrisCorners(in.img.cview(), o, **ex, corners, ws); !st.ok()) Die(st);
  for (auto _ : state) {
    Status st = HarrisCorners(in.img.cview(), o, **ex, corners, ws);
    if (!st.ok()) state.SkipWithError(st.ToString().c_str());
    benchmark::DoNotOptimize(corners.data());
  }
  state.counters["corners"] = static_cast<double>(corners.size());
  SetCounters(state, in, window);
}

struct CvCorner {
  float response;
  int x, y;
};

// OpenCV: response, 3x3 dilate-compare NMS, threshold, sorted list. rel: relative threshold
// (0: R > 0); max_corners 0 = all.
void OpenCvHarris(const cv::Mat& src, int block, double rel, int max_corners, cv::Mat& R,
                  cv::Mat& dil, cv::Mat& mask, std::vector<cv::Point>& pts,
                  std::vector<CvCorner>& out) {
  cv::cornerHarris(src, R, block, 3, 0.04);
  double max_v = 0;
  cv::minMaxLoc(R, nullptr, &max_v);
  cv::dilate(R, dil, cv::Mat());
  cv::compare(R, dil, mask, cv::CMP_GE);
  cv::Mat above;
  cv::compare(R, std::max(0.0, rel * max_v), above, cv::CMP_GT);
  cv::bitwise_and(mask, above, mask);
  cv::findNonZero(mask, pts);
  out.clear();
  for (const cv::Point& p : pts) out.push_back({R.at<float>(p.y, p.x), p.x, p.y});
  std::stable_sort(out.begin(), out.end(),
                   [](const CvCorner& a, const CvCorner& b) { return a.response > b.response; });
  if (max_corners > 0 && out.size() > size_t(max_corners)) out.resize(max_corners);
}

void BM_OpenCV(benchmark::State& state, int which, int block) {
  const Input& in = GetInput(which);
  const int saved = cv::getNumThreads();
  cv::setNumThreads(static_cast<int>(state.range(0)));
  const cv::Mat src = AsMat(in.img);
  cv::Mat R, dil, mask;
  std::vector<cv::Point> pts;
  std::vector<CvCorner> corners;
  OpenCvHarris(src, block, 0.01, 0, R, dil, mask, pts, corners);
  for (auto _ : state) {
    OpenCvHarris(src, block, 0.01, 0, R, dil, mask, pts, corners);
    benchmark::DoNotOptimize(corners.data());
  }
  cv::setNumThreads(saved);
  state.counters["corners"] = static_cast<double>(corners.size());
  SetCounters(state, in, block);
}

std::string Name(const char* fn, int which, int window) {
  return std::string(fn) + "/" + GetInput(which).name + "/w" + std::to_string(window);
}

void Register() {
  for (int which = 0; which < kNumInputs; ++which)
    for (int window : {3, 5}) {
      auto* a = benchmark::RegisterBenchmark(Name("BM_Parvis", which, window).c_str(), BM_Parvis,
                                             which, window);
      auto* b = benchmark::RegisterBenchmark(Name("BM_OpenCV", which, window).c_str(), BM_OpenCV,
                                             which, window);
      for (auto* x : {a, b}) {
        x->ArgName("threads")->UseRealTime()->Unit(benchmark::kMillisecond)->Arg(1)->Arg(2);
      }
    }
}

// Repeatability, top 1000 corners (R > 0), same window and 3x3 NMS for both.
void Repeatabilities() {
  const std::string data = PARVIS_SHARED_DATA_DIR;
  struct Pair {
    const char* seq;
    int n;
  };
  const Pair pairs[] = {{"boat", 2}, {"boat", 3}, {"graf", 3}};
  auto ex = Executor::Create({.num_workers = 2});
  if (!ex.ok()) Die(ex.status());
  std::printf("\nrepeatability, top 1000 corners, tolerance 1.5 px, 3x3 NMS, R > 0\n");
  std::printf("%-10s %-6s | %8s %8s | %8s | %8s %8s | %s\n", "pair", "window", "parvis",
              "visible", "subpixel", "OpenCV", "visible", "parvis - OpenCV (integer, subpixel)");
  for (int window : {3, 5}) {
    for (const Pair& p : pairs) {
      const std::string dir = data + "/oxford/" + p.seq;
      const Image<uint8_t> a = ReadGreyAny(dir + "/img1.png");
      const Image<uint8_t> b = ReadGreyAny(dir + "/img" + std::to_string(p.n) + ".png");
      auto H = ReadHomography(dir + "/H1to" + std::to_string(p.n) + "p");
      if (!H.ok()) Die(H.status());
      HarrisOptions o{.window = window, .relative_threshold = 0, .max_corners = 1000};
      std::vector<HarrisCorner> ca, cb;
      if (Status st = HarrisCorners(a.cview(), o, **ex, ca); !st.ok()) Die(st);
      if (Status st = HarrisCorners(b.cview(), o, **ex, cb); !st.ok()) Die(st);
      auto ours = CornerRepeatability({ca, a.width(), a.height()}, {cb, b.width(), b.height()}, *H);
      o.subpixel = true;
      if (Status st = HarrisCorners(a.cview(), o, **ex, ca); !st.ok()) Die(st);
      if (Status st = HarrisCorners(b.cview(), o, **ex, cb); !st.ok()) Die(st);
      auto sub = CornerRepeatability({ca, a.width(), a.height()}, {cb, b.width(), b.height()}, *H);
      cv::Mat R, dil, mask;
      std::vector<cv::Point> pts;
      std::vector<CvCorner> oa, ob;
      OpenCvHarris(AsMat(a), window, 0, 1000, R, dil, mask, pts, oa);
      OpenCvHarris(AsMat(b), window, 0, 1000, R, dil, mask, pts, ob);
      auto conv = [](const std::vector<CvCorner>& v) {
        std::vector<HarrisCorner> c;
        for (const CvCorner& k : v) c.push_back({float(k.x), float(k.y), k.response});
        return c;
      };
      auto theirs = CornerRepeatability({conv(oa), a.width(), a.height()},
                                        {conv(ob), b.width(), b.height()}, *H);
      if (!ours.ok() || !theirs.ok() || !sub.ok()) Die(InternalError("repeatability failed"));
      std::printf("%-4s 1->%d  w%-5d | %8.3f %8d | %8.3f | %8.3f %8d | %+.3f  %+.3f\n", p.seq, p.n,
                  window, ours->repeatability, ours->visible, sub->repeatability,
                  theirs->repeatability, theirs->visible,
                  ours->repeatability - theirs->repeatability,
                  sub->repeatability - theirs->repeatability);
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
  const std::string load_before = parvis::bench::LoadAverageText();
  parvis::bench::RecordingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();

  using parvis::GetInput;
  parvis::bench::PrintMachine();
  std::printf("%s before the benchmarks, %s after\n", load_before.c_str(),
              parvis::bench::LoadAverageText().c_str());
  auto find = [&](const std::string& key) { return reporter.RealTimeS(key); };
  auto cpu = [&](const std::string& key) { return reporter.CpuTimeS(key); };
  std::printf("\nTable 1 layout: parvis HCD vs OpenCV cornerHarris + 3x3 dilate NMS + threshold "
              "(real-time medians with --benchmark_repetitions); GFLOPS = ops/px (w3 46, w5 64) "
              "x W x H x fps\n");
  std::printf("(cpu: the same ratio of CPU-time medians, 1 thread only: on a shared machine it "
              "leaves out preemption)\n");
  std::printf("%-10s %-3s %-3s | %9s %8s %7s | %9s %8s %7s | %8s | %s\n", "image", "win", "thr",
              "parvis ms", "fps", "GFLOPS", "OpenCV ms", "fps", "GFLOPS", "speed-up", "cpu");
  for (int which = 0; which < parvis::kNumInputs; ++which)
    for (int window : {3, 5})
      for (int threads : {1, 2}) {
        const std::string suffix = "/threads:" + std::to_string(threads);
        const double ours = find(parvis::Name("BM_Parvis", which, window) + suffix);
        const double theirs = find(parvis::Name("BM_OpenCV", which, window) + suffix);
        if (ours <= 0 || theirs <= 0) continue;
        const double px = double(GetInput(which).img.width()) * GetInput(which).img.height();
        const double ops = px * parvis::OpsPerPixel(window) / 1e9;
        const double cpu_ours = cpu(parvis::Name("BM_Parvis", which, window) + suffix);
        const double cpu_theirs = cpu(parvis::Name("BM_OpenCV", which, window) + suffix);
        char cpu_ratio[16] = "-";
        if (threads == 1 && cpu_ours > 0 && cpu_theirs > 0) {
          std::snprintf(cpu_ratio, sizeof cpu_ratio, "%.2fx", cpu_theirs / cpu_ours);
        }
        std::printf("%-10s %-3d %-3d | %9.3f %8.0f %7.2f | %9.3f %8.0f %7.2f | %7.2fx | %s\n",
                    GetInput(which).name.c_str(), window, threads, ours * 1e3, 1 / ours,
                    ops / ours, theirs * 1e3, 1 / theirs, ops / theirs, theirs / ours, cpu_ratio);
      }
  parvis::Repeatabilities();
  return 0;
}
