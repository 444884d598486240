// Bilinear resize (contract in include/parvis/core/resize.h).
#include "parvis/core/resize.h"

#include <cmath>
#include <string>

#include "parvis/core/message_text.h"

namespace parvis {
namespace {

// dst index -> (i0, i1, weight of i1) along one axis.
void Axis(int src, int dst, std::vector<int32_t>& i0, std::vector<int32_t>& i1,
          std::vector<int32_t>& w1) {
  i0.resize(dst);
  i1.resize(dst);
  w1.resize(dst);
  const double scale = static_cast<double>(src) / dst;
  for (int d = 0; d < dst; ++d) {
    double s = (d + 0.5) * scale - 0.5;
    if (s < 0) s = 0;
    int k = static_cast<int>(std::floor(s));
    double a = s - k;
    if (k >= src - 1) k = src - 1, a = 0;
    i0[d] = k;
    i1[d] = std::min(k + 1, src - 1);
    w1[d] = static_cast<int32_t>(std::lround(a * kResizeWeightOne));
  }
}

template <class P>
Status CheckSizes(ImageView<const P> src, ImageView<P> dst) {
  if (src.empty() || dst.empty()) {
    return InvalidArgumentError("ResizeBilinear: src and dst must be non-empty, got src " +
                                SizeText(src.width(), src.height()) + ", dst " +
                                SizeText(dst.width(), dst.height()));
  }
  return Status::Ok();
}

// Destination rows [y0, y1) with one cache (the caller's stripe).
template <class P>
void ResizeRows(ImageView<const P> src, ImageView<P> dst, const ResizeTables& t, int y0, int y1,
                ResizeRowCache& cache) {
  const int n = dst.width() * PixelTraits<P>::kChannels;
  for (int y = y0; y < y1; ++y) {
    const ResizeRowInputs in = ResizeRow(src, t, y, cache);
    uint8_t* out = reinterpret_cast<uint8_t*>(dst.Row(y));
    for (int i = 0; i < n; ++i) out[i] = static_cast<uint8_t>(ResizeCombine(in, i));
  }
}

template <class P>
Status Resize(ImageView<const P> src, ImageView<P> dst, Executor* ex) {
  PARVIS_RETURN_IF_ERROR(CheckSizes(src, dst));
  ResizeTables t;
  PARVIS_RETURN_IF_ERROR(MakeResizeTables(src.width(), src.height(), dst.width(), dst.height(), t));
  const size_t samples = static_cast<size_t>(dst.width()) * PixelTraits<P>::kChannels;
  if (!ex) {
    ResizeRowCache cache;
    cache.Prepare(samples);
    ResizeRows(src, dst, t, 0, dst.height(), cache);
    return Status::Ok();
  }
  // A cache per stripe: a row's value never depends on what the cache held before.
  ex->ParallelForStripes(dst.height(), 16, [&](int y0, int y1, int) {
    ResizeRowCache cache;
    cache.Prepare(samples);
    ResizeRows(src, dst, t, y0, y1, cache);
  });
  return Status::Ok();
}

}  // namespace

Status MakeResizeTables(int src_width, int src_height, int dst_width, int dst_height,
                        ResizeTables& t) {
  PARVIS_RETURN_IF_ERROR(CheckImageSize(src_width, src_height, "MakeResizeTables: source"));
  PARVIS_RETURN_IF_ERROR(CheckImageSize(dst_width, dst_height, "MakeResizeTables: destination"));
  t.src_width = src_width, t.src_height = src_height;
  t.dst_width = dst_width, t.dst_height = dst_height;
  Axis(src_width, dst_width, t.x0, t.x1, t.xw);
  Axis(src_height, dst_height, t.y0, t.y1, t.yw);
  return Status::Ok();
}

Status ResizeBilinear(ImageView<const uint8_t> src, ImageView<uint8_t> dst, Executor& ex) {
  return Resize(src, dst, &ex);
}
Status ResizeBilinear(ImageView<const Rgb8> src, ImageView<Rgb8> dst, Executor& ex) {
  return Resize(src, dst, &ex);
}
Status ResizeBilinear(ImageView<const uint8_t> src, ImageView<uint8_t> dst) {
  return Resize(src, dst, nullptr);
}
Status ResizeBilinear(ImageView<const Rgb8> src, ImageView<Rgb8> dst) {
  return Resize(src, dst, nullptr);
}

}  // namespace parvis
