// Python binding overhead, in one process: each case as a C++ call and as the same call made
// by the parvis Python module, through an embedded interpreter (pybind11::embed), timed by the
// same Google Benchmark loop and reported side by side (docs/python.md, "Figures"). Cases:
// Harris on 64x64 (the call overhead), an empty managed-loop frame (C++: PacedLoop::Push with a
// kernel that does nothing; Python: parvis.Loop.push with a PythonKernel that does nothing, so
// the GIL hand-over and the Python call are in it), and the kernels on 640x480 (the bundled
// Tsukuba pair tiled 2x2 and cropped), executor and workspaces reused as in a frame loop. The
// Python side includes one C++ -> Python call per iteration (the benchmark loop is C++).
//
//   build/bench/bench_binding --benchmark_repetitions=9 --benchmark_enable_random_interleaving=true \
//       --benchmark_report_aggregates_only=true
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
#include "parvis/core/simd.h"

#include <pybind11/embed.h>

#include "bench_util.h"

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
  // Workspaces and outputs live as long as the process, as the Python side's (owned by its
  // Executor): a repetition does not pay the first call's allocation and page faults.
  static HarrisWorkspace ws;
  static std::vector<HarrisCorner> corners;
  for (auto _ : state) {
    if (Status s = HarrisCorners(img, {}, Ex(), corners, ws); !s.ok()) Die(s);
  }
}
BENCHMARK_CAPTURE(BM_Harris, 64x64, true)->Name("Cpp/harris_64x64")->UseRealTime();
BENCHMARK_CAPTURE(BM_Harris, 640x480, false)->Name("Cpp/harris_640x480")->UseRealTime();

void BM_Ssd(benchmark::State& state) {
  static Image<float> d = Must(Image<float>::Create(640, 480));
  static SsdWorkspace ws;
  for (auto _ : state) {
    if (Status s = StereoSsd(In().grey_left.cview(), In().grey_right.cview(),
                             {.num_disparities = 64}, Ex(), d.view(), ws);
        !s.ok())
      Die(s);
  }
}
BENCHMARK(BM_Ssd)->Name("Cpp/ssd_640x480_d64")->UseRealTime();

void BM_Cvf(benchmark::State& state) {
  static Image<float> d = Must(Image<float>::Create(640, 480));
  static CvfWorkspace ws;
  for (auto _ : state) {
    if (Status s = StereoCvf(In().left.cview(), In().right.cview(), {.num_disparities = 32}, Ex(),
                             d.view(), ws);
        !s.ok())
      Die(s);
  }
}
BENCHMARK(BM_Cvf)->Name("Cpp/cvf_640x480_d32")->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_Hog(benchmark::State& state) {
  static HogWorkspace ws;
  static std::vector<HogDetection> found;
  for (auto _ : state) {
    if (Status s = HogDetect(In().left.cview(), DefaultPeopleHogModel(), {}, Ex(), found, ws);
        !s.ok())
      Die(s);
  }
}
BENCHMARK(BM_Hog)->Name("Cpp/hog_640x480")->UseRealTime()->Unit(benchmark::kMillisecond);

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

// The steady clock without the sleep: at the highest target (1 us slots) a frame of the null
// kernel ends before its deadline and the pacer would sleep to the next slot, which costs the
// timer slack (about 25 us here), not the loop; from Python every frame is later than 1 us and
// never sleeps. So both sides measure the loop's own work.
class NoSleepClock final : public rtm::Clock {
 public:
  double NowS() override { return steady_.NowS(); }
  Result<std::optional<double>> SleepUntilS(double, const volatile std::sig_atomic_t*) override {
    return std::optional<double>();
  }

 private:
  rtm::SteadyClock steady_;
};

