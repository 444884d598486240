// Cost-volume filtering stereo: argument checks, per-frame guide statistics, threading over
// groups of disparity slices in bands of rows, and the post-processing (left-right check, fill,
// weighted median).
// The per-slice SIMD body is in cvf-inl.h.
#include "parvis/stereo/cvf.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <new>
#include <string>
#include <vector>

#include "core/checked_alloc.h"
#include "parvis/core/message_text.h"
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
HWY_EXPORT(MaxVectorsPerTask);
HWY_EXPORT(WeightedMedian);
HWY_EXPORT(AccumulateColumns);
HWY_EXPORT(BoxMeanRow);
HWY_EXPORT(GuideInverseRow);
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

// v / 255.0 for every byte v, the very doubles the division gives.
constexpr std::array<double, 256> kByteToUnit = [] {
  std::array<double, 256> t{};
  for (int i = 0; i < 256; ++i) t[i] = i / 255.0;
  return t;
}();

// Colour and gradient planes of one view, with margins (ViewPlanes). Lives in the workspace:
// reallocated only when the size, the margin or the vector width grows.
class ColourPlanes {
 public:
  // margin: columns each side (>= D + lanes); lanes: LanesPerGroup() of the dispatched target.
  Status Prepare(int w, int h, int margin, int lanes) {
    if (v_.w == w && v_.h == h && v_.margin >= margin && lanes == lanes_) return Status::Ok();
    v_.w = v_.h = 0;  // not ready until the buffer exists
    lanes_ = 0;
    floats_ = 0;
    const int m = PaddedWidth(margin, lanes);
    const int stride = w + 2 * m;
    size_t plane = 0, floats = 0;
    if (!CheckedMulSize({static_cast<size_t>(stride), static_cast<size_t>(h)}, &plane) ||
        !CheckedMulSize({plane, 4}, &floats)) {
      return SizeOverflow("colour planes");
    }
    PARVIS_RETURN_IF_ERROR(AllocateAlignedChecked(floats, "StereoCvf: colour planes", &v_.storage));
    floats_ = floats;
    v_.margin = m;
    v_.stride = stride;
    float* p = v_.storage.get() + m;
    for (auto& c : v_.c) c = p, p += plane;
    v_.grad = p;
    v_.w = w, v_.h = h;
    lanes_ = lanes;
    return Status::Ok();
  }
  // Forgets the sizes, so the next Prepare reallocates (frees nothing, cannot fail).
  void Reset() { v_.w = v_.h = v_.margin = lanes_ = 0; }
  size_t Bytes() const { return floats_ * sizeof(float); }
  const ViewPlanes& planes() const { return v_; }

  // Colours in [0, 1] minus kColourShift and the grey x-gradient, computed in double; the
  // margins replicate the edge values (the kReplicate border).
  void Build(ImageView<const Rgb8> img) {
    const int w = v_.w, h = v_.h, m = v_.margin;
    std::vector<double> grey(w);
    for (int y = 0; y < h; ++y) {
      const Rgb8* row = img.Row(y);
      const size_t o = static_cast<size_t>(y) * v_.stride;
      for (int x = 0; x < w; ++x) {
        const double rgb[3] = {kByteToUnit[row[x].r], kByteToUnit[row[x].g], kByteToUnit[row[x].b]};
        for (int c = 0; c < 3; ++c) {
          v_.c[c][o + x] = static_cast<float>(rgb[c] - cvf_internal::kColourShift);
        }
        grey[x] = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2];
      }
      for (int x = 0; x < w; ++x) {
        v_.grad[o + x] =
            static_cast<float>(0.5 * (grey[std::min(x + 1, w - 1)] - grey[std::max(x - 1, 0)]));
      }
      for (float* plane : {v_.c[0], v_.c[1], v_.c[2], v_.grad}) {
        float* out = plane + o;
        std::fill(out - m, out, out[0]);
        std::fill(out + w, out + w + m, out[w - 1]);
      }
    }
  }

 private:
  ViewPlanes v_;
  int lanes_ = 0;  // the vector width the margins are sized for
  size_t floats_ = 0;
};



