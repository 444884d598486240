// HOG detection over the pyramid: the levels (OpenCV detectMultiScale's sizes), the two
// schedules of levels onto workers (scale by scale; the paper's BFDH shelves of
// self-contained chunks), the hits in a fixed order and their grouping. The per-level stages
// are in hog_blocks.cc, the packing in hog_schedule.cc. Contract in include/parvis/detect/hog.h.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "detect/hog_level.h"
#include "detect/hog_schedule.h"
#include "parvis/core/message_text.h"
#include "parvis/detect/hog.h"

namespace parvis {
namespace {

using hog_internal::CellsNeeded;
using hog_internal::CheckImage;
using hog_internal::CheckModel;
using hog_internal::Level;
using hog_internal::LevelBlockStripe;
using hog_internal::LevelChunk;
using hog_internal::LevelCost;
using hog_internal::PackBfdh;
using hog_internal::Round;
using hog_internal::SetGrid;
using hog_internal::Split;
using hog_internal::Task;
using hog_internal::WindowStripe;

template <class P>
Status DetectImpl(ImageView<const P> image, const HogModel& model, const HogDetectOptions& o,
                  Executor& ex, std::vector<HogDetection>& detections, HogWorkspace& workspace,
                  HogStats* stats) {
  const std::string fn = "HogDetect: ";
  PARVIS_RETURN_IF_ERROR(CheckImage(fn, image, "image"));
  PARVIS_RETURN_IF_ERROR(CheckModel(fn, model));
  PARVIS_RETURN_IF_ERROR(CheckHogDetectOptions(o, image.width(), image.height()));
  HogWorkspace::Impl& W = WorkspaceImpl(workspace);
  // Levels (OpenCV detectMultiScale: sizes rounded, stop before the window no longer fits).
  int n = 0;
  int max_w = 0;
  size_t max_cells = 0;
  for (double scale = 1.0; n < o.max_levels; scale *= o.scale_step) {
    const double f = o.upscale / scale;
    const int lw = static_cast<int>(std::lround(image.width() * f));
    const int lh = static_cast<int>(std::lround(image.height() * f));
    if (lw < kHogWindowWidth || lh < kHogWindowHeight) break;
    if (static_cast<int>(W.levels.size()) <= n) W.levels.emplace_back();
    Level& L = W.levels[n];
    SetGrid(L, 0, 0, lw, lh);
    PARVIS_RETURN_IF_ERROR(L.Prepare(image.width(), image.height(), lw, lh));
    L.scores.resize(static_cast<size_t>(L.nwx) * L.nwy);
    max_w = std::max(max_w, lw);
    max_cells = std::max(max_cells, CellsNeeded(L, L.nby));
    ++n;
  }
  const int workers = ex.ActiveWorkers();
  PARVIS_RETURN_IF_ERROR(W.PrepareScratch(workers, max_w, max_cells));
  int num_rounds = 0;
  std::vector<Task> tasks;
  if (o.schedule == HogSchedule::kScaleByScale) {
    // Each level split over all workers: block rows, barrier, window rows, barrier.
    for (int i = 0; i < n; ++i) {
      Level& L = W.levels[i];
      tasks.clear();
      Split(i, L.nby, workers, tasks);
      ex.ParallelFor(0, static_cast<int64_t>(tasks.size()), [&](int64_t t, int worker) {
        LevelBlockStripe(image, L, tasks[t].r0, tasks[t].r1, W.scratch[worker]);
      });
      tasks.clear();
      Split(i, L.nwy, workers, tasks);
      ex.ParallelFor(0, static_cast<int64_t>(tasks.size()),
                     [&](int64_t t, int) { WindowStripe(L, model, tasks[t].r0, tasks[t].r1); });
    }
    num_rounds = n;
  } else {
    // The shelves in order, each item split into `width` self-contained chunks of window rows
    // (each computes the 14 block rows below its last window row too). The chunks are issued
    // shelf by shelf through one parallel loop: no barrier between shelves, a worker that
    // finishes its part of a shelf early starts on the next one.
    std::vector<LevelCost> costs;
    for (int i = 0; i < n; ++i) {
      costs.push_back({double(W.levels[i].w) * W.levels[i].h, W.levels[i].nwy});
    }
    const std::vector<Round> rounds = PackBfdh(costs, workers);
    num_rounds = static_cast<int>(rounds.size());
    tasks.clear();
    size_t max_blocks = 0;
    for (const Round& round : rounds) {
      for (auto [level, width] : round.items) {
        const size_t first = tasks.size();
        Split(level, W.levels[level].nwy, width, tasks);
        for (size_t t = first; t < tasks.size(); ++t) {
          const int rows = tasks[t].r1 - tasks[t].r0 + kHogBlocksY - 1;
          max_blocks = std::max(max_blocks,
                                static_cast<size_t>(W.levels[level].nbx) * rows * kHogBlockValues);
        }
      }
    }
    for (int i = 0; i < workers; ++i)
      PARVIS_RETURN_IF_ERROR(W.scratch[i].PrepareBlocks(max_blocks));
    ex.ParallelFor(0, static_cast<int64_t>(tasks.size()), [&](int64_t t, int worker) {
      const Task& k = tasks[t];
      LevelChunk(image, W.levels[k.level], model, k.r0, k.r1, W.scratch[worker]);
    });
  }
  // Hits in a fixed order (level, row, column) as window boxes in image coordinates.
  std::vector<HogDetection> hits;
  int64_t windows = 0;
  for (int i = 0; i < n; ++i) {
    const Level& L = W.levels[i];
    const double inv = 1.0 / (o.upscale / std::pow(o.scale_step, i));
    windows += static_cast<int64_t>(L.nwx) * L.nwy;
    for (int wy = 0; wy < L.nwy; ++wy) {
      for (int wx = 0; wx < L.nwx; ++wx) {
        const float s = L.scores[size_t(wy) * L.nwx + wx];
        if (s >= o.hit_threshold) {
          hits.push_back({kHogCellPixels * wx * inv, kHogCellPixels * wy * inv,
                          kHogWindowWidth * inv, kHogWindowHeight * inv, s});
        }
      }
    }
  }
  PARVIS_RETURN_IF_ERROR(GroupHogHits(
      hits, {.group_threshold = o.group_threshold, .group_eps = o.group_eps}, detections));
  if (o.person_box) {
    for (HogDetection& d : detections) {
      d = {d.x + 0.1 * d.w, d.y + 0.07 * d.h, 0.8 * d.w, 0.8 * d.h, d.score};
    }
  }
  if (stats) {
    stats->levels = n;
    stats->windows = windows;
    stats->hits = static_cast<int64_t>(hits.size());
    stats->rounds = num_rounds;
  }
  return Status::Ok();
}

}  // namespace
Status CheckHogDetectOptions(const HogDetectOptions& o, int width, int height) {
  const std::string fn = "HogDetect: ";
  if (!(o.scale_step > 1.0 && o.scale_step <= 4.0)) {
    return InvalidArgumentError(fn + "scale_step must be in (1, 4], got " + NumText(o.scale_step));
  }
  if (!(o.upscale >= 1.0 && o.upscale <= 8.0)) {
    return InvalidArgumentError(fn + "upscale must be in [1, 8], got " + NumText(o.upscale));
  }
  if (!std::isfinite(o.hit_threshold)) {
    return InvalidArgumentError(fn + "hit_threshold must be finite, got " +
                                NumText(o.hit_threshold));
  }
  if (o.max_levels < 1 || o.max_levels > 256) {
    return InvalidArgumentError(fn + "max_levels must be in [1, 256], got " +
                                std::to_string(o.max_levels));
  }
  if (o.group_threshold < 0) {
    return InvalidArgumentError(fn + "group_threshold must be >= 0, got " +
                                std::to_string(o.group_threshold));
  }
  if (!(o.group_eps >= 0.0 && o.group_eps <= 1.0)) {
    return InvalidArgumentError(fn + "group_eps must be in [0, 1], got " + NumText(o.group_eps));
  }
  if (o.schedule != HogSchedule::kScaleByScale && o.schedule != HogSchedule::kBfdh) {
    return InvalidArgumentError(fn + "schedule must be kScaleByScale or kBfdh, got " +
                                std::to_string(static_cast<int>(o.schedule)));
  }
  const int64_t lw = std::llround(width * o.upscale), lh = std::llround(height * o.upscale);
  if (lw < kHogWindowWidth || lh < kHogWindowHeight) {
    return InvalidArgumentError(fn + "image " + SizeText(width, height) + " (x" +
                                NumText(o.upscale) + " upscale: " + std::to_string(lw) + "x" +
                                std::to_string(lh) +
                                ") must be at least the 64x128 detection window");
  }
  if (lw * lh > kMaxImagePixels) {
    return InvalidArgumentError(fn + "image " + SizeText(width, height) + " x" +
                                NumText(o.upscale) + " upscale exceeds " +
                                std::to_string(kMaxImagePixels) + " pixels");
  }
  return Status::Ok();
}

Status HogDetect(ImageView<const Rgb8> image, const HogModel& model, const HogDetectOptions& o,
                 Executor& ex, std::vector<HogDetection>& detections, HogWorkspace& ws,
                 HogStats* stats) {
  return DetectImpl(image, model, o, ex, detections, ws, stats);
}
Status HogDetect(ImageView<const uint8_t> image, const HogModel& model, const HogDetectOptions& o,
                 Executor& ex, std::vector<HogDetection>& detections, HogWorkspace& ws,
                 HogStats* stats) {
  return DetectImpl(image, model, o, ex, detections, ws, stats);
}
}  // namespace parvis
