#include "parvis/stereo/evaluation.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/strict_json.h"
#include "parvis/core/file_read.h"
#include "parvis/io/image_io.h"
#include "parvis/core/message_text.h"

namespace parvis {
namespace {

namespace fs = std::filesystem;
constexpr float kInf = std::numeric_limits<float>::infinity();

std::string SizeString(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

template <typename A, typename B>
bool SameSize(const A& a, const B& b) {
  return a.width() == b.width() && a.height() == b.height();
}

constexpr int kMaxMasks = 16;
constexpr size_t kMaxMaskNameBytes = 64;
constexpr size_t kMaxMaskFileBytes = 255;

// [A-Za-z0-9_.-]: safe in a path, a message, a table and a JSON key without any quoting.
bool PlainName(const std::string& s, size_t max_bytes) {
  if (s.empty() || s.size() > max_bytes) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '.' || c == '-';
  });
}

// One meta.json key: presence, type and range, the value echoed capped.
class MetaReader {
 public:
  MetaReader(const nlohmann::json& j, const std::string& source) : j_(j), source_(source) {}

  Status Fail(const std::string& key, const std::string& rule, const nlohmann::json& v) const {
    return InvalidArgumentError(source_ + ": key \"" + key + "\" must be " + rule + ", got " +
                                internal::JsonForMessage(v) + " (" + internal::JsonTypeName(v) +
                                ")");
  }

  const nlohmann::json* Find(const char* key) const {
    auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }

  Status Number(const char* key, double lo, double hi, double* out) const {
    const nlohmann::json* v = Find(key);
    if (v == nullptr) return Status::Ok();
    const std::string rule = "a number in [" + NumText(lo) + ", " + NumText(hi) + "]";
    if (!v->is_number()) return Fail(key, rule, *v);
    const double x = v->get<double>();
    if (!(x >= lo && x <= hi)) return Fail(key, rule, *v);
    *out = x;
    return Status::Ok();
  }

  Status Integer(const char* key, int64_t lo, int64_t hi, bool required, int64_t* out) const {
    const nlohmann::json* v = Find(key);
    const std::string rule =
        "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    if (v == nullptr) {
      if (!required) return Status::Ok();
      return InvalidArgumentError(source_ + ": missing required key \"" + key + "\" (" + rule +
                                  ")");
    }
    if (!internal::JsonInteger(*v, lo, hi, out)) return Fail(key, rule, *v);
    return Status::Ok();
  }

 private:
  const nlohmann::json& j_;
  const std::string& source_;
};

