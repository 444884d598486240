// Cost-volume filtering stereo: argument checks, per-frame guide statistics, threading over
// disparity slices, and the post-processing (left-right check, fill, weighted median).
// The per-slice SIMD body is in cvf-inl.h.
#include "parvis/stereo/cvf.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <new>
#include <string>
#include <vector>

#include "parvis/core/message_text.h"
#include "core/checked_alloc.h"
#include "stereo/cvf_internal.h"
#include "stereo/lr_check.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "stereo/cvf-inl.h"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "stereo/cvf-inl.h"

#if HWY_ONCE
namespace parvis {
namespace cvf_internal {
HWY_EXPORT(FilterSliceLanes);
HWY_EXPORT(LanesPerGroup);
HWY_EXPORT(WeightedMedian);
HWY_EXPORT(CompiledTarget);
}  // namespace cvf_internal

namespace {

using cvf_internal::CostParams;
using cvf_internal::PaddedWidth;
using cvf_internal::ViewPlanes;
using internal::AllocateAlignedChecked;
using internal::CheckedMulSize;

template <typename T>
Status ZeroedArray(size_t n, const std::string& what, hwy::AlignedFreeUniquePtr<T[]>* out) {
  PARVIS_RETURN_IF_ERROR(AllocateAlignedChecked(n, what, out));
  std::fill(out->get(), out->get() + n, T{0});
  return Status::Ok();
}

Status SizeOverflow(const std::string& what) {
  return InternalError("StereoCvf: the size of the " + what + " overflows size_t");
}

// Sum over the clipped (2r+1)^2 window, in double, by a separable running sum; divided by
// the number of pixels inside. `value(x, y)` gives the input.
template <typename F>
void BoxMeanDouble(int w, int h, int r, F value, double* out) {
  std::vector<double> col(w, 0.0);
  std::vector<double> prefix(w + 1);
  // col[x] = sum of value(x, y') for y' in the window of row y, updated row by row.
  for (int y = 0; y < std::min(h, r + 1); ++y)
    for (int x = 0; x < w; ++x) col[x] += value(x, y);
  for (int y = 0; y < h; ++y) {
    if (y > 0) {
      if (y + r < h)
        for (int x = 0; x < w; ++x) col[x] += value(x, y + r);
      if (y - r - 1 >= 0)
        for (int x = 0; x < w; ++x) col[x] -= value(x, y - r - 1);
    }
    prefix[0] = 0;
    for (int x = 0; x < w; ++x) prefix[x + 1] = prefix[x] + col[x];
    const int ny = std::min(h - 1, y + r) - std::max(0, y - r) + 1;
    for (int x = 0; x < w; ++x) {
      const int x0 = std::max(0, x - r), x1 = std::min(w - 1, x + r);
      out[static_cast<size_t>(y) * w + x] = (prefix[x1 + 1] - prefix[x0]) / ((x1 - x0 + 1) * ny);
    }
  }
}

// Colour planes, gradient and guide statistics of one view, in double, stored as float.
// Lives in the workspace: buffers are reallocated only when the image size changes.
class ViewBuilder {
 public:
  // margin: columns each side of the margin planes (>= D + lanes); lanes: LanesPerGroup() of
  // the dispatched target. A failure (out of memory; std::bad_alloc from the double planes)
  // leaves the builder to be reset by Reset().
  Status Prepare(ImageView<const Rgb8> img, int r, double eps, int margin, int lanes) {
    img_ = img;
    r_ = r;
    eps_ = eps;
    const int w = img.width(), h = img.height();
    ViewPlanes& v = v_;
    if (v.w != w || v.h != h || v.margin < margin || lanes != lanes_) {
      const int new_margin = PaddedWidth(margin, lanes);
      const int mstride = w + 2 * new_margin;
      size_t floats = 0;
      if (!CheckedMulSize({static_cast<size_t>(mstride), static_cast<size_t>(h), 4}, &floats)) {
        return SizeOverflow("margin planes");
      }
      mstorage_floats_ = 0;
      PARVIS_RETURN_IF_ERROR(
          AllocateAlignedChecked(floats, "StereoCvf: margin planes", &v.mstorage));
      mstorage_floats_ = floats;
      v.margin = new_margin;
      v.mstride = mstride;
      for (int c = 0; c < 4; ++c) v.mc[c] = v.mstorage.get() + static_cast<size_t>(v.mstride) * h * c;
    }
    if (v.w != w || v.h != h || lanes != lanes_) {
      v.w = v.h = 0;  // not ready until every buffer below exists
      lanes_ = 0;
      const int stride = PaddedWidth(w, lanes);
      size_t plane = 0, floats = 0;
      // Zeroed once: the padding past w must read as zero and is never written afterwards.
      // Two vectors of slack at the end let the weighted median load whole vectors.
      const size_t slack = 2 * static_cast<size_t>(cvf_internal::RowPadFloats(lanes));
      if (!CheckedMulSize({static_cast<size_t>(stride), static_cast<size_t>(h)}, &plane) ||
          !CheckedMulSize({plane, 13}, &floats) ||
          !internal::CheckedAddSize(floats, slack, &floats)) {
        return SizeOverflow("guide planes");
      }
      storage_floats_ = 0;
      PARVIS_RETURN_IF_ERROR(ZeroedArray<float>(floats, "StereoCvf: guide planes", &v.storage));
      storage_floats_ = floats;
      v.stride = stride;
      float* p = v.storage.get();
      for (auto& c : v.c) c = p, p += plane;
      v.grad = p, p += plane;
      for (auto& m : v.mean) m = p, p += plane;
      for (auto& i : v.inv) i = p, p += plane;
      const size_t n = static_cast<size_t>(w) * h;
      for (auto& c : rgb_) c.resize(n);
      for (auto& m : stats_) m.resize(n);
      v.w = w;
      v.h = h;
    }
    lanes_ = lanes;
    return Status::Ok();
  }
  // Forgets the sizes, so the next Prepare rebuilds every buffer (frees nothing, cannot fail).
  void Reset() { v_.w = v_.h = v_.margin = lanes_ = 0; }
  // Bytes of the buffers held now.
  size_t Bytes() const {
    size_t n = (storage_floats_ + mstorage_floats_) * sizeof(float);
    for (const auto& c : rgb_) n += c.capacity() * sizeof(double);
    for (const auto& m : stats_) n += m.capacity() * sizeof(double);
    return n;
  }
  const ViewPlanes& planes() const { return v_; }

