// The HOG fast path's per-level state, shared by the block/window stage (hog_blocks.cc) and the
// pyramid and its schedules (hog_detect.cc): one pyramid level, a worker's scratch, the
// workspace that holds them, and the stage entry points over a level.
#pragma once

#include <hwy/aligned_allocator.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "parvis/core/image.h"
#include "parvis/core/message_text.h"
#include "parvis/core/resize.h"
#include "parvis/core/status.h"
#include "parvis/detect/hog.h"

namespace parvis {
namespace hog_internal {

// Block rows per phase-A task and window rows per phase-B task where the split is fixed
// (HogWindowScores). Each block task recomputes one block row (8 pixel rows) of gradients
// above its last block, so 4 block rows cost 25% extra gradient work on those rows.
inline constexpr int kBlockRowsPerTask = 4;
inline constexpr int kWindowRowsPerTask = 4;

// One pyramid level: its size, the resize tables from the source, the block grid and outputs.
struct Level {
  int w = 0, h = 0;      // level image size
  int ox = 0, oy = 0;    // top-left pixel of the block grid
  int nbx = 0, nby = 0, nwx = 0, nwy = 0;
  double factor = 1;  // level size / source size
  ResizeTables resize;
  hwy::AlignedFreeUniquePtr<float[]> blocks;  // column-major: block (bx, by) at 36 (bx nby + by)
  size_t blocks_capacity = 0;
  std::vector<float> scores;  // row-major nwy x nwx

  // Size lw x lh from a src_w x src_h source, for the grid set by SetGrid before.
  Status Prepare(int src_w, int src_h, int lw, int lh);
};

// Block grid and window grid of a level whose grid starts at (ox, oy) and spans gw x gh pixels.
void SetGrid(Level& L, int ox, int oy, int gw, int gh);

// Per-worker scratch: the vertical resize sums of one source-width row, a ring of 3 gamma-corrected
// planar rows, one gradient row and the horizontally accumulated cell rows of one block stripe.
struct Scratch {
  hwy::AlignedFreeUniquePtr<int32_t[]> sums;  // 3 x plane_stride
  hwy::AlignedFreeUniquePtr<float[]> planar;  // 3 ring slots x 3 channels x plane_stride
  size_t plane_stride = 0;
  int tag[3] = {-1, -1, -1};
  hwy::AlignedFreeUniquePtr<int32_t[]> bin;
  hwy::AlignedFreeUniquePtr<float[]> w0, w1;
  hwy::AlignedFreeUniquePtr<float[]> cells;   // rows x CellRowFloats(level)
  hwy::AlignedFreeUniquePtr<float[]> blocks;  // a self-contained chunk's block histograms
  hwy::AlignedFreeUniquePtr<float[]> weighted;  // 2 x cell row: a block row's two cell rows
  size_t width_capacity = 0, cells_capacity = 0, blocks_capacity = 0;
  size_t weighted_stride = 0;  // floats per cell row of `weighted`

  Status PrepareBlocks(size_t n);
  Status Prepare(int max_w, size_t cells_needed, int lanes);
  float* Plane(int slot, int c) { return planar.get() + (3 * slot + c) * plane_stride + 1; }
};

// Floats of one pixel row's cell histograms: (nbx + 2) slots of 18 (slot 0 and nbx + 1 catch
// the edge votes), then the 16 floats VoteRow's last vector may write past them.
inline int CellRowFloats(const Level& L) { return (L.nbx + 2) * 18 + 16; }

// Floats of cell rows a stripe of `block_rows` block rows needs.
size_t CellsNeeded(const Level& L, int block_rows);

// The image is non-empty; fn and what name it in the message.
template <class P>
Status CheckImage(const std::string& fn, ImageView<const P> image, const std::string& what) {
  if (image.empty()) {
    return InvalidArgumentError(fn + what + " must be non-empty, got " +
                                SizeText(image.width(), image.height()));
  }
  return Status::Ok();
}

// The model has 3780 weights and a finite bias; fn prefixes the message.
Status CheckModel(const std::string& fn, const HogModel& m);

// Phase A (block histograms of block rows [b0, b1) into L.blocks) and phase B (window scores
// of window rows [r0, r1) into L.scores) of scale-by-scale parallelism.
template <class P>
void LevelBlockStripe(ImageView<const P> src, Level& L, int b0, int b1, Scratch& s);
void WindowStripe(Level& L, const HogModel& m, int r0, int r1);

// A self-contained chunk: window rows [r0, r1) from its own block rows [r0, r1 + 14) in the
// worker's scratch (no other task reads them).
template <class P>
void LevelChunk(ImageView<const P> src, Level& L, const HogModel& m, int r0, int r1, Scratch& s);

// Lanes of a float vector on the dispatched target (the planar rows' padding).
int DispatchedLanesF32();

}  // namespace hog_internal

struct HogWorkspace::Impl {
  std::vector<hog_internal::Level> levels;
  std::vector<hog_internal::Scratch> scratch;
  int lanes = 0;

  Status PrepareScratch(int workers, int max_w, size_t cells) {
    if (lanes == 0) lanes = hog_internal::DispatchedLanesF32();
    if (static_cast<int>(scratch.size()) < workers) scratch.resize(workers);
    for (int i = 0; i < workers; ++i) {
      PARVIS_RETURN_IF_ERROR(scratch[i].Prepare(max_w, cells, lanes));
    }
    return Status::Ok();
  }
};

HogWorkspace::Impl& WorkspaceImpl(HogWorkspace& w);

}  // namespace parvis
