// Cost-volume filtering stereo: parvis StereoCvf against the same algorithm composed from
// OpenCV pieces (cost slices with cv::absdiff/cv::min/cv::addWeighted, aggregation with
// cv::ximgproc::GuidedFilter, winner-takes-all with cv::compare, both views), in one process.
//
//   build/bench/bench_stereo_cvf --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Two OpenCV compositions: BM_CvfOpenCv calls cv::ximgproc::guidedFilter() on every slice, as
// the algorithm is usually written with OpenCV (the guide statistics are recomputed per slice);
// BM_CvfOpenCvReusedGuide gives OpenCV its best chance by building one
// cv::ximgproc::GuidedFilter per view per frame. Both stop after the left-right check, so they
// do less work than parvis (no fill, no weighted median). After the table the binary prints the speed ratios and the scaling of
// parvis over 1..N workers.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/edge_filter.hpp>
#include <string>

#include "bench_util.h"
#include "parvis/io/image_io.h"
#include "parvis/stereo/cvf.h"

namespace parvis {
namespace {

struct Pair {
  std::string name;
  Image<Rgb8> left, right;
  int num_disparities = 0;
};

cv::Mat AsMat(const Image<Rgb8>& img) {
  return cv::Mat(img.height(), img.width(), CV_8UC3, const_cast<Rgb8*>(img.Row(0)),
                 static_cast<size_t>(img.stride_bytes()));
}

Image<Rgb8> FromMat(const cv::Mat& m) {
  Image<Rgb8> img = std::move(*Image<Rgb8>::Create(m.cols, m.rows));
  for (int y = 0; y < m.rows; ++y) std::memcpy(img.Row(y), m.ptr(y), m.cols * 3);
  return img;
}

// Teddy as shipped (450x375, D = 60), and Teddy resized to 640x480 with D = 64.
const Pair& GetPair(int which) {
  static Pair pairs[2];
  Pair& p = pairs[which];
  if (p.num_disparities == 0) {
    const std::string dir = std::string(PARVIS_SHARED_DATA_DIR) + "/middlebury2001_2003/teddy/";
    auto l = ReadRgb8(dir + "left.png");
    auto r = ReadRgb8(dir + "right.png");
    if (!l.ok() || !r.ok()) {
      std::fprintf(stderr, "bench: %s\n", (l.ok() ? r.status() : l.status()).ToString().c_str());
      std::exit(1);
    }
    if (which == 0) {
      p = {"teddy", std::move(*l), std::move(*r), 60};
    } else {
      cv::Mat lm, rm;
      cv::resize(AsMat(*l), lm, cv::Size(640, 480), 0, 0, cv::INTER_LINEAR);
      cv::resize(AsMat(*r), rm, cv::Size(640, 480), 0, 0, cv::INTER_LINEAR);
      p = {"640x480", FromMat(lm), FromMat(rm), 64};
    }
  }
  return p;
}

// The CVF cost + guided filter + WTA + left-right check from OpenCV building blocks.
class OpenCvCvf {
 public:
  explicit OpenCvCvf(bool reuse_guide) : reuse_guide_(reuse_guide) {}
  void Run(const cv::Mat& left8, const cv::Mat& right8, int D, const CvfOptions& o,
           cv::Mat& disp_left) {
    const int w = left8.cols, h = left8.rows;
    left8.convertTo(img_[0], CV_32FC3, 1.0 / 255);
    right8.convertTo(img_[1], CV_32FC3, 1.0 / 255);
    const cv::Mat kernel = (cv::Mat_<float>(1, 3) << -0.5f, 0.0f, 0.5f);
    for (int v = 0; v < 2; ++v) {
      cv::cvtColor(img_[v], grey_, cv::COLOR_RGB2GRAY);
      cv::filter2D(grey_, grad_[v], CV_32F, kernel, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
    }
    const float max_cost = (1 - o.alpha) * o.tc + o.alpha * o.tg;
    const cv::Matx13f mean3(1.0f / 3, 1.0f / 3, 1.0f / 3);
    for (int v = 0; v < 2; ++v) {
      const int o_v = 1 - v;
      cv::Ptr<cv::ximgproc::GuidedFilter> gf;
      if (reuse_guide_) gf = cv::ximgproc::createGuidedFilter(img_[v], o.radius, o.eps);
      best_[v].create(h, w, CV_32F);
      best_[v].setTo(std::numeric_limits<float>::infinity());
      disp_[v].create(h, w, CV_32F);
      disp_[v].setTo(0);
      for (int d = 0; d < D; ++d) {
        cost_.create(h, w, CV_32F);
        cost_.setTo(max_cost);
        // Columns whose match lies inside the other image.
        const cv::Rect ref_roi = v == 0 ? cv::Rect(d, 0, w - d, h) : cv::Rect(0, 0, w - d, h);
        const cv::Rect oth_roi = v == 0 ? cv::Rect(0, 0, w - d, h) : cv::Rect(d, 0, w - d, h);
        cv::absdiff(img_[v](ref_roi), img_[o_v](oth_roi), diff3_);
        cv::transform(diff3_, m_, mean3);
        cv::min(m_, o.tc, m_);
        cv::absdiff(grad_[v](ref_roi), grad_[o_v](oth_roi), g_);
        cv::min(g_, o.tg, g_);
        cv::Mat c = cost_(ref_roi);
        cv::addWeighted(m_, 1 - o.alpha, g_, o.alpha, 0, c);
        if (reuse_guide_) {
          gf->filter(cost_, q_);
        } else {
          cv::ximgproc::guidedFilter(img_[v], cost_, q_, o.radius, o.eps);
        }
        cv::compare(q_, best_[v], mask_, cv::CMP_LT);
        q_.copyTo(best_[v], mask_);
        disp_[v].setTo(d, mask_);
      }
    }
    // Left-right check; inconsistent pixels marked invalid.
    disp_left.create(h, w, CV_32F);
    for (int y = 0; y < h; ++y) {
      const float* dl = disp_[0].ptr<float>(y);
      const float* dr = disp_[1].ptr<float>(y);
      float* out = disp_left.ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        const int d = static_cast<int>(dl[x]);
        out[x] = (x - d >= 0 && static_cast<int>(dr[x - d]) == d)
                     ? dl[x]
                     : std::numeric_limits<float>::infinity();
      }
    }
  }

