// HOG's per-level stages: the level's rows (read directly, or resized on demand through the
// core resize), gamma correction, gradients and the cell/block histograms with L2-Hys
// (phase A), and the linear SVM over every window (phase B); the single-window descriptor and
// the fixed-split window scores built on them. The SIMD bodies (gradients, window dot
// products) are in hog-inl.h, the reference in hog_ref.cc, the contract in
// include/parvis/detect/hog.h and docs/hog.md.
#include <hwy/aligned_allocator.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "detect/hog_internal.h"
#include "detect/hog_level.h"
#include "parvis/core/message_text.h"
#include "parvis/detect/hog.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "detect/hog-inl.h"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "detect/hog-inl.h"

#if HWY_ONCE
namespace parvis {
namespace hog_internal {
HWY_EXPORT(LanesF32);
HWY_EXPORT(GradientRow);
HWY_EXPORT(ResizedPlanarRow);
HWY_EXPORT(ScoreWindowRow);
HWY_EXPORT(VoteRow);
HWY_EXPORT(WeightedRows16);
HWY_EXPORT(L2HysRow);
HWY_EXPORT(CompiledTarget);

int DispatchedLanesF32() { return HWY_DYNAMIC_DISPATCH(LanesF32)(); }

namespace {

// Per axis: weights AxisWeight(c, t) for c in {0, 1}, t in [0, 16), as float.
struct AxisTable {
  float w[2][16];
};
const AxisTable& Axis() {
  static const AxisTable t = [] {
    AxisTable a{};
    for (int c = 0; c < 2; ++c)
      for (int i = 0; i < 16; ++i) a.w[c][i] = static_cast<float>(hog_internal::AxisWeight(c, i));
    return a;
  }();
  return t;
}

template <class P>
constexpr int Channels() {
  return PixelTraits<P>::kChannels;
}

// Gamma-corrected planar row y (reflected index) in its ring slot (reflection at the image
// border in columns -1 and w).
template <class P>
int PlanarRow(ImageView<const P> src, const Level& L, int y, Scratch& s) {
  constexpr int C = Channels<P>();
  const int slot = y % 3;
  if (s.tag[slot] == y) return slot;
  float* p[3];
  for (int c = 0; c < 3; ++c) p[c] = s.Plane(slot, c < C ? c : 0);
  const ResizeTables& t = L.resize;
  const int w1 = t.yw[y];
  const uint8_t* r0 = reinterpret_cast<const uint8_t*>(src.Row(t.y0[y]));
  const uint8_t* r1 = w1 == 0 ? r0 : reinterpret_cast<const uint8_t*>(src.Row(t.y1[y]));
  HWY_DYNAMIC_DISPATCH(hog_internal::ResizedPlanarRow)
  (r0, r1, kResizeWeightOne - w1, w1, t.src_width, C, t.x0.data(), t.x1.data(), t.xw.data(), L.w,
   s.sums.get(), p);
  for (int c = 0; c < C; ++c) {
    p[c][-1] = p[c][1];
    p[c][L.w] = p[c][L.w - 2];
  }
  s.tag[slot] = y;
  return slot;
}

// in a fixed order.
template <class P>
void BlockStripe(ImageView<const P> src, const Level& L, int b0, int b1, Scratch& s, float* out,
                 int out_nby) {
  constexpr int C = Channels<P>();
  const int wu = kHogCellPixels * (L.nbx + 1);  // pixel columns the blocks cover
  const int cell_stride = CellRowFloats(L);
  const int y_begin = L.oy + kHogCellPixels * b0, y_end = L.oy + kHogCellPixels * b1 + 8;
  const AxisTable& ax = Axis();
  s.tag[0] = s.tag[1] = s.tag[2] = -1;  // the rings are per level and stripe
  for (int y = y_begin; y < y_end; ++y) {
    const int sl[3] = {PlanarRow(src, L, Reflect101(y - 1, L.h), s), PlanarRow(src, L, y, s),
                       PlanarRow(src, L, Reflect101(y + 1, L.h), s)};
    const float* rows[9];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) rows[3 * c + r] = s.Plane(sl[r], c < C ? c : 0) + L.ox;
    HWY_DYNAMIC_DISPATCH(hog_internal::GradientRow)
    (rows, C, wu, s.bin.get(), s.w0.get(), s.w1.get());
    float* cells = s.cells.get() + static_cast<size_t>(y - y_begin) * cell_stride;
    HWY_DYNAMIC_DISPATCH(hog_internal::VoteRow)
    (s.bin.get(), s.w0.get(), s.w1.get(), wu, &ax.w[0][0], cells);
  }
  for (int by = b0; by < b1; ++by) {
    const float* base =
        s.cells.get() + static_cast<size_t>(kHogCellPixels * (by - b0)) * cell_stride;
    // t[cy][bx * 18 + cx * 9 + k]: the block row's 16 pixel rows with the weights of cell row cy.
    float* t[2] = {s.weighted.get(), s.weighted.get() + s.weighted_stride};
    for (int cy = 0; cy < 2; ++cy) {
      HWY_DYNAMIC_DISPATCH(hog_internal::WeightedRows16)
      (base + 18, cell_stride, ax.w[cy], 18 * L.nbx, t[cy]);
    }
    HWY_DYNAMIC_DISPATCH(hog_internal::L2HysRow)
    (t[0], t[1], L.nbx, static_cast<float>(hog_internal::kL2HysEps1),
     static_cast<float>(hog_internal::kL2HysClip), static_cast<float>(hog_internal::kL2HysEps2),
     out + static_cast<size_t>(by - b0) * kHogBlockValues,
     static_cast<size_t>(out_nby) * kHogBlockValues);
  }
}

// Scores of window rows [r0, r1) of the level from block histograms stored as BlockStripe
// writes them (first block row b0, out_nby rows per block column).
void ScoreWindows(const Level& L, const float* blocks, int b0, int out_nby, const HogModel& m,
                  int r0, int r1, float* scores) {
  for (int wy = r0; wy < r1; ++wy) {
    HWY_DYNAMIC_DISPATCH(hog_internal::ScoreWindowRow)
    (blocks, out_nby, m.weights.data(), m.bias, wy - b0, L.nwx, scores + size_t(wy) * L.nwx);
  }
}

// Phase A and B of scale-by-scale parallelism: the level's shared block array.

}  // namespace

Status Level::Prepare(int src_w, int src_h, int lw, int lh) {
  w = lw, h = lh;
  factor = static_cast<double>(lw) / src_w;
  // At scale 1 the tables are the identity (weight 0 on the second tap): one row path for all.
  PARVIS_RETURN_IF_ERROR(MakeResizeTables(src_w, src_h, lw, lh, resize));
  const size_t need = static_cast<size_t>(nbx) * nby * kHogBlockValues;
  if (need > blocks_capacity) {
    blocks = hwy::AllocateAligned<float>(need);
    if (!blocks)
      return InternalError("HOG: out of memory for " + std::to_string(need * 4) +
                           " bytes of block histograms");
    blocks_capacity = need;
  }
  return Status::Ok();
}

void SetGrid(Level& L, int ox, int oy, int gw, int gh) {
  L.ox = ox, L.oy = oy;
  L.nbx = gw / kHogCellPixels - 1;
  L.nby = gh / kHogCellPixels - 1;
  L.nwx = (gw - kHogWindowWidth) / kHogCellPixels + 1;
  L.nwy = (gh - kHogWindowHeight) / kHogCellPixels + 1;
}

Status Scratch::PrepareBlocks(size_t n) {
  if (n > blocks_capacity) {
    blocks = hwy::AllocateAligned<float>(n);
    if (!blocks) return InternalError("HOG: out of memory for chunk block histograms");
    blocks_capacity = n;
  }
  return Status::Ok();
}

Status Scratch::Prepare(int max_w, size_t cells_needed, int lanes) {
  if (static_cast<size_t>(max_w) > width_capacity) {
    const size_t n = static_cast<size_t>(max_w) + 2 * lanes + 4;
    plane_stride = n;
    planar = hwy::AllocateAligned<float>(9 * n);
    bin = hwy::AllocateAligned<int32_t>(n);
    w0 = hwy::AllocateAligned<float>(n);
    w1 = hwy::AllocateAligned<float>(n);
    sums = hwy::AllocateAligned<int32_t>(3 * n);
    // A level's cell row holds (nbx + 2) x 18 floats, nbx <= max_w / 8; plus a vector's overrun.
    weighted_stride = 18 * (static_cast<size_t>(max_w) / 8 + 2) + 64;
    weighted = hwy::AllocateAligned<float>(2 * weighted_stride);
    if (!planar || !bin || !w0 || !w1 || !sums || !weighted)
      return InternalError("HOG: out of memory for row buffers");
    std::memset(planar.get(), 0, 9 * n * sizeof(float));
    std::memset(sums.get(), 0, 3 * n * sizeof(int32_t));  // read (times 0) past a row's end
    width_capacity = max_w;
  }
  if (cells_needed > cells_capacity) {
    cells = hwy::AllocateAligned<float>(cells_needed);
    if (!cells) return InternalError("HOG: out of memory for cell rows");
    cells_capacity = cells_needed;
  }
  return Status::Ok();
}

template <class P>
void LevelBlockStripe(ImageView<const P> src, Level& L, int b0, int b1, Scratch& s) {
  BlockStripe(src, L, b0, b1, s, L.blocks.get() + static_cast<size_t>(b0) * kHogBlockValues, L.nby);
}
template void LevelBlockStripe(ImageView<const uint8_t>, Level&, int, int, Scratch&);
template void LevelBlockStripe(ImageView<const Rgb8>, Level&, int, int, Scratch&);

void WindowStripe(Level& L, const HogModel& m, int r0, int r1) {
  ScoreWindows(L, L.blocks.get(), 0, L.nby, m, r0, r1, L.scores.data());
}

template <class P>
void LevelChunk(ImageView<const P> src, Level& L, const HogModel& m, int r0, int r1, Scratch& s) {
  const int b1 = r1 + kHogBlocksY - 1;
  BlockStripe(src, L, r0, b1, s, s.blocks.get(), b1 - r0);
  ScoreWindows(L, s.blocks.get(), r0, b1 - r0, m, r0, r1, L.scores.data());
}
template void LevelChunk(ImageView<const uint8_t>, Level&, const HogModel&, int, int, Scratch&);
template void LevelChunk(ImageView<const Rgb8>, Level&, const HogModel&, int, int, Scratch&);

size_t CellsNeeded(const Level& L, int block_rows) {
  return static_cast<size_t>(kHogCellPixels * block_rows + 8) * CellRowFloats(L);
}

Status CheckModel(const std::string& fn, const HogModel& m) {
  if (m.weights.size() != static_cast<size_t>(kHogDescriptorSize)) {
    return InvalidArgumentError(fn + "model must have " + std::to_string(kHogDescriptorSize) +
                                " weights (64x128 window), got " +
                                std::to_string(m.weights.size()));
  }
  if (!std::isfinite(m.bias)) return InvalidArgumentError(fn + "model bias must be finite");
  return Status::Ok();
}

}  // namespace hog_internal