// The schema of ParseStereoSceneMeta on a parsed document.
Result<StereoSceneMeta> ReadMeta(const nlohmann::json& j, const std::string& source) {
  if (!j.is_object()) {
    return DataLossError(source + ": must hold a JSON object, got " + internal::JsonTypeName(j));
  }
  static constexpr const char* kKeys[] = {"gt_scale", "max_disp",           "invalid",
                                          "masks",    "mask_counted_value", "bad_threshold_px"};
  for (const auto& [key, value] : j.items()) {
    if (std::find(std::begin(kKeys), std::end(kKeys), key) == std::end(kKeys)) {
      std::string known;
      for (const char* k : kKeys) known += (known.empty() ? "" : ", ") + std::string(k);
      return InvalidArgumentError(source + ": unknown key " + QuoteForMessage(key) +
                                  " (known: " + known + ")");
    }
  }
  StereoSceneMeta meta;
  const MetaReader r(j, source);
  int64_t max_disp = 0, counted = meta.mask_counted_value;
  PARVIS_RETURN_IF_ERROR(r.Integer("max_disp", 1, 1024, /*required=*/true, &max_disp));
  PARVIS_RETURN_IF_ERROR(r.Number("gt_scale", 1e-6, 1e6, &meta.gt_scale));
  PARVIS_RETURN_IF_ERROR(r.Number("invalid", -1e9, 1e9, &meta.invalid));
  PARVIS_RETURN_IF_ERROR(r.Integer("mask_counted_value", 0, 255, false, &counted));
  PARVIS_RETURN_IF_ERROR(r.Number("bad_threshold_px", 0, 1e6, &meta.bad_threshold_px));
  meta.max_disp = static_cast<int>(max_disp);
  meta.mask_counted_value = static_cast<uint8_t>(counted);

  if (const nlohmann::json* masks = r.Find("masks")) {
    if (!masks->is_object()) {
      return r.Fail("masks", "an object of name: file", *masks);
    }
    if (masks->size() > static_cast<size_t>(kMaxMasks)) {
      return InvalidArgumentError(source + ": key \"masks\" must hold at most " +
                                  std::to_string(kMaxMasks) + " masks, got " +
                                  std::to_string(masks->size()));
    }
    for (const auto& [name, file] : masks->items()) {
      if (!PlainName(name, kMaxMaskNameBytes)) {
        return InvalidArgumentError(source + ": mask name " + QuoteForMessage(name) +
                                    " must be 1.." + std::to_string(kMaxMaskNameBytes) +
                                    " bytes of letters, digits, '_', '.', '-'");
      }
      if (!file.is_string() || !PlainName(file.get_ref<const std::string&>(), kMaxMaskFileBytes) ||
          file.get_ref<const std::string&>()[0] == '.') {
        return r.Fail("masks." + name,
                      "a file name in the scene folder (1.." + std::to_string(kMaxMaskFileBytes) +
                          " bytes of letters, digits, '_', '.', '-', not starting with '.')",
                      file);
      }
      meta.masks.push_back({name, file.get<std::string>()});
    }
  }
  return meta;
}

}  // namespace

Result<StereoSceneMeta> ParseStereoSceneMeta(std::string_view json_text,
                                             const std::string& source) {
  Result<nlohmann::json> parsed = internal::ParseStrictJson(json_text, source);
  if (!parsed.ok()) return parsed.status();
  // ReadMeta only uses accessors that cannot throw on the types it checked; the catch keeps the
  // library's no-exception promise should that ever change (or memory run out).
  try {
    return ReadMeta(*parsed, source);
  } catch (const std::exception& e) {
    return InvalidArgumentError(
        source + ": cannot read the scene meta data: " + QuoteForMessage(e.what(), 160));
  }
}

namespace {

// Ground truth in pixels from a PNG (grey, 8 or 16 bit) or PFM file.
Result<Image<float>> ReadGroundTruth(const std::string& path, double gt_scale, double invalid) {
  Result<AnyImage> any = ReadImage(path);
  if (!any.ok()) return any.status();
  if (any->channels() != 1) {
    return InvalidArgumentError(path + ": ground truth must have 1 channel, file has " +
                                std::to_string(any->channels()));
  }
  Result<Image<float>> gt = Image<float>::Create(any->width(), any->height());
  if (!gt.ok()) return gt.status();
  auto convert = [&](const auto& img, bool is_float) {
    for (int y = 0; y < img.height(); ++y) {
      for (int x = 0; x < img.width(); ++x) {
        const double v = static_cast<double>(img(x, y));
        const bool unknown = is_float ? !std::isfinite(v) : v == invalid;
        (*gt)(x, y) = unknown ? kInf : static_cast<float>(v / gt_scale);
      }
    }
  };
  if (auto* u8 = std::get_if<Image<uint8_t>>(&any->image)) {
    convert(*u8, false);
  } else if (auto* u16 = std::get_if<Image<uint16_t>>(&any->image)) {
    convert(*u16, false);
  } else if (auto* f = std::get_if<Image<float>>(&any->image)) {
    convert(*f, true);
  } else {
    return InvalidArgumentError(path + ": unsupported ground-truth pixel type");
  }
  return gt;
}

int MaskOrder(const std::string& name) {
  if (name == "nonocc") return 0;
  if (name == "all") return 1;
  if (name == "disc") return 2;
  return 3;
}

}  // namespace