void BM_EmptyLoopFrame(benchmark::State& state) {
  NullKernel kernel;
  Machine machine = Must(Machine::Open({.threads = 1, .want_frequency_knob = false}));
  NoSleepClock clock;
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
BENCHMARK(BM_EmptyLoopFrame)->Name("Cpp/empty_loop_frame")->UseRealTime();

namespace py = pybind11;

// The Python side: the same inputs made by the module (read_image, rgb_to_grey), the same calls.
constexpr const char* kPythonSetup = R"py(
import numpy as np
import parvis
left = parvis.read_image(SOURCE + "/data/middlebury/tsukuba/left.png", "rgb")
right = parvis.read_image(SOURCE + "/data/middlebury/tsukuba/right.png", "rgb")
big_l = np.ascontiguousarray(np.tile(left, (2, 2, 1))[:480, :640])
big_r = np.ascontiguousarray(np.tile(right, (2, 2, 1))[:480, :640])
gl, gr = parvis.rgb_to_grey(big_l), parvis.rgb_to_grey(big_r)
g64 = np.ascontiguousarray(gl[:64, :64])
ex = parvis.Executor()
disp = np.empty((480, 640), np.float32)  # out=: the output reused, as the C++ side's
loop = parvis.Loop(parvis.PythonKernel(lambda a, b: None), target_fps=1e6, policy="fixed",
                   threads=1, frequency_knob=False)
cases = {
    "harris_64x64": lambda: parvis.harris(g64, executor=ex),
    "empty_loop_frame": lambda: loop.push(g64),
    "harris_640x480": lambda: parvis.harris(gl, executor=ex),
    "ssd_640x480_d64": lambda: parvis.stereo_ssd(gl, gr, num_disparities=64, executor=ex),
    "ssd_640x480_d64_out": lambda: parvis.stereo_ssd(gl, gr, num_disparities=64, executor=ex,
                                                     out=disp),
    "cvf_640x480_d32": lambda: parvis.stereo_cvf(big_l, big_r, num_disparities=32, executor=ex),
    "hog_640x480": lambda: parvis.hog_detect(big_l, executor=ex),
}
)py";

// Python case -> the C++ case it is compared with.
const std::pair<const char*, const char*> kCases[] = {
    {"harris_64x64", "harris_64x64"},       {"empty_loop_frame", "empty_loop_frame"},
    {"harris_640x480", "harris_640x480"},   {"ssd_640x480_d64", "ssd_640x480_d64"},
    {"ssd_640x480_d64_out", "ssd_640x480_d64"}, {"cvf_640x480_d32", "cvf_640x480_d32"},
    {"hog_640x480", "hog_640x480"}};

void BM_Python(benchmark::State& state, py::object fn) {
  for (auto _ : state) fn();
}

}  // namespace
}  // namespace parvis

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  namespace py = pybind11;
  py::scoped_interpreter python;
  py::module_::import("sys").attr("path").attr("insert")(0, PARVIS_PYTHON_DIR);
  py::dict scope;
  scope["SOURCE"] = PARVIS_SOURCE_DIR;
  py::exec(parvis::kPythonSetup, scope);
  const py::dict cases = scope["cases"];
  for (const auto& [name, cpp_name] : parvis::kCases) {
    auto* b = benchmark::RegisterBenchmark((std::string("Python/") + name).c_str(),
                                           parvis::BM_Python, cases[name]);
    b->UseRealTime();
    if (std::string(name).find("cvf") != std::string::npos ||
        std::string(name).find("hog") != std::string::npos) {
      b->Unit(benchmark::kMillisecond);
    }
  }
  parvis::bench::RecordingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  double load[1] = {-1};
  getloadavg(load, 1);
  std::printf("machine: %s, %d CPUs available, parvis SIMD target %s, %d threads, "
              "load average %.2f at the end\n",
              parvis::bench::CpuModel().c_str(), parvis::AvailableCpuCount(),
              parvis::SimdTargetName(), parvis::Ex().NumWorkers(), load[0]);
  std::printf("\nreal-time medians, microseconds per call: C++, Python, difference, Python / C++\n");
  for (const auto& [name, cpp_name] : parvis::kCases) {
    // The reporter's key is "function/args"; these benchmarks have no args.
    const double c = reporter.RealTimeS(std::string("Cpp/") + cpp_name + "/");
    const double p = reporter.RealTimeS(std::string("Python/") + name + "/");
    if (c <= 0 || p <= 0) continue;
    std::printf("%-20s %12.2f %12.2f %10.2f %7.3f\n", name, c * 1e6, p * 1e6, (p - c) * 1e6, p / c);
  }
  return 0;
}