HogWorkspace::HogWorkspace() : impl_(std::make_unique<Impl>()) {}
HogWorkspace::~HogWorkspace() = default;
HogWorkspace::HogWorkspace(HogWorkspace&&) noexcept = default;
HogWorkspace& HogWorkspace::operator=(HogWorkspace&&) noexcept = default;
HogWorkspace::Impl& WorkspaceImpl(HogWorkspace& w) { return *w.impl_; }

namespace {

using hog_internal::CellsNeeded;
using hog_internal::CheckImage;
using hog_internal::CheckModel;
using hog_internal::kBlockRowsPerTask;
using hog_internal::kWindowRowsPerTask;
using hog_internal::Level;
using hog_internal::LevelBlockStripe;
using hog_internal::SetGrid;
using hog_internal::WindowStripe;

// Block histograms of one level into L.blocks, split in fixed stripes over the executor.
template <class P>
Status LevelBlocks(ImageView<const P> image, Level& L, Executor& ex, HogWorkspace::Impl& W) {
  PARVIS_RETURN_IF_ERROR(
      W.PrepareScratch(ex.ActiveWorkers(), L.w, CellsNeeded(L, kBlockRowsPerTask)));
  ex.ParallelForStripes(L.nby, kBlockRowsPerTask, [&](int b0, int b1, int worker) {
    LevelBlockStripe(image, L, b0, b1, W.scratch[worker]);
  });
  return Status::Ok();
}

template <class P>
Status DescriptorImpl(ImageView<const P> image, int x, int y, std::vector<float>& descriptor) {
  const std::string fn = "HogDescriptor: ";
  PARVIS_RETURN_IF_ERROR(CheckImage(fn, image, "image"));
  if (x < 0 || y < 0 || int64_t{x} + kHogWindowWidth > image.width() ||
      int64_t{y} + kHogWindowHeight > image.height()) {
    return InvalidArgumentError(fn + "the 64x128 window at x=" + std::to_string(x) +
                                " y=" + std::to_string(y) + " must lie inside the " +
                                SizeText(image.width(), image.height()) + " image");
  }
  HogWorkspace ws;
  HogWorkspace::Impl& W = WorkspaceImpl(ws);
  Level L;
  SetGrid(L, x, y, kHogWindowWidth, kHogWindowHeight);
  PARVIS_RETURN_IF_ERROR(L.Prepare(image.width(), image.height(), image.width(), image.height()));
  PARVIS_RETURN_IF_ERROR(W.PrepareScratch(1, L.w, CellsNeeded(L, L.nby)));
  LevelBlockStripe(image, L, 0, L.nby, W.scratch[0]);
  descriptor.assign(L.blocks.get(), L.blocks.get() + kHogDescriptorSize);
  return Status::Ok();
}

template <class P>
Status WindowScoresImpl(ImageView<const P> image, const HogModel& model, Executor& ex,
                        ImageView<float> scores) {
  const std::string fn = "HogWindowScores: ";
  PARVIS_RETURN_IF_ERROR(CheckImage(fn, image, "image"));
  PARVIS_RETURN_IF_ERROR(CheckModel(fn, model));
  if (image.width() < kHogWindowWidth || image.height() < kHogWindowHeight) {
    return InvalidArgumentError(fn + "image must be at least the 64x128 window, got " +
                                SizeText(image.width(), image.height()));
  }
  Level L;
  SetGrid(L, 0, 0, image.width(), image.height());
  if (scores.width() != L.nwx || scores.height() != L.nwy) {
    return InvalidArgumentError(fn + "scores must be " + SizeText(L.nwx, L.nwy) +
                                " ((W - 64) / 8 + 1 x (H - 128) / 8 + 1), got " +
                                SizeText(scores.width(), scores.height()));
  }
  HogWorkspace ws;
  HogWorkspace::Impl& W = WorkspaceImpl(ws);
  PARVIS_RETURN_IF_ERROR(L.Prepare(image.width(), image.height(), image.width(), image.height()));
  L.scores.resize(static_cast<size_t>(L.nwx) * L.nwy);
  PARVIS_RETURN_IF_ERROR(LevelBlocks(image, L, ex, W));
  ex.ParallelForStripes(L.nwy, kWindowRowsPerTask,
                        [&](int r0, int r1, int) { WindowStripe(L, model, r0, r1); });
  for (int j = 0; j < L.nwy; ++j) {
    std::copy_n(L.scores.data() + size_t(j) * L.nwx, L.nwx, scores.Row(j));
  }
  return Status::Ok();
}

}  // namespace

Status HogDescriptor(ImageView<const uint8_t> image, int x, int y, std::vector<float>& d) {
  return DescriptorImpl(image, x, y, d);
}
Status HogDescriptor(ImageView<const Rgb8> image, int x, int y, std::vector<float>& d) {
  return DescriptorImpl(image, x, y, d);
}
Status HogWindowScores(ImageView<const uint8_t> image, const HogModel& model, Executor& ex,
                       ImageView<float> scores) {
  return WindowScoresImpl(image, model, ex, scores);
}
Status HogWindowScores(ImageView<const Rgb8> image, const HogModel& model, Executor& ex,
                       ImageView<float> scores) {
  return WindowScoresImpl(image, model, ex, scores);
}

const char* HogSimdTarget() {
  return hwy::TargetName(HWY_DYNAMIC_DISPATCH(hog_internal::CompiledTarget)());
}

}  // namespace parvis
#endif  // HWY_ONCE