// Box means of I_c (3) and I_i I_j (6) of one view over the clipped (2r+1)^2 window, in
// double, produced row by row: each statistic keeps its column sums and carries them down the
// image by adding the row entering the window and subtracting the row leaving it. The order of
// those adds fixes the rounding, so a statistic's rows are produced in order from row 0; the
// nine statistics are independent of each other (two tasks share them out). Then the means and the
// inverse of cov + eps I, as float, into the band of guide rows.
class GuideStream {
 public:
  // Vectors: may throw std::bad_alloc (StereoCvf catches it).
  void Prepare(int w, int h, int r, int band) {
    w_ = w, h_ = h, r_ = r, band_ = band;
    for (int k = 0; k < 9; ++k) {
      col_[k].resize(w);
      prefix_[k].resize(static_cast<size_t>(w) + 1);
      mean_[k].resize(static_cast<size_t>(w) * band);
    }
    for (auto& task : unit_)
      for (auto& u : task) u.resize(w);
  }
  size_t Bytes() const {
    size_t n = 0;
    for (int k = 0; k < 9; ++k) {
      n += col_[k].capacity() + prefix_[k].capacity() + mean_[k].capacity();
    }
    for (const auto& task : unit_)
      for (const auto& u : task) n += u.capacity();
    return n * sizeof(double);
  }
  void Begin(ImageView<const Rgb8> img, double eps) {
    img_ = img;
    eps_ = eps;
  }

  // Task `task` of kTasks: statistics [kFirst[task], kFirst[task + 1]) for rows [y0, y1), y0
  // the row after the last one produced (0 first), at most `band` rows; row y goes to band row
  // y - y0.
  void Produce(int task, int y0, int y1) {
    const int k0 = kFirst[task], k1 = kFirst[task + 1], n = k1 - k0;
    static_assert(kFirst[1] - kFirst[0] == 5 && kFirst[2] - kFirst[1] == 4);
    const int w = w_, h = h_, r = r_;
    for (int y = y0; y < y1; ++y) {
      if (y == 0) {
        for (int k = k0; k < k1; ++k) std::fill(col_[k].begin(), col_[k].end(), 0.0);
        for (int yy = 0; yy < std::min(h, r + 1); ++yy) AddRow(task, yy, +1);
      } else {
        if (y + r < h) AddRow(task, y + r, +1);
        if (y - r - 1 >= 0) AddRow(task, y - r - 1, -1);
      }
      if (n == 5) {
        PrefixSums<5>(k0);
      } else {
        PrefixSums<4>(k0);
      }
      const int ny = std::min(h - 1, y + r) - std::max(0, y - r) + 1;
      for (int k = k0; k < k1; ++k) {
        HWY_DYNAMIC_DISPATCH(cvf_internal::BoxMeanRow)
        (prefix_[k].data(), mean_[k].data() + static_cast<size_t>(y - y0) * w, w, r, ny);
      }
    }
  }

  static constexpr int kTasks = 2;

  // Row y of the rows [y0, ...) last produced: means and inverse into ring row y % g.rows.
  void Inverse(int y, int y0, const cvf_internal::GuideRows& g) const {
    const size_t b = static_cast<size_t>(y - y0) * w_;
    const size_t o = static_cast<size_t>(y % g.rows) * g.stride;
    cvf_internal::GuideInverseArgs a{};
    for (int k = 0; k < 9; ++k) a.mean[k] = mean_[k].data() + b;
    a.w = w_;
    a.eps = eps_;
    for (int c = 0; c < 3; ++c) a.out_mean[c] = g.mean[c] + o;
    for (int k = 0; k < 6; ++k) a.out_inv[k] = g.inv[k] + o;
    HWY_DYNAMIC_DISPATCH(cvf_internal::GuideInverseRow)(a);
  }

 private:
  // The statistics of task t are [kFirst[t], kFirst[t + 1]): the three means and two products,
  // then four products.
  static constexpr int kFirst[kTasks + 1] = {0, 5, 9};

