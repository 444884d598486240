// HOG pedestrian detection: parvis HogDetect against cv::HOGDescriptor::detectMultiScale in one
// process on a 640x480 frame of ../shared/data/people, both with the default people SVM,
// scale step 1.05, window stride 8, hit threshold 0, grouping threshold 2 (OpenCV's
// finalThreshold), no padding, 2 workers (cv::setNumThreads(2)); then the paper's BFDH
// schedule of scales onto workers against scale-by-scale parallelism
// (../shared/papers/001, "Histogram of Oriented Gradient", Tables 6-7, Fig. 4).
//
//   build/bench/bench_hog --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Before timing, parvis' detections are checked to be identical for 1 and 2 workers and both
// schedules.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <string>
#include <vector>

#include "bench_util.h"
#include "parvis/io/image_io.h"
#include "parvis/detect/hog.h"

namespace parvis {
namespace {

[[noreturn]] void Die(const Status& st) {
  std::fprintf(stderr, "bench: %s\n", st.ToString().c_str());
  std::exit(1);
}

const char* kFrame = "tud_campus_000008.jpg";

const Image<Rgb8>& Frame() {
  static const Image<Rgb8> img = [] {
    auto r = ReadRgb8(std::string(PARVIS_SHARED_DATA_DIR) + "/people/" + kFrame);
    if (!r.ok()) Die(r.status());
    return std::move(*r);
  }();
  return img;
}

const cv::Mat& FrameBgr() {
  static const cv::Mat bgr = [] {
    const Image<Rgb8>& f = Frame();
    cv::Mat rgb(f.height(), f.width(), CV_8UC3, const_cast<Rgb8*>(f.Row(0)),
                static_cast<size_t>(f.stride_bytes()));
    cv::Mat out;
    cv::cvtColor(rgb, out, cv::COLOR_RGB2BGR);
    return out;
  }();
  return bgr;
}

std::unique_ptr<Executor> MakeEx(int n) {
  auto ex = Executor::Create({.num_workers = n});
  if (!ex.ok()) Die(ex.status());
  return std::move(*ex);
}

void Check() {
  std::vector<HogDetection> first;
  for (HogSchedule s : {HogSchedule::kScaleByScale, HogSchedule::kBfdh}) {
    for (int workers : {1, 2}) {
      auto ex = MakeEx(workers);
      HogWorkspace ws;
      std::vector<HogDetection> d;
      if (Status st =
              HogDetect(Frame().cview(), DefaultPeopleHogModel(), {.schedule = s}, *ex, d, ws);
          !st.ok()) {
        Die(st);
      }
      if (first.empty()) first = d;
      bool same = d.size() == first.size();
      for (size_t i = 0; same && i < d.size(); ++i) {
        same = d[i].x == first[i].x && d[i].y == first[i].y && d[i].score == first[i].score;
      }
      if (!same) {
        std::fprintf(stderr, "bench: detections differ between workers / schedules\n");
        std::exit(1);
      }
    }
  }
  std::printf("check %s: %zu people, identical for 1 and 2 workers and both schedules\n", kFrame,
              first.size());
}

void BM_ParvisHog(benchmark::State& state, HogSchedule schedule) {
  auto ex = MakeEx(static_cast<int>(state.range(0)));
  HogWorkspace ws;
  std::vector<HogDetection> d;
  const HogDetectOptions o{.scale_step = 1.05, .schedule = schedule};
  for (auto _ : state) {
    if (Status st = HogDetect(Frame().cview(), DefaultPeopleHogModel(), o, *ex, d, ws); !st.ok()) {
      state.SkipWithError(st.message().c_str());
      return;
    }
    benchmark::DoNotOptimize(d.data());
  }
  state.counters["fps"] = benchmark::Counter(state.iterations(), benchmark::Counter::kIsRate);
  state.counters["people"] = static_cast<double>(d.size());
  state.SetItemsProcessed(state.iterations());
}

void BM_OpenCvHog(benchmark::State& state) {
  const int saved = cv::getNumThreads();
  cv::setNumThreads(static_cast<int>(state.range(0)));
  cv::HOGDescriptor hog;  // 64x128, 16x16 blocks, stride 8, 8x8 cells, 9 bins, L2-Hys 0.2
  hog.setSVMDetector(cv::HOGDescriptor::getDefaultPeopleDetector());
  std::vector<cv::Rect> found;
  std::vector<double> weights;
  for (auto _ : state) {
    hog.detectMultiScale(FrameBgr(), found, weights, /*hitThreshold=*/0, cv::Size(8, 8),
                         cv::Size(0, 0), /*scale=*/1.05, /*groupThreshold=*/2);
    benchmark::DoNotOptimize(found.data());
  }
  state.counters["fps"] = benchmark::Counter(state.iterations(), benchmark::Counter::kIsRate);
  state.counters["people"] = static_cast<double>(found.size());
  state.SetItemsProcessed(state.iterations());
  cv::setNumThreads(saved);
}

void Register() {
  for (int threads : {1, 2}) {
    benchmark::RegisterBenchmark("BM_ParvisHog/640x480/step1.05/bfdh", BM_ParvisHog,
                                 HogSchedule::kBfdh)
        ->Arg(threads)
        ->ArgName("threads")
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark("BM_ParvisHog/640x480/step1.05/scale", BM_ParvisHog,
                                 HogSchedule::kScaleByScale)
        ->Arg(threads)
        ->ArgName("threads")
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark("BM_OpenCvHog/640x480/step1.05", BM_OpenCvHog)
        ->Arg(threads)
        ->ArgName("threads")
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
  }
}

}  // namespace
}  // namespace parvis

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  parvis::Check();
  parvis::Register();
  parvis::bench::RecordingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  parvis::bench::PrintMachine();
  auto find = [&](const std::string& key) { return reporter.RealTimeS(key); };
  std::printf(
      "\nHOG people detection, %s 640x480, scale 1.05, stride 8 (real-time medians with "
      "--benchmark_repetitions)\n",
      parvis::kFrame);
  std::printf("%-8s | %12s %7s | %12s %7s | %12s %7s | %s | %s\n", "threads", "parvis bfdh ms",
              "fps", "parvis scale ms", "fps", "OpenCV ms", "fps", "OpenCV / parvis (default)",
              "scale-by-scale / bfdh");
  for (int threads : {1, 2}) {
    const std::string s = "/threads:" + std::to_string(threads);
    const double bfdh = find("BM_ParvisHog/640x480/step1.05/bfdh" + s);
    const double naive = find("BM_ParvisHog/640x480/step1.05/scale" + s);
    const double cv = find("BM_OpenCvHog/640x480/step1.05" + s);
    if (bfdh <= 0 || naive <= 0 || cv <= 0) continue;
    const double def = parvis::kDefaultHogSchedule == parvis::HogSchedule::kBfdh ? bfdh : naive;
    std::printf("%-8d | %12.2f %7.1f | %15.2f %7.1f | %12.2f %7.1f | %.2fx | %.3f\n", threads,
                bfdh * 1e3, 1 / bfdh, naive * 1e3, 1 / naive, cv * 1e3, 1 / cv, cv / def,
                naive / bfdh);
  }
  return 0;
}
