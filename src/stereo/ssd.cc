// SSD stereo: argument checks, the padded rows both passes read, threading over fixed stripes
// of rows, and the left-right check with the background fill. The SIMD stripe kernel is in
// ssd-inl.h.
//
// The right view's map comes, with packed keys, from the left pass's own keys (ssd-inl.h, "the
// right view": cost_R(x_r, d) = cost_L(x_r + d, d)). Otherwise it is the same matcher run on
// the mirrored pair (left' = mirror(right), right' = mirror(left)): left' x' = w - 1 - x_r
// matches right' x' - d, i.e. left x_r + d, and because window pixels are clamped per image
// the cost is exactly the right view's cost; the candidate rule d <= x' becomes
// x_r + d <= w - 1 and ties still go to the smaller d. The mirrored rows need no copy: the
// left' row padded is the right row reversed and the right' row reversed is the left row
// padded, which the first pass uses already.
#include "parvis/stereo/ssd.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "parvis/core/message_text.h"
#include "stereo/lr_check.h"
#include "stereo/ssd_internal.h"

#include <hwy/aligned_allocator.h>

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "stereo/ssd-inl.h"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "stereo/ssd-inl.h"

#if HWY_ONCE
namespace parvis {
namespace ssd_internal {
HWY_EXPORT(LanesU32);
HWY_EXPORT(MatchStripe);
HWY_EXPORT(CompiledTarget);
HWY_EXPORT(ReverseBytes);

namespace {
}  // namespace

Status CheckArguments(const std::string& fn, ImageView<const uint8_t> left,
                      ImageView<const uint8_t> right, const SsdOptions& o,
                      ImageView<float> disparity, ImageView<float> right_disparity) {
  if (left.empty()) return InvalidArgumentError(fn + "left image is empty");
  if (right.width() != left.width() || right.height() != left.height()) {
    return InvalidArgumentError(fn + "right image size " + SizeText(right.width(), right.height()) +
                                " must equal left image size " +
                                SizeText(left.width(), left.height()));
  }
  if (disparity.width() != left.width() || disparity.height() != left.height()) {
    return InvalidArgumentError(fn + "disparity size " +
                                SizeText(disparity.width(), disparity.height()) +
                                " must equal left image size " +
                                SizeText(left.width(), left.height()));
  }
  if (!right_disparity.empty()) {
    if (!o.lr_check) {
      return InvalidArgumentError(fn + "right_disparity is only computed with lr_check; pass "
                                       "an empty view or set lr_check");
    }
    if (right_disparity.width() != left.width() || right_disparity.height() != left.height()) {
      return InvalidArgumentError(fn + "right_disparity size " +
                                  SizeText(right_disparity.width(), right_disparity.height()) +
                                  " must equal left image size " +
                                  SizeText(left.width(), left.height()));
    }
  }
  const Status st = CheckSsdOptions(o, left.width(), left.height());
  if (!st.ok()) {
    // CheckSsdOptions names itself "StereoSsd: "; keep the caller's prefix instead.
    return Status(st.code(), fn + st.message().substr(std::string("StereoSsd: ").size()));
  }
  return Status::Ok();
}

}  // namespace ssd_internal

namespace {

using ssd_internal::PassArgs;

// Rows per stripe, the unit of work handed to the executor; a function of the options only, so
// the split is the same for every worker count. Each stripe starts its running sums afresh (w
// rows summed per column sum), so short stripes repeat that set-up and long ones balance badly
// over workers. With 5 windows a stripe also computes 2r rows of window sums beyond its own
// (40 sum rows for 32 output rows at w = 9), so it takes twice the rows.
// TODO(measure): 32 was chosen before measuring; see docs/stereo-ssd.md for the measured effect.
int StripeRows(const SsdOptions& o) { return o.multi_window ? 64 : 32; }

size_t RoundUp(size_t n, size_t m) { return (n + m - 1) / m * m; }

}  // namespace

struct SsdWorkspace::Impl {
  int w = 0, h = 0, pad = 0, d_pad = 0;
  size_t row_stride = 0;
  // Per image row: A = the left row padded (L(clamp(j - pad))), B = the right row reversed
  // (R(clamp(w - 1 + pad - j))); each row_stride bytes.
  hwy::AlignedFreeUniquePtr<uint8_t[]> rows_a, rows_b;
  size_t rows_bytes = 0;
  std::vector<hwy::AlignedFreeUniquePtr<uint32_t[]>> scratch;
  size_t scratch_words = 0;
  std::vector<int32_t> disp[2];
  std::vector<int32_t> filled;  // per stripe: one row of LeftRightCheckRow's output
  std::vector<uint8_t> ok;       // and its consistency flags
  std::vector<int64_t> bad_per_stripe;

