// Bilinear resize of 8-bit images (grey and RGB), the one resize of every kernel: HOG's pyramid
// levels and the registration front end's pyramid.
//
// Contract: pixel centres aligned (source coordinate s = (d + 0.5) * src / dst - 0.5, clamped
// to [0, src - 1]), weights rounded to 11-bit fixed point per axis, the horizontal pass first
// (32-bit sums), then the vertical one, rounded once to nearest. Tolerance against OpenCV's
// cv::resize INTER_LINEAR_EXACT (tests/resize_oracle_test.cc): within 1 level per sample,
// identical at scale 1 and at 2x upscaling. Results do not depend on the executor's worker
// count.
//
// Two ways to use it:
//  - ResizeBilinear: a whole image into a caller-sized destination.
//  - ResizeTables + ResizeRowCache + ResizeRowInputs: one destination row at a time, for a
//    kernel that consumes rows as it makes them (HOG builds each level row on demand and never
//    stores the level). The tables are read-only once made and shared by all workers; each
//    worker has its own row cache.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis {

inline constexpr int kResizeWeightBits = 11;
inline constexpr int32_t kResizeWeightOne = 1 << kResizeWeightBits;
inline constexpr int kResizeShift = 2 * kResizeWeightBits;
inline constexpr int32_t kResizeRound = 1 << (kResizeShift - 1);

// The bilinear tables of one destination size: per destination column x the source columns
// x0[x] <= x1[x] and the weight xw[x] of x1 (out of kResizeWeightOne); per destination row y
// the source rows y0[y] <= y1[y] and the weight yw[y] of y1.
struct ResizeTables {
  int src_width = 0, src_height = 0, dst_width = 0, dst_height = 0;
  std::vector<int32_t> x0, x1, xw, y0, y1, yw;
};

// Fills `tables` for src -> dst. Errors (InvalidArgument) name the sizes when any is < 1 or
// above kMaxImagePixels.
PARVIS_API Status MakeResizeTables(int src_width, int src_height, int dst_width, int dst_height,
                                   ResizeTables& tables);

// A worker's cache of horizontal passes: the two most recent source rows (consecutive
// destination rows share a source row when downscaling by less than 2). Reset() between
// images or whenever the source changes.
struct ResizeRowCache {
  std::vector<int32_t> row[2];
  int tag[2] = {-1, -1};
  // Room for `samples` interleaved samples per row (dst_width * channels).
  void Prepare(size_t samples) {
    for (auto& r : row)
      if (r.size() < samples) r.assign(samples, 0);
    Reset();
  }
  void Reset() { tag[0] = tag[1] = -1; }
};

// The inputs of destination row y: the horizontal passes h0, h1 of its two source rows
// (interleaved samples, dst_width * channels) and their vertical weights. Sample i of the row
// is ResizeCombine(inputs, i).
struct ResizeRowInputs {
  const int32_t* h0;
  const int32_t* h1;
  int32_t w0, w1;
};

inline int32_t ResizeCombine(const ResizeRowInputs& in, int i) {
  return (in.h0[i] * in.w0 + in.h1[i] * in.w1 + kResizeRound) >> kResizeShift;
}

namespace resize_internal {
// The horizontal pass of source row sy, cached; never evicts row `keep`.
template <class P>
const int32_t* HorizontalPass(ImageView<const P> src, const ResizeTables& t, int sy, int keep,
                              ResizeRowCache& c) {
  constexpr int C = PixelTraits<P>::kChannels;
  for (int k = 0; k < 2; ++k)
    if (c.tag[k] == sy) return c.row[k].data();
  const int k = c.tag[0] == keep ? 1 : 0;
  int32_t* out = c.row[k].data();
  const uint8_t* row = reinterpret_cast<const uint8_t*>(src.Row(sy));
  const int32_t* x0 = t.x0.data();
  const int32_t* x1 = t.x1.data();
  const int32_t* xw = t.xw.data();
  for (int x = 0; x < t.dst_width; ++x) {
    const int a = x0[x] * C, b = x1[x] * C, w1 = xw[x], w0 = kResizeWeightOne - w1;
    for (int ch = 0; ch < C; ++ch) out[x * C + ch] = row[a + ch] * w0 + row[b + ch] * w1;
  }
  c.tag[k] = sy;
  return out;
}
}  // namespace resize_internal

// Row y's inputs. src must have the tables' source size and P 8-bit samples (uint8_t, Rgb8);
// the cache must be prepared for dst_width * channels samples. Not checked: the caller made
// the tables from src's size.
template <class P>
ResizeRowInputs ResizeRow(ImageView<const P> src, const ResizeTables& t, int y, ResizeRowCache& c) {
  const int sy0 = t.y0[y], sy1 = t.y1[y];
  const int32_t w1 = t.yw[y];
  const int32_t* h0 = resize_internal::HorizontalPass(src, t, sy0, sy1, c);
  const int32_t* h1 = w1 == 0 ? h0 : resize_internal::HorizontalPass(src, t, sy1, sy0, c);
  return {h0, h1, kResizeWeightOne - w1, w1};
}

// src resized into dst (both non-empty; the sizes are dst's), rows split in fixed stripes over
// `ex`. Errors (InvalidArgument) name the sizes.
PARVIS_API Status ResizeBilinear(ImageView<const uint8_t> src, ImageView<uint8_t> dst,
                                 Executor& ex);
PARVIS_API Status ResizeBilinear(ImageView<const Rgb8> src, ImageView<Rgb8> dst, Executor& ex);
// The same on the calling thread.
PARVIS_API Status ResizeBilinear(ImageView<const uint8_t> src, ImageView<uint8_t> dst);
PARVIS_API Status ResizeBilinear(ImageView<const Rgb8> src, ImageView<Rgb8> dst);

}  // namespace parvis
