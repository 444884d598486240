// HOG pedestrian detection ("Histogram of Oriented Gradient", ../shared/papers/001, Tables 6-7):
// the Dalal-Triggs descriptor with OpenCV's default geometry, a linear SVM over sliding windows
// at every scale of an image pyramid, the standard grouping of overlapping hits, and the
// paper's mapping of scales onto workers (best-fit decreasing height strip packing).
// Contract, parameters, tolerances and figures: docs/hog.md.
//
//   auto model = parvis::DefaultPeopleHogModel();            // the INRIA people SVM (embedded)
//   parvis::HogWorkspace ws;                                  // reused frame after frame
//   std::vector<parvis::HogDetection> people;
//   PARVIS_RETURN_IF_ERROR(parvis::HogDetect(rgb, model, {.scale_step = 1.05}, executor,
//                                            people, ws));
//
// Descriptor of a 64x128 window (OpenCV HOGDescriptor() defaults, Dalal & Triggs CVPR 2005):
//  - gamma: each 8-bit sample v is replaced by sqrt(v) (float).
//  - gradients [-1 0 1] per channel, the image extended by reflection without repeating the
//    border pixel (OpenCV BORDER_REFLECT_101) at the image border (not at the window border);
//    on RGB the channel with the largest dx^2 + dy^2 is used (ties: R, then G, then B).
//  - unsigned orientation theta in [0, 180) degrees, 9 bins centred at 20k + 10 degrees; the
//    magnitude is split linearly between the two nearest bins (8 wraps to 0).
//  - cells 8x8, blocks 16x16 with stride 8 (7 x 15 blocks per window); each pixel votes into
//    the 4 cells of a block with bilinear weights in cell-centre coordinates (zero outside the
//    block) times a Gaussian of sigma 4 centred at (8, 8) of the block.
//  - L2-Hys per block: v / (|v|_2 + 3.6), clipped at 0.2, then v / (|v|_2 + 1e-3).
//  - layout: block (bx, by) at offset 36 (bx * 15 + by), cell (cx, cy) at 9 (cx * 2 + cy),
//    then the bin: the layout of the model file data/models/hog_people_default_64x128.txt.
//  - score = weights . descriptor + bias; a window is a hit when score >= hit_threshold.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis {

inline constexpr int kHogWindowWidth = 64;
inline constexpr int kHogWindowHeight = 128;
inline constexpr int kHogCellPixels = 8;  // cell side = block stride = window stride
inline constexpr int kHogBins = 9;
inline constexpr int kHogBlockValues = 36;  // 2 x 2 cells x 9 bins
inline constexpr int kHogBlocksX = 7, kHogBlocksY = 15;
inline constexpr int kHogDescriptorSize = kHogBlocksX * kHogBlocksY * kHogBlockValues;  // 3780

// A linear SVM over the 3780-value descriptor.
struct HogModel {
  std::vector<float> weights;  // kHogDescriptorSize values, in the descriptor layout above
  float bias = 0;
};

// Parses the model text format: '#' comment lines and blank lines ignored, then exactly
// kHogDescriptorSize + 1 numbers (whitespace separated): the weights then the bias. `what`
// names the source in messages. DataLoss on a token that is not a finite number or on the
// wrong count (the message gives the count found and the count expected).
PARVIS_API Result<HogModel> ParseHogModel(const std::string& text, const std::string& what);
// Reads (ReadFileBounded, kMaxTextFileBytes) and parses a model file: NotFound, InvalidArgument
// (not a regular file, over 64 MiB), IoError, DataLoss (ParseHogModel).
PARVIS_API Result<HogModel> LoadHogModel(const std::string& path);
// The Dalal-Triggs INRIA people detector as shipped with OpenCV (embedded in the library).
PARVIS_API const HogModel& DefaultPeopleHogModel();

// Descriptor of the 64x128 window with top-left corner (x, y) of image (fast path, float).
// Gradients at the window border use the image pixels outside the window (reflection only at
// the image border). Fails unless the window lies inside the image.
PARVIS_API Status HogDescriptor(ImageView<const uint8_t> image, int x, int y,
                                std::vector<float>& descriptor);
PARVIS_API Status HogDescriptor(ImageView<const Rgb8> image, int x, int y,
                                std::vector<float>& descriptor);

// Scores of every window at stride 8 of one image (no pyramid): scores(i, j) is the score of
// the window at (8 i, 8 j); scores must be ((W - 64) / 8 + 1) x ((H - 128) / 8 + 1). The block
// histograms are computed once and shared by all windows. Bit-identical for any worker count.
PARVIS_API Status HogWindowScores(ImageView<const uint8_t> image, const HogModel& model,
                                  Executor& executor, ImageView<float> scores);
PARVIS_API Status HogWindowScores(ImageView<const Rgb8> image, const HogModel& model,
                                  Executor& executor, ImageView<float> scores);

// How the scales of the pyramid are mapped onto the workers.
enum class HogSchedule {
  // One scale after the other, each split over all workers (two barriers per scale).
  kScaleByScale,
  // The paper's schedule: each scale is a rectangle (height = its pixel count / its width,
  // width = the workers it gets: ceil(2 P pixels / all pixels), clipped to 1 .. P), packed onto
  // P workers by best-fit decreasing height; a scale of width w is cut into w self-contained
  // chunks of window rows, issued shelf by shelf through one parallel loop (no barrier between
  // shelves).
  kBfdh,
};

// The default is the faster of the two in bench/hog_bench.cc (docs/hog.md gives the figures).
inline constexpr HogSchedule kDefaultHogSchedule = HogSchedule::kBfdh;

