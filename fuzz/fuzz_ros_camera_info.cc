// libFuzzer target: ROS camera_info YAML (ParseRosCameraInfo, and the pair built from the input
// as both cameras: StereoCalibrationFromRos; include/parvis/io/calibration_file.h). A pair that
// is accepted passes CheckStereoCalibration. docs/fuzzing.md.
#include <string>

#include "fuzz_util.h"
#include "parvis/io/calibration_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string kSource = "fuzz/left.yaml";
  auto cam = parvis::ParseRosCameraInfo(parvis::fuzz::AsText(data, size), kSource);
  if (!cam.ok()) {
    parvis::fuzz::CheckError(cam.status(), kSource);
    return 0;
  }
  FUZZ_CHECK(cam->image_width >= 1 && cam->image_height >= 1, "image size below 1");
  // The same camera twice has no baseline unless P carries one; either way no crash, and an
  // accepted pair obeys the rules.
  auto pair = parvis::StereoCalibrationFromRos(*cam, *cam, kSource, kSource);
  if (!pair.ok()) {
    parvis::fuzz::CheckError(pair.status(), kSource);
    return 0;
  }
  const parvis::Status st = parvis::CheckStereoCalibration(*pair, kSource);
  FUZZ_CHECK(st.ok(), "an accepted pair breaks the rules: " + st.message());
  return 0;
}