  // prefix[x + 1] = prefix[x] + col[x] for the n statistics from k0: each is a chain of
  // dependent adds, so the n chains are run side by side, in registers.
  template <int n>
  void PrefixSums(int k0) {
    double* pre[n];
    const double* col[n];
    double acc[n];
    for (int j = 0; j < n; ++j) {
      pre[j] = prefix_[k0 + j].data();
      col[j] = col_[k0 + j].data();
      acc[j] = 0;
      pre[j][0] = 0;
    }
    for (int x = 0; x < w_; ++x) {
      for (int j = 0; j < n; ++j) {
        acc[j] += col[j][x];
        pre[j][x + 1] = acc[j];
      }
    }
  }

  // col[x] += sign * the value at (x, y), for the statistics of `task`.
  void AddRow(int task, int y, int sign) {
    // The statistics' channels, as (first, second) with -1 for none.
    static constexpr int kChannels[9][2] = {{0, -1}, {1, -1}, {2, -1}, {0, 0}, {0, 1},
                                            {0, 2},  {1, 1},  {1, 2},  {2, 2}};
    const Rgb8* row = img_.Row(y);
    double* u[3] = {unit_[task][0].data(), unit_[task][1].data(), unit_[task][2].data()};
    // v / 255.0, the same double a division gives, from a table.
    for (int x = 0; x < w_; ++x) {
      u[0][x] = kByteToUnit[row[x].r];
      u[1][x] = kByteToUnit[row[x].g];
      u[2][x] = kByteToUnit[row[x].b];
    }
    for (int k = kFirst[task]; k < kFirst[task + 1]; ++k) {
      const double* b = kChannels[k][1] < 0 ? nullptr : u[kChannels[k][1]];
      HWY_DYNAMIC_DISPATCH(cvf_internal::AccumulateColumns)
      (col_[k].data(), u[kChannels[k][0]], b, w_, sign);
    }
  }

  ImageView<const Rgb8> img_;
  int w_ = 0, h_ = 0, r_ = 0, band_ = 0;
  double eps_ = 0;
  std::vector<double> col_[9], prefix_[9], mean_[9];
  std::vector<double> unit_[kTasks][3];  // per task: one image row's channels in [0, 1]
};

// Sweep steps per band (see LaneArgs): the guide statistics and the groups' winners are held
// for this many rows only. Fewer rows cost more executor round trips per frame.
constexpr int kBandRows = 32;

struct GroupState {
  cvf_internal::LaneScratch lanes;
  size_t bytes = 0;
};

Status AllocateGroup(int w, int r, int N, int band, GroupState& gs) {
  const int ring = 2 * r + 2;
  cvf_internal::LaneScratch& l = gs.lanes;
  l.lanes = N, l.w = w, l.r = r, l.band = band;
  const size_t n = static_cast<size_t>(N);
  size_t row = 0, vline = 0, rings = 0, vlines = 0, wta = 0, lane_floats = 0;
  // row * ring * 5 + vline * 8 + N + band * w floats, each step checked.
  if (!CheckedMulSize({static_cast<size_t>(w), n}, &row) ||
      !CheckedMulSize({static_cast<size_t>(w) + 2 * static_cast<size_t>(r), n}, &vline) ||
      !CheckedMulSize({row, static_cast<size_t>(ring), 5}, &rings) ||
      !CheckedMulSize({vline, 8}, &vlines) ||
      !CheckedMulSize({static_cast<size_t>(w), static_cast<size_t>(band)}, &wta) ||
      !internal::CheckedAddSize(rings, vlines, &lane_floats) ||
      !internal::CheckedAddSize(lane_floats, n, &lane_floats) ||
      !internal::CheckedAddSize(lane_floats, wta, &lane_floats)) {
    return SizeOverflow("per-group filter rows");
  }
  PARVIS_RETURN_IF_ERROR(
      ZeroedArray<float>(lane_floats, "StereoCvf: per-group filter rows", &l.storage));
  PARVIS_RETURN_IF_ERROR(
      AllocateAlignedChecked(wta, "StereoCvf: per-group winner rows", &l.d_storage));
  float* q = l.storage.get();
  l.cost_ring = q, q += row * ring;
  l.ab_ring = q, q += row * ring * 4;
  l.v1 = q, q += vline * 4;
  l.v2 = q, q += vline * 4;
  l.q = q, q += n;
  l.wta_cost = q;
  l.wta_d = l.d_storage.get();
  gs.bytes = lane_floats * sizeof(float) + wta * sizeof(int32_t);
  return Status::Ok();
}

