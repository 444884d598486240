// libFuzzer target: the detection annotations CSV (ParseBoxAnnotations, include/parvis/detect/
// detection_eval.h). Parsed files are distinct, 1..4096 bytes without control characters, boxes
// finite with w, h >= 0; writing them back as CSV and parsing that gives the same values.
// docs/fuzzing.md.
#include <cmath>
#include <cstdio>
#include <string>

#include "fuzz_util.h"
#include "parvis/detect/detection_eval.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string kSource = "fuzz-annotations.csv";
  auto files = parvis::ParseBoxAnnotations(parvis::fuzz::AsText(data, size), kSource);
  if (!files.ok()) {
    parvis::fuzz::CheckError(files.status(), kSource);
    return 0;
  }
  std::string csv = "file,x,y,w,h\n";
  for (size_t i = 0; i < files->size(); ++i) {
    const parvis::AnnotatedFile& f = (*files)[i];
    FUZZ_CHECK(!f.file.empty() && f.file.size() <= 4096,
               "file name of " + std::to_string(f.file.size()) + " bytes");
    for (unsigned char c : f.file) {
      FUZZ_CHECK(c >= 0x20 && c != 0x7f, "control character in a file name");
    }
    for (size_t j = 0; j < i; ++j) {
      FUZZ_CHECK((*files)[j].file != f.file, "file listed twice: " + f.file.substr(0, 80));
    }
    for (const parvis::Box& b : f.boxes) {
      FUZZ_CHECK(std::isfinite(b.x) && std::isfinite(b.y) && std::isfinite(b.w) &&
                     std::isfinite(b.h) && b.w >= 0 && b.h >= 0,
                 "a box breaks the rules in " + f.file.substr(0, 80));
      char row[128];
      std::snprintf(row, sizeof row, ",%.17g,%.17g,%.17g,%.17g\n", b.x, b.y, b.w, b.h);
      csv += f.file + row;
    }
  }
  auto again = parvis::ParseBoxAnnotations(csv, kSource);
  FUZZ_CHECK(again.ok(), "re-parsing the written CSV failed: " + again.status().message());
  // Files without a box cannot be written back; every file with one must come back the same.
  size_t k = 0;
  for (const parvis::AnnotatedFile& f : *files) {
    if (f.boxes.empty()) continue;
    FUZZ_CHECK(k < again->size() && (*again)[k].file == f.file &&
                   (*again)[k].boxes.size() == f.boxes.size(),
               "round trip changed the files");
    for (size_t j = 0; j < f.boxes.size(); ++j) {
      const parvis::Box& a = f.boxes[j];
      const parvis::Box& b = (*again)[k].boxes[j];
      FUZZ_CHECK(a.x == b.x && a.y == b.y && a.w == b.w && a.h == b.h,
                 "round trip changed a box of " + f.file.substr(0, 80));
    }
    ++k;
  }
  FUZZ_CHECK(k == again->size(), "round trip added files");
  return 0;
}
