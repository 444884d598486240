// Registration of the parvis subcommands (one function per command family).
#pragma once

#include <vector>

#include "cli_common.h"
#include "kernel_targets.h"

namespace parvis::cli {

void AddEvalCommands(CLI::App& app, std::vector<Command>& commands);
void AddInfoCommand(CLI::App& app, std::vector<Command>& commands);
void AddStereoCommand(CLI::App& app, std::vector<Command>& commands);
// `parvis rtm ...`: the run-time manager (cmd_rtm.cc) and its `platform` subcommand
// (cmd_rtm_platform.cc).
void AddRtmCommands(CLI::App& app, std::vector<Command>& commands);
void AddRtmPlatformCommand(CLI::App& rtm, std::vector<Command>& commands);
// `parvis rtm evaluate` (cmd_rtm_evaluate.cc).
void AddRtmEvaluateCommand(CLI::App& rtm, std::vector<Command>& commands);
// `parvis run` (cmd_run.cc) and `parvis demo` (cmd_demo.cc): the real-time pipeline.
void AddRunCommand(CLI::App& app, std::vector<Command>& commands);
void AddDemoCommand(CLI::App& app, std::vector<Command>& commands);
// `parvis harris` and `parvis eval harris` (cmd_harris.cc).
void AddHarrisCommand(CLI::App& app, std::vector<Command>& commands);
void AddEvalHarrisCommand(CLI::App& eval, std::vector<Command>& commands);
// `parvis homography` and `parvis eval homography` (cmd_homography.cc).
void AddHomographyCommand(CLI::App& app, std::vector<Command>& commands);
void AddEvalHomographyCommand(CLI::App& eval, std::vector<Command>& commands);
// `parvis detect` and `parvis eval detect` (cmd_detect.cc).
void AddDetectCommand(CLI::App& app, std::vector<Command>& commands);
void AddEvalDetectCommand(CLI::App& eval, std::vector<Command>& commands);
// `parvis bench` (cmd_bench.cc): the seed papers' performance tables on this machine.
void AddBenchCommand(CLI::App& app, std::vector<Command>& commands);
#ifdef PARVIS_HAVE_CALIBRATE
// `parvis calibrate` (cmd_calibrate.cc): only when OpenCV's calib3d was found.
void AddCalibrateCommand(CLI::App& app, std::vector<Command>& commands);
#endif

}  // namespace parvis::cli
