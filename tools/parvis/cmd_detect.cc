// parvis detect IMAGE [--model F] [--scale-step S] [--upscale U] [--hit-threshold T]
//                     [--box person|window] [--schedule bfdh|scale] [--threads T] [--repeat R]
//                     [--json] [-o boxes.png]
// parvis eval detect DIR [same detector options] [--json]
// HOG pedestrian detection; contract: docs/hog.md.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <variant>
#include <vector>

#include "commands.h"
#include "parvis/io/image_io.h"
#include "parvis/core/simd.h"
#include "parvis/detect/detection_eval.h"
#include "parvis/detect/hog.h"

namespace parvis::cli {
namespace {

namespace fs = std::filesystem;

struct DetectorArgs {
  std::string model;  // empty = the embedded default people model
  double scale_step = 1.05;
  double upscale = 1.0;
  double hit_threshold = 0.0;
  std::string box = "person";
  std::string schedule = "bfdh";
  int threads = 0;
};

struct DetectArgs {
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

void AddDetectorOptions(CLI::App* cmd, DetectorArgs& d) {
  cmd->add_option("--model", d.model,
                  "Linear SVM file (3780 weights of a 64x128 window, then the bias; default: "
                  "the embedded INRIA people model)");
  cmd->add_option("--scale-step", d.scale_step, "Pyramid scale step, in (1, 4]")->default_val(1.05);
  cmd->add_option("--upscale", d.upscale,
                  "Resize the image by U in [1, 8] first (people smaller than 64x128)")
      ->default_val(1.0);
  cmd->add_option("--hit-threshold", d.hit_threshold,
                  "SVM score a window needs to be a hit (Dalal-Triggs / OpenCV: 0)")
      ->default_val(0.0);
  cmd->add_option("--box", d.box,
                  "person: the person inside the window (x+0.1w, y+0.07h, 0.8w, 0.8h, as "
                  "OpenCV's peopledetect); window: the 64x128 window box")
      ->default_val("person");
  cmd->add_option("--schedule", d.schedule,
                  "Scales onto workers: bfdh (best-fit decreasing height packing, default) or "
                  "scale (one scale after the other)")
      ->default_val("bfdh");
  cmd->add_option("--threads", d.threads, "Worker threads (0 = all CPUs)")->default_val(0);
}

Result<HogDetectOptions> MakeOptions(const DetectorArgs& d) {
  if (!(d.scale_step > 1.0 && d.scale_step <= 4.0)) {
    return InvalidArgumentError("--scale-step must be in (1, 4], got " +
                                std::to_string(d.scale_step));
  }
  if (!(d.upscale >= 1.0 && d.upscale <= 8.0)) {
    return InvalidArgumentError("--upscale must be in [1, 8], got " + std::to_string(d.upscale));
  }
  if (!std::isfinite(d.hit_threshold)) {
    return InvalidArgumentError("--hit-threshold must be finite, got " +
                                std::to_string(d.hit_threshold));
  }
  if (d.box != "person" && d.box != "window") {
    return InvalidArgumentError("--box must be person or window, got '" + d.box + "'");
  }
  if (d.schedule != "bfdh" && d.schedule != "scale") {
    return InvalidArgumentError("--schedule must be bfdh or scale, got '" + d.schedule + "'");
  }
  HogDetectOptions o;
  o.scale_step = d.scale_step;
  o.upscale = d.upscale;
  o.hit_threshold = d.hit_threshold;
  o.person_box = d.box == "person";
  o.schedule = d.schedule == "bfdh" ? HogSchedule::kBfdh : HogSchedule::kScaleByScale;
  return o;
}

Result<HogModel> GetModel(const DetectorArgs& d) {
  if (d.model.empty()) return DefaultPeopleHogModel();
  return LoadHogModel(d.model);
}

// The image as RGB or grey (the detector takes the strongest channel of RGB).
using AnyFrame = std::variant<Image<Rgb8>, Image<uint8_t>>;
Result<AnyFrame> ReadFrame(const std::string& path) {
  auto any = ReadImage(path);
  if (!any.ok()) return any.status();
  if (auto* g = std::get_if<Image<uint8_t>>(&any->image)) return AnyFrame(std::move(*g));
  if (auto* rgb = std::get_if<Image<Rgb8>>(&any->image)) return AnyFrame(std::move(*rgb));
  return InvalidArgumentError(path + ": expected an 8-bit grey or RGB image, got " +
                              std::to_string(any->bit_depth()) + "-bit with " +
                              std::to_string(any->channels()) + " channel(s)");
}

Status Detect(const AnyFrame& f, const HogModel& m, const HogDetectOptions& o, Executor& ex,
              std::vector<HogDetection>& det, HogWorkspace& ws, HogStats* stats) {
  if (auto* rgb = std::get_if<Image<Rgb8>>(&f))
    return HogDetect(rgb->cview(), m, o, ex, det, ws, stats);
  return HogDetect(std::get<Image<uint8_t>>(f).cview(), m, o, ex, det, ws, stats);
}

int FrameWidth(const AnyFrame& f) {
  return std::visit([](const auto& i) { return i.width(); }, f);
}
int FrameHeight(const AnyFrame& f) {
  return std::visit([](const auto& i) { return i.height(); }, f);
}

Status WriteBoxes(const std::string& path, const AnyFrame& f,
                  const std::vector<HogDetection>& det) {
  const int w = FrameWidth(f), h = FrameHeight(f);
  auto rgb = Image<Rgb8>::Create(w, h);
  if (!rgb.ok()) return rgb.status();
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (auto* c = std::get_if<Image<Rgb8>>(&f)) {
        (*rgb)(x, y) = (*c)(x, y);
      } else {
        const uint8_t g = std::get<Image<uint8_t>>(f)(x, y);
        (*rgb)(x, y) = {g, g, g};
      }
    }
  }
  auto put = [&](int x, int y) {
    if (x >= 0 && y >= 0 && x < w && y < h) (*rgb)(x, y) = {0, 255, 0};
  };
  for (const HogDetection& d : det) {
    const int x0 = static_cast<int>(std::lround(d.x)), y0 = static_cast<int>(std::lround(d.y));
    const int x1 = static_cast<int>(std::lround(d.x + d.w)) - 1;
    const int y1 = static_cast<int>(std::lround(d.y + d.h)) - 1;
    for (int t = 0; t < 2; ++t) {  // 2 px thick
      for (int x = x0; x <= x1; ++x) put(x, y0 + t), put(x, y1 - t);
      for (int y = y0; y <= y1; ++y) put(x0 + t, y), put(x1 - t, y);
    }
  }
  return WritePng(path, rgb->cview());
}

Json DetectionsJson(const std::vector<HogDetection>& det) {
  Json list = Json::array();
  for (const HogDetection& d : det) {
    list.push_back({{"x", d.x}, {"y", d.y}, {"w", d.w}, {"h", d.h}, {"score", d.score}});
  }
  return list;
}

int RunDetect(const DetectArgs& a) {
  auto opt = MakeOptions(a.d);
  if (!opt.ok()) return Fail(opt.status());
  if (Status st = CheckRepeat(a.repeat); !st.ok()) return Fail(st);
  if (!a.overlay.empty()) {
    if (Status st = CheckOutputFile("-o", a.overlay); !st.ok()) return Fail(st);
  }
  auto ex = MakeExecutor(a.d.threads);
  if (!ex.ok()) return Fail(ex.status());
  auto model = GetModel(a.d);
  if (!model.ok()) return Fail(model.status());
  auto frame = ReadFrame(a.image);
  if (!frame.ok()) return Fail(frame.status());
  if (Status st = CheckHogDetectOptions(*opt, FrameWidth(*frame), FrameHeight(*frame)); !st.ok()) {
    return Fail(st.WithContext(a.image));
  }
  HogWorkspace ws;
  std::vector<HogDetection> det;
  HogStats stats;
  auto ms = TimedRuns(a.repeat,
                      [&](bool) { return Detect(*frame, *model, *opt, **ex, det, ws, &stats); });
  if (!ms.ok()) return Fail(ms.status().WithContext(a.image));
  const double median_ms = Median(*ms);
  if (!a.overlay.empty()) {
    if (Status st = WriteBoxes(a.overlay, *frame, det); !st.ok()) return Fail(st);
  }
  if (a.json) {
    PrintJson({{"width", FrameWidth(*frame)},
               {"height", FrameHeight(*frame)},
               {"scale_step", opt->scale_step},
               {"upscale", opt->upscale},
               {"hit_threshold", opt->hit_threshold},
               {"box", a.d.box},
               {"schedule", a.d.schedule},
               {"levels", stats.levels},
               {"windows", stats.windows},
               {"hits", stats.hits},
               {"rounds", stats.rounds},
               {"threads", (*ex)->NumWorkers()},
               {"simd_target", SimdTargetName()},
               {"kernel_targets", KernelTargetsJson({Kernel::kHog})},
               {"repeat", a.repeat},
               {"median_ms", median_ms},
               {"count", det.size()},
               {"detections", DetectionsJson(det)}});
    return kExitOk;
  }
  std::printf(
      "%s %dx%d, %d levels (step %g, upscale %g), %d threads, SIMD %s, %s schedule: "
      "%zu people (%lld hits), %.3f ms median of %d\n",
      a.image.c_str(), FrameWidth(*frame), FrameHeight(*frame), stats.levels, opt->scale_step,
      opt->upscale, (*ex)->NumWorkers(), SimdTargetName(), a.d.schedule.c_str(), det.size(),
      static_cast<long long>(stats.hits), median_ms, a.repeat);
  for (const HogDetection& d : det) {
    std::printf("  x %.1f y %.1f w %.1f h %.1f score %.3f\n", d.x, d.y, d.w, d.h, d.score);
  }
  return kExitOk;
}

int RunEvalDetect(const EvalArgs& a) {
  auto opt = MakeOptions(a.d);
  if (!opt.ok()) return Fail(opt.status());
  auto ex = MakeExecutor(a.d.threads);
  if (!ex.ok()) return Fail(ex.status());
  auto model = GetModel(a.d);
  if (!model.ok()) return Fail(model.status());
  std::error_code ec;
  if (!fs::is_directory(a.dir, ec)) {
    return Fail(NotFoundError(a.dir + ": not a directory (expected images and annotations.csv)"));
  }
  auto ann = ReadBoxAnnotations((fs::path(a.dir) / "annotations.csv").string());
  if (!ann.ok()) return Fail(ann.status());
  std::map<std::string, std::vector<Box>> gt;
  for (const AnnotatedFile& f : *ann) gt[f.file] = f.boxes;
  // Every image in DIR is evaluated (those without a row have no people); every annotated file
  // must exist.
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(a.dir, ec)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".ppm" || ext == ".pgm") {
      files.push_back(e.path().filename().string());
    }
  }
  std::sort(files.begin(), files.end());
  for (const auto& [file, boxes] : gt) {
    if (!std::binary_search(files.begin(), files.end(), file)) {
      return Fail(NotFoundError(a.dir + ": annotations.csv names " + file +
                                ", which is not an image in the folder"));
    }
  }
  if (files.empty()) return Fail(NotFoundError(a.dir + ": no images"));
  HogWorkspace ws;
  std::vector<ImageDetections> per_image;
  std::vector<double> ms;
  std::vector<HogDetection> det;
  for (const std::string& file : files) {
    const std::string path = (fs::path(a.dir) / file).string();
    auto frame = ReadFrame(path);
    if (!frame.ok()) return Fail(frame.status());
    const auto t0 = std::chrono::steady_clock::now();
    if (Status st = Detect(*frame, *model, *opt, **ex, det, ws, nullptr); !st.ok()) {
      return Fail(st.WithContext(path));
    }
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    ImageDetections im;
    for (const HogDetection& d : det) im.detections.push_back({{d.x, d.y, d.w, d.h}, d.score});
    if (auto it = gt.find(file); it != gt.end()) im.ground_truth = it->second;
    per_image.push_back(std::move(im));
  }
  auto m = EvaluateDetections(per_image, 0.5);
  if (!m.ok()) return Fail(m.status());
  const double median_ms = Median(ms);
  if (a.json) {
    PrintJson({{"dir", a.dir},
               {"scale_step", opt->scale_step},
               {"upscale", opt->upscale},
               {"hit_threshold", opt->hit_threshold},
               {"box", a.d.box},
               {"iou_threshold", 0.5},
               {"images", m->images},
               {"gt_boxes", m->gt_boxes},
               {"detections", m->detections},
               {"true_positives", m->true_positives},
               {"precision", m->precision},
               {"recall", m->recall},
               {"average_precision", m->average_precision},
               {"threads", (*ex)->NumWorkers()},
               {"simd_target", SimdTargetName()},
               {"kernel_targets", KernelTargetsJson({Kernel::kHog})},
               {"median_ms", median_ms}});
    return kExitOk;
  }
  std::printf(
      "%s: %d images, %d people, %d detections: precision %.3f recall %.3f AP %.3f "
      "(IoU 0.5), %.1f ms median per image\n",
      a.dir.c_str(), m->images, m->gt_boxes, m->detections, m->precision, m->recall,
      m->average_precision, median_ms);
  return kExitOk;
}

}  // namespace

