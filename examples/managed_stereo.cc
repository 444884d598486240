// A folder of stereo frames through CVF under the run-time manager at a target frame rate, with
// per-frame depth statistics printed from the loop's callback. Built against an installed parvis
// (find_package(parvis)); docs/pipeline.md walks through it.
//
//   managed_stereo FOLDER [TARGET_FPS] [FRAMES] [DISPARITIES]
// FOLDER holds left/ and right/ (frames paired in sorted order), or left.png and right.png
// (one pair, repeated FRAMES times).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "parvis/io/image_io.h"
#include "parvis/pipeline/paced_loop.h"
#include "parvis/pipeline/stereo_kernels.h"

namespace fs = std::filesystem;

static std::vector<std::string> Sorted(const fs::path& dir) {
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s FOLDER [TARGET_FPS] [FRAMES] [DISPARITIES]\n", argv[0]);
    return 2;
  }
  const fs::path folder = argv[1];
  const double target_fps = argc > 2 ? std::stod(argv[2]) : 5.0;
  const int frames = argc > 3 ? std::stoi(argv[3]) : 20;
  const int disparities = argc > 4 ? std::stoi(argv[4]) : 16;
  std::vector<std::string> left, right;
  if (fs::is_directory(folder / "left")) {
    left = Sorted(folder / "left"), right = Sorted(folder / "right");
  } else {
    left.assign(frames, (folder / "left.png").string());
    right.assign(frames, (folder / "right.png").string());
  }

  auto machine = parvis::Machine::Open({.for_manager = true});  // executor, cpufreq, sensor
  if (!machine.ok()) return std::fprintf(stderr, "%s\n", machine.status().ToString().c_str()), 1;
  parvis::CvfKernel cvf({.num_disparities = disparities});
  parvis::rtm::SteadyClock clock;
  parvis::LoopOptions options;
  options.policy = {.kind = parvis::rtm::PolicyKind::kManager, .headroom_percent = 10};
  options.target.fps = target_fps;
  options.on_frame = [](const parvis::FrameRecord& r, const parvis::Kernel& k) {
    // Median and 95th percentile disparity of this frame: how far the scene is, and its nearest.
    auto& stereo = static_cast<const parvis::DisparityKernel&>(k);
    auto median = parvis::DisparityPercentile(stereo.disparity(), 50);
    const auto near = stereo.NearDisparityPx(95);
    std::printf("frame %3lld  %6.1f ms  %d cores  %s  median %5.2f px  near %5.2f px%s\n",
                static_cast<long long>(r.frame), r.latency_ms, r.knobs.cores,
                r.late ? "late   " : "on time", median.ok() && *median ? **median : -1.0,
                near.value_or(-1.0), r.training ? "  (training)" : "");
    return parvis::Status::Ok();
  };
  auto loop = parvis::PacedLoop::Create(cvf, *machine, clock, options);
  if (!loop.ok()) return std::fprintf(stderr, "%s\n", loop.status().ToString().c_str()), 1;

  for (size_t i = 0; i < left.size() && i < right.size(); ++i) {
    auto l = parvis::ReadRgb8(left[i]);
    auto r = parvis::ReadRgb8(right[i]);
    if (!l.ok() || !r.ok()) {
      std::fprintf(stderr, "%s\n", (l.ok() ? r.status() : l.status()).ToString().c_str());
      return 1;
    }
    parvis::FrameView frame = parvis::FrameView::Stereo(l->cview(), r->cview());
    frame.index = static_cast<int64_t>(i);
    frame.name = left[i];
    auto pushed = (*loop)->Push(frame);
    if (!pushed.ok() || !pushed->frame_error.ok()) {
      std::fprintf(stderr, "%s\n", (pushed.ok() ? pushed->frame_error : pushed.status())
                                       .ToString().c_str());
      return 1;
    }
  }
  if (auto st = (*loop)->Finish(); !st.ok()) {
    std::fprintf(stderr, "%s\n", st.ToString().c_str());
    return 1;
  }
  const parvis::LoopSummary& s = (*loop)->summary();
  std::printf("%lld frames, %d training: %.2f fps achieved for %.2f, %.1f %% late, %.2f cores\n",
              static_cast<long long>(s.frames), s.train_frames, s.achieved_fps,
              s.mean_target_fps, s.deadline_miss_percent, s.mean_threads);
  return 0;
}
