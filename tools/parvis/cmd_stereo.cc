// parvis stereo LEFT RIGHT --max-disp N [--method M] [--window W] [--fill | --no-fill]
//               [--threads T] [--repeat R] [--json]
//               [--out-pfm F] [-o F.png [--disp-scale S]] [--color F.png]
//               [--focal-px F --baseline-m B --depth-pfm F]
//               [--calib FILE [--calib RIGHT.yaml]] [--depth-pfm F] [--out-ply F]
// Contract and examples: docs/stereo-cli.md.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>
#include <set>
#include <vector>

#include "parvis/pipeline/colormap.h"
#include "commands.h"
#include "parvis/io/calibration_file.h"
#include "parvis/io/image_io.h"
#include "parvis/io/ply.h"
#include "parvis/stereo/depth.h"
#include "parvis/stereo/rectify.h"
#include "parvis/core/simd.h"
#include "parvis/core/message_text.h"
#include "stereo_methods.h"

namespace parvis::cli {
namespace {

namespace fs = std::filesystem;

// Largest --max-disp; the same bound the stereo kernels put on num_disparities.
constexpr int kMaxDisparities = 1024;
// --window range (odd), the bound of the SSD kernels (include/parvis/stereo/ssd.h).
constexpr int kMinWindow = 3, kMaxWindow = 31;

struct StereoArgs {
  std::string left, right;
  std::string method;
  int max_disp = 0;
  bool subpixel = false;
  std::optional<int> window;
  bool fill = true;
  int threads = 0;
  int repeat = 1;
  bool json = false;
  std::string out_pfm, out_png, color_png, depth_pfm;
  std::optional<double> disp_scale;
  std::optional<double> focal_px, baseline_m;
  std::vector<std::string> calib;  // one OpenCV file, or two ROS camera_info files
  std::string out_ply;
};

// Options whose presence (not only value) matters; filled in when the command is registered.
struct StereoOptions {
  CLI::Option* out_pfm = nullptr;
  CLI::Option* out_png = nullptr;
  CLI::Option* disp_scale = nullptr;
  CLI::Option* color_png = nullptr;
  CLI::Option* focal_px = nullptr;
  CLI::Option* baseline_m = nullptr;
  CLI::Option* depth_pfm = nullptr;
  CLI::Option* fill = nullptr;
  CLI::Option* out_ply = nullptr;
};

// "a, b and c": the methods with a capability, for error messages.
std::string MethodsWith(bool StereoMethod::*capability) {
  std::string names;
  for (const auto& m : StereoMethods()) {
    if (m.*capability) names += (names.empty() ? "" : ", ") + m.name;
  }
  return names;
}

// How -o stores disparity d in a PNG: value = round(d * scale) clamped to [0, 2^bits - 1],
// non-finite d -> 0. Default scale: floor(255 / (N - 1)), at least 1 (N = 1: 255), so the full
// range 0..N-1 fills an 8-bit PNG. 8 bits when scale * (N - 1) <= 255, 16 bits otherwise.
struct PngScale {
  double scale = 1.0;
  int bits = 8;
};

PngScale ChoosePngScale(int num_disparities, std::optional<double> user_scale) {
  const int top = num_disparities - 1;
  PngScale s;
  s.scale = user_scale ? *user_scale : std::max(1, 255 / std::max(top, 1));
  s.bits = s.scale * top <= 255.0 ? 8 : 16;
  return s;
}

template <typename T>
Result<Image<T>> QuantiseDisparity(ImageView<const float> disparity, double scale) {
  auto out = Image<T>::Create(disparity.width(), disparity.height());
  if (!out.ok()) return out.status();
  constexpr double kMax = std::numeric_limits<T>::max();
  for (int y = 0; y < disparity.height(); ++y) {
    const float* d = disparity.Row(y);
    T* o = out->Row(y);
    for (int x = 0; x < disparity.width(); ++x) {
      // Clamp before rounding so the conversion to T can never overflow.
      const double v = std::isfinite(d[x]) ? std::clamp(d[x] * scale, 0.0, kMax) : 0.0;
      o[x] = static_cast<T>(std::lround(v));
    }
  }
  return out;
}

Status WriteDisparityPng(const std::string& path, ImageView<const float> disparity,
                         const PngScale& s) {
  if (s.bits == 8) {
    auto q = QuantiseDisparity<uint8_t>(disparity, s.scale);
    if (!q.ok()) return q.status();
    return WritePng(path, q->cview());
  }
  auto q = QuantiseDisparity<uint16_t>(disparity, s.scale);
  if (!q.ok()) return q.status();
  return WritePng(path, q->cview());
}

// Z = focal_px * baseline_m / d in metres; +inf where d <= 0 or d is not finite.
Result<Image<float>> DepthFromDisparity(ImageView<const float> disparity, double focal_px,
                                        double baseline_m) {
  auto out = Image<float>::Create(disparity.width(), disparity.height());
  if (!out.ok()) return out.status();
  const double fb = focal_px * baseline_m;
  for (int y = 0; y < disparity.height(); ++y) {
    const float* d = disparity.Row(y);
    float* z = out->Row(y);
    for (int x = 0; x < disparity.width(); ++x) {
      z[x] = std::isfinite(d[x]) && d[x] > 0.0f ? static_cast<float>(fb / d[x])
                                                : std::numeric_limits<float>::infinity();
    }
  }
  return out;
}

// Every check that needs no image, in one block, before anything is read or computed.
Status CheckStereoArgs(const StereoArgs& a, const StereoOptions& o) {
  if (a.max_disp < 1 || a.max_disp > kMaxDisparities) {
    return InvalidArgumentError(
        "--max-disp must satisfy 1 <= N < image width and N <= " + std::to_string(kMaxDisparities) +
        ", got " + std::to_string(a.max_disp));
  }
  if (a.window && (*a.window < kMinWindow || *a.window > kMaxWindow || *a.window % 2 == 0)) {
    return InvalidArgumentError("--window must be odd and in [" + std::to_string(kMinWindow) +
                                ", " + std::to_string(kMaxWindow) + "], got " +
                                std::to_string(*a.window));
  }
  if (a.threads < 0) {
    return InvalidArgumentError("--threads must be >= 0 (0 = all CPUs), got " +
                                std::to_string(a.threads));
  }
  PARVIS_RETURN_IF_ERROR(CheckRepeat(a.repeat));
  if (a.disp_scale && !(std::isfinite(*a.disp_scale) && *a.disp_scale > 0.0)) {
    return InvalidArgumentError("--disp-scale must be finite and > 0, got " +
                                NumText(*a.disp_scale));
  }
  if (a.disp_scale && o.out_png->count() == 0) {
    return InvalidArgumentError("--disp-scale needs -o (it only scales the PNG output)");
  }
  if (a.calib.size() > 2) {
    return InvalidArgumentError("--calib takes one OpenCV file or two ROS camera_info files "
                                "(left, right), got " + std::to_string(a.calib.size()));
  }
  const bool has_calib = !a.calib.empty();
  // Depth: from the calibration's Q, or from all three of --focal-px --baseline-m --depth-pfm.
  const bool has_f = a.focal_px.has_value(), has_b = a.baseline_m.has_value();
  const bool has_z = o.depth_pfm->count() > 0;
  if (has_calib && (has_f || has_b)) {
    return InvalidArgumentError("--focal-px/--baseline-m and --calib both define depth; with "
                                "--calib depth comes from the calibration's Q");
  }
  if (o.out_ply->count() > 0 && !has_calib) {
    return InvalidArgumentError("--out-ply needs --calib (the points come from its Q)");
  }
  if (!has_calib && (has_f || has_b || has_z)) {
    std::string missing;
    if (!has_f) missing += " --focal-px";
    if (!has_b) missing += " --baseline-m";
    if (!has_z) missing += " --depth-pfm";
    if (!missing.empty()) {
      return InvalidArgumentError(
          "depth output needs --focal-px, --baseline-m and --depth-pfm together (all three or "
          "none); missing:" +
          missing);
    }
    if (!(std::isfinite(*a.focal_px) && *a.focal_px > 0.0)) {
      return InvalidArgumentError("--focal-px must be finite and > 0, got " + NumText(*a.focal_px));
    }
    if (!(std::isfinite(*a.baseline_m) && *a.baseline_m > 0.0)) {
      return InvalidArgumentError("--baseline-m must be finite and > 0, got " +
                                  NumText(*a.baseline_m));
    }
  }
  std::set<std::string> seen;
  const struct {
    const char* name;
    const CLI::Option* option;
    const std::string& path;
  } outputs[] = {{"--out-pfm", o.out_pfm, a.out_pfm},
                 {"-o", o.out_png, a.out_png},
                 {"--color", o.color_png, a.color_png},
                 {"--depth-pfm", o.depth_pfm, a.depth_pfm},
                 {"--out-ply", o.out_ply, a.out_ply}};
  for (const auto& [name, option, path] : outputs) {
    if (option->count() == 0) continue;
    PARVIS_RETURN_IF_ERROR(CheckOutputFile(name, path));
    if (!seen.insert(path).second) {
      return InvalidArgumentError(std::string(name) + " " + path +
                                  ": the same file is given for two outputs");
    }
  }
  return Status::Ok();
}

int RunStereo(const StereoArgs& args, const StereoOptions& opts) {
  const std::string method_name = args.method.empty() ? StereoMethods().front().name : args.method;
  auto method = FindStereoMethod(method_name);
  if (!method.ok()) return Fail(method.status());
  if (args.subpixel && !(*method)->supports_subpixel) {
    return Fail(InvalidArgumentError("--subpixel: method \"" + method_name +
                                     "\" has no sub-pixel refinement (cvf and cvf-ref have)"));
  }
  if (args.window && !(*method)->supports_window) {
    return Fail(InvalidArgumentError("--window: method \"" + method_name +
                                     "\" has no matching window (" +
                                     MethodsWith(&StereoMethod::supports_window) + " have)"));
  }
  if (opts.fill->count() > 0 && !(*method)->supports_fill) {
    return Fail(InvalidArgumentError("--fill/--no-fill: method \"" + method_name +
                                     "\" has no fill choice (" +
                                     MethodsWith(&StereoMethod::supports_fill) + " have)"));
  }
  if (Status st = CheckStereoArgs(args, opts); !st.ok()) return Fail(st);
  auto ex = MakeExecutor(args.threads);
  if (!ex.ok()) return Fail(ex.status());

  auto left = ReadRgb8(args.left);
  if (!left.ok()) return Fail(left.status());
  auto right = ReadRgb8(args.right);
  if (!right.ok()) return Fail(right.status());
  const int width = left->width(), height = left->height();
  if (right->width() != width || right->height() != height) {
    return Fail(InvalidArgumentError("left image " + args.left + " is " + SizeText(width, height) +
                                     " but right image " + args.right + " is " +
                                     SizeText(right->width(), right->height()) +
                                     "; they must have the same size"));
  }
  if (args.max_disp >= width) {
    return Fail(InvalidArgumentError(
        "--max-disp must satisfy 1 <= N < image width (" + std::to_string(width) + ") and N <= " +
        std::to_string(kMaxDisparities) + ", got " + std::to_string(args.max_disp)));
  }
  // Rectification: maps made once for this size, the pair remapped before matching.
  std::optional<StereoRectifier> rectifier;
  double rectify_ms = 0;
  if (!args.calib.empty()) {
    std::string files;
    for (const std::string& f : args.calib) files += (files.empty() ? "" : ", ") + f;
    auto calib = ReadStereoCalibration(args.calib);
    if (!calib.ok()) return Fail(calib.status());
    auto r = StereoRectifier::Create(*calib, width, height);
    if (!r.ok()) {
      // The rectifier names its input "calibration"; name the files instead.
      const std::string& m = r.status().message();
      const std::string kPrefix = "calibration";
      return Fail(Status(r.status().code(),
                         m.rfind(kPrefix, 0) == 0 ? files + m.substr(kPrefix.size())
                                                  : files + ": " + m));
    }
    rectifier = std::move(*r);
    auto raw_l = std::move(*left);
    auto raw_r = std::move(*right);
    auto rl = Image<Rgb8>::Create(width, height);
    if (!rl.ok()) return Fail(rl.status());
    auto rr = Image<Rgb8>::Create(width, height);
    if (!rr.ok()) return Fail(rr.status());
    auto ms = TimedRuns(1, [&](bool) {
      return rectifier->Rectify(raw_l.cview(), raw_r.cview(), **ex, rl->view(), rr->view());
    });
    if (!ms.ok()) return Fail(ms.status());
    rectify_ms = Median(*ms);
    left = std::move(*rl);
    right = std::move(*rr);
  }
  const int window = args.window.value_or(StereoParams().window);
  if (args.window && (window > width || window > height)) {
    return Fail(InvalidArgumentError("--window must not exceed the image size " +
                                     SizeText(width, height) + ", got " + std::to_string(window)));
  }

  // Buffers live across frames: the output here, the method's scratch inside the runner.
  auto disparity = Image<float>::Create(width, height);
  if (!disparity.ok()) return Fail(disparity.status());
  const StereoFn run = (*method)->MakeRunner();
  StereoRunInfo info;
  auto frame_ms = TimedRuns(args.repeat, [&](bool) {
    return run(left->cview(), right->cview(),
               {.num_disparities = args.max_disp,
                .subpixel = args.subpixel,
                .window = window,
                .fill = args.fill},
               **ex, disparity->view(), &info);
  });
  if (!frame_ms.ok()) return Fail(frame_ms.status());
  const double median_ms = Median(*frame_ms);
  const double seconds = std::max(median_ms, 1e-9) / 1000.0;
  const double fps = 1.0 / seconds;
  const double mpds = double{1} * width * height * args.max_disp / seconds / 1e6;

  // Outputs, each written atomically (temporary file + rename).
  std::vector<std::string> written;
  const ImageView<const float> d = disparity->cview();
  if (!args.out_pfm.empty()) {
    if (Status st = WritePfm(args.out_pfm, d); !st.ok()) return Fail(st);
    written.push_back(args.out_pfm);
  }
  const PngScale png = ChoosePngScale(args.max_disp, args.disp_scale);
  if (!args.out_png.empty()) {
    if (Status st = WriteDisparityPng(args.out_png, d, png); !st.ok()) return Fail(st);
    written.push_back(args.out_png);
  }
  if (!args.color_png.empty()) {
    auto rgb = ColorizeDisparity(d, static_cast<float>(std::max(args.max_disp - 1, 1)));
    if (!rgb.ok()) return Fail(rgb.status());
    if (Status st = WritePng(args.color_png, rgb->cview()); !st.ok()) return Fail(st);
    written.push_back(args.color_png);
  }
  if (!args.depth_pfm.empty() && rectifier) {
    auto depth = Image<float>::Create(width, height);
    if (!depth.ok()) return Fail(depth.status());
    if (Status st = ::parvis::DepthFromDisparity(d, rectifier->calibration().Q, depth->view());
        !st.ok()) {
      return Fail(st);
    }
    if (Status st = WritePfm(args.depth_pfm, depth->cview()); !st.ok()) return Fail(st);
    written.push_back(args.depth_pfm);
  } else if (!args.depth_pfm.empty()) {
    auto depth = DepthFromDisparity(d, *args.focal_px, *args.baseline_m);
    if (!depth.ok()) return Fail(depth.status());
    if (Status st = WritePfm(args.depth_pfm, depth->cview()); !st.ok()) return Fail(st);
    written.push_back(args.depth_pfm);
  }
  if (!args.out_ply.empty()) {
    PointCloud cloud;
    if (Status st = ReprojectToPointCloud(d, left->cview(), rectifier->calibration().Q, cloud);
        !st.ok()) {
      return Fail(st);
    }
    if (Status st = WritePly(args.out_ply, cloud); !st.ok()) return Fail(st);
    written.push_back(args.out_ply);
  }

  const int threads = (*ex)->NumWorkers();
  if (args.json) {
    Json j = {{"width", width},        {"height", height},       {"max_disp", args.max_disp},
              {"method", method_name}, {"threads", threads},     {"simd_target", SimdTargetName()},
              {"kernel_targets", KernelTargetsJson((*method)->kernels)},
              {"repeat", args.repeat}, {"median_ms", median_ms}, {"fps", fps},
              {"mpds", mpds},          {"outputs", written}};
    if (info.peak_workspace_bytes >= 0) {
      j["peak_workspace_bytes"] = info.peak_workspace_bytes;
      j["workspace_bytes_per_pixel"] =
          static_cast<double>(info.peak_workspace_bytes) / (static_cast<double>(width) * height);
    }
    if (rectifier) {
      j["calib"] = args.calib;
      j["rectify_ms"] = rectify_ms;
      j["rectify_simd_target"] = RectifySimdTarget();
    }
    if (!args.out_png.empty()) {
      j["png_disp_scale"] = png.scale;
      j["png_bit_depth"] = png.bits;
    }
    PrintJson(j);
    return kExitOk;
  }
  std::string wrote;
  for (const std::string& f : written) wrote += " " + f;
  std::printf(
      "%s %dx%d, %d disparities, %d threads, SIMD %s: %.2f ms median of %d (%.1f fps, "
      "%.1f Mpd/s)%s%s\n",
      method_name.c_str(), width, height, args.max_disp, threads, SimdTargetName(), median_ms,
      args.repeat, fps, mpds, written.empty() ? "" : "; wrote", wrote.c_str());
  return kExitOk;
}

}  // namespace

void AddStereoCommand(CLI::App& app, std::vector<Command>& commands) {
  auto args = std::make_shared<StereoArgs>();
  auto opts = std::make_shared<StereoOptions>();
  CLI::App* cmd = app.add_subcommand(
      "stereo",
      "Disparity of the left view of a rectified stereo pair, timed, with optional PFM / PNG / "
      "colour / depth outputs (docs/stereo-cli.md)");
  cmd->add_option("LEFT", args->left, "Left image (PNG, JPEG, PPM/PGM)")->required();
  cmd->add_option("RIGHT", args->right, "Right image, same size as LEFT")->required();
  std::string methods_help =
      "Stereo method (default: " + StereoMethods().front().name + "). Known:";
  for (const auto& m : StereoMethods()) methods_help += "\n  " + m.name + ": " + m.description;
  cmd->add_option("--method", args->method, methods_help);
  cmd->add_option("--max-disp", args->max_disp,
                  "Number of disparity levels N, searched 0..N-1; 1 <= N < image width, "
                  "N <= 1024")
      ->required();
  cmd->add_option("--threads", args->threads, "Worker threads (0 = all CPUs)")->default_val(0);
  AddRepeatOption(cmd, args->repeat, "frames");
  opts->out_pfm = cmd->add_option("--out-pfm", args->out_pfm, "Write the float disparity (PFM)");
  opts->out_png = cmd->add_option(
      "-o,--out-png", args->out_png,
      "Write the disparity as a grey PNG: value = round(d * S) clamped to the PNG range; 8-bit "
      "when S * (N-1) <= 255, else 16-bit (clamped to 65535)");
  opts->disp_scale = cmd->add_option(
      "--disp-scale", args->disp_scale,
      "PNG scale S > 0 for -o (default: floor(255 / (N-1)), at least 1, so 0..N-1 fills an "
      "8-bit PNG)");
  opts->color_png = cmd->add_option(
      "--color", args->color_png,
      "Write a colour-mapped RGB PNG (jet: 0 = far = dark blue .. N-1 = near = dark red; "
      "invalid = black)");
  opts->focal_px = cmd->add_option("--focal-px", args->focal_px,
                                   "Focal length in pixels (> 0), for --depth-pfm");
  opts->baseline_m = cmd->add_option("--baseline-m", args->baseline_m,
                                     "Stereo baseline in metres (> 0), for --depth-pfm");
  opts->depth_pfm = cmd->add_option(
      "--depth-pfm", args->depth_pfm,
      "Write depth in metres (PFM; +inf where d <= 0 or invalid): from the calibration's Q with "
      "--calib, else Z = focal_px * baseline_m / d with --focal-px and --baseline-m");
  cmd->add_option("--calib", args->calib,
                  "Rectify the pair first: one OpenCV FileStorage file (YAML/XML: K1 D1 K2 D2 R T, "
                  "optional R1 R2 P1 P2 Q, image size) or --calib LEFT.yaml --calib RIGHT.yaml "
                  "(ROS camera_info); docs/calibration.md")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  opts->out_ply = cmd->add_option(
      "--out-ply", args->out_ply,
      "Write the coloured point cloud (binary PLY; metres, from the calibration's Q; needs "
      "--calib)");
  cmd->add_option("--window", args->window,
                  "Matching window W x W for the block-matching methods (ssd, ssd-mw5, ssd-lr, "
                  "ref-ssd, ref-sad): odd, 3 <= W <= 31, W <= image width and height; default 9");
  opts->fill = cmd->add_flag(
      "--fill,!--no-fill", args->fill,
      "ssd-lr: give pixels failing the left-right check the background disparity (default); "
      "--no-fill leaves them invalid (NaN in --out-pfm, 0 in -o, black in --color)");
  cmd->add_flag("--subpixel", args->subpixel,
                "Sub-pixel refinement (parabola through the filtered costs; cvf methods only)");
  cmd->add_flag("--json", args->json, "Print JSON instead of a one-line summary");
  commands.push_back({cmd, [args, opts] { return RunStereo(*args, *opts); }});
}

}  // namespace parvis::cli