void AddDetectCommand(CLI::App& app, std::vector<Command>& commands) {
  auto args = std::make_shared<DetectArgs>();
  CLI::App* cmd =
      app.add_subcommand("detect", "HOG pedestrian detection in one image (docs/hog.md)");
  cmd->add_option("IMAGE", args->image, "8-bit grey or RGB image (PNG, JPEG, PGM/PPM)")->required();
  AddDetectorOptions(cmd, args->d);
  AddRepeatOption(cmd, args->repeat, "frames");
  cmd->add_option("-o", args->overlay, "Write the image with a green box per detection (PNG)");
  cmd->add_flag("--json", args->json, "Print JSON (detections by score, descending)");
  commands.push_back({cmd, [args] { return RunDetect(*args); }});
}

void AddEvalDetectCommand(CLI::App& eval, std::vector<Command>& commands) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "detect",
      "Precision, recall and average precision (IoU 0.5, greedy by score) of HOG detection "
      "on a folder of images with annotations.csv (file,x,y,w,h)");
  cmd->add_option("DIR", args->dir, "Folder with the images and annotations.csv")->required();
  AddDetectorOptions(cmd, args->d);
  cmd->add_flag("--json", args->json, "Print JSON");
  commands.push_back({cmd, [args] { return RunEvalDetect(*args); }});
}

}  // namespace parvis::cli
