// parvis calibrate (DIR | --input V [--stereo-layout L] | --input-left A --input-right B
//                   [--capture-every-s S] [--pairs N] [--save-pairs DIR])
//                  --board COLSxROWS --square-m S [-o stereo.yaml] [--json]
// Stereo calibration from chessboard image pairs with OpenCV's calib3d (built only when CMake
// finds it; the library stays OpenCV-free): from a folder of pairs, or captured from a video
// input (a camera, a file) every S seconds of stream time or on each Enter on stdin.
// Contract: docs/calibration.md#parvis-calibrate.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include <poll.h>
#include <unistd.h>

#include "commands.h"
#include "parvis/core/file_write.h"
#include "parvis/core/message_text.h"
#include "parvis/io/image_io.h"
#include "run/video_input.h"

namespace parvis::cli {
namespace {

namespace fs = std::filesystem;

struct CalibrateArgs {
  std::string dir;
  VideoInputArgs video;         // --input / --input-left + --input-right / --stereo-layout
  double capture_every_s = 0;   // video: take a pair every S s of stream time; 0 = on Enter
  int pairs = 15;               // video: stop once the board was found in this many pairs
  std::string save_pairs;       // video: write the pairs used as DIR/left|right/pairNNN.png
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

// The boards found so far: corners per view of every pair where both views showed it.
struct Views {
  std::vector<std::vector<cv::Point2f>> corners[2];
  cv::Size size;
  size_t used = 0;   // pairs with the board in both views
  size_t total = 0;  // pairs looked at
};

// Looks for the board in both grey views of one pair (`name` for messages); a pair where it is
// in both is added to `v`. Sets *found accordingly.
Status AddPair(const cv::Mat (&grey)[2], const std::string& name, cv::Size pattern, Views& v,
               bool* found) {
  ++v.total;
  *found = false;
  std::vector<cv::Point2f> corners[2];
  for (int k = 0; k < 2; ++k) {
    if (v.size.area() == 0) v.size = grey[k].size();
    if (grey[k].size() != v.size) {
      return InvalidArgumentError(name + " is " + SizeText(grey[k].cols, grey[k].rows) +
                                  " but the first image is " +
                                  SizeText(v.size.width, v.size.height));
    }
    if (!cv::findChessboardCorners(grey[k], pattern, corners[k],
                                   cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
      return Status::Ok();
    }
    cv::cornerSubPix(grey[k], corners[k], cv::Size(11, 11), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01));
  }
  v.corners[0].push_back(std::move(corners[0]));
  v.corners[1].push_back(std::move(corners[1]));
  ++v.used;
  *found = true;
  return Status::Ok();
}

// A plane as an OpenCV grey image (a view of the plane's memory when it is grey).
cv::Mat GreyMat(const PlaneView& p) {
  if (p.format == PixelFormat::kGrey8) {
    return cv::Mat(p.height(), p.width(), CV_8U, const_cast<uint8_t*>(p.grey.Row(0)),
                   static_cast<size_t>(p.grey.stride_bytes()));
  }
  const cv::Mat rgb(p.height(), p.width(), CV_8UC3, const_cast<Rgb8*>(p.rgb.Row(0)),
                    static_cast<size_t>(p.rgb.stride_bytes()));
  cv::Mat grey;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  return grey;
}

Status CollectFromFolder(const std::string& dir, cv::Size pattern, Views& v) {
  auto names = PairNames(dir);
  if (!names.ok()) return names.status();
  for (const std::string& name : *names) {
    cv::Mat grey[2];
    for (int k = 0; k < 2; ++k) {
      const std::string path = (fs::path(dir) / (k ? "right" : "left") / name).string();
      auto img = ReadRgb8(path);
      if (!img.ok()) return img.status();
      grey[k] = GreyMat(PlaneView::Rgb(img->cview())).clone();
    }
    bool found = false;
    PARVIS_RETURN_IF_ERROR(
        AddPair(grey, (fs::path(dir) / "left" / name).string(), pattern, v, &found));
  }
  return Status::Ok();
}

// Enter presses waiting on stdin (a terminal, a pipe or a file), without blocking; *eof when
// stdin has ended.
int PendingEnters(bool* eof) {
  int enters = 0;
  for (;;) {
    pollfd p{STDIN_FILENO, POLLIN, 0};
    if (::poll(&p, 1, 0) <= 0 || !(p.revents & (POLLIN | POLLHUP))) return enters;
    char buf[256];
    const ssize_t n = ::read(STDIN_FILENO, buf, sizeof(buf));
    if (n <= 0) {
      *eof = true;
      return enters;
    }
    enters += static_cast<int>(std::count(buf, buf + n, '\n'));
  }
}

// Pairs from the video input: one every capture_every_s of stream time, or one per Enter on
// stdin, until `pairs` showed the board, the input ends, or (Enter mode) stdin ends.
Status CollectFromVideo(const CalibrateArgs& a, cv::Size pattern, Views& v) {
  VideoInputInfo info;
  auto src = OpenVideoInput(a.video, &info);
  if (!src.ok()) return src.status();
  if (!info.stereo) {
    return InvalidArgumentError("--input " + a.video.input +
                                ": calibrate needs a stereo input "
                                "(--stereo-layout, or --input-left and --input-right)");
  }
  if (!a.save_pairs.empty()) {
    std::error_code ec;
    for (const char* side : {"left", "right"})
      fs::create_directories(fs::path(a.save_pairs) / side, ec);
    if (ec) return IoError("--save-pairs " + a.save_pairs + ": " + ec.message());
  }
  const bool on_enter = a.capture_every_s == 0;
  if (on_enter) std::fprintf(stderr, "calibrate: press Enter to take a pair (end with Ctrl-D)\n");
  int64_t next_take_ns = 0;
  int requests = 0;
  bool stdin_ended = false;
  for (;;) {
    auto f = (*src)->Next();
    if (!f.ok()) return f.status();
    if (!*f) break;
    const FrameView& view = (*f)->view;
    bool take = false;
    if (on_enter) {
      requests += PendingEnters(&stdin_ended);
      take = requests > 0;
      if (take) --requests;
    } else {
      const int64_t t_ns = (*f)->pts_ns.value_or(view.capture_ns);
      take = t_ns >= next_take_ns;
      if (take) next_take_ns = t_ns + static_cast<int64_t>(a.capture_every_s * 1e9);
    }
    if (take) {
      const cv::Mat grey[2] = {GreyMat(view.left).clone(), GreyMat(view.right).clone()};
      bool found = false;
      const std::string name = "frame " + std::to_string(view.index);
      PARVIS_RETURN_IF_ERROR(AddPair(grey, name, pattern, v, &found));
      std::fprintf(stderr, "calibrate: %s: board %s (%zu of %d pairs)\n", name.c_str(),
                   found ? "found" : "not found in both views", v.used, a.pairs);
      if (found && !a.save_pairs.empty()) {
        char file[32];
        std::snprintf(file, sizeof(file), "pair%03zu.png", v.used - 1);
        for (int k = 0; k < 2; ++k) {
          const cv::Mat& g = grey[k];
          ImageView<const uint8_t> gv(g.ptr<uint8_t>(), g.cols, g.rows,
                                      static_cast<ptrdiff_t>(g.step));
          PARVIS_RETURN_IF_ERROR(
              WritePng((fs::path(a.save_pairs) / (k ? "right" : "left") / file).string(), gv));
        }
      }
      if (v.used >= static_cast<size_t>(a.pairs)) break;
    }
    if (on_enter && stdin_ended && requests == 0) break;
  }
  (*src)->Stop();
  return Status::Ok();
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
  const bool from_video = !a.video.input.empty() || !a.video.input_left.empty();
  if (from_video == !a.dir.empty()) {
    return Fail(InvalidArgumentError(
        "give the pairs once: DIR (left/ and right/ folders) or a video input (--input, or "
        "--input-left and --input-right)"));
  }
  if (!(std::isfinite(a.capture_every_s) && a.capture_every_s >= 0)) {
    return Fail(InvalidArgumentError("--capture-every-s must be finite and >= 0, got " +
                                     NumText(a.capture_every_s)));
  }
  if (a.pairs < 3 || a.pairs > 1000) {
    return Fail(
        InvalidArgumentError("--pairs must be in [3, 1000], got " + std::to_string(a.pairs)));
  }
  const cv::Size pattern(cols, rows);
  Views views;
  const Status collected =
      from_video ? CollectFromVideo(a, pattern, views) : CollectFromFolder(a.dir, pattern, views);
  if (!collected.ok()) return Fail(collected);
  const std::string source = from_video ? "the video input" : a.dir;
  std::vector<cv::Point3f> board;
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i)
      board.emplace_back(static_cast<float>(i * a.square_m), static_cast<float>(j * a.square_m),
                         0.f);
  const std::vector<std::vector<cv::Point3f>> object(views.used, board);
  std::vector<std::vector<cv::Point2f>>* corners = views.corners;
  const cv::Size size = views.size;
  constexpr size_t kMinPairs = 3;
  if (views.used < kMinPairs) {
    return Fail(InvalidArgumentError(source + ": the " + a.board + " board was found in both "
                                     "views of " + std::to_string(views.used) + " of " +
                                     std::to_string(views.total) + " pairs; need at least " +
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
  fs << "rms_reprojection_error_px" << rms << "pairs_used" << static_cast<int>(views.used);
  if (Status st = WriteFileAtomic(a.out, fs.releaseAndGetString()); !st.ok()) return Fail(st);
  const double baseline_m = cv::norm(T);
  if (a.json) {
    PrintJson({{"pairs_total", views.total}, {"pairs_used", views.used},
               {"image_width", size.width}, {"image_height", size.height},
               {"rms_px", rms}, {"fx1", K[0].at<double>(0, 0)}, {"fy1", K[0].at<double>(1, 1)},
               {"fx2", K[1].at<double>(0, 0)}, {"fy2", K[1].at<double>(1, 1)},
               {"baseline_m", baseline_m}, {"output", a.out}});
  } else {
    std::printf("calibrate: %zu of %zu pairs used, RMS reprojection error %.3f px, fx %.2f / %.2f "
                "px, baseline %.4f m; wrote %s\n",
                views.used, views.total, rms, K[0].at<double>(0, 0), K[1].at<double>(0, 0),
                baseline_m, a.out.c_str());
  }
  return kExitOk;
}

}  // namespace

void AddCalibrateCommand(CLI::App& app, std::vector<Command>& commands) {
  auto a = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Stereo calibration from chessboard pairs in DIR/left/ and DIR/right/ (same file names) or "
      "captured from a video input, with OpenCV; writes the OpenCV YAML file --calib reads "
      "(docs/calibration.md)");
  cmd->add_option("DIR", a->dir, "Folder with left/ and right/ image folders (or a video input)");
  cmd->add_option("--input", a->video.input,
                  "Video input to capture pairs from: a file, v4l2:///dev/videoN, rtsp://..., "
                  "gst:DESCRIPTION (docs/video.md), split with --stereo-layout");
  cmd->add_option("--input-left", a->video.input_left, "Left video input (with --input-right)");
  cmd->add_option("--input-right", a->video.input_right, "Right video input");
  cmd->add_option("--stereo-layout", a->video.stereo_layout,
                  "side-by-side or top-bottom: both views in one --input frame");
  cmd->add_option("--capture-every-s", a->capture_every_s,
                  "Video: take a pair every S seconds of stream time (0: on each Enter on stdin)")
      ->default_val(0);
  cmd->add_option("--pairs", a->pairs,
                  "Video: stop once the board was found in N pairs, N in [3, 1000]")
      ->default_val(15);
  cmd->add_option("--save-pairs", a->save_pairs,
                  "Video: also write the pairs used as DIR/left/ and DIR/right/ PNGs (grey)");
  cmd->add_option("--board", a->board, "Inner corners of the chessboard, COLSxROWS (e.g. 9x6)")
      ->required();
  cmd->add_option("--square-m", a->square_m, "Side of one square in metres (> 0)")->required();
  cmd->add_option("-o,--out", a->out, "Calibration file to write (default stereo.yaml)");
  cmd->add_flag("--json", a->json, "Print JSON instead of a one-line summary");
  commands.push_back({cmd, [a] { return RunCalibrate(*a); }});
}

}  // namespace parvis::cli
