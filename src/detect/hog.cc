// HOG detection: argument checks, the model file, the pyramid (bilinear rows made on demand),
// the per-level block histograms and window scores, the two schedules of levels onto workers
// (scale by scale, and the paper's best-fit decreasing height packing) and the grouping.
// The SIMD bodies (gradients, window dot products) are in hog-inl.h, the reference in
// hog_ref.cc, the contract in include/parvis/detect/hog.h and docs/hog.md.
#include "parvis/detect/hog.h"

#include <hwy/aligned_allocator.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include "detect/hog_internal.h"
#include "parvis/core/file_read.h"
#include "parvis/core/message_text.h"
#include "parvis_hog_people_default.h"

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
HWY_EXPORT(ScoreWindowRow);
HWY_EXPORT(CompiledTarget);
}  // namespace hog_internal

namespace {

using hog_internal::Reflect101;

// Block rows per phase-A task and window rows per phase-B task where the split is fixed
// (HogWindowScores). Each block task recomputes one block row (8 pixel rows) of gradients
// above its last block, so 4 block rows cost 25% extra gradient work on those rows.
constexpr int kBlockRowsPerTask = 4;
constexpr int kWindowRowsPerTask = 4;
// Resize weights: 11-bit fixed point, as OpenCV's INTER_LINEAR_EXACT.
constexpr int kResizeBits = 11;
constexpr int kResizeOne = 1 << kResizeBits;

// sqrt(v) for the 8-bit samples: the gamma correction (OpenCV's lut with gammaCorrection).
const std::array<float, 256>& SqrtLut() {
  static const std::array<float, 256> lut = [] {
    std::array<float, 256> t{};
    for (int i = 0; i < 256; ++i) t[i] = std::sqrt(static_cast<float>(i));
    return t;
  }();
  return lut;
}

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

// Fixed-point bilinear tables of one axis: dst index -> (i0, weight of i0 + 1).
void ResizeAxis(int src, int dst, std::vector<int32_t>& i0, std::vector<int32_t>& w1) {
  i0.resize(dst);
  w1.resize(dst);
  const double scale = static_cast<double>(src) / dst;
  for (int d = 0; d < dst; ++d) {
    double s = (d + 0.5) * scale - 0.5;
    if (s < 0) s = 0;
    int k = static_cast<int>(std::floor(s));
    double a = s - k;
    if (k >= src - 1) k = src - 1, a = 0;
    i0[d] = k;
    w1[d] = static_cast<int32_t>(std::lround(a * kResizeOne));
  }
}

// One pyramid level: its size, the resize tables from the source, the block grid and outputs.
struct Level {
  int w = 0, h = 0;      // level image size
  bool identity = true;  // level == source: rows are read directly
  int ox = 0, oy = 0;    // top-left pixel of the block grid
  int nbx = 0, nby = 0, nwx = 0, nwy = 0;
  double factor = 1;  // level size / source size
  std::vector<int32_t> x0, x1, xw, y0, yw;
  hwy::AlignedFreeUniquePtr<float[]> blocks;  // column-major: block (bx, by) at 36 (bx nby + by)
  size_t blocks_capacity = 0;
  std::vector<float> scores;  // row-major nwy x nwx

  Status Prepare(int src_w, int src_h, int lw, int lh) {
    w = lw, h = lh;
    identity = lw == src_w && lh == src_h;
    factor = static_cast<double>(lw) / src_w;
    if (!identity) {
      ResizeAxis(src_w, lw, x0, xw);
      ResizeAxis(src_h, lh, y0, yw);
      x1.resize(lw);
      for (int i = 0; i < lw; ++i) x1[i] = std::min(x0[i] + 1, src_w - 1);
    }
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
};

// Per-worker scratch: resize rows, a ring of 3 gamma-corrected planar rows, one gradient row
// and the horizontally accumulated cell rows of one block stripe.
struct Scratch {
  std::vector<int32_t> hrow[2];  // horizontal resize passes of two source rows
  int hrow_tag[2] = {-1, -1};    // their source rows (-1: none; reset per level and stripe)
  std::vector<uint8_t> u8;
  hwy::AlignedFreeUniquePtr<float[]> planar;  // 3 ring slots x 3 channels x plane_stride
  size_t plane_stride = 0;
  int tag[3] = {-1, -1, -1};
  hwy::AlignedFreeUniquePtr<int32_t[]> bin;
  hwy::AlignedFreeUniquePtr<float[]> w0, w1;
  hwy::AlignedFreeUniquePtr<float[]> cells;   // rows x 2 x (nbx + 2) x 18
  hwy::AlignedFreeUniquePtr<float[]> blocks;  // a self-contained chunk's block histograms
  size_t width_capacity = 0, cells_capacity = 0, blocks_capacity = 0;

