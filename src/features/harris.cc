// Harris corners: argument checks, the per-worker line buffers, threading over fixed stripes of
// rows, and the merge (threshold relative to the maximum, sort, max_corners). The fused SIMD
// stripe kernel is in harris-inl.h; the reference in harris_ref.cc.
#include "parvis/features/harris.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "parvis/core/message_text.h"
#include "features/harris_internal.h"

#include <hwy/aligned_allocator.h>

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "features/harris-inl.h"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "features/harris-inl.h"

#if HWY_ONCE
namespace parvis {
namespace harris_internal {
HWY_EXPORT(LanesI32);
HWY_EXPORT(RunStripe);
HWY_EXPORT(CompiledTarget);
}  // namespace harris_internal

namespace {

using harris_internal::LineBuffers;

// Rows per stripe (the unit of work). Each stripe recomputes r response rows and window / 2
// product rows above and below itself; see docs/harris.md for the measured choice.
constexpr int kStripeRows = 64;
// Frames of at most this many pixels run on the calling thread: at 128x128 (two stripes,
// ~0.04 ms of work) waking a pool thread cost more than it saved (0.073 ms with 2 workers
// against 0.059 ms with 1, bench_harris, docs/harris.md).
constexpr int64_t kSerialPixels = 128 * 128;
// Double rows carry this many elements before column 0 and after the rounded width
// (>= kMaxNmsRadius, and 256 bytes keeps column 0 aligned for every vector width).
constexpr int kPadR = 32;

int RoundUp(int n, int m) { return (n + m - 1) / m * m; }

// Fewer candidates in a stripe than this are sorted by std::sort instead of SortByResponse:
// n log2 n comparisons against the radix sort's ~4000 fixed operations plus ~30 per corner.
constexpr size_t kRadixSortMinCorners = 256;

// Stable LSD radix sort (8 passes of 8 bits, a pass skipped when one bucket holds every key) of
// a stripe's candidates by response, descending. They arrive in raster order and equal
// responses keep it, so without subpixel (reported coordinates = the pixel) this is
// CornerOrder's order exactly. Every response must be > 0: positive doubles order as their bit
// patterns. (bench_harris, 1 thread: 640x480 HCD_3x3 CPU time 1.01-1.04 -> 0.96 ms.)
void SortByResponse(std::vector<HarrisCorner>& c, std::vector<HarrisCorner>& scratch) {
  const size_t n = c.size();
  auto key = [](const HarrisCorner& k) { return ~std::bit_cast<uint64_t>(k.response); };
  uint32_t count[8][256] = {};
  for (const HarrisCorner& k : c) {
    const uint64_t v = key(k);
    for (int b = 0; b < 8; ++b) ++count[b][(v >> (8 * b)) & 0xff];
  }
  scratch.resize(n);
  HarrisCorner* src = c.data();
  HarrisCorner* dst = scratch.data();
  for (int b = 0; b < 8 && n > 1; ++b) {
    uint32_t* h = count[b];
    if (h[(key(src[0]) >> (8 * b)) & 0xff] == n) continue;
    uint32_t sum = 0;
    for (int i = 0; i < 256; ++i) {
      const uint32_t t = h[i];
      h[i] = sum;
      sum += t;
    }
    for (size_t i = 0; i < n; ++i) dst[h[(key(src[i]) >> (8 * b)) & 0xff]++] = src[i];
    std::swap(src, dst);
  }
  if (src != c.data()) std::copy(src, src + n, c.data());
}

}  // namespace

struct HarrisWorkspace::Impl {
  int wv = 0, pad_i = 0, r = 0;
  std::vector<hwy::AlignedFreeUniquePtr<int32_t[]>> ints;
  std::vector<hwy::AlignedFreeUniquePtr<double[]>> doubles;
  std::vector<LineBuffers> lines;
  std::vector<std::vector<HarrisCorner>> candidates;  // per stripe
  std::vector<double> max_response;                    // per stripe
  std::vector<std::vector<HarrisCorner>> sort_scratch;  // per worker: SortByResponse's buffer
  std::vector<size_t> runs;                            // merge: run boundaries in the output
  std::vector<HarrisCorner> merge_buffer;              // merge: the other ping-pong half

