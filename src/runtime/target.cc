#include "parvis/runtime/target.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <vector>

#include "parvis/core/file_read.h"
#include "parvis/core/message_text.h"
#include "text_util.h"

namespace parvis::rtm {
namespace {

}  // namespace

bool InTargetFpsRange(double fps) { return fps >= kMinTargetFps && fps <= kMaxTargetFps; }

std::string TargetFpsRangeText() {
  std::ostringstream s;
  s << '[' << kMinTargetFps << ", " << kMaxTargetFps << "] fps";
  return s.str();
}

Status CheckTargetSchedule(const TargetSchedule& schedule, const std::string& what) {
  if (schedule.empty()) return InvalidArgumentError(what + ": the target schedule is empty");
  if (schedule.size() > kMaxSchedulePoints) {
    return InvalidArgumentError(what + ": more than " + std::to_string(kMaxSchedulePoints) +
                                " points in the target schedule");
  }
  for (size_t i = 0; i < schedule.size(); ++i) {
    const TargetPoint& p = schedule[i];
    const std::string at = what + ": point " + std::to_string(i) + ": ";
    if (!InTargetFpsRange(p.target_fps)) {
      return InvalidArgumentError(at + "every target must be in " + TargetFpsRangeText() +
                                  ", got " + NumText(p.target_fps));
    }
    if (i == 0 && p.time_s != 0) {
      return InvalidArgumentError(at + "the first time must be 0, got " + NumText(p.time_s));
    }
    if (!(p.time_s >= 0 && p.time_s <= kMaxScheduleTimeS)) {
      return InvalidArgumentError(at + "the time must be in [0, " + NumText(kMaxScheduleTimeS) +
                                  "] s, got " + NumText(p.time_s));
    }
    if (i > 0 && !(p.time_s > schedule[i - 1].time_s)) {
      return InvalidArgumentError(at + "times must increase strictly, got " + NumText(p.time_s) +
                                  " after " + NumText(schedule[i - 1].time_s));
    }
  }
  return Status::Ok();
}

Result<TargetSchedule> ParseTargetSchedule(std::string_view text, const std::string& source) {
  TargetSchedule out;
  size_t pos = 0;
  for (int64_t line_no = 1; pos < text.size(); ++line_no) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    std::string line(text.substr(pos, eol - pos));
    pos = eol + 1;
    if (const size_t hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::replace(line.begin(), line.end(), ',', ' ');
    std::vector<std::string> fields;
    {
      std::istringstream words(line);
      for (std::string w; fields.size() < 3 && words >> w;) fields.push_back(std::move(w));
    }
    if (fields.empty()) continue;  // blank or comment only
    const std::string where = source + ":" + std::to_string(line_no) + ": ";
    if (fields.size() != 2) {
      return InvalidArgumentError(where + "expected \"TIME_S FPS\", got " + QuoteForMessage(line));
    }
    double v[2] = {0, 0};
    static constexpr const char* kWhat[] = {"time", "target"};
    for (int i = 0; i < 2; ++i) {
      const std::string& f = fields[i];
      char* end = nullptr;
      errno = 0;
      v[i] = std::strtod(f.c_str(), &end);
      if (end == f.c_str() || *end != '\0') {
        return InvalidArgumentError(where + "expected two numbers \"TIME_S FPS\", the " + kWhat[i] +
                                    " " + QuoteForMessage(f) + " is not a number");
      }
      if (!std::isfinite(v[i])) {
        return InvalidArgumentError(where + "the " + kWhat[i] + " " + QuoteForMessage(f) +
                                    " is not a finite number");
      }
    }
    const double t = v[0], fps = v[1];
    if (!(t >= 0 && t <= kMaxScheduleTimeS)) {
      return InvalidArgumentError(where + "the time must be in [0, " + NumText(kMaxScheduleTimeS) +
                                  "] s, got " + QuoteForMessage(fields[0]));
    }
    if (!(fps >= kMinTargetFps && fps <= kMaxTargetFps)) {
      return InvalidArgumentError(where + "the target must be in [" + NumText(kMinTargetFps) +
                                  ", " + NumText(kMaxTargetFps) + "] fps, got " +
                                  QuoteForMessage(fields[1]));
    }
    if (out.empty() && t != 0) {
      return InvalidArgumentError(where + "the first time must be 0, got " + NumText(t));
    }
    if (!out.empty() && t <= out.back().time_s) {
      return InvalidArgumentError(where + "times must increase strictly, got " + NumText(t) +
                                  " after " + NumText(out.back().time_s));
    }
    if (out.size() >= kMaxSchedulePoints) {
      return InvalidArgumentError(where + "more than " + std::to_string(kMaxSchedulePoints) +
                                  " points in the target schedule");
    }
    out.push_back({t, fps});
  }
  if (out.empty()) {
    return InvalidArgumentError(source + ": no \"TIME_S FPS\" line in the target schedule");
  }
  return out;
}

Result<TargetSchedule> ReadTargetSchedule(const std::string& path) {
  Result<std::string> text = ReadFileBounded(path, kMaxTextFileBytes, "target schedule");
  if (!text.ok()) {
    return Status(text.status().code(), "--target-schedule " + text.status().message());
  }
  return ParseTargetSchedule(*text, path);
}

double TargetAt(const TargetSchedule& schedule, double time_s) {
  // upper_bound: the first point strictly after time_s; the one before it holds.
  auto it = std::upper_bound(schedule.begin(), schedule.end(), time_s,
                             [](double t, const TargetPoint& p) { return t < p.time_s; });
  return it == schedule.begin() ? schedule.front().target_fps : std::prev(it)->target_fps;
}

Status CheckDepthTargetRule(const DepthTargetRule& r) {
  if (!std::isfinite(r.max_fps) || r.max_fps <= 0) {
    return InvalidArgumentError("--target-fps must be finite and > 0, got " + NumText(r.max_fps));
  }
  if (!std::isfinite(r.min_fps) || r.min_fps <= 0 || r.min_fps > r.max_fps) {
    return InvalidArgumentError("--depth-min-fps must be in (0, --target-fps = " +
                                NumText(r.max_fps) + "], got " + NumText(r.min_fps));
  }
  if (!std::isfinite(r.ref_disp_px) || r.ref_disp_px <= 0) {
    return InvalidArgumentError("--depth-ref-disp must be finite and > 0, got " +
                                NumText(r.ref_disp_px));
  }
  if (!std::isfinite(r.percentile) || r.percentile < 0 || r.percentile > 100) {
    return InvalidArgumentError("--depth-percentile must be in [0, 100], got " +
                                NumText(r.percentile));
  }
  return Status::Ok();
}

double DepthTarget(const DepthTargetRule& r, std::optional<double> near_disp_px) {
  if (!near_disp_px) return r.max_fps;
  const double d = std::isfinite(*near_disp_px) ? std::max(*near_disp_px, 0.0) : 0.0;
  return std::clamp(r.max_fps * d / r.ref_disp_px, r.min_fps, r.max_fps);
}

}  // namespace parvis::rtm