  // Sizes every buffer; fails with InternalError naming the size when an
  // allocation fails, e.g. the 5-window ring at w = 31, D = 1024 on a wide image.
  Status Prepare(int w_, int h_, int pad_, int d_pad_, int passes, int workers, size_t words,
                 int stripes) {
    w = w_, h = h_, pad = pad_, d_pad = d_pad_;
    row_stride = RoundUp(static_cast<size_t>(w + 2 * pad + d_pad), 64);
    const size_t bytes = row_stride * h;
    if (bytes > rows_bytes) {
      rows_bytes = 0;
      rows_a = hwy::AllocateAligned<uint8_t>(bytes);
      rows_b = hwy::AllocateAligned<uint8_t>(bytes);
      if (!rows_a || !rows_b) {
        return InternalError("StereoSsd: out of memory for 2 x " + std::to_string(bytes) +
                             " bytes of padded rows");
      }
      rows_bytes = bytes;
    }
    if (words > scratch_words) {
      scratch.clear();
      scratch_words = words;
    }
    while (static_cast<int>(scratch.size()) < workers) {
      scratch.push_back(hwy::AllocateAligned<uint32_t>(scratch_words));
      if (!scratch.back()) {
        scratch.pop_back();
        return InternalError("StereoSsd: out of memory for " +
                             std::to_string(scratch_words * 4) + " bytes of scratch per worker");
      }
    }
    const size_t n = static_cast<size_t>(w) * h;
    for (int p = 0; p < passes; ++p)
      if (disp[p].size() < n) disp[p].resize(n);
    const size_t n_rows = static_cast<size_t>(stripes) * w;
    if (filled.size() < n_rows) filled.resize(n_rows);
    if (ok.size() < n_rows) ok.resize(n_rows);
    bad_per_stripe.assign(stripes, 0);
    return Status::Ok();
  }
};

SsdWorkspace::SsdWorkspace() : impl_(std::make_unique<Impl>()) {}
SsdWorkspace::~SsdWorkspace() = default;
SsdWorkspace::SsdWorkspace(SsdWorkspace&&) noexcept = default;
SsdWorkspace& SsdWorkspace::operator=(SsdWorkspace&&) noexcept = default;

Status CheckSsdOptions(const SsdOptions& o, int width, int height) {
  const std::string fn = "StereoSsd: ";
  if (width < 1 || height < 1) {
    return InvalidArgumentError(fn + "image size must be at least 1x1, got " +
                                std::to_string(width) + "x" + std::to_string(height));
  }
  if (o.num_disparities < 1 || o.num_disparities > 1024 || o.num_disparities >= width) {
    return InvalidArgumentError(fn + "num_disparities must be in [1, min(1024, width - 1 = " +
                                std::to_string(width - 1) + ")], got " +
                                std::to_string(o.num_disparities));
  }
  if (o.window < 3 || o.window > 31 || o.window % 2 == 0) {
    return InvalidArgumentError(fn + "window must be odd and in [3, 31], got " +
                                std::to_string(o.window));
  }
  if (o.window > width || o.window > height) {
    return InvalidArgumentError(fn + "window must not exceed the image size " +
                                std::to_string(width) + "x" + std::to_string(height) + ", got " +
                                std::to_string(o.window));
  }
  return Status::Ok();
}

Status StereoSsd(ImageView<const uint8_t> left, ImageView<const uint8_t> right,
                 const SsdOptions& o, Executor& ex, ImageView<float> disparity,
                 SsdStats* stats) {
  SsdWorkspace workspace;
  return StereoSsd(left, right, o, ex, disparity, workspace, stats);
}

Status StereoSsd(ImageView<const uint8_t> left, ImageView<const uint8_t> right,
                 const SsdOptions& o, Executor& ex, ImageView<float> disparity,
                 SsdWorkspace& workspace, SsdStats* stats, ImageView<float> right_disparity) {
  PARVIS_RETURN_IF_ERROR(ssd_internal::CheckArguments("StereoSsd: ", left, right, o, disparity,
                                                      right_disparity));
  const int w = left.width(), h = left.height(), r = o.window / 2, D = o.num_disparities;
  const int lanes = HWY_DYNAMIC_DISPATCH(ssd_internal::LanesU32)();
  PassArgs pa;
  pa.w = w, pa.h = h, pa.r = r, pa.pad = o.multi_window ? 2 * r : r, pa.D = D;
  pa.d_pad = static_cast<int>(RoundUp(D, lanes));
  pa.mw5 = o.multi_window;
  // Packed keys (PassArgs::pack_bits) when d < 64 and the largest cost times 64 leaves the
  // low 6 bits: plain SSD for every window (961 * 65025 * 64 + 63 < 2^32), 5 windows up to
  // w = 17 (3 * 289 * 65025 * 64 < 2^32 < 3 * 361 * 65025 * 64).
  const uint64_t max_cost = uint64_t{65025} * o.window * o.window * (pa.mw5 ? 3 : 1);
  pa.pack_bits = pa.d_pad <= 64 && (max_cost << 6) + 63 <= 0xFFFFFFFFull ? 6 : 0;
  pa.right = o.lr_check && pa.pack_bits > 0;
  // Matcher passes: the mirrored one only where the right view cannot come from the first.
  const int passes = o.lr_check && !pa.right ? 2 : 1;
  const int workers = ex.ActiveWorkers();
  const int stripe_rows = StripeRows(o), stripes = (h + stripe_rows - 1) / stripe_rows;
  SsdWorkspace::Impl& W = *workspace.impl_;
  PARVIS_RETURN_IF_ERROR(W.Prepare(w, h, pa.pad, pa.d_pad, o.lr_check ? 2 : 1, workers,
                                   ssd_internal::ScratchWords(pa), stripes));

  // Padded rows, once per frame, on the calling thread: a few memset/memcpy and one SIMD reverse
  // per row (Teddy: 2 x 375 rows of 518 bytes), cheaper than one more parallel section to start
  // and join.
  const int pad = pa.pad, len = w + 2 * pad + pa.d_pad;
  {
    for (int y = 0; y < h; ++y) {
      const uint8_t* l = left.Row(y);
      const uint8_t* rr = right.Row(y);
      uint8_t* a = W.rows_a.get() + y * W.row_stride;
      uint8_t* b = W.rows_b.get() + y * W.row_stride;
      // a[j] = L(clamp(j - pad)), b[j] = R(clamp(w - 1 + pad - j)), j in [0, len).
      std::memset(a, l[0], pad);
      std::memcpy(a + pad, l, w);
      std::memset(a + pad + w, l[w - 1], len - pad - w);
      std::memset(b, rr[w - 1], pad);
      HWY_DYNAMIC_DISPATCH(ssd_internal::ReverseBytes)(rr, w, b + pad);
      std::memset(b + pad + w, rr[0], len - pad - w);
    }
  }

  PassArgs pass[2] = {pa, pa};
  pass[0].left_rows = W.rows_a.get(), pass[0].right_rev_rows = W.rows_b.get();
  pass[1].left_rows = W.rows_b.get(), pass[1].right_rev_rows = W.rows_a.get();
  pass[0].row_stride = pass[1].row_stride = W.row_stride;

  // The left-right check and fill of the rows [y0, y1) of stripe s, once both maps have them.
  auto check_rows = [&](int s, int y0, int y1) {
    int32_t* filled = W.filled.data() + static_cast<size_t>(s) * w;
    uint8_t* ok = W.ok.data() + static_cast<size_t>(s) * w;
    constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
    int64_t bad = 0;
    for (int y = y0; y < y1; ++y) {
      const int32_t* dl = W.disp[0].data() + static_cast<size_t>(y) * w;
      const int32_t* dr = W.disp[1].data() + static_cast<size_t>(y) * w;
      bad += stereo_internal::LeftRightCheckRow(dl, dr, w, ok, filled);
      float* out = disparity.Row(y);
      // Two loops, so that the common one (fill) is a plain conversion the compiler vectorises.
      if (o.fill) {
        for (int x = 0; x < w; ++x) out[x] = static_cast<float>(filled[x]);
      } else {
        for (int x = 0; x < w; ++x) out[x] = ok[x] ? static_cast<float>(filled[x]) : kNaN;
      }
      if (!right_disparity.empty()) {
        float* rd = right_disparity.Row(y);
        for (int x = 0; x < w; ++x) rd[x] = static_cast<float>(dr[x]);
      }
    }
    W.bad_per_stripe[s] = bad;
  };

  // Tasks (pass, stripe): each writes only its own rows of its pass's plane(s).
  ex.ParallelFor(0, int64_t{passes} * stripes, [&](int64_t t, int worker) {
    const int p = static_cast<int>(t % passes), s = static_cast<int>(t / passes);
    const int y0 = s * stripe_rows, y1 = std::min(h, y0 + stripe_rows);
    int32_t* out = W.disp[p].data() + static_cast<size_t>(y0) * w;
    int32_t* out_right = pa.right ? W.disp[1].data() + static_cast<size_t>(y0) * w : nullptr;
    const ssd_internal::StripeScratch sc{W.scratch[worker].get(), W.scratch_words};
    HWY_DYNAMIC_DISPATCH(ssd_internal::MatchStripe)(pass[p], sc, y0, y1, out, out_right, w);
    if (p == 1) {
      // The mirrored pass: x' = w - 1 - x_r.
      for (int y = y0; y < y1; ++y) std::reverse(out + (y - y0) * w, out + (y - y0 + 1) * w);
    } else if (!o.lr_check) {
      for (int y = y0; y < y1; ++y) {
        float* d = disparity.Row(y);
        const int32_t* in = out + static_cast<size_t>(y - y0) * w;
        for (int x = 0; x < w; ++x) d[x] = static_cast<float>(in[x]);
      }
    } else if (pa.right) {
      check_rows(s, y0, y1);  // both maps of these rows are done: no second parallel section
    }
  });
  if (!o.lr_check) {
    if (stats) stats->inconsistent_pixels = 0;
    return Status::Ok();
  }
  if (!pa.right) {
    ex.ParallelForStripes(h, stripe_rows,
                          [&](int y0, int y1, int) { check_rows(y0 / stripe_rows, y0, y1); });
  }
  int64_t bad_total = 0;
  for (int s = 0; s < stripes; ++s) bad_total += W.bad_per_stripe[s];
  if (stats) stats->inconsistent_pixels = bad_total;
  return Status::Ok();
}

const char* SsdSimdTarget() {
  return hwy::TargetName(HWY_DYNAMIC_DISPATCH(ssd_internal::CompiledTarget)());
}

}  // namespace parvis
#endif  // HWY_ONCE