  // Task 0: colour and gradient planes (needed by every other task).
  void BuildColour() {
    const int w = v_.w, h = v_.h;
    std::vector<double> grey(w);
    for (int y = 0; y < h; ++y) {
      const Rgb8* row = img_.Row(y);
      for (int x = 0; x < w; ++x) {
        const double rgb[3] = {row[x].r / 255.0, row[x].g / 255.0, row[x].b / 255.0};
        for (int c = 0; c < 3; ++c) {
          rgb_[c][static_cast<size_t>(y) * w + x] = rgb[c];
          v_.c[c][static_cast<size_t>(y) * v_.stride + x] =
              static_cast<float>(rgb[c] - cvf_internal::kColourShift);
        }
        grey[x] = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2];
      }
      for (int x = 0; x < w; ++x) {
        v_.grad[static_cast<size_t>(y) * v_.stride + x] =
            static_cast<float>(0.5 * (grey[std::min(x + 1, w - 1)] - grey[std::max(x - 1, 0)]));
      }
      // Margin copies: the edge value replicated into the margins (the kReplicate border).
      const float* src[4] = {v_.c[0], v_.c[1], v_.c[2], v_.grad};
      for (int c = 0; c < 4; ++c) {
        const float* in = src[c] + static_cast<size_t>(y) * v_.stride;
        float* out = v_.mc[c] + static_cast<size_t>(y) * v_.mstride;
        std::fill(out, out + v_.margin, in[0]);
        std::copy(in, in + w, out + v_.margin);
        std::fill(out + v_.margin + w, out + v_.mstride, in[w - 1]);
      }
    }
  }