  Status PrepareBlocks(size_t n) {
    if (n > blocks_capacity) {
      blocks = hwy::AllocateAligned<float>(n);
      if (!blocks) return InternalError("HOG: out of memory for chunk block histograms");
      blocks_capacity = n;
    }
    return Status::Ok();
  }

  Status Prepare(int max_w, size_t cells_needed, int lanes) {
    if (static_cast<size_t>(max_w) > width_capacity) {
      const size_t n = static_cast<size_t>(max_w) + 2 * lanes + 4;
      plane_stride = n;
      planar = hwy::AllocateAligned<float>(9 * n);
      bin = hwy::AllocateAligned<int32_t>(n);
      w0 = hwy::AllocateAligned<float>(n);
      w1 = hwy::AllocateAligned<float>(n);
      if (!planar || !bin || !w0 || !w1) return InternalError("HOG: out of memory for row buffers");
      std::memset(planar.get(), 0, 9 * n * sizeof(float));
      hrow[0].assign(3 * n, 0);
      hrow[1].assign(3 * n, 0);
      u8.assign(3 * n, 0);
      width_capacity = max_w;
    }
    if (cells_needed > cells_capacity) {
      cells = hwy::AllocateAligned<float>(cells_needed);
      if (!cells) return InternalError("HOG: out of memory for cell rows");
      cells_capacity = cells_needed;
    }
    return Status::Ok();
  }
  float* Plane(int slot, int c) { return planar.get() + (3 * slot + c) * plane_stride + 1; }
};

template <class P>
constexpr int Channels() {
  return PixelTraits<P>::kChannels;
}

constexpr int kResizeShift = 2 * kResizeBits;
constexpr int32_t kResizeRound = 1 << (kResizeShift - 1);

// The horizontal resize pass of source row sy (11-bit weights), cached in one of two slots:
// consecutive level rows share a source row when downscaling by less than 2.
template <class P>
const int32_t* HorizontalPass(ImageView<const P> src, const Level& L, int sy, int keep,
                              Scratch& s) {
  constexpr int C = Channels<P>();
  for (int k = 0; k < 2; ++k)
    if (s.hrow_tag[k] == sy) return s.hrow[k].data();
  const int k = s.hrow_tag[0] == keep ? 1 : 0;  // never evict the other row in use
  int32_t* out = s.hrow[k].data();
  const uint8_t* row = reinterpret_cast<const uint8_t*>(src.Row(sy));
  const int32_t* x0 = L.x0.data();
  const int32_t* x1 = L.x1.data();
  const int32_t* xw = L.xw.data();
  for (int x = 0; x < L.w; ++x) {
    const int a = x0[x] * C, b = x1[x] * C, w1 = xw[x], w0 = kResizeOne - w1;
    for (int c = 0; c < C; ++c) out[x * C + c] = row[a + c] * w0 + row[b + c] * w1;
  }
  s.hrow_tag[k] = sy;
  return out;
}

// Row y of a resized level: f(i, value) for every interleaved sample i of the row, value the
// 8-bit result (OpenCV's INTER_LINEAR_EXACT scheme: 11-bit weights per axis, horizontal then
// vertical, rounded once).
template <class P, class F>
void ResizedRow(ImageView<const P> src, const Level& L, int y, Scratch& s, F&& f) {
  constexpr int C = Channels<P>();
  const int sy0 = L.y0[y];
  const int sy1 = std::min(sy0 + 1, src.height() - 1);
  const int wy1 = L.yw[y];
  const int32_t* h0 = HorizontalPass(src, L, sy0, sy1, s);
  const int n = L.w * C;
  if (wy1 == 0) {
    for (int i = 0; i < n; ++i) f(i, (h0[i] * kResizeOne + kResizeRound) >> kResizeShift);
  } else {
    const int32_t* h1 = HorizontalPass(src, L, sy1, sy0, s);
    const int32_t wy0 = kResizeOne - wy1;
    for (int i = 0; i < n; ++i) f(i, (h0[i] * wy0 + h1[i] * wy1 + kResizeRound) >> kResizeShift);
  }
}

// Gamma-corrected planar row y (reflected index) in its ring slot (reflection at the image
// border in columns -1 and w).
template <class P>
int PlanarRow(ImageView<const P> src, const Level& L, int y, Scratch& s) {
  constexpr int C = Channels<P>();
  const int slot = y % 3;
  if (s.tag[slot] == y) return slot;
  const auto& lut = SqrtLut();
  float* p[3];
  for (int c = 0; c < 3; ++c) p[c] = s.Plane(slot, c < C ? c : 0);
  if (L.identity) {
    const uint8_t* row = reinterpret_cast<const uint8_t*>(src.Row(y));
    for (int x = 0; x < L.w; ++x)
      for (int c = 0; c < C; ++c) p[c][x] = lut[row[x * C + c]];
  } else if constexpr (C == 1) {
    ResizedRow(src, L, y, s, [&](int i, int32_t v) { p[0][i] = lut[v]; });
  } else {
    // Inline ResizedRow for 3 channels: the samples go straight to the planes.
    const int sy0 = L.y0[y];
    const int sy1 = std::min(sy0 + 1, src.height() - 1);
    const int32_t wy1 = L.yw[y], wy0 = kResizeOne - wy1;
    const int32_t* h0 = HorizontalPass(src, L, sy0, sy1, s);
    const int32_t* h1 = wy1 == 0 ? h0 : HorizontalPass(src, L, sy1, sy0, s);
    for (int x = 0; x < L.w; ++x) {
      for (int c = 0; c < 3; ++c) {
        const int i = 3 * x + c;
        p[c][x] = lut[(h0[i] * wy0 + h1[i] * wy1 + kResizeRound) >> kResizeShift];
      }
    }
  }
  for (int c = 0; c < C; ++c) {
    p[c][-1] = p[c][1];
    p[c][L.w] = p[c][L.w - 2];
  }
  s.tag[slot] = y;
  return slot;
}

// Block histograms of block rows [b0, b1) of the level (all block columns): block (bx, by)
// goes to out + 36 (bx * out_nby + by - b0). The cell rows hold, per pixel row, the horizontal
// votes of each block column (18 = 2 cell columns x 9 bins); two copies (even and odd pixels)
// keep consecutive read-modify-writes of the same bin off one dependency chain; they are added
// in a fixed order.
template <class P>
void BlockStripe(ImageView<const P> src, const Level& L, int b0, int b1, Scratch& s, float* out,
                 int out_nby) {
  constexpr int C = Channels<P>();
  const int wu = kHogCellPixels * (L.nbx + 1);  // pixel columns the blocks cover
  const int slots = (L.nbx + 2) * 18;           // slot 0 and nbx + 1 catch the edge votes
  const int cell_stride = 2 * slots;
  const int y_begin = L.oy + kHogCellPixels * b0, y_end = L.oy + kHogCellPixels * b1 + 8;
  const AxisTable& ax = Axis();
  s.tag[0] = s.tag[1] = s.tag[2] = -1;  // the rings are per level and stripe
  s.hrow_tag[0] = s.hrow_tag[1] = -1;
  for (int y = y_begin; y < y_end; ++y) {
    const int sl[3] = {PlanarRow(src, L, Reflect101(y - 1, L.h), s), PlanarRow(src, L, y, s),
                       PlanarRow(src, L, Reflect101(y + 1, L.h), s)};
    const float* rows[9];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) rows[3 * c + r] = s.Plane(sl[r], c < C ? c : 0) + L.ox;
    HWY_DYNAMIC_DISPATCH(hog_internal::GradientRow)
    (rows, C, wu, s.bin.get(), s.w0.get(), s.w1.get());
    float* cells = s.cells.get() + static_cast<size_t>(y - y_begin) * cell_stride;
    std::fill(cells, cells + cell_stride, 0.0f);
    const int32_t* bin = s.bin.get();
    const float* w0 = s.w0.get();
    const float* w1 = s.w1.get();
    // Quadrant by quadrant (8 pixels): pixel j votes into the left half of block q (slot
    // q + 1) and the right half of block q - 1 (slot q).
    for (int q = 0; q * 8 < wu; ++q) {
#pragma GCC unroll 8
      for (int j = 0; j < 8; ++j) {
        const int x = 8 * q + j;
        const int k0 = bin[x], k1 = k0 == kHogBins - 1 ? 0 : k0 + 1;
        const float v0 = w0[x], v1 = w1[x];
        float* acc = cells + (j & 1) * slots;
        float* a = acc + (q + 1) * 18;
        float* b = acc + q * 18;
        const float a0 = ax.w[0][j], a1 = ax.w[1][j], c0 = ax.w[0][j + 8], c1 = ax.w[1][j + 8];
        // Pixels 0-3 of a quadrant lie left of the centre of the block's cell 1 (weight 0 for
        // it), pixels 4-7 right of the centre of block q - 1's cell 0: 3 of the 4 weights are
        // non-zero, 6 votes instead of 8 (the votes are >= 0, so skipping + 0 changes nothing).
        a[k0] += v0 * a0, a[k1] += v1 * a0;
        if (j >= 4) a[9 + k0] += v0 * a1, a[9 + k1] += v1 * a1;
        if (j < 4) b[k0] += v0 * c0, b[k1] += v1 * c0;
        b[9 + k0] += v0 * c1, b[9 + k1] += v1 * c1;
      }
    }
    for (int i = 0; i < slots; ++i) cells[i] += cells[slots + i];
  }
  for (int by = b0; by < b1; ++by) {
    const float* base =
        s.cells.get() + static_cast<size_t>(kHogCellPixels * (by - b0)) * cell_stride;
    for (int bx = 0; bx < L.nbx; ++bx) {
      // t[cy][cx * 9 + k]: vertical sums with the weights of cell row cy.
      float t[2][18] = {};
      for (int i = 0; i < 16; ++i) {
        const float* h = base + static_cast<size_t>(i) * cell_stride + (bx + 1) * 18;
        const float v0 = ax.w[0][i], v1 = ax.w[1][i];
        for (int k = 0; k < 18; ++k) t[0][k] += v0 * h[k];
        for (int k = 0; k < 18; ++k) t[1][k] += v1 * h[k];
      }
      float hist[kHogBlockValues];
      for (int cx = 0; cx < 2; ++cx)
        for (int cy = 0; cy < 2; ++cy)
          for (int k = 0; k < kHogBins; ++k) hist[(cx * 2 + cy) * 9 + k] = t[cy][cx * 9 + k];
      // L2-Hys (OpenCV normalizeBlockHistogram).
      float sum = 0;
      for (float v : hist) sum += v * v;
      float scale = 1.0f / (std::sqrt(sum) + static_cast<float>(hog_internal::kL2HysEps1));
      const float clip = static_cast<float>(hog_internal::kL2HysClip);
      sum = 0;
      for (float& v : hist) {
        v = std::min(v * scale, clip);
        sum += v * v;
      }
      scale = 1.0f / (std::sqrt(sum) + static_cast<float>(hog_internal::kL2HysEps2));
      float* o = out + (static_cast<size_t>(bx) * out_nby + (by - b0)) * kHogBlockValues;
      for (int i = 0; i < kHogBlockValues; ++i) o[i] = hist[i] * scale;
    }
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
template <class P>
void LevelBlockStripe(ImageView<const P> src, Level& L, int b0, int b1, Scratch& s) {
  BlockStripe(src, L, b0, b1, s, L.blocks.get() + static_cast<size_t>(b0) * kHogBlockValues, L.nby);
}
void WindowStripe(Level& L, const HogModel& m, int r0, int r1) {
  ScoreWindows(L, L.blocks.get(), 0, L.nby, m, r0, r1, L.scores.data());
}

// A self-contained chunk: window rows [r0, r1) from its own block rows [r0, r1 + 14) in the
// worker's scratch (no other task reads them).
template <class P>
void LevelChunk(ImageView<const P> src, Level& L, const HogModel& m, int r0, int r1, Scratch& s) {
  const int b1 = r1 + kHogBlocksY - 1;
  BlockStripe(src, L, r0, b1, s, s.blocks.get(), b1 - r0);
  ScoreWindows(L, s.blocks.get(), r0, b1 - r0, m, r0, r1, L.scores.data());
}

size_t CellsNeeded(const Level& L, int block_rows) {
  return static_cast<size_t>(kHogCellPixels * block_rows + 8) * 2 * (L.nbx + 2) * 18;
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

}  // namespace

// ---- model ----

Result<HogModel> ParseHogModel(const std::string& text, const std::string& what) {
  constexpr size_t kNumbers = static_cast<size_t>(kHogDescriptorSize) + 1;
  std::vector<float> values;
  values.reserve(kNumbers);
  std::istringstream in(text);
  std::string line;
  int64_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream tokens(line);
    std::string tok;
    while (tokens >> tok) {
      errno = 0;
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      const std::string at = what + ": line " + std::to_string(line_no) + ": ";
      // A float weight: a value beyond float's range would become inf in the cast below.
      if (end == tok.c_str() || *end != '\0' || !std::isfinite(v) ||
          std::fabs(v) > std::numeric_limits<float>::max()) {
        return DataLossError(at + QuoteForMessage(tok) + " is not a finite number");
      }
      // Stop at the first surplus number: a 64 MiB file of numbers must not become 64 M floats.
      if (values.size() == kNumbers) {
        return DataLossError(what + ": a HOG model must have " + std::to_string(kNumbers) +
                             " numbers (3780 weights of a 64x128 window, then the bias), line " +
                             std::to_string(line_no) + " holds one more");
      }
      values.push_back(static_cast<float>(v));
    }
  }
  if (values.size() != kNumbers) {
    return DataLossError(what + ": a HOG model must have " + std::to_string(kNumbers) +
                         " numbers (3780 weights of a 64x128 window, then the bias), got " +
                         std::to_string(values.size()));
  }
  HogModel m;
  m.bias = values.back();
  values.pop_back();
  m.weights = std::move(values);
  return m;
}

Result<HogModel> LoadHogModel(const std::string& path) {
  Result<std::string> text = ReadFileBounded(path, kMaxTextFileBytes, "HOG model");
  if (!text.ok()) {
    if (text.status().code() == StatusCode::kNotFound) {
      return NotFoundError("HOG model " + path + ": cannot open (no such file)");
    }
    return Status(text.status().code(), "HOG model " + text.status().message());
  }
  return ParseHogModel(*text, "HOG model " + path);
}

const HogModel& DefaultPeopleHogModel() {
  static const HogModel model = [] {
    auto m = ParseHogModel(hog_embedded::kHogPeopleDefault, "embedded HOG people model");
    // The embedded text is checked by the tests; a failure here is a build defect.
    if (!m.ok()) std::abort();
    return std::move(*m);
  }();
  return model;
}

// ---- workspace ----

struct HogWorkspace::Impl {
  std::vector<Level> levels;
  std::vector<Scratch> scratch;
  int lanes = 0;

