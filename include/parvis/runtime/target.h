// Where the frame-rate target of a paced run comes from (`parvis run`, `parvis rtm simulate`,
// the pipeline module's PacedLoop): a constant, a time -> target schedule
// file (`--target-schedule`), or the scene itself (`--target-from-depth`: the nearer the nearest
// object, the higher the rate). Rules and file format: docs/run.md.
//
//   auto schedule = parvis::rtm::ReadTargetSchedule("targets.txt");   // Result<TargetSchedule>
//   double fps = parvis::rtm::TargetAt(*schedule, /*time_s=*/12.5);
//   parvis::rtm::DepthTargetRule rule{.max_fps = 20, .min_fps = 5, .ref_disp_px = 59};
//   double near_fps = parvis::rtm::DepthTarget(rule, /*near_disp_px=*/30.0);   // 10.2
//
// Pure functions; thread-safe.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/core/status.h"

namespace parvis::rtm {

struct TargetPoint {
  double time_s = 0;      // from the start of the run
  double target_fps = 0;  // holds from time_s until the next point
};
using TargetSchedule = std::vector<TargetPoint>;

// Ranges of every target (--target-fps, a schedule's values, the depth rule's). A target of
// 1e-300 fps would ask for a 1e300 s frame period,
// which overflows the deadline arithmetic of the pacing loop (seconds -> clock ticks); 1e6 fps
// is far beyond any kernel here. Times up to 1e7 s (115 days) keep every deadline exact in
// nanoseconds of an int64 clock.
inline constexpr double kMinTargetFps = 1e-3;
inline constexpr double kMaxTargetFps = 1e6;
inline constexpr double kMaxScheduleTimeS = 1e7;
inline constexpr size_t kMaxSchedulePoints = 100000;

// Whether a target is in [kMinTargetFps, kMaxTargetFps]; false for NaN.
PARVIS_API bool InTargetFpsRange(double fps);
PARVIS_API std::string TargetFpsRangeText();  // "[0.001, 1e+06] fps"
// InvalidArgument unless the schedule is a valid parse result: non-empty, the first time 0,
// times strictly increasing within [0, kMaxScheduleTimeS], every target in range (`what`
// names it in the message: "--target-schedule", "RunScenario").
PARVIS_API Status CheckTargetSchedule(const TargetSchedule& schedule, const std::string& what);

// One point per line: "TIME_S FPS" (whitespace or a comma between), '#' starts a comment,
// blank lines are skipped. The first time must be 0, times strictly increasing and in
// [0, kMaxScheduleTimeS], targets in [kMinTargetFps, kMaxTargetFps]; NaN, inf and
// overflowing numbers are "not a finite number"; at most kMaxSchedulePoints points. `source`
// names the file in messages ("f.txt:3: ..."), values are echoed quoted and cut at 64 bytes.
// InvalidArgument on any broken rule (naming the line), or when there is no point at all.
PARVIS_API Result<TargetSchedule> ParseTargetSchedule(std::string_view text,
                                                     const std::string& source);
// Reads (ReadFileBounded, kMaxTextFileBytes: NotFound for a missing file, InvalidArgument for a
// folder, a FIFO or a file over 64 MiB) and parses a file; messages start with
// "--target-schedule ".
PARVIS_API Result<TargetSchedule> ReadTargetSchedule(const std::string& path);

// The target at `time_s`: the last point with time <= time_s (the first point before time 0).
// The schedule must be non-empty (a valid parse result).
PARVIS_API double TargetAt(const TargetSchedule& schedule, double time_s);

// Content-driven target. A camera approaching an object at speed v sees it at depth
// Z = f B / d (focal f px, baseline B, disparity d); to get k frames before reaching it needs
// k v / Z = k v d / (f B) frames per second: the rate is proportional to the disparity. So:
//   target = clamp(max_fps * near_disp_px / ref_disp_px, min_fps, max_fps)
// where near_disp_px is the `percentile` of the last frame's disparities (robust to a few
// wrong matches) and ref_disp_px the disparity that deserves max_fps (default: the largest
// disparity searched, D - 1). No disparity yet (first frame): max_fps.
struct DepthTargetRule {
  double max_fps = 0;        // > 0, finite
  double min_fps = 0;        // (0, max_fps]
  double ref_disp_px = 0;    // > 0, finite
  double percentile = 95;    // [0, 100]
};
// InvalidArgument naming the option (--target-fps, --depth-min-fps, --depth-ref-disp,
// --depth-percentile) whose rule is broken.
PARVIS_API Status CheckDepthTargetRule(const DepthTargetRule& rule);
// The rule above; the rule must have passed CheckDepthTargetRule. A non-finite or negative
// near_disp_px counts as 0 (far).
PARVIS_API double DepthTarget(const DepthTargetRule& rule, std::optional<double> near_disp_px);

}  // namespace parvis::rtm
