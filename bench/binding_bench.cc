// The C++ side of the Python binding overhead comparison (bench/python_bench.py runs this and
// the same calls from Python, and prints both): per-call time of Harris on 64x64, of an empty
// managed-loop frame (PacedLoop, fixed policy, a kernel that does nothing), and of the kernels
// on 640x480 (the bundled Tsukuba pair tiled 2x2 and cropped), each with its executor and
// workspace reused as a frame loop does.
//
//   build/bench/bench_binding --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/detect/hog.h"
#include "parvis/features/harris.h"
#include "parvis/io/image_io.h"
#include "parvis/pipeline/machine.h"
#include "parvis/pipeline/paced_loop.h"
#include "parvis/runtime/clock.h"
#include "parvis/stereo/cvf.h"
#include "parvis/stereo/ssd.h"
#include "parvis/core/convert.h"

#ifndef PARVIS_SOURCE_DIR
#define PARVIS_SOURCE_DIR "."
#endif

namespace parvis {
namespace {

[[noreturn]] void Die(const Status& st) {
  std::fprintf(stderr, "bench_binding: %s\n", st.ToString().c_str());
  std::exit(1);
}
template <typename T>
T Must(Result<T> r) {
  if (!r.ok()) Die(r.status());
  return std::move(r).value();
}

// The bundled pair tiled 2 x 2 and cropped to width x height (python_bench.py does the same
// with numpy: np.tile(img, (2, 2, 1))[:height, :width]).
Image<Rgb8> Tiled(const char* file, int width, int height) {
  const Image<Rgb8> src = Must(ReadRgb8(std::string(PARVIS_SOURCE_DIR) + "/data/middlebury/tsukuba/" + file));
  Image<Rgb8> out = Must(Image<Rgb8>::Create(width, height));
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) out(x, y) = src(x % src.width(), y % src.height());
  }
  return out;
}
Image<uint8_t> Grey(const Image<Rgb8>& rgb) {
  Image<uint8_t> g = Must(Image<uint8_t>::Create(rgb.width(), rgb.height()));
  if (Status s = RgbToGrey(rgb.cview(), g.view()); !s.ok()) Die(s);
  return g;
}

struct Inputs {
  Image<Rgb8> left = Tiled("left.png", 640, 480), right = Tiled("right.png", 640, 480);
  Image<uint8_t> grey_left = Grey(left), grey_right = Grey(right);
  Image<uint8_t> small = [this] {
    Image<uint8_t> s = Must(Image<uint8_t>::Create(64, 64));
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) s(x, y) = grey_left(x, y);
    return s;
  }();
};
Inputs& In() {
  static Inputs in;
  return in;
}
Executor& Ex() {
  static std::unique_ptr<Executor> ex = Must(Executor::Create({.num_workers = 0}));
  return *ex;
}

void BM_Harris(benchmark::State& state, bool small) {
  const ImageView<const uint8_t> img = small ? In().small.cview() : In().grey_left.cview();
  HarrisWorkspace ws;
  std::vector<HarrisCorner> corners;
  for (auto _ : state) {
    if (Status s = HarrisCorners(img, {}, Ex(), corners, ws); !s.ok()) Die(s);
  }
}
BENCHMARK_CAPTURE(BM_Harris, 64x64, true)->UseRealTime();
BENCHMARK_CAPTURE(BM_Harris, 640x480, false)->UseRealTime();

void BM_Ssd(benchmark::State& state) {
  Image<float> d = Must(Image<float>::Create(640, 480));
  SsdWorkspace ws;
  for (auto _ : state) {
    if (Status s = StereoSsd(In().grey_left.cview(), In().grey_right.cview(),
                             {.num_disparities = 64}, Ex(), d.view(), ws);
        !s.ok())
      Die(s);
  }
}
BENCHMARK(BM_Ssd)->Name("BM_Ssd/640x480")->UseRealTime();

void BM_Cvf(benchmark::State& state) {
  Image<float> d = Must(Image<float>::Create(640, 480));
  CvfWorkspace ws;
  for (auto _ : state) {
    if (Status s = StereoCvf(In().left.cview(), In().right.cview(), {.num_disparities = 32}, Ex(),
                             d.view(), ws);
        !s.ok())
      Die(s);
  }
}
BENCHMARK(BM_Cvf)->Name("BM_Cvf/640x480")->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_Hog(benchmark::State& state) {
  HogWorkspace ws;
  std::vector<HogDetection> found;
  for (auto _ : state) {
    if (Status s = HogDetect(In().left.cview(), DefaultPeopleHogModel(), {}, Ex(), found, ws);
        !s.ok())
      Die(s);
  }
}
BENCHMARK(BM_Hog)->Name("BM_Hog/640x480")->UseRealTime()->Unit(benchmark::kMillisecond);

// A kernel that does nothing: what is left is the loop's own cost per frame.
class NullKernel final : public Kernel {
 public:
  const char* name() const override { return "null"; }
  bool stereo() const override { return false; }
  Status Prepare(int, int) override { return Status::Ok(); }
  Status Run(const FrameView&, Executor&) override { return Status::Ok(); }
  Result<std::vector<std::string>> WriteOutputs(const std::string&) const override {
    return std::vector<std::string>{};
  }
};

void BM_EmptyLoopFrame(benchmark::State& state) {
  NullKernel kernel;
  Machine machine = Must(Machine::Open({.threads = 1, .want_frequency_knob = false}));
  rtm::SteadyClock clock;
  LoopOptions o;
  o.policy.kind = rtm::PolicyKind::kFixed;
  o.target.fps = rtm::kMaxTargetFps;
  auto loop = Must(PacedLoop::Create(kernel, machine, clock, o));
  const FrameView f = FrameView::Mono(In().small.cview());
  for (auto _ : state) {
    auto r = loop->Push(f);
    if (!r.ok()) Die(r.status());
  }
}
BENCHMARK(BM_EmptyLoopFrame)->UseRealTime();

}  // namespace
}  // namespace parvis

BENCHMARK_MAIN();