  // pad_i_: harris_internal::PadI of the dispatched target's lanes (a test may switch targets).
  Status Prepare(int wv_, int pad_i_, int r_, int workers, int stripes) {
    if (wv_ != wv || pad_i_ != pad_i || r_ != r) {
      ints.clear(), doubles.clear(), lines.clear();
      wv = wv_, pad_i = pad_i_, r = r_;
    }
    const size_t irow = size_t(pad_i) + wv + pad_i;   // padded int32 row
    const size_t drow = size_t(kPadR) + wv + kPadR;   // padded double row
    const int nd = 2 * r + 1;
    const size_t iwords = 8 * irow + 15 * size_t(wv);
    const size_t dwords = 2 * nd * drow;
    while (static_cast<int>(lines.size()) < workers) {
      auto iw = hwy::AllocateAligned<int32_t>(iwords);
      auto dw = hwy::AllocateAligned<double>(dwords);
      if (!iw || !dw) {
        return InternalError("HarrisCorners: out of memory for " +
                             std::to_string(iwords * 4 + dwords * 8) +
                             " bytes of line buffers per worker");
      }
      std::memset(iw.get(), 0, iwords * 4);
      std::memset(dw.get(), 0, dwords * 8);
      LineBuffers b{};
      b.pad_i = pad_i;
      int32_t* p = iw.get();
      for (int i = 0; i < 3; ++i, p += irow) b.img[i] = p + pad_i;
      b.vs = p + pad_i, p += irow;
      b.vd = p + pad_i, p += irow;
      for (int i = 0; i < 3; ++i, p += irow) b.prod[i] = p + pad_i;
      for (int s = 0; s < 5; ++s)
        for (int c = 0; c < 3; ++c, p += wv) b.hsum[s][c] = p;
      double* q = dw.get();
      for (int i = 0; i < nd; ++i, q += drow) b.resp[i] = q + kPadR;
      for (int i = 0; i < nd; ++i, q += drow) b.hmax[i] = q + kPadR;
      ints.push_back(std::move(iw));
      doubles.push_back(std::move(dw));
      lines.push_back(b);
    }
    if (static_cast<int>(sort_scratch.size()) < workers) sort_scratch.resize(workers);
    if (static_cast<int>(candidates.size()) < stripes) candidates.resize(stripes);
    max_response.assign(stripes, 0.0);
    return Status::Ok();
  }
};

HarrisWorkspace::HarrisWorkspace() : impl_(std::make_unique<Impl>()) {}
HarrisWorkspace::~HarrisWorkspace() = default;
HarrisWorkspace::HarrisWorkspace(HarrisWorkspace&&) noexcept = default;
HarrisWorkspace& HarrisWorkspace::operator=(HarrisWorkspace&&) noexcept = default;
HarrisWorkspace::Impl& WorkspaceImpl(HarrisWorkspace& w) { return *w.impl_; }

Status CheckHarrisOptions(const HarrisOptions& o, int width, int height) {
  const std::string fn = "HarrisCorners: ";
  if (o.window != 3 && o.window != 5) {
    return InvalidArgumentError(fn + "window must be 3 or 5, got " + std::to_string(o.window));
  }
  if (width < o.window || height < o.window) {
    return InvalidArgumentError(fn + "image must be at least window x window (" +
                                std::to_string(o.window) + "x" + std::to_string(o.window) +
                                "), got " + std::to_string(width) + "x" +
                                std::to_string(height));
  }
  if (!(o.k >= 0.0 && o.k < 0.25)) {
    return InvalidArgumentError(fn + "k must be in [0, 0.25), got " + NumText(o.k));
  }
  if (!(o.threshold >= 0.0) || !std::isfinite(o.threshold)) {
    return InvalidArgumentError(fn + "threshold must be finite and >= 0, got " +
                                NumText(o.threshold));
  }
  if (!(o.relative_threshold >= 0.0 && o.relative_threshold <= 1.0)) {
    return InvalidArgumentError(fn + "relative_threshold must be in [0, 1], got " +
                                NumText(o.relative_threshold));
  }
  if (o.nms_radius < 1 || o.nms_radius > harris_internal::kMaxNmsRadius) {
    return InvalidArgumentError(fn + "nms_radius must be in [1, " +
                                std::to_string(harris_internal::kMaxNmsRadius) + "], got " +
                                std::to_string(o.nms_radius));
  }
  if (o.max_corners < 0) {
    return InvalidArgumentError(fn + "max_corners must be >= 0 (0 = all), got " +
                                std::to_string(o.max_corners));
  }
  return Status::Ok();
}

namespace {

Status Check(const std::string& fn, ImageView<const uint8_t> image, const HarrisOptions& o) {
  const Status st =
      CheckHarrisOptions(o, image.empty() ? 0 : image.width(), image.empty() ? 0 : image.height());
  if (st.ok()) return st;
  return Status(st.code(), fn + st.message().substr(std::string("HarrisCorners: ").size()));
}

// Runs the stripe kernel over every stripe; per-stripe candidates and maxima in the workspace.
Status RunStripes(ImageView<const uint8_t> image, const HarrisOptions& o, Executor& ex,
                  bool corners, ImageView<double> response, HarrisWorkspace::Impl& W) {
  const int w = image.width(), h = image.height();
  const int lanes = HWY_DYNAMIC_DISPATCH(harris_internal::LanesI32)();
  const int stripes = (h + kStripeRows - 1) / kStripeRows;
  PARVIS_RETURN_IF_ERROR(W.Prepare(RoundUp(w, lanes), harris_internal::PadI(lanes), o.nms_radius,
                                   ex.ActiveWorkers(), stripes));
  harris_internal::StripeArgs a;
  a.image = image;
  a.window = o.window, a.r = o.nms_radius, a.wv = W.wv;
  a.k = o.k, a.scale = harris_internal::ResponseScale(o.window), a.threshold = o.threshold;
  a.relative_threshold = o.relative_threshold;
  a.subpixel = o.subpixel, a.corners = corners, a.response = response;
  auto stripe = [&](int y0, int y1, int worker) {
    const int s = y0 / kStripeRows;
    std::vector<HarrisCorner>& c = W.candidates[s];
    c.clear();
    harris_internal::StripeOut out{&c, 0.0};
    HWY_DYNAMIC_DISPATCH(harris_internal::RunStripe)(a, W.lines[worker], y0, y1, out);
    W.max_response[s] = out.max_response;
    if (!corners) return;
    // The kernel's running threshold saw only the rows above; the stripe's own maximum is a
    // lower bound of the image's, so tau >= bound and whatever is <= bound can never be a
    // corner: dropping it before the sort (a third to a half of a textured stripe's
    // candidates) is exact.
    const double bound = std::max(o.threshold, o.relative_threshold * out.max_response);
    c.erase(std::remove_if(c.begin(), c.end(),
                           [bound](const HarrisCorner& k) { return !(k.response > bound); }),
            c.end());
    // bound >= 0, so every response left is > 0, as SortByResponse needs.
    // The radix sort's fixed cost (8 x 256 counters cleared and summed) is more than a
    // comparison sort of a few hundred corners; CornerOrder is the same order (see above).
    if (o.subpixel || c.size() < kRadixSortMinCorners) {
      harris_internal::SortCorners(c, 0);
    } else {
      SortByResponse(c, W.sort_scratch[worker]);
    }
  };
  // A frame of a few stripes is done before a sleeping pool thread is up: run it on the
  // calling thread (the same stripes, so the same result).
  if (int64_t{w} * h <= kSerialPixels || ex.ActiveWorkers() == 1) {
    for (int y0 = 0; y0 < h; y0 += kStripeRows) stripe(y0, std::min(h, y0 + kStripeRows), 0);
  } else {
    ex.ParallelForStripes(h, kStripeRows, stripe);
  }
  return Status::Ok();
}

}  // namespace

Status HarrisCorners(ImageView<const uint8_t> image, const HarrisOptions& o, Executor& ex,
                     std::vector<HarrisCorner>& corners, HarrisStats* stats) {
  HarrisWorkspace ws;
  return HarrisCorners(image, o, ex, corners, ws, stats);
}

Status HarrisCorners(ImageView<const uint8_t> image, const HarrisOptions& o, Executor& ex,
                     std::vector<HarrisCorner>& corners, HarrisWorkspace& workspace,
                     HarrisStats* stats) {
  PARVIS_RETURN_IF_ERROR(Check("HarrisCorners: ", image, o));
  HarrisWorkspace::Impl& W = WorkspaceImpl(workspace);
  PARVIS_RETURN_IF_ERROR(RunStripes(image, o, ex, true, ImageView<double>(), W));
  const int stripes = (image.height() + kStripeRows - 1) / kStripeRows;
  double max_r = W.max_response[0];
  for (int s = 0; s < stripes; ++s) max_r = std::max(max_r, W.max_response[s]);
  const double tau = std::max(o.threshold, o.relative_threshold * max_r);
  // Each stripe's candidates are sorted (in its task) in the order of SortCorners, so the
  // corners above tau are a prefix of each; the prefixes are gathered and merged pairwise
  // (log2(stripes) passes of std::merge, ping-pong with the workspace buffer). The order is
  // total on distinct pixels, so this equals SortCorners of their union.
  // Only the first max_corners of a stripe can be among the first max_corners of the image.
  std::vector<size_t>& runs = W.runs;  // run i is [runs[i], runs[i + 1])
  runs.assign(1, 0);
  corners.clear();
  int64_t above = 0;
  for (int s = 0; s < stripes; ++s) {
    const auto& c = W.candidates[s];
    auto end = std::partition_point(c.begin(), c.end(),
                                    [&](const HarrisCorner& k) { return k.response > tau; });
    above += end - c.begin();
    if (o.max_corners > 0 && end - c.begin() > o.max_corners) end = c.begin() + o.max_corners;
    if (end == c.begin()) continue;
    corners.insert(corners.end(), c.begin(), end);
    runs.push_back(corners.size());
  }
  std::vector<HarrisCorner>& other = W.merge_buffer;
  while (runs.size() > 2) {
    other.resize(corners.size());
    size_t out = 1;
    for (size_t i = 0; i + 1 < runs.size(); i += 2) {
      const size_t a = runs[i], b = runs[i + 1];
      const size_t e = i + 2 < runs.size() ? runs[i + 2] : b;
      std::merge(corners.begin() + a, corners.begin() + b, corners.begin() + b,
                 corners.begin() + e, other.begin() + a, harris_internal::CornerOrder());
      runs[out++] = e;
    }
    runs.resize(out);
    corners.swap(other);
  }
  if (o.max_corners > 0 && corners.size() > size_t(o.max_corners)) corners.resize(o.max_corners);
  if (stats) *stats = {max_r, tau, above};
  return Status::Ok();
}

Status HarrisResponse(ImageView<const uint8_t> image, const HarrisOptions& o, Executor& ex,
                      ImageView<double> response) {
  PARVIS_RETURN_IF_ERROR(Check("HarrisResponse: ", image, o));
  if (response.width() != image.width() || response.height() != image.height()) {
    return InvalidArgumentError("HarrisResponse: response size " +
                                std::to_string(response.width()) + "x" +
                                std::to_string(response.height()) + " must equal image size " +
                                std::to_string(image.width()) + "x" +
                                std::to_string(image.height()));
  }
  HarrisWorkspace ws;
  return RunStripes(image, o, ex, false, response, WorkspaceImpl(ws));
}

const char* HarrisSimdTarget() {
  return hwy::TargetName(HWY_DYNAMIC_DISPATCH(harris_internal::CompiledTarget)());
}

}  // namespace parvis
#endif  // HWY_ONCE