std::vector<float> InverseCounts(int n, int padded, int r) {
  std::vector<float> inv(padded, 0.0f);
  for (int i = 0; i < n; ++i) {
    inv[i] = 1.0f / static_cast<float>(std::min(n - 1, i + r) - std::max(0, i - r) + 1);
  }
  return inv;
}

// Per column x, the lowest and highest of filled(x, qy) over the rows qy of the weighted
// median's window around row y: a window's disparity range is then the range of n columns,
// not of n^2 pixels.
void MedianColumnRange(const int* filled, int w, int h, int y, int radius, int* col_min,
                       int* col_max) {
  const int qy0 = std::max(0, y - radius), qy1 = std::min(h - 1, y + radius);
  const int* first = filled + static_cast<size_t>(qy0) * w;
  std::copy(first, first + w, col_min);
  std::copy(first, first + w, col_max);
  for (int qy = qy0 + 1; qy <= qy1; ++qy) {
    const int* f = filled + static_cast<size_t>(qy) * w;
    for (int x = 0; x < w; ++x) {
      col_min[x] = std::min(col_min[x], f[x]);
      col_max[x] = std::max(col_max[x], f[x]);
    }
  }
}

}  // namespace

// Everything StereoCvf needs between frames; sized on first use and on size changes.
struct CvfWorkspace::Impl {
  int w = 0, h = 0, r = 0, lanes = 0;
  int task_lanes = 0;  // lanes of one task's scratch: lanes x the vectors a task sweeps
  ColourPlanes colour[2];
  GuideStream stream;
  hwy::AlignedFreeUniquePtr<float[]> guide_storage;
  size_t guide_floats = 0;
  cvf_internal::GuideRows guide;
  std::vector<GroupState> groups;
  std::vector<std::vector<float>> median;  // per worker: the weighted median's scratch
  std::vector<std::vector<int>> median_cols;  // per worker: MedianColumnRange's two rows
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
  Status Prepare(int w_, int h_, int r_, int lanes_, int task_lanes_, int num_tasks,
                 int num_workers) {
    if (w_ != w || h_ != h || r_ != r || lanes_ != lanes) {
      w = h = r = lanes = 0;  // not ready until every buffer below exists
      groups.clear();
      guide_floats = 0;
      const int stride = PaddedWidth(w_, lanes_);
      size_t plane = 0, floats = 0;
      // The guide ring holds two bands: the next band's rows are made while the groups read
      // the current band's.
      if (!CheckedMulSize({static_cast<size_t>(stride), size_t{2 * kBandRows}}, &plane) ||
          !CheckedMulSize({plane, 9}, &floats)) {
        return SizeOverflow("guide rows");
      }
      PARVIS_RETURN_IF_ERROR(ZeroedArray<float>(floats, "StereoCvf: guide rows", &guide_storage));
      guide_floats = floats;
      guide.rows = 2 * kBandRows;
      guide.stride = stride;
      float* p = guide_storage.get();
      for (auto& m : guide.mean) m = p, p += plane;
      for (auto& i : guide.inv) i = p, p += plane;
      stream.Prepare(w_, h_, r_, kBandRows);
      icx = InverseCounts(w_, stride, r_);
      icy = InverseCounts(h_, h_, r_);
      const size_t n = static_cast<size_t>(w_) * h_;
      for (auto& d : disp) d.resize(n);
      ok.resize(n);
      filled.resize(n);
      bad_per_stripe.resize((h_ + 15) / 16);
      w = w_, h = h_, r = r_, lanes = lanes_;
    }
    if (task_lanes_ != task_lanes) {
      groups.clear();
      task_lanes = task_lanes_;
    }
    while (static_cast<int>(groups.size()) < num_tasks) {
      groups.emplace_back();
      const Status s = AllocateGroup(w, r, task_lanes, kBandRows, groups.back());
      if (!s.ok()) {
        groups.pop_back();
        return s;
      }
    }
    if (static_cast<int>(median.size()) < num_workers) median.resize(num_workers);
    if (static_cast<int>(median_cols.size()) < num_workers) median_cols.resize(num_workers);
    return Status::Ok();
  }

