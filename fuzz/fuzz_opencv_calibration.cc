// libFuzzer target: OpenCV FileStorage calibration files, YAML and XML (ParseOpenCvCalibration,
// include/parvis/io/calibration_file.h). A parsed calibration passes CheckStereoCalibration and
// carries Q whenever it carries the rectification. docs/fuzzing.md.
#include <string>

#include "fuzz_util.h"
#include "parvis/io/calibration_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string kSource = "fuzz/stereo.yaml";
  auto c = parvis::ParseOpenCvCalibration(parvis::fuzz::AsText(data, size), kSource);
  if (!c.ok()) {
    parvis::fuzz::CheckError(c.status(), kSource);
    return 0;
  }
  const parvis::Status st = parvis::CheckStereoCalibration(*c, kSource);
  FUZZ_CHECK(st.ok(), "a parsed calibration breaks the rules: " + st.message());
  FUZZ_CHECK(!c->has_rectification || c->has_q, "rectification without Q");
  return 0;
}
