// parvis harris IMAGE [--window 3|5] [--k K] [--threshold T | --rel-threshold F]
//               [--nms-radius R] [--max-corners N] [--subpixel] [--threads T] [--repeat R]
//               [--json] [-o overlay.png]
// parvis eval harris SEQ_DIR [same detector options] [--json]
// Contract: docs/harris.md.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <vector>

#include "commands.h"
#include "parvis/core/convert.h"
#include "parvis/io/image_io.h"
#include "parvis/core/simd.h"
#include "parvis/features/harris.h"
#include "parvis/geometry/repeatability.h"

namespace parvis::cli {
namespace {

namespace fs = std::filesystem;

struct DetectorArgs {
  int window = 3;
  double k = 0.04;
  std::optional<double> threshold, rel_threshold;
  int nms_radius = 1;
  int max_corners = 0;
  bool subpixel = false;
  int threads = 0;
};

struct HarrisArgs {
  std::string image;
  DetectorArgs d;
  int repeat = 1;
  bool json = false;
  std::string overlay;
};

struct EvalArgs {
  std::string dir;
  DetectorArgs d;
  bool json = false;
};

void AddDetectorOptions(CLI::App* cmd, DetectorArgs& d, int default_max_corners,
                        const char* threshold_default) {
  d.max_corners = default_max_corners;
  cmd->add_option("--window", d.window, "Gaussian window: 3 (HCD_3x3) or 5 (HCD_5x5)")
      ->default_val(3);
  cmd->add_option("--k", d.k, "Harris constant k in [0, 0.25)")->default_val(0.04);
  cmd->add_option("--threshold", d.threshold,
                  "Absolute threshold on the response (>= 0); alone, it replaces the relative "
                  "default");
  cmd->add_option("--rel-threshold", d.rel_threshold,
                  std::string("Threshold as a fraction of the image's maximum response, in [0, "
                              "1] (default ") +
                      threshold_default + ")");
  cmd->add_option("--nms-radius", d.nms_radius, "Non-maximum suppression radius r, window "
                                                "(2r+1)^2, r in [1, 32]")
      ->default_val(1);
  cmd->add_option("--max-corners", d.max_corners,
                  "Keep the N strongest corners (0 = all)")
      ->default_val(default_max_corners);
  cmd->add_flag("--subpixel", d.subpixel, "Sub-pixel refinement (parabola fit per axis)");
  cmd->add_option("--threads", d.threads, "Worker threads (0 = all CPUs)")->default_val(0);
}

// Checks the flags (named as the user typed them) and builds the options.
Result<HarrisOptions> MakeOptions(const DetectorArgs& d, double default_rel) {
  if (d.window != 3 && d.window != 5) {
    return InvalidArgumentError("--window must be 3 or 5, got " + std::to_string(d.window));
  }
  if (d.nms_radius < 1 || d.nms_radius > 32) {
    return InvalidArgumentError("--nms-radius must be in [1, 32], got " +
                                std::to_string(d.nms_radius));
  }
  if (!(d.k >= 0 && d.k < 0.25)) {
    return InvalidArgumentError("--k must be in [0, 0.25), got " + std::to_string(d.k));
  }
  if (d.max_corners < 0) {
    return InvalidArgumentError("--max-corners must be >= 0, got " +
                                std::to_string(d.max_corners));
  }
  if (d.threshold && !(*d.threshold >= 0 && std::isfinite(*d.threshold))) {
    return InvalidArgumentError("--threshold must be finite and >= 0, got " +
                                std::to_string(*d.threshold));
  }
  if (d.rel_threshold && !(*d.rel_threshold >= 0 && *d.rel_threshold <= 1)) {
    return InvalidArgumentError("--rel-threshold must be in [0, 1], got " +
                                std::to_string(*d.rel_threshold));
  }
  HarrisOptions o;
  o.window = d.window;
  o.k = d.k;
  o.threshold = d.threshold.value_or(0.0);
  o.relative_threshold = d.rel_threshold.value_or(d.threshold ? 0.0 : default_rel);
  o.nms_radius = d.nms_radius;
  o.max_corners = d.max_corners;
  o.subpixel = d.subpixel;
  return o;
}

Status WriteOverlay(const std::string& path, const Image<uint8_t>& grey,
                    const std::vector<HarrisCorner>& corners) {
  auto rgb = Image<Rgb8>::Create(grey.width(), grey.height());
  if (!rgb.ok()) return rgb.status();
  PARVIS_RETURN_IF_ERROR(GreyToRgb(grey.cview(), rgb->view()));
  for (const HarrisCorner& c : corners) {
    const int cx = static_cast<int>(std::lround(c.x)), cy = static_cast<int>(std::lround(c.y));
    for (int d = -3; d <= 3; ++d) {
      for (auto [x, y] : {std::pair{cx + d, cy}, std::pair{cx, cy + d}}) {
        if (x >= 0 && y >= 0 && x < grey.width() && y < grey.height()) (*rgb)(x, y) = {255, 0, 0};
      }
    }
  }
  return WritePng(path, rgb->cview());
}

int RunHarris(const HarrisArgs& a) {
  auto opt = MakeOptions(a.d, 0.01);
  if (!opt.ok()) return Fail(opt.status());
  if (Status st = CheckRepeat(a.repeat); !st.ok()) return Fail(st);
  if (!a.overlay.empty()) {
    if (Status st = CheckOutputFile("-o", a.overlay); !st.ok()) return Fail(st);
  }
  auto ex = MakeExecutor(a.d.threads);
  if (!ex.ok()) return Fail(ex.status());
  auto img = ReadGreyImage(a.image);
  if (!img.ok()) return Fail(img.status());
  HarrisWorkspace ws;
  std::vector<HarrisCorner> corners;
  HarrisStats stats;
  auto ms = TimedRuns(a.repeat, [&](bool) {
    return HarrisCorners(img->cview(), *opt, **ex, corners, ws, &stats);
  });
  if (!ms.ok()) return Fail(ms.status().WithContext(a.image));
  const double median_ms = Median(*ms);
  if (!a.overlay.empty()) {
    if (Status st = WriteOverlay(a.overlay, *img, corners); !st.ok()) return Fail(st);
  }
  if (a.json) {
    Json list = Json::array();
    for (const HarrisCorner& c : corners) {
      list.push_back({{"x", c.x}, {"y", c.y}, {"response", c.response}});
    }
    PrintJson({{"width", img->width()},
               {"height", img->height()},
               {"window", opt->window},
               {"k", opt->k},
               {"nms_radius", opt->nms_radius},
               {"threshold", stats.threshold},
               {"max_response", stats.max_response},
               {"above_threshold", stats.above_threshold},
               {"count", corners.size()},
               {"threads", (*ex)->NumWorkers()},
               {"simd_target", SimdTargetName()},
               {"kernel_targets", KernelTargetsJson({Kernel::kHarris})},
               {"repeat", a.repeat},
               {"median_ms", median_ms},
               {"corners", list}});
    return kExitOk;
  }
  std::printf("%s %dx%d, HCD_%dx%d, %d threads, SIMD %s: %zu corners (%lld above threshold "
              "%.3g), %.3f ms median of %d\n",
              a.image.c_str(), img->width(), img->height(), opt->window, opt->window,
              (*ex)->NumWorkers(), SimdTargetName(), corners.size(),
              static_cast<long long>(stats.above_threshold), stats.threshold, median_ms, a.repeat);
  return kExitOk;
}

int RunEvalHarris(const EvalArgs& a) {
  auto opt = MakeOptions(a.d, 0.0);
  if (!opt.ok()) return Fail(opt.status());
  auto ex = MakeExecutor(a.d.threads);
  if (!ex.ok()) return Fail(ex.status());
  std::error_code ec;
  if (!fs::is_directory(a.dir, ec)) {
    return Fail(NotFoundError(a.dir + ": not a directory (expected img1.png, imgN.png, H1toNp)"));
  }
  const std::string first = FindImage(a.dir, 1);
  if (first.empty()) return Fail(NotFoundError(a.dir + ": no img1.png"));
  auto img1 = ReadGreyImage(first);
  if (!img1.ok()) return Fail(img1.status());
  std::vector<HarrisCorner> c1, cn;
  if (Status st = HarrisCorners(img1->cview(), *opt, **ex, c1); !st.ok()) {
    return Fail(st.WithContext(first));
  }
  Json pairs = Json::array();
  double sum = 0;
  for (int n = 2; n < 100; ++n) {
    const std::string hpath = (fs::path(a.dir) / ("H1to" + std::to_string(n) + "p")).string();
    const std::string path = FindImage(a.dir, n);
    if (path.empty() || !fs::is_regular_file(hpath, ec)) continue;
    auto H = ReadHomography(hpath);
    if (!H.ok()) return Fail(H.status());
    auto img = ReadGreyImage(path);
    if (!img.ok()) return Fail(img.status());
    if (Status st = HarrisCorners(img->cview(), *opt, **ex, cn); !st.ok()) {
      return Fail(st.WithContext(path));
    }
    auto rep =
        CornerRepeatability({.corners = c1, .width = img1->width(), .height = img1->height()},
                            {.corners = cn, .width = img->width(), .height = img->height()}, *H);
    if (!rep.ok()) return Fail(rep.status());
    pairs.push_back({{"pair", "1->" + std::to_string(n)},
                     {"repeatability", rep->repeatability},
                     {"visible", rep->visible},
                     {"repeated", rep->repeated},
                     {"corners1", c1.size()},
                     {"cornersN", cn.size()}});
    sum += rep->repeatability;
  }
  if (pairs.empty()) {
    return Fail(NotFoundError(a.dir + ": no imgN with an H1toNp beside it (N >= 2)"));
  }
  const double mean = sum / pairs.size();
  if (a.json) {
    PrintJson({{"sequence", a.dir},
               {"window", opt->window},
               {"nms_radius", opt->nms_radius},
               {"max_corners", opt->max_corners},
               {"subpixel", opt->subpixel},
               {"tolerance_px", 1.5},
               {"kernel_targets", KernelTargetsJson({Kernel::kHarris})},
               {"pairs", pairs},
               {"mean", mean}});
    return kExitOk;
  }
  std::printf("%s: HCD_%dx%d, top %d corners, repeatability (1.5 px)\n", a.dir.c_str(),
              opt->window, opt->window, opt->max_corners);
  for (const auto& p : pairs) {
    std::printf("  %-6s %.3f  (%d of %d visible)\n", p["pair"].get<std::string>().c_str(),
                p["repeatability"].get<double>(), p["repeated"].get<int>(),
                p["visible"].get<int>());
  }
  std::printf("  mean   %.3f\n", mean);
  return kExitOk;
}

}  // namespace

void AddHarrisCommand(CLI::App& app, std::vector<Command>& commands) {
  auto args = std::make_shared<HarrisArgs>();
  CLI::App* cmd = app.add_subcommand("harris", "Harris corners of one image (docs/harris.md)");
  cmd->add_option("IMAGE", args->image, "8-bit grey or RGB image (PNG, JPEG, PGM/PPM)")
      ->required();
  AddDetectorOptions(cmd, args->d, 0, "0.01");
  AddRepeatOption(cmd, args->repeat, "frames");
  cmd->add_option("-o", args->overlay, "Write the image with a red cross on every corner (PNG)");
  cmd->add_flag("--json", args->json, "Print JSON (corners by response, descending)");
  commands.push_back({cmd, [args] { return RunHarris(*args); }});
}

void AddEvalHarrisCommand(CLI::App& eval, std::vector<Command>& commands) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "harris",
      "Repeatability of Harris corners img1 -> imgN under the ground-truth homographies H1toNp "
      "(Oxford layout)");
  cmd->add_option("SEQ_DIR", args->dir, "Sequence folder: img1.png, imgN.png, H1toNp")
      ->required();
  AddDetectorOptions(cmd, args->d, 1000, "0: every positive response");
  cmd->add_flag("--json", args->json, "Print JSON");
  commands.push_back({cmd, [args] { return RunEvalHarris(*args); }});
}

}  // namespace parvis::cli