struct HogDetectOptions {
  // Pyramid: level k is the image resized by upscale / scale_step^k (ResizeBilinear of
  // parvis/core/resize.h, made row by row and never stored), for every k
  // whose resized size is at least 64x128, at most max_levels levels. scale_step in (1, 4].
  double scale_step = 1.05;
  // Resize factor of level 0, in [1, 8]: > 1 finds people smaller than the 64x128 window.
  double upscale = 1.0;
  // A window is a hit when its score >= hit_threshold (Dalal-Triggs / OpenCV: 0). Finite.
  double hit_threshold = 0.0;
  int max_levels = 64;  // in [1, 256] (OpenCV nlevels)
  // Grouping (OpenCV groupRectangles, the standard HOG NMS): hits (window rectangles in image
  // coordinates) are clustered by the relation "every edge within group_eps * (mean of the
  // smaller width and the smaller height) of the other's" (transitively); a cluster with
  // at most group_threshold hits is dropped; a cluster's box is the mean of its hits, its score
  // the maximum; a box lying inside another cluster's (with group_eps margins) that has more
  // than max(3, n) hits, or when it has fewer than 3, is dropped. group_threshold = 0 reports
  // every hit ungrouped. group_threshold >= 0, group_eps in [0, 1].
  int group_threshold = 2;
  double group_eps = 0.2;
  // true: report the person inside the window, as OpenCV's peopledetect sample draws it:
  // (x + 0.1 w, y + 0.07 h, 0.8 w, 0.8 h) of the grouped window box; false: the window box.
  bool person_box = true;
  HogSchedule schedule = kDefaultHogSchedule;
};

struct HogDetection {
  double x = 0, y = 0, w = 0, h = 0;  // box in image pixels (top-left corner, size)
  double score = 0;                   // SVM score (maximum over the cluster)
};

struct HogStats {
  int levels = 0;       // pyramid levels computed
  int64_t windows = 0;  // windows scored over all levels
  int64_t hits = 0;     // windows with score >= hit_threshold, before grouping
  int rounds = 0;       // parallel rounds (scales or BFDH shelves)
};

// Per-level images, gradients, block histograms and scores, reused from frame to frame.
// Move-only; one per concurrent caller.
class PARVIS_API HogWorkspace {
 public:
  HogWorkspace();
  ~HogWorkspace();
  HogWorkspace(HogWorkspace&&) noexcept;
  HogWorkspace& operator=(HogWorkspace&&) noexcept;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  friend Impl& WorkspaceImpl(HogWorkspace&);
};

// The checks HogDetect makes on options for an image of width x height.
PARVIS_API Status CheckHogDetectOptions(const HogDetectOptions& options, int width, int height);

// Multi-scale detection. The image must be at least 64x128 after the upscale. detections:
// replaced by the result, sorted by score descending (ties by y, then x). Bit-identical for any
// worker count and either schedule. Not thread-safe for concurrent calls on one executor or
// one workspace.
PARVIS_API Status HogDetect(ImageView<const Rgb8> image, const HogModel& model,
                            const HogDetectOptions& options, Executor& executor,
                            std::vector<HogDetection>& detections, HogWorkspace& workspace,
                            HogStats* stats = nullptr);
PARVIS_API Status HogDetect(ImageView<const uint8_t> image, const HogModel& model,
                            const HogDetectOptions& options, Executor& executor,
                            std::vector<HogDetection>& detections, HogWorkspace& workspace,
                            HogStats* stats = nullptr);

// The options of the grouping step (the same meaning and defaults as the fields of
// HogDetectOptions that HogDetect passes on).
struct HogGroupOptions {
  int group_threshold = 2;  // >= 0; 0 = every hit, ungrouped
  double group_eps = 0.2;   // [0, 1]
};

// The checks GroupHogHits makes on options (InvalidArgument naming the option).
PARVIS_API Status CheckHogGroupOptions(const HogGroupOptions& options);

// The grouping step alone (the contract of HogDetectOptions::group_threshold): hits are
// window boxes with scores; person_box is not applied. `groups` is replaced. Fails on what
// CheckHogGroupOptions refuses or a hit with a non-finite or negative coordinate or size.
//   std::vector<parvis::HogDetection> groups;
//   PARVIS_RETURN_IF_ERROR(parvis::GroupHogHits(hits, {.group_threshold = 2}, groups));
PARVIS_API Status GroupHogHits(const std::vector<HogDetection>& hits,
                               const HogGroupOptions& options, std::vector<HogDetection>& groups);

namespace ref {
// Plain double-precision reference of the descriptor, written from the contract above.
PARVIS_API Status HogDescriptor(ImageView<const uint8_t> image, int x, int y,
                                std::vector<double>& descriptor);
PARVIS_API Status HogDescriptor(ImageView<const Rgb8> image, int x, int y,
                                std::vector<double>& descriptor);
// weights . descriptor + bias in double; fails on a descriptor of the wrong length.
PARVIS_API Result<double> HogScore(const HogModel& model, const std::vector<double>& descriptor);
// HogWindowScores from ref::HogDescriptor of each window (slow: use small images).
PARVIS_API Status HogWindowScores(ImageView<const Rgb8> image, const HogModel& model,
                                  ImageView<double> scores);
}  // namespace ref

// Name of the Highway target the HOG kernels (HogWindowScores, HogDetect) dispatch to on this CPU ("AVX3", "SVE2", "NEON", ...),
// as the run-time dispatch itself reports it: the best target that is both compiled into the
// kernel and supported by the CPU. Thread-safe.
PARVIS_API const char* HogSimdTarget();

}  // namespace parvis
