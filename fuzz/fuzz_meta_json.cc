// libFuzzer target: stereo scene meta.json (ParseStereoSceneMeta, include/parvis/stereo/
// evaluation.h). A parsed meta obeys the schema's ranges and name rules, and writing it back as
// JSON and parsing that gives the same values. docs/fuzzing.md.
#include <cmath>
#include <cstdio>
#include <string>

#include "fuzz_util.h"
#include "parvis/stereo/evaluation.h"

namespace {

bool NameChars(const std::string& s) {
  for (char c : s) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '.' || c == '-';
    if (!ok) return false;
  }
  return true;
}

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// The meta as meta.json text (names and files need no escaping: [A-Za-z0-9_.-] only).
std::string ToJson(const parvis::StereoSceneMeta& m) {
  std::string j = "{\"max_disp\": " + std::to_string(m.max_disp) +
                  ", \"gt_scale\": " + Num(m.gt_scale) + ", \"invalid\": " + Num(m.invalid) +
                  ", \"mask_counted_value\": " + std::to_string(m.mask_counted_value) +
                  ", \"bad_threshold_px\": " + Num(m.bad_threshold_px) + ", \"masks\": {";
  for (size_t i = 0; i < m.masks.size(); ++i) {
    j += (i ? ", \"" : "\"") + m.masks[i].name + "\": \"" + m.masks[i].file + "\"";
  }
  return j + "}}";
}

void CheckMeta(const parvis::StereoSceneMeta& m) {
  FUZZ_CHECK(m.max_disp >= 1 && m.max_disp <= 1024, "max_disp " + std::to_string(m.max_disp));
  FUZZ_CHECK(std::isfinite(m.gt_scale) && m.gt_scale >= 1e-6 && m.gt_scale <= 1e6,
             "gt_scale " + Num(m.gt_scale));
  FUZZ_CHECK(std::isfinite(m.invalid) && m.invalid >= -1e9 && m.invalid <= 1e9,
             "invalid " + Num(m.invalid));
  FUZZ_CHECK(std::isfinite(m.bad_threshold_px) && m.bad_threshold_px >= 0 &&
                 m.bad_threshold_px <= 1e6,
             "bad_threshold_px " + Num(m.bad_threshold_px));
  FUZZ_CHECK(m.masks.size() <= 16, "masks: " + std::to_string(m.masks.size()));
  for (size_t i = 0; i < m.masks.size(); ++i) {
    const auto& k = m.masks[i];
    FUZZ_CHECK(!k.name.empty() && k.name.size() <= 64 && NameChars(k.name),
               "mask name breaks the rules: " + k.name.substr(0, 80));
    FUZZ_CHECK(!k.file.empty() && k.file.size() <= 255 && NameChars(k.file) && k.file[0] != '.',
               "mask file breaks the rules: " + k.file.substr(0, 80));
    if (i > 0) FUZZ_CHECK(m.masks[i - 1].name < k.name, "masks not sorted by name, or repeated");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string kSource = "fuzz-scene/meta.json";
  auto meta = parvis::ParseStereoSceneMeta(parvis::fuzz::AsText(data, size), kSource);
  if (!meta.ok()) {
    parvis::fuzz::CheckError(meta.status(), kSource);
    return 0;
  }
  CheckMeta(*meta);
  const std::string again_text = ToJson(*meta);
  auto again = parvis::ParseStereoSceneMeta(again_text, kSource);
  FUZZ_CHECK(again.ok(), "re-parsing the written meta failed: " + again.status().message() +
                             "; text: " + again_text);
  const parvis::StereoSceneMeta& a = *meta;
  const parvis::StereoSceneMeta& b = *again;
  FUZZ_CHECK(a.max_disp == b.max_disp && a.gt_scale == b.gt_scale && a.invalid == b.invalid &&
                 a.mask_counted_value == b.mask_counted_value &&
                 a.bad_threshold_px == b.bad_threshold_px && a.masks.size() == b.masks.size(),
             "round trip changed a value: " + again_text);
  for (size_t i = 0; i < a.masks.size(); ++i) {
    FUZZ_CHECK(a.masks[i].name == b.masks[i].name && a.masks[i].file == b.masks[i].file,
               "round trip changed mask " + std::to_string(i));
  }
  return 0;
}