  // Tasks 0..8: the box means of I_c (3) and I_i I_j (6).
  void BuildStat(int k) {
    static constexpr int kPairs[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
    const int w = v_.w;
    if (k < 3) {
      const double* c = rgb_[k].data();
      BoxMeanDouble(v_.w, v_.h, r_, [&](int x, int y) { return c[static_cast<size_t>(y) * w + x]; },
                    stats_[k].data());
    } else {
      const double* a = rgb_[kPairs[k - 3][0]].data();
      const double* b = rgb_[kPairs[k - 3][1]].data();
      BoxMeanDouble(
          v_.w, v_.h, r_,
          [&](int x, int y) {
            const size_t i = static_cast<size_t>(y) * w + x;
            return a[i] * b[i];
          },
          stats_[k].data());
    }
  }

  // Rows [y0, y1): means and the inverse of cov + eps I.
  void BuildInverse(int y0, int y1) {
    const int w = v_.w;
    for (int y = y0; y < y1; ++y) {
      for (int x = 0; x < w; ++x) {
        const size_t i = static_cast<size_t>(y) * w + x;
        const size_t o = static_cast<size_t>(y) * v_.stride + x;
        const double m0 = stats_[0][i], m1 = stats_[1][i], m2 = stats_[2][i];
        const double a = stats_[3][i] - m0 * m0 + eps_, b = stats_[4][i] - m0 * m1,
                     c = stats_[5][i] - m0 * m2, d = stats_[6][i] - m1 * m1 + eps_,
                     e = stats_[7][i] - m1 * m2, f = stats_[8][i] - m2 * m2 + eps_;
        const double i00 = d * f - e * e, i01 = c * e - b * f, i02 = b * e - c * d;
        const double i11 = a * f - c * c, i12 = b * c - a * e, i22 = a * d - b * b;
        const double inv_det = 1.0 / (a * i00 + b * i01 + c * i02);
        v_.mean[0][o] = static_cast<float>(m0 - cvf_internal::kColourShift);
        v_.mean[1][o] = static_cast<float>(m1 - cvf_internal::kColourShift);
        v_.mean[2][o] = static_cast<float>(m2 - cvf_internal::kColourShift);
        v_.inv[0][o] = static_cast<float>(i00 * inv_det);
        v_.inv[1][o] = static_cast<float>(i01 * inv_det);
        v_.inv[2][o] = static_cast<float>(i02 * inv_det);
        v_.inv[3][o] = static_cast<float>(i11 * inv_det);
        v_.inv[4][o] = static_cast<float>(i12 * inv_det);
        v_.inv[5][o] = static_cast<float>(i22 * inv_det);
      }
    }
  }

 private:
  ImageView<const Rgb8> img_;
  int r_ = 0;
  double eps_ = 0;
  int lanes_ = 0;  // the vector width the planes are padded for
  ViewPlanes v_;
  size_t storage_floats_ = 0, mstorage_floats_ = 0;
  std::vector<double> rgb_[3];
  std::vector<double> stats_[9];
};

struct WorkerState {
  cvf_internal::LaneScratch lanes;
  hwy::AlignedFreeUniquePtr<float[]> planes;  // best, best_d for the left and right views
  float* best[2] = {};
  float* best_d[2] = {};
  // Whether this frame's winner planes of view v hold anything yet: the first group a worker
  // filters overwrites them, which saves clearing them every frame.
  bool touched[2] = {false, false};
  size_t floats = 0;  // held by lanes.storage and planes
  std::vector<float> median;  // the weighted median's histograms and window weights
};

Status AllocateWorker(int w, int h, int r, int N, WorkerState& ws) {
  const int stride = PaddedWidth(w, N);
  const int ring = 2 * r + 2;
  cvf_internal::LaneScratch& l = ws.lanes;
  l.lanes = N, l.w = w, l.r = r;
  const size_t n = static_cast<size_t>(N);
  size_t row = 0, vline = 0, rings = 0, vlines = 0, rows = 0, lane_floats = 0, plane = 0,
         planes = 0;
  // row * ring * 5 + vline * 8 + row * 4 + N floats, each step checked.
  if (!CheckedMulSize({static_cast<size_t>(w), n}, &row) ||
      !CheckedMulSize({static_cast<size_t>(w) + 2 * static_cast<size_t>(r), n}, &vline) ||
      !CheckedMulSize({row, static_cast<size_t>(ring), 5}, &rings) ||
      !CheckedMulSize({vline, 8}, &vlines) || !CheckedMulSize({row, 4}, &rows) ||
      !internal::CheckedAddSize(rings, vlines, &lane_floats) ||
      !internal::CheckedAddSize(lane_floats, rows, &lane_floats) ||
      !internal::CheckedAddSize(lane_floats, n, &lane_floats) ||
      !CheckedMulSize({static_cast<size_t>(stride), static_cast<size_t>(h)}, &plane) ||
      !CheckedMulSize({plane, 4}, &planes)) {
    return SizeOverflow("per-worker scratch");
  }
  PARVIS_RETURN_IF_ERROR(
      ZeroedArray<float>(lane_floats, "StereoCvf: per-worker filter rows", &l.storage));
  float* q = l.storage.get();
  l.cost_ring = q, q += row * ring;
  l.ab_ring = q, q += row * ring * 4;
  l.v1 = q, q += vline * 4;
  l.v2 = q, q += vline * 4;
  l.s = q, q += row * 4;
  l.q = q;
  PARVIS_RETURN_IF_ERROR(
      AllocateAlignedChecked(planes, "StereoCvf: per-worker winner planes", &ws.planes));
  ws.floats = lane_floats + planes;
  for (int v = 0; v < 2; ++v) {
    ws.best[v] = ws.planes.get() + plane * (2 * v);
    ws.best_d[v] = ws.planes.get() + plane * (2 * v + 1);
  }
  return Status::Ok();
}

std::vector<float> InverseCounts(int n, int padded, int r) {
  std::vector<float> inv(padded, 0.0f);
  for (int i = 0; i < n; ++i) {
    inv[i] = 1.0f / static_cast<float>(std::min(n - 1, i + r) - std::max(0, i - r) + 1);
  }
  return inv;
}

}  // namespace

// Everything StereoCvf needs between frames; sized on first use and on size changes.
struct CvfWorkspace::Impl {
  int w = 0, h = 0, r = 0, lanes = 0;
  ViewBuilder builders[2];
  std::vector<WorkerState> workers;
  std::vector<float> icx, icy;
  hwy::AlignedFreeUniquePtr<float[]> volume;
  size_t volume_floats = 0;
  std::vector<int> disp[2];
  std::vector<uint8_t> ok;
  std::vector<int> filled;
  std::vector<int64_t> bad_per_stripe;
  std::vector<float> spatial;