  Status PrepareScratch(int workers, int max_w, size_t cells) {
    if (lanes == 0) lanes = HWY_DYNAMIC_DISPATCH(hog_internal::LanesF32)();
    if (static_cast<int>(scratch.size()) < workers) scratch.resize(workers);
    for (int i = 0; i < workers; ++i) {
      PARVIS_RETURN_IF_ERROR(scratch[i].Prepare(max_w, cells, lanes));
    }
    return Status::Ok();
  }
};

HogWorkspace::HogWorkspace() : impl_(std::make_unique<Impl>()) {}
HogWorkspace::~HogWorkspace() = default;
HogWorkspace::HogWorkspace(HogWorkspace&&) noexcept = default;
HogWorkspace& HogWorkspace::operator=(HogWorkspace&&) noexcept = default;
HogWorkspace::Impl& WorkspaceImpl(HogWorkspace& w) { return *w.impl_; }

namespace {

// Block grid and window grid of a level whose grid starts at (ox, oy) and spans gw x gh pixels.
void SetGrid(Level& L, int ox, int oy, int gw, int gh) {
  L.ox = ox, L.oy = oy;
  L.nbx = gw / kHogCellPixels - 1;
  L.nby = gh / kHogCellPixels - 1;
  L.nwx = (gw - kHogWindowWidth) / kHogCellPixels + 1;
  L.nwy = (gh - kHogWindowHeight) / kHogCellPixels + 1;
}

template <class P>
Status CheckImage(const std::string& fn, ImageView<const P> image, const std::string& what) {
  if (image.empty()) {
    return InvalidArgumentError(fn + what + " must be non-empty, got " +
                                SizeText(image.width(), image.height()));
  }
  return Status::Ok();
}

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

// One unit of parallel work: block rows or window rows [r0, r1) of a level.
struct Task {
  int level, r0, r1;
};

// Splits [0, rows) into `parts` near-equal chunks (parts clipped to rows).
void Split(int level, int rows, int parts, std::vector<Task>& out) {
  parts = std::max(1, std::min(parts, rows));
  for (int p = 0; p < parts; ++p) {
    const int r0 = static_cast<int>(int64_t{rows} * p / parts);
    const int r1 = static_cast<int>(int64_t{rows} * (p + 1) / parts);
    if (r1 > r0) out.push_back({level, r0, r1});
  }
}

// The rounds of the schedule: each round lists (level, workers) items run side by side.
struct Round {
  std::vector<std::pair<int, int>> items;
};

// BFDH (paper, Fig. 4): level i is a rectangle of width w_i (workers) and height t_i / w_i,
// t_i = its pixel count (its time, up to a constant). w_i = ceil(2 P t_i / sum t), clipped to
// [1, P]: the fewest workers that bring the level's height down to half of a worker's fair
// share of the frame (a longer item would leave the other workers idle at the end). The
// rectangles, by decreasing height, go to the shelf with the least free width that holds them
// (best fit), or open a new shelf.
std::vector<Round> PackBfdh(const std::vector<Level>& levels, int n, int workers) {
  double total = 0;
  for (int i = 0; i < n; ++i) total += double(levels[i].w) * levels[i].h;
  struct Item {
    int level, width;
    double height;
  };
  std::vector<Item> items;
  for (int i = 0; i < n; ++i) {
    const double t = double(levels[i].w) * levels[i].h;
    int width = static_cast<int>(std::ceil(2.0 * workers * t / total - 1e-9));
    width = std::clamp(width, 1, std::min(workers, levels[i].nwy));
    items.push_back({i, width, t / width});
  }
  std::stable_sort(items.begin(), items.end(),
                   [](const Item& a, const Item& b) { return a.height > b.height; });
  std::vector<Round> rounds;
  std::vector<int> free_width;
  for (const Item& it : items) {
    int best = -1;
    for (int s = 0; s < static_cast<int>(rounds.size()); ++s) {
      if (free_width[s] >= it.width && (best < 0 || free_width[s] < free_width[best])) best = s;
    }
    if (best < 0) {
      rounds.push_back({});
      free_width.push_back(workers);
      best = static_cast<int>(rounds.size()) - 1;
    }
    rounds[best].items.push_back({it.level, it.width});
    free_width[best] -= it.width;
  }
  return rounds;
}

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
    const std::vector<Round> rounds = PackBfdh(W.levels, n, workers);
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

// ---- public entry points ----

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

Status CheckHogGroupOptions(const HogGroupOptions& o) {
  if (o.group_threshold < 0) {
    return InvalidArgumentError("GroupHogHits: group_threshold must be >= 0, got " +
                                std::to_string(o.group_threshold));
  }
  if (!(o.group_eps >= 0.0 && o.group_eps <= 1.0)) {
    return InvalidArgumentError("GroupHogHits: group_eps must be in [0, 1], got " +
                                NumText(o.group_eps));
  }
  return Status::Ok();
}

Status GroupHogHits(const std::vector<HogDetection>& hits, const HogGroupOptions& options,
                    std::vector<HogDetection>& groups) {
  PARVIS_RETURN_IF_ERROR(CheckHogGroupOptions(options));
  const int group_threshold = options.group_threshold;
  const double eps = options.group_eps;
  for (const HogDetection& h : hits) {
    if (!(std::isfinite(h.x) && std::isfinite(h.y) && h.w >= 0 && h.h >= 0 && std::isfinite(h.w) &&
          std::isfinite(h.h) && std::isfinite(h.score))) {
      return InvalidArgumentError(
          "GroupHogHits: hits must have finite coordinates and scores "
          "and sizes >= 0");
    }
  }
  groups.clear();
  auto by_score = [](const HogDetection& a, const HogDetection& b) {
    if (a.score != b.score) return a.score > b.score;
    if (a.y != b.y) return a.y < b.y;
    return a.x < b.x;
  };
  if (group_threshold == 0) {
    groups = hits;
    std::stable_sort(groups.begin(), groups.end(), by_score);
    return Status::Ok();
  }
  const int n = static_cast<int>(hits.size());
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  auto similar = [&](const HogDetection& a, const HogDetection& b) {
    const double delta = eps * (std::min(a.w, b.w) + std::min(a.h, b.h)) * 0.5;
    return std::abs(a.x - b.x) <= delta && std::abs(a.y - b.y) <= delta &&
           std::abs(a.x + a.w - b.x - b.w) <= delta && std::abs(a.y + a.h - b.y - b.h) <= delta;
  };
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (similar(hits[i], hits[j])) {
        const int a = find(i), b = find(j);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
      }
    }
  }
  // Clusters in order of their first hit; sums in hit order (deterministic).
  std::vector<int> cluster_of_root(n, -1);
  std::vector<HogDetection> mean;
  std::vector<int> count;
  for (int i = 0; i < n; ++i) {
    const int r = find(i);
    if (cluster_of_root[r] < 0) {
      cluster_of_root[r] = static_cast<int>(mean.size());
      mean.push_back({0, 0, 0, 0, hits[i].score});
      count.push_back(0);
    }
    HogDetection& m = mean[cluster_of_root[r]];
    m.x += hits[i].x, m.y += hits[i].y, m.w += hits[i].w, m.h += hits[i].h;
    m.score = std::max(m.score, hits[i].score);
    ++count[cluster_of_root[r]];
  }
  const int nc = static_cast<int>(mean.size());
  for (int c = 0; c < nc; ++c) {
    const double s = 1.0 / count[c];
    mean[c].x *= s, mean[c].y *= s, mean[c].w *= s, mean[c].h *= s;
  }
  for (int c = 0; c < nc; ++c) {
    const int n1 = count[c];
    if (n1 <= group_threshold) continue;
    const HogDetection& r1 = mean[c];
    bool inside = false;
    for (int k = 0; k < nc && !inside; ++k) {
      const int n2 = count[k];
      if (k == c || n2 <= group_threshold) continue;
      const HogDetection& r2 = mean[k];
      const double dx = r2.w * eps, dy = r2.h * eps;
      inside = r1.x >= r2.x - dx && r1.y >= r2.y - dy && r1.x + r1.w <= r2.x + r2.w + dx &&
               r1.y + r1.h <= r2.y + r2.h + dy && (n2 > std::max(3, n1) || n1 < 3);
    }
    if (!inside) groups.push_back(r1);
  }
  std::stable_sort(groups.begin(), groups.end(), by_score);
  return Status::Ok();
}

Status ResizeBilinear(ImageView<const Rgb8> src, ImageView<Rgb8> dst) {
  if (src.empty() || dst.empty()) {
    return InvalidArgumentError("ResizeBilinear: src and dst must be non-empty, got src " +
                                SizeText(src.width(), src.height()) + ", dst " +
                                SizeText(dst.width(), dst.height()));
  }
  Level L;
  L.w = dst.width(), L.h = dst.height();
  L.identity = false;
  ResizeAxis(src.width(), dst.width(), L.x0, L.xw);
  ResizeAxis(src.height(), dst.height(), L.y0, L.yw);
  L.x1.resize(L.w);
  for (int i = 0; i < L.w; ++i) L.x1[i] = std::min(L.x0[i] + 1, src.width() - 1);
  Scratch s;
  PARVIS_RETURN_IF_ERROR(s.Prepare(dst.width(), 0, 1));
  for (int y = 0; y < dst.height(); ++y) {
    uint8_t* row = reinterpret_cast<uint8_t*>(dst.Row(y));
    ResizedRow(src, L, y, s, [&](int i, int32_t v) { row[i] = static_cast<uint8_t>(v); });
  }
  return Status::Ok();
}

const char* HogSimdTarget() {
  return hwy::TargetName(HWY_DYNAMIC_DISPATCH(hog_internal::CompiledTarget)());
}

}  // namespace parvis
#endif  // HWY_ONCE
