// libFuzzer target: `--target-schedule` files (ParseTargetSchedule, include/parvis/runtime/target.h).
// A parsed schedule must obey the documented rules (first time 0, times strictly increasing,
// finite values, fps > 0), and TargetAt must return one of its values. docs/fuzzing.md.
#include <cmath>
#include <string>

#include "fuzz_util.h"
#include "parvis/runtime/target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string kSource = "fuzz-schedule.txt";
  const std::string text(parvis::fuzz::AsText(data, size));
  auto schedule = parvis::rtm::ParseTargetSchedule(text, kSource);
  if (!schedule.ok()) {
    parvis::fuzz::CheckError(schedule.status(), kSource);
    return 0;
  }
  const parvis::rtm::TargetSchedule& s = *schedule;
  FUZZ_CHECK(!s.empty(), "an empty schedule was accepted");
  FUZZ_CHECK(parvis::rtm::CheckTargetSchedule(s, kSource).ok(),
             "CheckTargetSchedule refuses a parse result");
  FUZZ_CHECK(s.front().time_s == 0, "first time " + std::to_string(s.front().time_s));
  for (size_t i = 0; i < s.size(); ++i) {
    FUZZ_CHECK(std::isfinite(s[i].time_s) && std::isfinite(s[i].target_fps) &&
                   s[i].target_fps > 0,
               "point " + std::to_string(i) + " not finite or fps <= 0");
    if (i > 0) {
      FUZZ_CHECK(s[i].time_s > s[i - 1].time_s,
                 "times not strictly increasing at point " + std::to_string(i));
    }
  }
  // Before the first point, at each point, between points and after the last.
  for (size_t i = 0; i < s.size(); ++i) {
    FUZZ_CHECK(parvis::rtm::TargetAt(s, s[i].time_s) == s[i].target_fps,
               "TargetAt at point " + std::to_string(i) + " is not its value");
    const double next = i + 1 < s.size() ? s[i + 1].time_s : s[i].time_s + 1.0;
    const double mid = s[i].time_s + (next - s[i].time_s) / 2;
    if (mid > s[i].time_s && mid < next) {
      FUZZ_CHECK(parvis::rtm::TargetAt(s, mid) == s[i].target_fps,
                 "TargetAt between points " + std::to_string(i) + " and the next");
    }
  }
  FUZZ_CHECK(parvis::rtm::TargetAt(s, -1.0) == s.front().target_fps, "TargetAt before 0");
  return 0;
}
