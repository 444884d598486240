// parvis eval stereo DIR [--method M] [--window W] [--fill | --no-fill] [--threads T] [--json]
#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>

#include "commands.h"
#include "parvis/core/simd.h"
#include "parvis/stereo/evaluation.h"
#include "stereo_methods.h"

namespace parvis::cli {
namespace {

struct EvalStereoArgs {
  std::string dir;
  std::string method;
  std::optional<int> window;
  bool fill = true;
  CLI::Option* fill_option = nullptr;
  int threads = 0;
  bool json = false;
};

int RunEvalStereo(const EvalStereoArgs& args) {
  const std::string method_name =
      args.method.empty() ? StereoMethods().front().name : args.method;
  auto method = FindStereoMethod(method_name);
  if (!method.ok()) return Fail(method.status());
  if (args.window && !(*method)->supports_window) {
    return Fail(InvalidArgumentError("--window: method \"" + method_name +
                                     "\" has no matching window"));
  }
  if (args.window && (*args.window < 3 || *args.window > 31 || *args.window % 2 == 0)) {
    return Fail(InvalidArgumentError("--window must be odd and in [3, 31], got " +
                                     std::to_string(*args.window)));
  }
  if (args.fill_option->count() > 0 && !(*method)->supports_fill) {
    return Fail(InvalidArgumentError("--fill/--no-fill: method \"" + method_name +
                                     "\" has no fill choice"));
  }
  StereoParams params;
  params.window = args.window.value_or(params.window);
  params.fill = args.fill;
  auto ex = MakeExecutor(args.threads);
  if (!ex.ok()) return Fail(ex.status());
  auto scene_dirs = ListStereoScenes(args.dir);
  if (!scene_dirs.ok()) return Fail(scene_dirs.status());

  Json scenes = Json::array();
  double sum = 0;
  int count = 0;
  for (const std::string& dir : *scene_dirs) {
    auto scene = LoadStereoScene(dir);
    if (!scene.ok()) return Fail(scene.status());
    auto disparity = Image<float>::Create(scene->left.width(), scene->left.height());
    if (!disparity.ok()) return Fail(disparity.status());
    const auto t0 = std::chrono::steady_clock::now();
    Status st = (*method)->compute(
        scene->left.cview(), scene->right.cview(),
        {.num_disparities = scene->num_disparities, .window = params.window, .fill = params.fill},
        **ex, disparity->view(), nullptr);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!st.ok()) return Fail(st.WithContext(dir));
    auto score = EvaluateDisparity(*scene, disparity->cview());
    if (!score.ok()) return Fail(score.status());
    Json s = {{"name", score->name}};
    for (const RegionScore& r : score->regions) {
      s[r.name] = r.bad_percent;
      sum += r.bad_percent;
      ++count;
    }
    s["ms"] = ms;
    scenes.push_back(s);
  }
  const double average = count > 0 ? sum / count : 0.0;

  if (args.json) {
    PrintJson({{"method", method_name},
               {"threads", (*ex)->NumWorkers()},
               {"simd_target", SimdTargetName()},
               {"kernel_targets", KernelTargetsJson((*method)->kernels)},
               {"scenes", scenes},
               {"average", average}});
    return kExitOk;
  }
  std::printf("method %s, %d threads, SIMD %s; bad pixels (%%), error > threshold\n",
              method_name.c_str(), (*ex)->NumWorkers(),
              KernelTargetsText((*method)->kernels).c_str());
  for (const auto& s : scenes) {
    std::printf("  %-12s", s["name"].get<std::string>().c_str());
    for (const auto& [key, value] : s.items()) {
      if (key == "name" || key == "ms") continue;
      std::printf("  %s %6.2f", key.c_str(), value.get<double>());
    }
    std::printf("  (%.0f ms)\n", s["ms"].get<double>());
  }
  std::printf("  average      %.2f\n", average);
  return kExitOk;
}

}  // namespace

void AddEvalCommands(CLI::App& app, std::vector<Command>& commands) {
  CLI::App* eval = app.add_subcommand("eval", "Evaluate a kernel on a dataset");
  eval->require_subcommand(1);

  auto args = std::make_shared<EvalStereoArgs>();
  CLI::App* stereo = eval->add_subcommand(
      "stereo",
      "Middlebury v2 bad-pixel percentages for every scene folder under DIR (left.png, "
      "right.png, disp_left.png|pfm, meta.json)");
  stereo->add_option("DIR", args->dir, "Dataset folder, or one scene folder")->required();
  std::string methods_help = "Stereo method (default: the best available, " +
                             StereoMethods().front().name + "). Known:";
  for (const auto& m : StereoMethods()) methods_help += "\n  " + m.name + ": " + m.description;
  stereo->add_option("--method", args->method, methods_help);
  stereo->add_option("--window", args->window,
                     "Matching window W x W for the block-matching methods: odd, 3..31 "
                     "(default 9)");
  args->fill_option = stereo->add_flag(
      "--fill,!--no-fill", args->fill,
      "ssd-lr: background fill of pixels failing the left-right check (default) or NaN");
  stereo->add_option("--threads", args->threads, "Worker threads (0 = all CPUs)")
      ->default_val(0);
  stereo->add_flag("--json", args->json, "Print JSON instead of a table");
  commands.push_back({stereo, [args] { return RunEvalStereo(*args); }});
  AddEvalHarrisCommand(*eval, commands);
  AddEvalHomographyCommand(*eval, commands);
  AddEvalDetectCommand(*eval, commands);
}

}  // namespace parvis::cli