  // Bytes of every buffer held now.
  size_t Bytes() const {
    size_t n = colour[0].Bytes() + colour[1].Bytes() + stream.Bytes();
    n += (guide_floats + volume_floats) * sizeof(float);
    for (const GroupState& g : groups) n += g.bytes;
    for (const auto& m : median) n += m.capacity() * sizeof(float);
    for (const auto& m : median_cols) n += m.capacity() * sizeof(int);
    n += (icx.capacity() + icy.capacity() + spatial.capacity()) * sizeof(float);
    n += (disp[0].capacity() + disp[1].capacity() + filled.capacity()) * sizeof(int);
    n += ok.capacity() + bad_per_stripe.capacity() * sizeof(int64_t);
    return n;
  }

  // After a failed frame: the next call rebuilds everything (frees nothing, cannot fail).
  void Reset() {
    w = h = r = lanes = task_lanes = 0;
    groups.clear();
    colour[0].Reset();
    colour[1].Reset();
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
  // Tasks are (group of `lanes` slices, one per vector lane); the winners do not depend on the
  // grouping, so neither on the SIMD width nor on the worker count.
  const int groups = (D + lanes - 1) / lanes;
  // A task sweeps two groups at once where the target's registers hold both groups' sums and
  // every worker still gets a task: the per-pixel guide and colour loads and the winner's
  // reduction are then shared. The winners are the same bits either way.
  const int vecs =
      HWY_DYNAMIC_DISPATCH(cvf_internal::MaxVectorsPerTask)() >= 2 && groups >= 2 * workers ? 2 : 1;
  const int tasks = (groups + vecs - 1) / vecs;
  if (Status s = W.Prepare(w, h, r, lanes, lanes * vecs, tasks, workers); !s.ok()) {
    return fail(std::move(s));
  }
  for (ColourPlanes& c : W.colour) {
    if (Status s = c.Prepare(w, h, D + lanes, lanes); !s.ok()) return fail(std::move(s));
  }

  // 1. Colour and gradient planes of both views.
  const ImageView<const Rgb8> images[2] = {left, right};
  const ViewPlanes* vp[2] = {&W.colour[0].planes(), &W.colour[1].planes()};
  ex.ParallelFor(0, 2, [&](int64_t v, int) { W.colour[v].Build(images[v]); });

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

  // 2. One view after the other, band by band of kBandRows sweep steps: the guide statistics
  //    of the rows the band needs, every group's steps, then the winner over the groups of the
  //    rows the band finished. Every group sweeps its slices in the same order whatever the
  //    band split, and the lowest (cost, d) over the groups does not depend on which worker
  //    filtered which group.
  //    Two executor round trips per band: (the groups' steps of band b, the statistics of
  //    band b + 1), then (the inverse of band b + 1, the winners of band b). Tasks of one round
  //    trip touch different buffers: the statistics go to the stream's band buffer that the
  //    inverse of band b read before, the inverse to the other half of the two-band guide ring.
  std::vector<int>* disp = W.disp;
  const int steps = h + 2 * r;
  // Row y of the band whose steps began at t0: the lowest (cost, d) over the groups.
  auto merge_row = [&](int v, int t0, int y) {
    const size_t band_row = static_cast<size_t>(y - (t0 - 2 * r)) * w;
    int* out = disp[v].data() + static_cast<size_t>(y) * w;
    const float* c0 = W.groups[0].lanes.wta_cost + band_row;
    const int32_t* d0 = W.groups[0].lanes.wta_d + band_row;
    for (int x = 0; x < w; ++x) {
      float bc = c0[x];
      int bd = d0[x];
      for (int g = 1; g < tasks; ++g) {
        const float c = W.groups[g].lanes.wta_cost[band_row + x];
        const int d = W.groups[g].lanes.wta_d[band_row + x];
        if (c < bc || (c == bc && d < bd)) bc = c, bd = d;
      }
      out[x] = bd;
    }
  };
  // Rows of the band that began at t0 that its steps finished.
  auto finished = [&](int t0, int* q0, int* q1) {
    *q0 = std::clamp(t0 - 2 * r, 0, h);
    *q1 = std::clamp(std::min(steps, t0 + kBandRows) - 2 * r, 0, h);
  };
  // Guide rows [g0, g1) the steps of band b read.
  auto guide_rows = [&](int b, int* g0, int* g1) {
    const int t0 = b * kBandRows, t1 = std::min(steps, t0 + kBandRows);
    *g0 = std::clamp(t0 - r, 0, h);
    *g1 = std::clamp(t1 - r, 0, h);
  };
  const int bands = (steps + kBandRows - 1) / kBandRows;
  for (int v = 0; v < views; ++v) {
    W.stream.Begin(images[v], o.eps);
    int g0 = 0, g1 = 0;
    guide_rows(0, &g0, &g1);
    if (g1 > g0) {
      ex.ParallelFor(0, GuideStream::kTasks,
                     [&](int64_t k, int) { W.stream.Produce(static_cast<int>(k), g0, g1); });
    }
    // (inverse of band b, winners of band b - 1), then (steps of band b, statistics of b + 1).
    for (int b = 0; b <= bands; ++b) {
      const int t0 = b * kBandRows, t1 = std::min(steps, t0 + kBandRows);
      int q0 = 0, q1 = 0;
      if (b > 0) finished(t0 - kBandRows, &q0, &q1);
      const int inverse = b < bands ? g1 - g0 : 0;
      ex.ParallelFor(0, inverse + (q1 - q0), [&](int64_t k, int) {
        if (k < inverse) {
          W.stream.Inverse(g0 + static_cast<int>(k), g0, W.guide);
        } else {
          merge_row(v, t0 - kBandRows, q0 + static_cast<int>(k - inverse));
        }
      });
      if (b == bands) break;  // the round trip above merged the last band
      int n0 = 0, n1 = 0;
      if (b + 1 < bands) guide_rows(b + 1, &n0, &n1);
      const int produce = n1 > n0 ? GuideStream::kTasks : 0;
      ex.ParallelFor(0, tasks + produce, [&](int64_t k, int) {
        if (k >= tasks) {
          W.stream.Produce(static_cast<int>(k - tasks), n0, n1);
          return;
        }
        const int g = static_cast<int>(k);
        const int d0 = g * vecs * lanes;
        const int count = std::min(vecs * lanes, D - d0);
        const cvf_internal::LaneArgs args{vp[v],
                                          vp[1 - v],
                                          &W.guide,
                                          d0,
                                          count > lanes ? vecs : 1,
                                          count,
                                          v == 0 ? -1 : +1,
                                          r,
                                          &cp,
                                          icx.data(),
                                          icy.data(),
                                          &W.groups[g].lanes,
                                          t0,
                                          t1,
                                          t0 - 2 * r,
                                          (o.subpixel && v == 0) ? volume : nullptr,
                                          plane,
                                          stride};
        HWY_DYNAMIC_DISPATCH(cvf_internal::FilterSliceLanes)(args);
      });
      g0 = n0, g1 = n1;
    }
  }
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
  // Per worker: the window's weights; the column ranges of a row, then the window's disparities.
  const size_t window_floats = cvf_internal::MedianWeightFloats(mr, lanes);
  for (int k = 0; k < workers; ++k) {
    W.median[k].resize(window_floats);
    W.median_cols[k].resize(2 * static_cast<size_t>(w) + window_floats);
  }
  if (stats) stats->peak_workspace_bytes = static_cast<int64_t>(W.Bytes());
  const auto median_fn = HWY_DYNAMIC_DISPATCH(cvf_internal::WeightedMedian);
  ex.ParallelForStripes(h, 16, [&](int y0, int y1, int worker) {
    float* weights = W.median[worker].data();
    int* col_min = W.median_cols[worker].data();
    int* col_max = col_min + w;
    int32_t* window_d = col_max + w;
    for (int y = y0; y < y1; ++y) {
      const size_t row = static_cast<size_t>(y) * w;
      if (mr > 0 && std::find(ok.begin() + row, ok.begin() + row + w, 0) != ok.begin() + row + w) {
        MedianColumnRange(filled.data(), w, h, y, mr, col_min, col_max);
      }
      for (int x = 0; x < w; ++x) {
        const size_t i = row + x;
        float out = static_cast<float>(filled[i]);
        if (!ok[i] && mr > 0) {
          out = static_cast<float>(median_fn(margs, x, y, col_min, col_max, weights, window_d));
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
