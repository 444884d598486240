// Remap of one 640x480 frame (grey and RGB, 1 and 2 threads): parvis Remap against cv::remap
// (INTER_LINEAR, BORDER_CONSTANT 0) on the same maps, both the CV_32FC1 float maps and the
// CV_16SC2 + CV_16UC1 fixed-point maps of cv::convertMaps; prints OpenCV time / parvis time.
//
//   build/bench/bench_rectify --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Maps: the left camera of a synthetic 640x480 rig (f 560 px, barrel distortion k1 -0.12, a few
// tenths of a degree of rotation), as parvis' StereoRectifier makes them (bit-identical to
// cv::initUndistortRectifyMap here, tests/rectify_oracle_test.cc). Input: Teddy left, resized
// to 640x480. Before timing, parvis' output is checked equal to cv::remap's on the float maps.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "bench_util.h"
#include "parvis/core/convert.h"
#include "parvis/core/resize.h"
#include "parvis/io/image_io.h"
#include "parvis/stereo/rectify.h"

namespace parvis {
namespace {

constexpr int kW = 640, kH = 480;

[[noreturn]] void Die(const std::string& what) {
  std::fprintf(stderr, "bench_rectify: %s\n", what.c_str());
  std::exit(1);
}

struct Setup {
  StereoRectifier rect;
  Image<Rgb8> rgb;
  Image<uint8_t> grey;
  cv::Mat map_x, map_y, fixed_xy, fixed_a;  // float maps and convertMaps' CV_16SC2 + CV_16UC1
};

Setup& GetSetup() {
  static Setup* s = [] {
    auto* s = new Setup;
    StereoCalibration c;
    c.K1 = {560, 0, 323.5, 0, 565.6, 237.5, 0, 0, 1};
    c.K2 = {571.2, 0, 316, 0, 568.4, 243, 0, 0, 1};
    c.D1 = {-0.12, 0.04, 0.0008, -0.0012, 0.005};
    c.D2 = {-0.10, 0.03, -0.0006, 0.0009, 0};
    cv::Mat om = (cv::Mat_<double>(3, 1) << 0.004, -0.008, 0.003), R;
    cv::Rodrigues(om, R);
    for (int i = 0; i < 9; ++i) c.R[i] = R.at<double>(i);
    c.T = {-0.12, 0.0015, 0.0008};
    auto r = StereoRectifier::Create(c, kW, kH);
    if (!r.ok()) Die(r.status().ToString());
    s->rect = std::move(*r);
    const std::string teddy = std::string(PARVIS_SHARED_DATA_DIR) + "/middlebury2001_2003/teddy/left.png";
    auto src = ReadRgb8(teddy);
    if (!src.ok()) Die(src.status().ToString());
    s->rgb = std::move(Image<Rgb8>::Create(kW, kH).value());
    if (!ResizeBilinear(src->cview(), s->rgb.view()).ok()) Die("resize");
    s->grey = std::move(Image<uint8_t>::Create(kW, kH).value());
    if (!RgbToGrey(s->rgb.cview(), s->grey.view()).ok()) Die("grey");
    s->map_x = cv::Mat(kH, kW, CV_32F), s->map_y = cv::Mat(kH, kW, CV_32F);
    for (int y = 0; y < kH; ++y) {
      std::memcpy(s->map_x.ptr(y), s->rect.map_x(0).Row(y), kW * 4);
      std::memcpy(s->map_y.ptr(y), s->rect.map_y(0).Row(y), kW * 4);
    }
    cv::convertMaps(s->map_x, s->map_y, s->fixed_xy, s->fixed_a, CV_16SC2);
    return s;
  }();
  return *s;
}

template <class P>
cv::Mat AsMat(const Image<P>& img) {
  return cv::Mat(img.height(), img.width(), PixelTraits<P>::kChannels == 3 ? CV_8UC3 : CV_8UC1,
                 const_cast<P*>(img.Row(0)), static_cast<size_t>(img.stride_bytes()));
}

template <class P>
void BM_Parvis(benchmark::State& state) {
  Setup& s = GetSetup();
  const Image<P>& src = [&]() -> const Image<P>& {
    if constexpr (std::is_same_v<P, Rgb8>) return s.rgb; else return s.grey;
  }();
  auto ex = Executor::Create({.num_workers = static_cast<int>(state.range(0))});
  if (!ex.ok()) Die(ex.status().ToString());
  Image<P> out = std::move(Image<P>::Create(kW, kH).value());
  RemapWorkspace ws;
  // Checked against OpenCV before timing.
  if (!Remap(src.cview(), s.rect.plan(0), **ex, out.view(), ws).ok()) Die("remap");
  cv::Mat want;
  cv::remap(AsMat(src), want, s.map_x, s.map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::Mat diff;
  cv::absdiff(want, AsMat(out), diff);
  if (cv::countNonZero(diff.reshape(1)) != 0) Die("parvis Remap differs from cv::remap");
  for (auto _ : state) {
    if (!Remap(src.cview(), s.rect.plan(0), **ex, out.view(), ws).ok()) Die("remap");
    benchmark::DoNotOptimize(out.Row(0));
  }
  state.SetItemsProcessed(state.iterations() * kW * kH);
}

template <class P>
void BM_OpenCV(benchmark::State& state, bool fixed) {
  Setup& s = GetSetup();
  const Image<P>& src = [&]() -> const Image<P>& {
    if constexpr (std::is_same_v<P, Rgb8>) return s.rgb; else return s.grey;
  }();
  const int saved = cv::getNumThreads();
  cv::setNumThreads(static_cast<int>(state.range(0)));
  const cv::Mat in = AsMat(src);
  cv::Mat out(kH, kW, in.type());
  for (auto _ : state) {
    if (fixed) {
      cv::remap(in, out, s.fixed_xy, s.fixed_a, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    } else {
      cv::remap(in, out, s.map_x, s.map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    }
    benchmark::DoNotOptimize(out.data);
  }
  cv::setNumThreads(saved);
  state.SetItemsProcessed(state.iterations() * kW * kH);
}

void Register() {
  for (int threads : {1, 2}) {
    benchmark::RegisterBenchmark("BM_RemapParvis/640x480/grey", BM_Parvis<uint8_t>)->Arg(threads)->ArgName("threads")->UseRealTime();
    benchmark::RegisterBenchmark("BM_RemapParvis/640x480/rgb", BM_Parvis<Rgb8>)->Arg(threads)->ArgName("threads")->UseRealTime();
    benchmark::RegisterBenchmark("BM_RemapOpenCV32F/640x480/grey",
                                 [](benchmark::State& st) { BM_OpenCV<uint8_t>(st, false); })
        ->Arg(threads)->ArgName("threads")->UseRealTime();
    benchmark::RegisterBenchmark("BM_RemapOpenCV32F/640x480/rgb",
                                 [](benchmark::State& st) { BM_OpenCV<Rgb8>(st, false); })
        ->Arg(threads)->ArgName("threads")->UseRealTime();
    benchmark::RegisterBenchmark("BM_RemapOpenCV16S/640x480/grey",
                                 [](benchmark::State& st) { BM_OpenCV<uint8_t>(st, true); })
        ->Arg(threads)->ArgName("threads")->UseRealTime();
    benchmark::RegisterBenchmark("BM_RemapOpenCV16S/640x480/rgb",
                                 [](benchmark::State& st) { BM_OpenCV<Rgb8>(st, true); })
        ->Arg(threads)->ArgName("threads")->UseRealTime();
  }
}

}  // namespace
}  // namespace parvis

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  parvis::Register();
  parvis::bench::RecordingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  parvis::bench::PrintMachine();
  std::printf("remap SIMD target %s\n", parvis::RectifySimdTarget());
  std::printf("\n640x480 remap, real-time medians: OpenCV time / parvis time (> 1: parvis faster)\n");
  std::printf("%-5s %-7s | %10s | %12s %6s | %12s %6s\n", "image", "threads", "parvis ms",
              "OpenCV 32F ms", "ratio", "OpenCV 16S ms", "ratio");
  for (const char* img : {"grey", "rgb"}) {
    for (int threads : {1, 2}) {
      const std::string suffix = std::string("/640x480/") + img + "/threads:" + std::to_string(threads);
      const double ours = reporter.RealTimeS("BM_RemapParvis" + suffix);
      const double f32 = reporter.RealTimeS("BM_RemapOpenCV32F" + suffix);
      const double s16 = reporter.RealTimeS("BM_RemapOpenCV16S" + suffix);
      if (ours <= 0 || f32 <= 0 || s16 <= 0) continue;
      std::printf("%-5s %-7d | %10.3f | %12.3f %6.2f | %12.3f %6.2f\n", img, threads, ours * 1e3,
                  f32 * 1e3, f32 / ours, s16 * 1e3, s16 / ours);
    }
  }
  return 0;
}
