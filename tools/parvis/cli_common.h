// Shared pieces of the parvis CLI: exit codes, error printing, executor creation, and the small
// helpers several commands use (median of timings, grey image input, Oxford-style image names).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis::cli {

// JSON printed by the CLI keeps keys in the order they were added.
using Json = nlohmann::ordered_json;

// Exit codes of every subcommand.
inline constexpr int kExitOk = 0;
inline constexpr int kExitRuntime = 1;   // the work itself failed (I/O error, internal error)
inline constexpr int kExitBadInput = 2;  // bad usage, bad argument, missing or corrupt input

// 2 for problems with what the user gave (arguments, files), 1 for everything else.
int ExitCodeFor(const Status& status);

// Prints "parvis: <message>" to stderr and returns ExitCodeFor(status).
int Fail(const Status& status);

// Builds the executor for --threads T (0 = all CPUs of this process, n = exactly n).
Result<std::unique_ptr<Executor>> MakeExecutor(int threads);

// Prints JSON (2-space indent) to stdout.
void PrintJson(const Json& j);

// --repeat R of the commands that time their kernel: 1 <= R <= kMaxRepeat, InvalidArgument
// naming it otherwise. The cap keeps the timings' storage and the run count far from overflow
// (a million runs of the fastest kernel already take minutes).
inline constexpr int kMaxRepeat = 1000000;
Status CheckRepeat(int repeat);
// Adds that --repeat option (default 1); `what` names one timed run ("frames", "estimates").
void AddRepeatOption(CLI::App* cmd, int& repeat, const std::string& what);

// Calls run(false) once when repeat > 1 (an untimed warm-up: it sizes the workspaces and faults
// their pages in), then run(true) `repeat` times; returns the wall-clock ms of the timed calls
// (exactly `repeat` of them), or the first error; CheckRepeat's error for a bad count.
Result<std::vector<double>> TimedRuns(int repeat, const std::function<Status(bool timed)>& run);

// An output file named by `option` (--trace, --plot, -o, ...) must go into an existing folder and
// not be a folder itself; checked before any work so that a typo costs nothing and leaves no
// file behind. InvalidArgument for an empty path, a folder, or a path under a regular file
// ("a.txt/x.png"); NotFound for a missing folder. Both are bad input (exit 2).
Status CheckOutputFile(const std::string& option, const std::string& path);
// An output folder (--out): the first existing folder at or above it must be a folder
// (InvalidArgument otherwise); missing levels are created later by the command.
Status CheckOutputFolder(const std::string& option, const std::string& path);

// Median of the values (mean of the two middle ones for an even count); 0 when empty.
double Median(std::vector<double> values);

// Reads an 8-bit grey image, converting 8-bit RGB with RgbToGrey; other formats are
// InvalidArgument naming the file, its bit depth and channels.
Result<Image<uint8_t>> ReadGreyImage(const std::string& path);

// dir/img<n> with the first of the extensions .png, .ppm, .pgm, .jpg that exists ("" if none).
std::string FindImage(const std::filesystem::path& dir, int n);

// CLI11 check for an unsigned option (a seed): digits only. CLI11 itself would wrap "-1" into
// 2^64 - 1 for a uint64_t.
CLI::Validator UnsignedInteger();

// A subcommand: its CLI11 node and the function to run once parsing succeeded.
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

}  // namespace parvis::cli