  // Vectors may throw std::bad_alloc; StereoCvf catches it and calls Reset(). lanes_:
  // LanesPerGroup() of the dispatched target (a test may switch targets between frames).
  Status Prepare(int w_, int h_, int r_, int lanes_, int num_workers) {
    if (w_ != w || h_ != h || r_ != r || lanes_ != lanes) {
      w = h = r = lanes = 0;  // not ready until every buffer below exists
      workers.clear();
      const int stride = PaddedWidth(w_, lanes_);
      icx = InverseCounts(w_, stride, r_);
      icy = InverseCounts(h_, h_, r_);
      const size_t n = static_cast<size_t>(w_) * h_;
      for (auto& d : disp) d.resize(n);
      ok.resize(n);
      filled.resize(n);
      bad_per_stripe.resize((h_ + 15) / 16);
      w = w_, h = h_, r = r_, lanes = lanes_;
    }
    while (static_cast<int>(workers.size()) < num_workers) {
      workers.emplace_back();
      const Status s = AllocateWorker(w, h, r, lanes, workers.back());
      if (!s.ok()) {
        workers.pop_back();
        return s;
      }
    }
    return Status::Ok();
  }

  // Bytes of every buffer held now.
  size_t Bytes() const {
    size_t n = builders[0].Bytes() + builders[1].Bytes() + volume_floats * sizeof(float);
    for (const WorkerState& s : workers) n += (s.floats + s.median.capacity()) * sizeof(float);
    n += (icx.capacity() + icy.capacity() + spatial.capacity()) * sizeof(float);
    n += (disp[0].capacity() + disp[1].capacity() + filled.capacity()) * sizeof(int);
    n += ok.capacity() + bad_per_stripe.capacity() * sizeof(int64_t);
    return n;
  }