Status CheckBadPixelOptions(const BadPixelOptions& o) {
  if (!(o.threshold_px >= 0) || !std::isfinite(o.threshold_px)) {
    return InvalidArgumentError("BadPixelPercent: threshold_px must be finite and >= 0, got " +
                                std::to_string(o.threshold_px));
  }
  return Status::Ok();
}

Result<BadPixelScore> BadPixelPercent(ImageView<const float> disparity,
                                      ImageView<const float> gt_px, ImageView<const uint8_t> mask,
                                      const BadPixelOptions& options) {
  const uint8_t counted_value = options.counted_value;
  const double threshold_px = options.threshold_px;
  if (disparity.empty()) return InvalidArgumentError("BadPixelPercent: disparity is empty");
  if (!SameSize(disparity, gt_px)) {
    return InvalidArgumentError("BadPixelPercent: ground truth size " +
                                SizeString(gt_px.width(), gt_px.height()) +
                                " must equal disparity size " +
                                SizeString(disparity.width(), disparity.height()));
  }
  if (!mask.empty() && !SameSize(disparity, mask)) {
    return InvalidArgumentError("BadPixelPercent: mask size " +
                                SizeString(mask.width(), mask.height()) +
                                " must equal disparity size " +
                                SizeString(disparity.width(), disparity.height()));
  }
  PARVIS_RETURN_IF_ERROR(CheckBadPixelOptions(options));
  int64_t n = 0, bad = 0;
  for (int y = 0; y < disparity.height(); ++y) {
    const float* d = disparity.Row(y);
    const float* g = gt_px.Row(y);
    const uint8_t* m = mask.empty() ? nullptr : mask.Row(y);
    for (int x = 0; x < disparity.width(); ++x) {
      if (!std::isfinite(g[x]) || (m != nullptr && m[x] != counted_value)) continue;
      ++n;
      // Compared in double so the threshold is exact for the quarter-pixel ground truth.
      if (!std::isfinite(d[x]) || std::fabs(double{d[x]} - double{g[x]}) > threshold_px) ++bad;
    }
  }
  BadPixelScore score;
  score.counted_pixels = n;
  score.bad_pixels = bad;
  score.bad_percent = n == 0 ? 0.0 : 100.0 * static_cast<double>(bad) / static_cast<double>(n);
  return score;
}

