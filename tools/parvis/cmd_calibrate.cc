// parvis calibrate DIR --board COLSxROWS --square-m S [-o stereo.yaml] [--json]
// Stereo calibration from chessboard image pairs with OpenCV's calib3d (built only when CMake
// finds it; the library stays OpenCV-free). Contract: docs/calibration.md#parvis-calibrate.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "commands.h"
#include "parvis/core/file_write.h"
#include "parvis/core/message_text.h"
#include "parvis/io/image_io.h"

namespace parvis::cli {
namespace {

namespace fs = std::filesystem;

struct CalibrateArgs {
  std::string dir;
  std::string board;
  double square_m = 0;
  std::string out = "stereo.yaml";
  bool json = false;
};

// Pairs: DIR/left/NAME and DIR/right/NAME, by equal file names, sorted.
Result<std::vector<std::string>> PairNames(const std::string& dir) {
  for (const char* side : {"left", "right"}) {
    std::error_code ec;
    if (!fs::is_directory(fs::path(dir) / side, ec)) {
      return NotFoundError(dir + ": needs the folders left/ and right/ (one image per pair in "
                           "each, same file names)");
    }
  }
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(dir) / "left", ec)) {
    if (!e.is_regular_file()) continue;
    const std::string name = e.path().filename().string();
    if (fs::is_regular_file(fs::path(dir) / "right" / name)) names.push_back(name);
  }
  if (ec) return IoError(dir + "/left: " + ec.message());
  std::sort(names.begin(), names.end());
  return names;
}

int RunCalibrate(const CalibrateArgs& a) {
  int cols = 0, rows = 0;
  char x = 0, tail = 0;
  if (std::sscanf(a.board.c_str(), "%d%c%d%c", &cols, &x, &rows, &tail) != 3 || x != 'x' ||
      cols < 2 || rows < 2 || cols > 100 || rows > 100) {
    return Fail(InvalidArgumentError("--board must be COLSxROWS inner corners, each in [2, 100], "
                                     "got " + QuoteForMessage(a.board)));
  }
  if (!(std::isfinite(a.square_m) && a.square_m > 0)) {
    return Fail(InvalidArgumentError("--square-m must be finite and > 0, got " +
                                     NumText(a.square_m)));
  }
  if (Status st = CheckOutputFile("-o", a.out); !st.ok()) return Fail(st);
  auto names = PairNames(a.dir);
  if (!names.ok()) return Fail(names.status());

  const cv::Size pattern(cols, rows);
  std::vector<cv::Point3f> board;
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i)
      board.emplace_back(static_cast<float>(i * a.square_m), static_cast<float>(j * a.square_m), 0.f);
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> corners[2];
  cv::Size size;
  std::vector<std::string> used;
  for (const std::string& name : *names) {
    std::vector<cv::Point2f> found[2];
    bool ok = true;
    for (int k = 0; k < 2 && ok; ++k) {
      const std::string path = (fs::path(a.dir) / (k ? "right" : "left") / name).string();
      auto img = ReadRgb8(path);
      if (!img.ok()) return Fail(img.status());
      cv::Mat rgb(img->height(), img->width(), CV_8UC3, img->Row(0),
                  static_cast<size_t>(img->stride_bytes()));
      cv::Mat grey;
      cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
      if (size.area() == 0) size = grey.size();
      if (grey.size() != size) {
        return Fail(InvalidArgumentError(path + " is " + SizeText(grey.cols, grey.rows) +
                                         " but the first image is " +
                                         SizeText(size.width, size.height)));
      }
      ok = cv::findChessboardCorners(grey, pattern, found[k],
                                     cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
      if (ok) {
        cv::cornerSubPix(grey, found[k], cv::Size(11, 11), cv::Size(-1, -1),
                         cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01));
      }
    }
    if (!ok) continue;
    object.push_back(board);
    corners[0].push_back(found[0]);
    corners[1].push_back(found[1]);
    used.push_back(name);
  }
  constexpr size_t kMinPairs = 3;
  if (used.size() < kMinPairs) {
    return Fail(InvalidArgumentError(a.dir + ": the " + a.board + " board was found in both views "
                                     "of " + std::to_string(used.size()) + " of " +
                                     std::to_string(names->size()) + " pairs; need at least " +
                                     std::to_string(kMinPairs)));
  }
  // Each camera alone first (k3 fixed at 0: ordinary lenses, and few views), then the pair.
  cv::Mat K[2], D[2];
  const int flags = cv::CALIB_FIX_K3;
  for (int k = 0; k < 2; ++k) {
    std::vector<cv::Mat> rv, tv;
    cv::calibrateCamera(object, corners[k], size, K[k], D[k], rv, tv, flags);
  }
  cv::Mat R, T, E, F;
  const double rms = cv::stereoCalibrate(
      object, corners[0], corners[1], K[0], D[0], K[1], D[1], size, R, T, E, F,
      cv::CALIB_USE_INTRINSIC_GUESS | flags,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-6));
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(K[0], D[0], K[1], D[1], size, R, T, R1, R2, P1, P2, Q);
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "image_width" << size.width << "image_height" << size.height;
  fs << "K1" << K[0] << "D1" << D[0] << "K2" << K[1] << "D2" << D[1] << "R" << R << "T" << T;
  fs << "R1" << R1 << "R2" << R2 << "P1" << P1 << "P2" << P2 << "Q" << Q;
  fs << "rms_reprojection_error_px" << rms << "pairs_used" << static_cast<int>(used.size());
  if (Status st = WriteFileAtomic(a.out, fs.releaseAndGetString()); !st.ok()) return Fail(st);
  const double baseline_m = cv::norm(T);
  if (a.json) {
    PrintJson({{"pairs_total", names->size()}, {"pairs_used", used.size()},
               {"image_width", size.width}, {"image_height", size.height},
               {"rms_px", rms}, {"fx1", K[0].at<double>(0, 0)}, {"fy1", K[0].at<double>(1, 1)},
               {"fx2", K[1].at<double>(0, 0)}, {"fy2", K[1].at<double>(1, 1)},
               {"baseline_m", baseline_m}, {"output", a.out}});
  } else {
    std::printf("calibrate: %zu of %zu pairs used, RMS reprojection error %.3f px, fx %.2f / %.2f "
                "px, baseline %.4f m; wrote %s\n",
                used.size(), names->size(), rms, K[0].at<double>(0, 0), K[1].at<double>(0, 0),
                baseline_m, a.out.c_str());
  }
  return kExitOk;
}

}  // namespace

void AddCalibrateCommand(CLI::App& app, std::vector<Command>& commands) {
  auto a = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Stereo calibration from chessboard pairs in DIR/left/ and DIR/right/ (same file names), "
      "with OpenCV; writes the OpenCV YAML file --calib reads (docs/calibration.md)");
  cmd->add_option("DIR", a->dir, "Folder with left/ and right/ image folders")->required();
  cmd->add_option("--board", a->board, "Inner corners of the chessboard, COLSxROWS (e.g. 9x6)")
      ->required();
  cmd->add_option("--square-m", a->square_m, "Side of one square in metres (> 0)")->required();
  cmd->add_option("-o,--out", a->out, "Calibration file to write (default stereo.yaml)");
  cmd->add_flag("--json", a->json, "Print JSON instead of a one-line summary");
  commands.push_back({cmd, [a] { return RunCalibrate(*a); }});
}

}  // namespace parvis::cli
