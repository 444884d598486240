// Stereo evaluation: Middlebury v2 bad-pixel percentages over scene folders.
//
//   auto scene = parvis::LoadStereoScene("data/middlebury2001_2003/teddy");
//   ... compute disparity (float, left view, pixels) ...
//   auto score = parvis::EvaluateDisparity(*scene, disparity.cview());
//   for (const auto& r : score->regions) std::printf("%s %.2f%%\n", r.name.c_str(), r.bad_percent);
//
// A scene folder holds left.png, right.png, disp_left.png or disp_left.pfm, and meta.json:
//   {"gt_scale": 4, "max_disp": 60, "invalid": 0,
//    "masks": {"nonocc": "nonocc.png", "all": "all.png", "disc": "disc.png"},
//    "mask_counted_value": 255, "bad_threshold_px": 1.0}
// Ground truth in pixels is value / gt_scale; a stored value equal to "invalid" (PNG) or a
// non-finite value (PFM) marks unknown ground truth. Masks and their keys are optional
// (defaults: no masks, mask_counted_value 255, bad_threshold_px 1.0, invalid 0, gt_scale 1);
// max_disp (the number of disparity levels D, searched 0..D-1) is required; the library calls
// it num_disparities (StereoScene::num_disparities, CvfOptions/SsdOptions::num_disparities).
//
// meta.json schema (strict, like the platform files; docs/stereo-evaluation.md):
//   key                 type                 range                  default
//   max_disp            integer              [1, 1024]              required
//   gt_scale            number               [1e-6, 1e6]            1
//   invalid             number               [-1e9, 1e9]            0
//   mask_counted_value  integer              [0, 255]               255
//   bad_threshold_px    number               [0, 1e6]               1.0
//   masks               object name -> file  at most 16 entries     none
// Mask names: 1..64 bytes of [A-Za-z0-9_.-]; mask files: a file name in the scene folder,
// 1..255 bytes of [A-Za-z0-9_.-], not starting with '.' (no path: a meta.json cannot point
// outside its folder). Unknown keys and keys given twice are refused; integers are
// range-checked before any conversion; the text is at most 4 MiB and nested at most 32 deep.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis {

struct BadPixelOptions {
  uint8_t counted_value = 255;  // with a mask: the mask value of the pixels counted
  double threshold_px = 1.0;    // |d - gt| above it is bad; finite, >= 0
};

struct BadPixelScore {
  double bad_percent = 0;      // 100 * bad_pixels / counted_pixels (0 when nothing counted)
  int64_t counted_pixels = 0;  // pixels with finite ground truth (and inside the mask)
  int64_t bad_pixels = 0;      // of those, invalid estimates or |d - gt| > threshold_px
};

// The checks BadPixelPercent makes on options (InvalidArgument naming the option).
PARVIS_API Status CheckBadPixelOptions(const BadPixelOptions& options);

// Bad-pixel percentage: of the counted pixels, the share (in %) where the estimate is not
// finite (an invalid output counts as bad) or |d - gt| > threshold_px. A pixel is counted when
// its ground truth is finite and (mask empty or mask == counted_value). 0 counted pixels gives
// 0%. Fails on size mismatch or what CheckBadPixelOptions refuses. Thread-safe.
//   auto s = parvis::BadPixelPercent(disp, gt, nonocc, {.threshold_px = 1.0});
//   if (s.ok()) std::printf("%.2f%% of %lld\n", s->bad_percent, (long long)s->counted_pixels);
PARVIS_API Result<BadPixelScore> BadPixelPercent(ImageView<const float> disparity,
                                                 ImageView<const float> gt_px,
                                                 ImageView<const uint8_t> mask,
                                                 const BadPixelOptions& options);

struct StereoSceneMaskFile {
  std::string name;  // "nonocc", "all", "disc", ...
  std::string file;  // a file name inside the scene folder
};

// Every key of meta.json, parsed and range-checked (the schema above). The one library struct
// that keeps the name max_disp: its fields mirror the file's keys one to one (StereoScene and the
// kernels call the same number num_disparities).
struct StereoSceneMeta {
  double gt_scale = 1;
  int max_disp = 0;  // key "max_disp": D, disparity levels 0..D-1; required
  double invalid = 0;
  std::vector<StereoSceneMaskFile> masks;  // sorted by name (JSON object order is not kept)
  uint8_t mask_counted_value = 255;
  double bad_threshold_px = 1.0;
};

// Parses meta.json text; `source` names it in messages (the path). Errors: DataLoss for text
// that is not JSON, breaks the nesting/string limits or repeats a key; InvalidArgument for a
// schema rule (unknown or missing key, wrong type, value out of range), naming the key, the
// rule and the value. Never throws; thread-safe.
PARVIS_API Result<StereoSceneMeta> ParseStereoSceneMeta(std::string_view json_text,
                                                        const std::string& source);

struct StereoSceneMask {
  std::string name;  // "nonocc", "all", "disc", ...
  Image<uint8_t> mask;
};

struct StereoScene {
  std::string name;  // folder name
  std::string dir;
  Image<Rgb8> left, right;
  Image<float> gt_px;       // ground truth in pixels; +inf where unknown
  int num_disparities = 0;  // D: disparity levels 0..D-1 (meta.json key "max_disp")
  double bad_threshold_px = 1.0;
  uint8_t mask_counted_value = 255;
  std::vector<StereoSceneMask> masks;  // nonocc, all, disc first (if present), then the rest by name
};

// Loads and checks one scene folder: all images the same size, meta.json valid (read with
// ReadFileBounded, kMaxJsonFileBytes, then ParseStereoSceneMeta). Errors name the file and the
// rule (e.g. "teddy/meta.json: key \"max_disp\" must be an integer in [1, 1024], got 0").
PARVIS_API Result<StereoScene> LoadStereoScene(const std::string& dir);

// The scene folders under root (sub-folders holding meta.json), sorted by name; root itself if
// it is a scene folder. NotFound if root does not exist, InvalidArgument if it holds no scene.
PARVIS_API Result<std::vector<std::string>> ListStereoScenes(const std::string& root);

struct RegionScore {
  std::string name;  // a mask name, or "valid" for a scene without masks
  double bad_percent = 0;
  int64_t counted_pixels = 0;
};

struct SceneScore {
  std::string name;
  std::vector<RegionScore> regions;
};

// Scores a disparity map (left view, pixels, non-finite = invalid) against the scene.
PARVIS_API Result<SceneScore> EvaluateDisparity(const StereoScene& scene,
                                                ImageView<const float> disparity);

}  // namespace parvis