  // After a failed frame: the next call rebuilds everything (frees nothing, cannot fail).
  void Reset() {
    w = h = r = lanes = 0;
    workers.clear();
    builders[0].Reset();
    builders[1].Reset();
    volume_floats = 0;
  }
};

CvfWorkspace::CvfWorkspace() : impl_(std::make_unique<Impl>()) {}
CvfWorkspace::~CvfWorkspace() = default;
CvfWorkspace::CvfWorkspace(CvfWorkspace&&) noexcept = default;
CvfWorkspace& CvfWorkspace::operator=(CvfWorkspace&&) noexcept = default;

Status CheckCvfOptions(const CvfOptions& o, int width, int height) {
  const std::string fn = "StereoCvf: ";
  if (width < 1 || height < 1) {
    return InvalidArgumentError(fn + "image size must be at least 1x1, got " +
                                SizeText(width, height));
  }
  if (o.num_disparities < 1 || o.num_disparities > 1024 || o.num_disparities >= width) {
    return InvalidArgumentError(fn + "num_disparities must be in [1, min(1024, width - 1 = " +
                                std::to_string(width - 1) + ")], got " +
                                std::to_string(o.num_disparities));
  }
  auto in = [](float v, float lo, float hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  if (!in(o.alpha, 0.0f, 1.0f)) {
    return InvalidArgumentError(fn + "alpha must be in [0, 1], got " + std::to_string(o.alpha));
  }
  if (!in(o.tc, 0.0f, 3.0f) || !in(o.tg, 0.0f, 1.0f)) {
    return InvalidArgumentError(fn + "tc must be in [0, 3] and tg in [0, 1], got tc " +
                                std::to_string(o.tc) + ", tg " + std::to_string(o.tg));
  }
  if (o.radius < 1 || o.radius > 64) {
    return InvalidArgumentError(fn + "radius must be in [1, 64], got " + std::to_string(o.radius));
  }
  if (!in(o.eps, 1e-12f, 1.0f)) {
    return InvalidArgumentError(fn + "eps must be in [1e-12, 1], got " + std::to_string(o.eps));
  }
  if (o.median_radius < 0 || o.median_radius > 64) {
    return InvalidArgumentError(fn + "median_radius must be in [0, 64], got " +
                                std::to_string(o.median_radius));
  }
  if (!in(o.sigma_s, 1e-3f, 1e6f) || !in(o.sigma_c, 1e-4f, 1e3f)) {
    return InvalidArgumentError(fn + "sigma_s must be in [1e-3, 1e6] and sigma_c in [1e-4, 1e3], got " +
                                std::to_string(o.sigma_s) + ", " + std::to_string(o.sigma_c));
  }
  return Status::Ok();
}

Status StereoCvf(ImageView<const Rgb8> left, ImageView<const Rgb8> right, const CvfOptions& o,
                 Executor& ex, ImageView<float> disparity, CvfStats* stats) {
  CvfWorkspace workspace;
  return StereoCvf(left, right, o, ex, disparity, workspace, stats);
}

// A function-try-block: every std::vector in the workspace and in the per-stripe scratch may
// throw std::bad_alloc (the executor hands a worker's exception back to this thread), and the
// library never throws. The hwy buffers are checked where they are allocated.
Status StereoCvf(ImageView<const Rgb8> left, ImageView<const Rgb8> right, const CvfOptions& o,
                 Executor& ex, ImageView<float> disparity, CvfWorkspace& workspace,
                 CvfStats* stats) try {
  if (left.empty()) return InvalidArgumentError("StereoCvf: left image is empty");
  if (right.width() != left.width() || right.height() != left.height()) {
    return InvalidArgumentError(
        "StereoCvf: right image size " + SizeText(right.width(), right.height()) +
        " must equal left image size " + SizeText(left.width(), left.height()));
  }
  if (disparity.width() != left.width() || disparity.height() != left.height()) {
    return InvalidArgumentError(
        "StereoCvf: disparity size " + SizeText(disparity.width(), disparity.height()) +
        " must equal left image size " + SizeText(left.width(), left.height()));
  }
  PARVIS_RETURN_IF_ERROR(CheckCvfOptions(o, left.width(), left.height()));
  // Views are not bounded by Image's limit; with it every int index y * w + x below fits.
  PARVIS_RETURN_IF_ERROR(CheckImageSize(left.width(), left.height(), "StereoCvf: left image"));

  const int w = left.width(), h = left.height(), D = o.num_disparities, r = o.radius;
  // The vector width of the dispatched target sets the slice grouping and the row padding.
  const int lanes = HWY_DYNAMIC_DISPATCH(cvf_internal::LanesPerGroup)();
  const int stride = PaddedWidth(w, lanes);
  const int views = o.lr_check ? 2 : 1;
  const size_t plane = static_cast<size_t>(stride) * h;

  CvfWorkspace::Impl& W = *workspace.impl_;
  const int workers = ex.ActiveWorkers();
  // Until the frame's buffers all exist the workspace is not trusted by the next call either.
  auto fail = [&W](Status s) {
    W.Reset();
    return s;
  };
  if (Status s = W.Prepare(w, h, r, lanes, workers); !s.ok()) return fail(std::move(s));

  // 1. Guide statistics of both views, once per frame.
  ViewBuilder& lb = W.builders[0];
  ViewBuilder& rb = W.builders[1];
  if (Status s = lb.Prepare(left, r, o.eps, D + lanes, lanes); !s.ok()) return fail(std::move(s));
  if (Status s = rb.Prepare(right, r, o.eps, D + lanes, lanes); !s.ok()) return fail(std::move(s));
  ViewBuilder* builders[2] = {&lb, &rb};
  const ViewPlanes* vp[2] = {&lb.planes(), &rb.planes()};
  ex.ParallelFor(0, 2, [&](int64_t v, int) { builders[v]->BuildColour(); });
  ex.ParallelFor(0, 18, [&](int64_t t, int) { builders[t / 9]->BuildStat(static_cast<int>(t % 9)); });
  ex.ParallelForStripes(h, 16, [&](int y0, int y1, int) {
    lb.BuildInverse(y0, y1);
    rb.BuildInverse(y0, y1);
  });

  // 2. Filter every slice of every view; each worker keeps its own winner-takes-all planes.
  std::vector<WorkerState>& ws = W.workers;
  for (WorkerState& s : ws) s.touched[0] = s.touched[1] = false;
  const std::vector<float>& icx = W.icx;
  const std::vector<float>& icy = W.icy;
  const CostParams cp{o.alpha, o.tc, o.tg,
                      o.color_mode == CvfColorMode::kMean ? 1.0f / 3.0f : 1.0f,
                      o.border == CvfBorder::kTruncated};
  size_t volume_floats = 0;
  if (o.subpixel && !CheckedMulSize({plane, static_cast<size_t>(D)}, &volume_floats)) {
    return fail(SizeOverflow("cost volume"));
  }
  if (o.subpixel && W.volume_floats < volume_floats) {
    W.volume_floats = 0;
    if (Status s =
            AllocateAlignedChecked(volume_floats, "StereoCvf: cost volume for subpixel", &W.volume);
        !s.ok()) {
      return fail(std::move(s));
    }
    W.volume_floats = volume_floats;
  }
  float* volume = W.volume.get();
  // Tasks are (view, group of `lanes` slices, one per vector lane); the winners do not depend
  // on the grouping, so neither on the SIMD width nor on the worker count.
  const int groups = (D + lanes - 1) / lanes;
  ex.ParallelFor(0, int64_t{views} * groups, [&](int64_t t, int worker) {
    const int v = static_cast<int>(t % views), g = static_cast<int>(t / views);
    const int d0 = g * lanes;
    cvf_internal::LaneArgs args{vp[v],
                                vp[1 - v],
                                d0,
                                std::min(lanes, D - d0),
                                v == 0 ? -1 : +1,
                                r,
                                &cp,
                                icx.data(),
                                icy.data(),
                                &ws[worker].lanes,
                                ws[worker].best[v],
                                ws[worker].best_d[v],
                                !ws[worker].touched[v],
                                (o.subpixel && v == 0) ? volume : nullptr,
                                plane};
    ws[worker].touched[v] = true;
    HWY_DYNAMIC_DISPATCH(cvf_internal::FilterSliceLanes)(args);
  });

  // 3. Merge the workers' winners: the lowest (cost, d), so the grouping of slices onto
  //    workers cannot change the result.
  std::vector<int>* disp = W.disp;
  ex.ParallelForStripes(h, 16, [&](int y0, int y1, int) {
    for (int v = 0; v < views; ++v) {
      for (int y = y0; y < y1; ++y) {
        for (int x = 0; x < w; ++x) {
          const size_t i = static_cast<size_t>(y) * stride + x;
          float bc = std::numeric_limits<float>::infinity(), bd = 0;
          for (int k = 0; k < workers; ++k) {
            if (!ws[k].touched[v]) continue;
            const float c = ws[k].best[v][i], dd = ws[k].best_d[v][i];
            if (c < bc || (c == bc && dd < bd)) bc = c, bd = dd;
          }
          disp[v][static_cast<size_t>(y) * w + x] = static_cast<int>(bd);
        }
      }
    }
  });
  if (!o.lr_check) {
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) disparity(x, y) = static_cast<float>(disp[0][y * w + x]);
    if (stats) {
      stats->inconsistent_pixels = 0;
      stats->peak_workspace_bytes = static_cast<int64_t>(W.Bytes());
    }
    return Status::Ok();
  }

  // 4. Left-right check and fill, per row.
  const std::vector<int>& dl = disp[0];
  const std::vector<int>& dr = disp[1];
  std::vector<uint8_t>& ok = W.ok;
  std::vector<int>& filled = W.filled;
  std::vector<int64_t>& bad_per_stripe = W.bad_per_stripe;
  ex.ParallelForStripes(h, 16, [&](int y0, int y1, int) {
    int64_t bad = 0;
    for (int y = y0; y < y1; ++y) {
      const size_t row = static_cast<size_t>(y) * w;
      bad += stereo_internal::LeftRightCheckRow(dl.data() + row, dr.data() + row, w,
                                                ok.data() + row, filled.data() + row);
    }
    bad_per_stripe[y0 / 16] = bad;
  });
  int64_t bad_total = 0;
  for (int64_t b : bad_per_stripe) bad_total += b;
  if (stats) stats->inconsistent_pixels = bad_total;

  // 5. Weighted median of the filled map at the filled pixels only.
  const int mr = o.median_radius;
  std::vector<float>& spatial = W.spatial;
  const int pad = cvf_internal::RowPadFloats(lanes);
  const int spatial_stride = 2 * mr + 1 + 2 * pad;
  spatial.assign(static_cast<size_t>(2 * mr + 1) * spatial_stride + pad, 0.f);
  for (int dy = -mr; dy <= mr; ++dy)
    for (int dx = -mr; dx <= mr; ++dx)
      spatial[(dy + mr) * spatial_stride + dx + mr] =
          static_cast<float>(-(dx * dx + dy * dy) / (double{o.sigma_s} * o.sigma_s));
  const cvf_internal::MedianArgs margs{
      vp[0],  filled.data(), D, mr, spatial.data(), spatial_stride,
      static_cast<float>(1.0 / (double{o.sigma_c} * o.sigma_c))};
  // Per worker: the histograms, then the window's weights.
  const size_t hist_floats = static_cast<size_t>(cvf_internal::kMedianSlots) * D;
  for (int k = 0; k < workers; ++k) {
    ws[k].median.resize(hist_floats + cvf_internal::kMaxWindow + pad);
  }
  if (stats) stats->peak_workspace_bytes = static_cast<int64_t>(W.Bytes());
  ex.ParallelForStripes(h, 16, [&](int y0, int y1, int worker) {
    float* scratch = ws[worker].median.data();
    for (int y = y0; y < y1; ++y) {
      for (int x = 0; x < w; ++x) {
        const size_t i = static_cast<size_t>(y) * w + x;
        float out = static_cast<float>(filled[i]);
        if (!ok[i] && mr > 0) {
          out = static_cast<float>(
              HWY_DYNAMIC_DISPATCH(cvf_internal::WeightedMedian)(
                  margs, x, y, scratch, scratch + hist_floats));
        } else if (o.subpixel && ok[i]) {
          const int d = dl[i];
          if (d > 0 && d < D - 1) {
            const size_t vi = static_cast<size_t>(y) * stride + x;
            const float cm = volume[plane * (d - 1) + vi], c0 = volume[plane * d + vi],
                        cpl = volume[plane * (d + 1) + vi];
            const float den = cm - 2 * c0 + cpl;
            if (den > 0) out = static_cast<float>(d) + 0.5f * (cm - cpl) / den;
          }
        }
        disparity(x, y) = out;
      }
    }
  });
  return Status::Ok();
} catch (const std::bad_alloc&) {
  workspace.impl_->Reset();
  return InternalError("StereoCvf: out of memory for the workspace of a " +
                       SizeText(left.width(), left.height()) + " pair with " +
                       std::to_string(o.num_disparities) + " disparities");
}

const char* CvfSimdTarget() {
  return hwy::TargetName(HWY_DYNAMIC_DISPATCH(cvf_internal::CompiledTarget)());
}

}  // namespace parvis
#endif  // HWY_ONCE