 private:
  bool reuse_guide_;
  cv::Mat img_[2], grad_[2], grey_, best_[2], disp_[2];
  cv::Mat cost_, diff3_, m_, g_, q_, mask_;
};

// Share of left-right-consistent OpenCV pixels where parvis gives the same disparity.
void CheckAgainstOpenCv(const Pair& p) {
  static bool checked[2] = {false, false};
  const int which = p.name == "teddy" ? 0 : 1;
  if (checked[which]) return;
  checked[which] = true;
  auto ex = Executor::Create({.num_workers = 1});
  Image<float> ours = std::move(*Image<float>::Create(p.left.width(), p.left.height()));
  const CvfOptions opt{.num_disparities = p.num_disparities};
  Status st = StereoCvf(p.left.cview(), p.right.cview(), opt, **ex, ours.view());
  if (!st.ok()) {
    std::fprintf(stderr, "bench: %s\n", st.ToString().c_str());
    std::exit(1);
  }
  cv::Mat theirs;
  OpenCvCvf ocv(/*reuse_guide=*/true);
  ocv.Run(AsMat(p.left), AsMat(p.right), p.num_disparities, opt, theirs);
  int64_t counted = 0, same = 0;
  for (int y = 0; y < theirs.rows; ++y) {
    for (int x = 0; x < theirs.cols; ++x) {
      const float t = theirs.at<float>(y, x);
      if (!std::isfinite(t)) continue;
      ++counted;
      same += ours(x, y) == t;
    }
  }
  std::printf("check %s: parvis equals the OpenCV composition on %.2f%% of its %lld "
              "left-right-consistent pixels\n",
              p.name.c_str(), 100.0 * same / std::max<int64_t>(counted, 1),
              static_cast<long long>(counted));
}

void SetCounters(benchmark::State& state, const Pair& p) {
  const double mpd = double(p.left.width()) * p.left.height() * p.num_disparities / 1e6;
  state.counters["MPDs"] = benchmark::Counter(mpd * state.iterations(), benchmark::Counter::kIsRate);
  state.counters["fps"] = benchmark::Counter(state.iterations(), benchmark::Counter::kIsRate);
}

void BM_CvfParvis(benchmark::State& state, int which) {
  const Pair& p = GetPair(which);
  CheckAgainstOpenCv(p);
  const int threads = static_cast<int>(state.range(0));
  auto ex = Executor::Create({.num_workers = threads});
  Image<float> disp = std::move(*Image<float>::Create(p.left.width(), p.left.height()));
  CvfWorkspace ws;
  const CvfOptions opt{.num_disparities = p.num_disparities};
  // One untimed frame: the first one sizes the workspace (and faults its pages in).
  CvfStats stats;
  (void)StereoCvf(p.left.cview(), p.right.cview(), opt, **ex, disp.view(), ws, &stats);
  for (auto _ : state) {
    Status st = StereoCvf(p.left.cview(), p.right.cview(), opt, **ex, disp.view(), ws);
    if (!st.ok()) state.SkipWithError(st.ToString().c_str());
  }
  SetCounters(state, p);
  // Workspace bytes per pixel of the image: CvfStats::peak_workspace_bytes / (W * H).
  state.counters["ws_B_per_px"] = static_cast<double>(stats.peak_workspace_bytes) /
                                  (static_cast<double>(p.left.width()) * p.left.height());
}

void RunOpenCv(benchmark::State& state, int which, bool reuse_guide) {
  const Pair& p = GetPair(which);
  const int threads = static_cast<int>(state.range(0));
  const int saved = cv::getNumThreads();
  cv::setNumThreads(threads);
  OpenCvCvf ocv(reuse_guide);
  cv::Mat disp;
  const CvfOptions opt{.num_disparities = p.num_disparities};
  ocv.Run(AsMat(p.left), AsMat(p.right), p.num_disparities, opt, disp);  // untimed warm-up
  for (auto _ : state) ocv.Run(AsMat(p.left), AsMat(p.right), p.num_disparities, opt, disp);
  cv::setNumThreads(saved);
  SetCounters(state, p);
}
void BM_CvfOpenCv(benchmark::State& state, int which) { RunOpenCv(state, which, false); }
void BM_CvfOpenCvReusedGuide(benchmark::State& state, int which) { RunOpenCv(state, which, true); }

void Register() {
  const int n = AvailableCpuCount();
  for (int which : {0, 1}) {
    const Pair& p = GetPair(which);
    const std::string suffix = "/" + p.name + "/d" + std::to_string(p.num_disparities);
    auto* ours = benchmark::RegisterBenchmark(("BM_CvfParvis" + suffix).c_str(), BM_CvfParvis, which);
    auto* theirs =
        benchmark::RegisterBenchmark(("BM_CvfOpenCv" + suffix).c_str(), BM_CvfOpenCv, which);
    auto* reused = benchmark::RegisterBenchmark(("BM_CvfOpenCvReusedGuide" + suffix).c_str(),
                                                BM_CvfOpenCvReusedGuide, which);
    for (auto* b : {ours, theirs, reused}) {
      b->ArgName("threads")->UseRealTime()->Unit(benchmark::kMillisecond);
    }
    for (int t = 1; t <= std::max(2, n); ++t) ours->Arg(t);
    for (auto* b : {theirs, reused}) {
      b->Arg(2);
      if (n > 2) b->Arg(n);
    }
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
  const auto& t = reporter.real_time_s();
  for (const char* scene : {"teddy/d60", "640x480/d64"}) {
    for (const auto& [key, ours_s] : t) {
      const std::string prefix = std::string("BM_CvfParvis/") + scene + "/";
      if (key.rfind(prefix, 0) != 0) continue;
      const std::string args = key.substr(prefix.size());
      const auto theirs = t.find(std::string("BM_CvfOpenCv/") + scene + "/" + args);
      const auto reused = t.find(std::string("BM_CvfOpenCvReusedGuide/") + scene + "/" + args);
      const auto one = t.find(prefix + "threads:1");
      std::printf("%-12s %-10s parvis %8.1f ms (%5.2f fps)", scene, args.c_str(), ours_s * 1e3,
                  1.0 / ours_s);
      if (one != t.end()) std::printf("  scaling vs 1 worker %.2fx", one->second / ours_s);
      if (theirs != t.end()) {
        std::printf("  OpenCV guidedFilter() %8.1f ms: parvis %.1fx faster", theirs->second * 1e3,
                    theirs->second / ours_s);
      }
      if (reused != t.end()) {
        std::printf("  OpenCV reused GuidedFilter %8.1f ms: parvis %.1fx faster",
                    reused->second * 1e3, reused->second / ours_s);
      }
      std::printf("\n");
    }
  }
  return 0;
}
