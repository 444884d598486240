// parvis demo [--out DIR] [--data DIR] [--seconds S] [--threads T] [--json]
// The README's main command: the bundled Tsukuba pair streamed through stereo-cvf under the
// run-time manager, at targets this machine can meet, with every output in one folder.
// Contract: docs/run.md ("parvis demo").
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "commands.h"
#include "parvis/core/file_write.h"
#include "pipeline.h"
#include "run/frame_source.h"
#include "run/run_command.h"

namespace parvis::cli {
namespace {

namespace fs = std::filesystem;

struct DemoArgs {
  std::string out_dir = "parvis-demo";
  std::string data_dir;  // empty: found next to the working directory or the executable
  double seconds = 24;
  int threads = 0;
  bool json = false;
};

// The target schedule as fractions of the fastest rate measured here, each held for a third
// of the run: low (one core suffices), high (needs every core), low again. Like the paper's
// Figure 9, it shows the manager following target changes.
constexpr double kTargetShares[] = {0.35, 0.8, 0.3};

// data/middlebury/tsukuba from the working directory (the README runs the demo from the
// repository root), else relative to the executable (build/<preset>/parvis), else the source
// folder this binary was built from.
Result<std::string> FindDemoData(const std::string& given) {
  std::error_code ec;
  if (!given.empty()) {
    if (!fs::is_directory(given, ec)) return NotFoundError("--data " + given + ": is not a folder");
    return given;
  }
  std::vector<fs::path> candidates = {fs::path("data/middlebury/tsukuba")};
  char exe[4096];
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof(exe) - 1);
  if (n > 0) {
    exe[n] = '\0';
    candidates.push_back(fs::path(exe).parent_path() / "../../data/middlebury/tsukuba");
  }
#ifdef PARVIS_SOURCE_DIR
  candidates.push_back(fs::path(PARVIS_SOURCE_DIR) / "data/middlebury/tsukuba");
#endif
  std::string looked;
  for (const fs::path& c : candidates) {
    if (fs::is_regular_file(c / "left.png", ec)) return c.lexically_normal().string();
    looked += " " + c.string();
  }
  return NotFoundError("demo data not found (looked in" + looked +
                       "); run from the repository root or give --data DIR");
}

// The fastest rate of this pipeline on this machine: the median of 3 frames on every worker,
// after one warm-up frame (which sizes the workspace).
Result<double> MeasureMaxFps(const std::string& scene, int threads) {
  auto input = DiscoverInput(scene);
  if (!input.ok()) return input.status();
  auto info = FindPipeline("stereo-cvf");
  if (!info.ok()) return info.status();
  auto pipeline = (*info)->make({.max_disp = input->meta_max_disp.value_or(16)});
  if (!pipeline.ok()) return pipeline.status();
  auto ex = MakeExecutor(threads);
  if (!ex.ok()) return ex.status();
  FrameReader reader(*input, {});
  auto f = reader.Next();
  if (!f.ok()) return f.status();
  if (!*f) return InvalidArgumentError(scene + ": no frame");
  PARVIS_RETURN_IF_ERROR((*pipeline)->Prepare((*f)->left.width(), (*f)->left.height()));
  const FrameView view = (*f)->view();
  std::vector<double> ms;
  for (int i = 0; i < 4; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    PARVIS_RETURN_IF_ERROR((*pipeline)->Run(view, **ex));
    const auto t1 = std::chrono::steady_clock::now();
    if (i > 0) ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return 1000.0 / std::max(ms[1], 1e-3);
}

int RunDemo(const DemoArgs& d) {
  if (!(std::isfinite(d.seconds) && d.seconds > 0 && d.seconds <= 3600)) {
    return Fail(InvalidArgumentError("--seconds must be in (0, 3600], got " +
                                     std::to_string(d.seconds)));
  }
  if (d.threads < 0) {
    return Fail(InvalidArgumentError("--threads must be >= 0 (0 = all CPUs), got " +
                                     std::to_string(d.threads)));
  }
  auto scene = FindDemoData(d.data_dir);
  if (!scene.ok()) return Fail(scene.status());
  std::error_code ec;
  if (fs::exists(d.out_dir, ec) && !fs::is_directory(d.out_dir, ec)) {
    return Fail(InvalidArgumentError("--out " + d.out_dir + ": exists and is not a folder"));
  }
  fs::create_directories(d.out_dir, ec);
  if (ec) return Fail(IoError("--out " + d.out_dir + ": cannot create: " + ec.message()));

  auto max_fps = MeasureMaxFps(*scene, d.threads);
  if (!max_fps.ok()) return Fail(max_fps.status());
  RunArgs a;
  a.pipeline = "stereo-cvf";
  a.input = *scene;
  a.loop = true;
  // The run ends after the frames its targets deliver in `seconds` when every deadline is met.
  const double segment_s = d.seconds / std::size(kTargetShares);
  for (size_t i = 0; i < std::size(kTargetShares); ++i) {
    a.target_schedule.push_back({segment_s * i, kTargetShares[i] * *max_fps});
  }
  double frames = 0;
  for (double share : kTargetShares) frames += share * *max_fps * segment_s;
  a.frames = std::max<int64_t>(1, static_cast<int64_t>(std::floor(frames)));
  a.threads = d.threads;
  const fs::path out(d.out_dir);
  a.trace_csv = (out / "trace.csv").string();
  a.plot_png = (out / "plot.png").string();
  a.out_dir = d.out_dir;
  a.title = "parvis demo: stereo-cvf on Tsukuba under the run-time manager";
  a.json = d.json;
  Json summary;
  if (!d.json) {
    std::printf("parvis demo: %s, fastest %.1f fps here; targets", scene->c_str(), *max_fps);
    for (const auto& p : a.target_schedule) std::printf(" %.1f", p.target_fps);
    std::printf(" fps for %.0f s each\n", segment_s);
    std::fflush(stdout);
  }
  const int rc = ExecuteRun(a, &summary);
  if (!summary.is_null()) {
    summary["demo_max_fps"] = *max_fps;
    const std::string path = (out / "summary.json").string();
    if (Status st = WriteFileAtomic(path, summary.dump(2) + "\n"); !st.ok()) return Fail(st);
    if (!d.json) std::printf("wrote %s\n", path.c_str());
  }
  return rc;
}

}  // namespace

void AddDemoCommand(CLI::App& app, std::vector<Command>& commands) {
  auto d = std::make_shared<DemoArgs>();
  CLI::App* cmd = app.add_subcommand(
      "demo", "Stereo depth on the bundled Tsukuba pair under the run-time manager; writes the "
              "disparity, its colour map, the trace and the plot into ./parvis-demo/");
  cmd->add_option("--out", d->out_dir, "Output folder")->default_val("parvis-demo");
  cmd->add_option("--data", d->data_dir, "Scene folder (default: data/middlebury/tsukuba)");
  cmd->add_option("--seconds", d->seconds, "Length of the run in seconds")->default_val(24);
  cmd->add_option("--threads", d->threads, "Workers (0 = all CPUs)")->default_val(0);
  cmd->add_flag("--json", d->json, "Print JSON instead of the summary");
  commands.push_back({cmd, [d] { return RunDemo(*d); }});
}

}  // namespace parvis::cli
