#include "cli_common.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <system_error>
#include <utility>
#include <variant>

#include "parvis/core/convert.h"
#include "parvis/io/image_io.h"

namespace parvis::cli {

namespace fs = std::filesystem;

CLI::Validator UnsignedInteger() {
  return CLI::Validator(
      [](std::string& value) -> std::string {
        const bool digits = !value.empty() && value.size() <= 20 &&
                            std::all_of(value.begin(), value.end(),
                                        [](char c) { return c >= '0' && c <= '9'; });
        if (digits && (value.size() < 20 || value <= "18446744073709551615")) return "";
        return "must be an integer in [0, 2^64), got " + value;
      },
      "UINT");
}

void AddRepeatOption(CLI::App* cmd, int& repeat, const std::string& what) {
  cmd->add_option("--repeat", repeat,
                  "Run R timed " + what + " (after one untimed warm-up when R > 1); median_ms is "
                  "their median")
      ->default_val(1);
}

Status CheckRepeat(int repeat) {
  if (repeat < 1 || repeat > kMaxRepeat) {
    return InvalidArgumentError("--repeat must be in [1, " + std::to_string(kMaxRepeat) +
                                "], got " + std::to_string(repeat));
  }
  return Status::Ok();
}

Result<std::vector<double>> TimedRuns(int repeat, const std::function<Status(bool timed)>& run) {
  // Checked here too, not only by the option: a count that does not hold would time nothing.
  PARVIS_RETURN_IF_ERROR(CheckRepeat(repeat));
  if (repeat > 1) PARVIS_RETURN_IF_ERROR(run(false));  // warm-up: not timed
  std::vector<double> ms;
  ms.reserve(static_cast<size_t>(repeat));
  for (int i = 0; i < repeat; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    PARVIS_RETURN_IF_ERROR(run(true));
    const auto t1 = std::chrono::steady_clock::now();
    ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  return ms;
}

namespace {

// The first existing path at or above `path` when it is not a folder ("a.txt" for
// "a.txt/sub/x"); empty when it is a folder or nothing exists.
fs::path FirstExistingNonFolder(const fs::path& path) {
  std::error_code ec;
  for (fs::path p = path; !p.empty(); p = p.parent_path()) {
    const fs::file_status st = fs::status(p, ec);
    if (st.type() != fs::file_type::not_found) return fs::is_directory(st) ? fs::path() : p;
    if (p == p.parent_path()) break;
  }
  return {};
}

}  // namespace

Status CheckOutputFolder(const std::string& option, const std::string& path) {
  if (path.empty()) return InvalidArgumentError(option + ": the output folder is empty");
  if (const fs::path bad = FirstExistingNonFolder(path); !bad.empty()) {
    return InvalidArgumentError(option + " " + path + ": " + bad.string() +
                                " exists and is not a folder");
  }
  return Status::Ok();
}

Status CheckOutputFile(const std::string& option, const std::string& path) {
  if (path.empty()) return InvalidArgumentError(option + ": the output path is empty");
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    return InvalidArgumentError(option + " " + path + ": is a folder, expected a file name");
  }
  fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) dir = ".";
  if (!fs::is_directory(dir, ec)) {
    if (const fs::path bad = FirstExistingNonFolder(dir); !bad.empty()) {
      return InvalidArgumentError(option + " " + path + ": " + bad.string() +
                                  " exists and is not a folder");
    }
    return NotFoundError(option + " " + path + ": folder " + dir.string() + " does not exist");
  }
  return Status::Ok();
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

Result<Image<uint8_t>> ReadGreyImage(const std::string& path) {
  auto any = ReadImage(path);
  if (!any.ok()) return any.status();
  if (auto* g = std::get_if<Image<uint8_t>>(&any->image)) return std::move(*g);
  if (auto* rgb = std::get_if<Image<Rgb8>>(&any->image)) {
    auto grey = Image<uint8_t>::Create(rgb->width(), rgb->height());
    if (!grey.ok()) return grey.status();
    PARVIS_RETURN_IF_ERROR(RgbToGrey(rgb->cview(), grey->view()));
    return grey;
  }
  return InvalidArgumentError(path + ": expected an 8-bit grey or RGB image, got " +
                              std::to_string(any->bit_depth()) + "-bit with " +
                              std::to_string(any->channels()) + " channel(s)");
}

std::string FindImage(const std::filesystem::path& dir, int n) {
  for (const char* ext : {".png", ".ppm", ".pgm", ".jpg"}) {
    const std::filesystem::path p = dir / ("img" + std::to_string(n) + ext);
    std::error_code ec;
    if (std::filesystem::is_regular_file(p, ec)) return p.string();
  }
  return "";
}

int ExitCodeFor(const Status& status) {
  switch (status.code()) {
    case StatusCode::kOk: return kExitOk;
    case StatusCode::kInvalidArgument:
    case StatusCode::kNotFound:
    case StatusCode::kDataLoss: return kExitBadInput;
    default: return kExitRuntime;
  }
}

int Fail(const Status& status) {
  std::cerr << "parvis: " << status.message() << "\n";
  return ExitCodeFor(status);
}

Result<std::unique_ptr<Executor>> MakeExecutor(int threads) {
  if (threads < 0) {
    return InvalidArgumentError("--threads must be >= 0 (0 = all CPUs), got " +
                                std::to_string(threads));
  }
  return Executor::Create({.num_workers = threads});
}

void PrintJson(const Json& j) { std::cout << j.dump(2) << std::endl; }

}  // namespace parvis::cli