Result<StereoScene> LoadStereoScene(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFoundError(dir + ": scene folder not found");
  const fs::path root(dir);
  const std::string meta_path = (root / "meta.json").string();
  Result<std::string> meta_text = ReadFileBounded(meta_path, kMaxJsonFileBytes, "scene meta file");
  if (!meta_text.ok()) return meta_text.status();
  Result<StereoSceneMeta> meta = ParseStereoSceneMeta(*meta_text, meta_path);
  if (!meta.ok()) return meta.status();

  StereoScene scene;
  scene.dir = dir;
  fs::path norm = fs::path(dir).lexically_normal();
  if (norm.filename().empty()) norm = norm.parent_path();  // "a/teddy/" -> "a/teddy"
  scene.name = norm.filename().string();
  scene.num_disparities = meta->max_disp;  // the file's "max_disp" is the library's D
  scene.bad_threshold_px = meta->bad_threshold_px;
  scene.mask_counted_value = meta->mask_counted_value;

  auto left = ReadRgb8((root / "left.png").string());
  if (!left.ok()) return left.status();
  auto right = ReadRgb8((root / "right.png").string());
  if (!right.ok()) return right.status();
  scene.left = std::move(*left);
  scene.right = std::move(*right);
  if (!SameSize(scene.left, scene.right)) {
    return InvalidArgumentError((root / "right.png").string() + ": size " +
                                SizeString(scene.right.width(), scene.right.height()) +
                                " must equal left.png size " +
                                SizeString(scene.left.width(), scene.left.height()));
  }
  if (scene.num_disparities >= scene.left.width()) {
    return InvalidArgumentError(meta_path + ": max_disp must be < image width " +
                                std::to_string(scene.left.width()) + ", got " +
                                std::to_string(scene.num_disparities));
  }

  std::string gt_path = (root / "disp_left.png").string();
  if (!fs::exists(gt_path, ec)) gt_path = (root / "disp_left.pfm").string();
  if (!fs::exists(gt_path, ec)) {
    return NotFoundError(dir + ": ground truth not found (disp_left.png or disp_left.pfm)");
  }
  auto gt = ReadGroundTruth(gt_path, meta->gt_scale, meta->invalid);
  if (!gt.ok()) return gt.status();
  if (!SameSize(*gt, scene.left)) {
    return InvalidArgumentError(gt_path + ": size " + SizeString(gt->width(), gt->height()) +
                                " must equal left.png size " +
                                SizeString(scene.left.width(), scene.left.height()));
  }
  scene.gt_px = std::move(*gt);

  for (const StereoSceneMaskFile& m : meta->masks) {
    const std::string mask_path = (root / m.file).string();
    auto mask = ReadGrey8(mask_path);
    if (!mask.ok()) return mask.status();
    if (!SameSize(*mask, scene.left)) {
      return InvalidArgumentError(
          mask_path + ": size " + SizeString(mask->width(), mask->height()) +
          " must equal left.png size " + SizeString(scene.left.width(), scene.left.height()));
    }
    scene.masks.push_back({m.name, std::move(*mask)});
  }
  std::stable_sort(scene.masks.begin(), scene.masks.end(), [](const auto& a, const auto& b) {
    return MaskOrder(a.name) != MaskOrder(b.name) ? MaskOrder(a.name) < MaskOrder(b.name)
                                                  : a.name < b.name;
  });
  return scene;
}

Result<std::vector<std::string>> ListStereoScenes(const std::string& root) {
  std::error_code ec;
  if (!fs::exists(root, ec)) return NotFoundError(root + ": not found");
  if (!fs::is_directory(root, ec)) return InvalidArgumentError(root + ": not a directory");
  if (fs::exists(fs::path(root) / "meta.json", ec)) return std::vector<std::string>{root};
  std::vector<std::string> scenes;
  for (const auto& entry : fs::directory_iterator(root, ec)) {
    if (entry.is_directory(ec) && fs::exists(entry.path() / "meta.json", ec)) {
      scenes.push_back(entry.path().string());
    }
  }
  if (ec) return IoError(root + ": cannot list: " + ec.message());
  if (scenes.empty()) {
    return InvalidArgumentError(root + ": holds no scene folder (a folder with meta.json)");
  }
  std::sort(scenes.begin(), scenes.end());
  return scenes;
}

Result<SceneScore> EvaluateDisparity(const StereoScene& scene, ImageView<const float> disparity) {
  if (!SameSize(disparity, scene.gt_px)) {
    return InvalidArgumentError("EvaluateDisparity: disparity size " +
                                SizeString(disparity.width(), disparity.height()) +
                                " must equal scene " + scene.name + " size " +
                                SizeString(scene.gt_px.width(), scene.gt_px.height()));
  }
  SceneScore score;
  score.name = scene.name;
  auto add = [&](const std::string& name, ImageView<const uint8_t> mask) -> Status {
    RegionScore r;
    r.name = name;
    auto pct = BadPixelPercent(
        disparity, scene.gt_px.cview(), mask,
        {.counted_value = scene.mask_counted_value, .threshold_px = scene.bad_threshold_px});
    if (!pct.ok()) return pct.status();
    r.bad_percent = pct->bad_percent;
    r.counted_pixels = pct->counted_pixels;
    score.regions.push_back(r);
    return Status::Ok();
  };
  if (scene.masks.empty()) {
    PARVIS_RETURN_IF_ERROR(add("valid", ImageView<const uint8_t>()));
  }
  for (const auto& m : scene.masks) PARVIS_RETURN_IF_ERROR(add(m.name, m.mask.cview()));
  return score;
}

}  // namespace parvis
