// `parvis run` as a function, so `parvis demo` runs exactly the same path (cmd_run.cc).
//
//   parvis::cli::RunArgs a{.pipeline = "stereo-cvf", .input = "data/middlebury/tsukuba",
//                          .loop = true, .frames = 100};
//   a.target_fps = 10;
//   int rc = parvis::cli::ExecuteRun(a);   // prints the summary (or JSON); 0 / 1 / 2
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "cli_common.h"
#include "parvis/runtime/target.h"

namespace parvis::cli {

struct RunArgs {
  std::string pipeline;
  std::string input;
  std::string input_left, input_right;  // two video sources paired by timestamp
  std::string stereo_layout;            // --input VIDEO holds both views: side-by-side, top-bottom
  bool realtime = false;                // video files at their own rate, newest frame wins
  std::string out_video;                // what Kernel::Render draws, as .mkv/.webm/.mp4 or gst:
  bool out_every_frame = false;         // --out: every frame into DIR/frame-NNNNNN/
  bool loop = false;
  // Frames to run, >= 1; empty = all (a scene without loop: 1; with loop: until SIGINT).
  std::optional<int64_t> frames;
  std::optional<double> target_fps;
  std::string target_schedule_file;
  rtm::TargetSchedule target_schedule;  // in memory (parvis demo); used when no file is given
  bool target_from_depth = false;
  std::optional<double> depth_min_fps, depth_ref_disp, depth_percentile;
  std::optional<double> power_cap_w;
  std::string policy = "rtm";
  int threads = 0;
  std::optional<double> freq_mhz;
  double headroom_percent = 10;
  // The manager's deadline mode (rtm::ManagerOptions::deadline_quantile); empty = mean mode.
  std::optional<double> deadline_quantile;
  std::optional<int> max_disp;
  std::vector<std::string> calib;  // --calib: one OpenCV file or two ROS camera_info files
  std::string trace_csv, plot_png, out_dir;
  std::string sysfs_root = "/sys";
  bool json = false;
  std::string title;  // plot title and summary label; empty = "parvis run PIPELINE"
};

// Runs the stream and writes the outputs; prints the summary (or, with json, the JSON) on
// stdout and messages on stderr. `summary` (optional) receives the JSON either way.
int ExecuteRun(const RunArgs& args, Json* summary = nullptr);

}  // namespace parvis::cli
