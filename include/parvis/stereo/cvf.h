// Stereo disparity by cost-volume filtering (Hosni, Rhemann, Bleyer, Rother, Gelautz:
// "Fast cost-volume filtering for visual correspondence and beyond", CVPR 2011 / TPAMI 2013).
//
//   parvis::CvfOptions opt{.num_disparities = 60};
//   auto disp = parvis::Image<float>::Create(left.width(), left.height());
//   parvis::CvfStats stats;
//   PARVIS_RETURN_IF_ERROR(parvis::StereoCvf(left, right, opt, executor, disp->view(), &stats));
//
// Pipeline (intensities in [0, 1], left view is the reference, x_right = x_left - d):
//  1. grey I = 0.299 R + 0.587 G + 0.114 B and its x-gradient gx = (I(x+1) - I(x-1)) / 2
//     (border pixels use their own value for the missing neighbour).
//  2. cost C(p, d) = (1 - alpha) min(Tc, M) + alpha min(Tg, G), with M the colour absolute
//     difference between left p and right p - d combined over R, G, B as `color_mode` says
//     (kMean: the mean of the three, as Hosni's reference code; kSum: the sum, as the paper's
//     equation 1), and G the absolute gradient difference. A right pixel p - d outside the
//     image takes the `border` rule: kTruncated = the truncated maximum cost (1 - alpha) Tc +
//     alpha Tg; kReplicate = the nearest right-image column.
//     alpha = 0.9 weights the gradient term, as in Hosni et al. (eq. 3 of their TPAMI paper),
//     where the constants come from; the Xeon Phi paper's eq. 3 writes alpha on the colour
//     term, which gives 9.64 % average bad pixels instead of 5.76 % (docs/stereo-cvf.md).
//  3. every disparity slice is filtered with the guided filter (He et al.), guide = the colour
//     image of the view, radius r (window (2r+1)^2, clipped at the image border with the mean
//     taken over the pixels inside), regularisation eps; guide means and the inverse of the
//     3x3 covariance + eps I are computed once per frame.
//  4. winner-takes-all (ties -> smaller d), for the left and (when lr_check) the right view,
//     the right view's cost comparing right p with left p + d.
//  5. left-right check: left p is consistent iff d_R(p - d_L(p)) == d_L(p). An inconsistent
//     pixel takes the lower of the nearest consistent disparities to its left and right on its
//     row (the one that exists if only one does; 0 if none); then a weighted median with
//     bilateral weights exp(-|q-p|^2 / sigma_s^2 - |I(q)-I(p)|^2 / sigma_c^2) over a
//     (2 median_radius + 1)^2 window replaces those filled pixels only (|I(q)-I(p)|: Euclidean
//     RGB distance in [0, 1] units).
//  6. optional sub-pixel refinement of consistent pixels: a parabola through the filtered costs
//     at d - 1, d, d + 1 (pixels at d = 0 or D - 1 keep the integer value).
// Output: left disparity in pixels (float). Every pixel gets a value (fill), unless
// lr_check is off, in which case the output is the plain left WTA.
#pragma once

#include <cstdint>
#include <memory>

#include "parvis/core/executor.h"
#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis {

enum class CvfColorMode { kMean, kSum };
enum class CvfBorder { kTruncated, kReplicate };

struct CvfOptions {
  int num_disparities = 64;  // D: disparities 0..D-1; 1 <= D < width, D <= 1024
  // Cost, {alpha, Tc, Tg} = {0.9, 0.028 (7/255), 0.008 (2/255)} from the paper and Hosni et
  // al.; alpha is the weight of the gradient term (see step 2 above).
  float alpha = 0.9f;
  float tc = 0.028f;
  float tg = 0.008f;
  CvfColorMode color_mode = CvfColorMode::kMean;
  CvfBorder border = CvfBorder::kTruncated;
  // Guided filter: radius 9 and eps 1e-4 from the paper.
  int radius = 9;
  float eps = 1e-4f;
  // Post-processing (Hosni et al.: weighted median, r = 9, sigma_s = 9, sigma_c = 0.1).
  bool lr_check = true;
  int median_radius = 9;
  float sigma_s = 9.0f;
  float sigma_c = 0.1f;
  bool subpixel = false;
};

struct CvfStats {
  int64_t inconsistent_pixels = 0;  // left pixels that failed the left-right check
  // Bytes of scratch the workspace held during the call, at its highest: every buffer it owns
  // (colour planes, guide statistics, per-group filter rows, post-processing maps, the volume of
  // `subpixel`), whether allocated by this call or kept from an earlier one. Excludes the
  // caller's images and a few rows of temporaries. Divide by width * height for bytes per
  // pixel. 0 from ref::StereoCvf, which has no workspace.
  int64_t peak_workspace_bytes = 0;
};

// Buffers reused from frame to frame (colour planes, bands of guide statistics, per-group filter
// rows, post-processing maps), so a frame loop does not allocate. Move-only; one per concurrent
// caller. CvfStats::peak_workspace_bytes says how much it holds.
class PARVIS_API CvfWorkspace {
 public:
  CvfWorkspace();
  ~CvfWorkspace();
  CvfWorkspace(CvfWorkspace&&) noexcept;
  CvfWorkspace& operator=(CvfWorkspace&&) noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  friend Status StereoCvf(ImageView<const Rgb8>, ImageView<const Rgb8>, const CvfOptions&,
                          Executor&, ImageView<float>, CvfWorkspace&, CvfStats*);
};

// Fast path: Highway SIMD, parallel over groups of disparity slices with the executor, in bands
// of rows. Memory: about 45 bytes per pixel (colour planes of both views, disparity maps) plus,
// per group of Lanes(float) slices, about (5 (2r + 2) + 8) W Lanes floats, whatever the worker
// count (1280x720, D = 64, r = 9: 95 bytes per pixel in all); `subpixel` adds the filtered
// volume, 4 D bytes per pixel. left, right: same size, >= 1x1; disparity: same size. Results are
// identical for any worker count. Not thread-safe for concurrent calls on one Executor.
// Errors: InvalidArgument for what CheckCvfOptions refuses, mismatched sizes, or views of more
// than 2^28 pixels; Internal "<buffer>: out of memory allocating N bytes" when a buffer cannot
// be had (never a crash; the workspace is reset and can be used again).
PARVIS_API Status StereoCvf(ImageView<const Rgb8> left, ImageView<const Rgb8> right,
                            const CvfOptions& options, Executor& executor,
                            ImageView<float> disparity, CvfWorkspace& workspace,
                            CvfStats* stats = nullptr);
// The same with a temporary workspace (allocates every call).
PARVIS_API Status StereoCvf(ImageView<const Rgb8> left, ImageView<const Rgb8> right,
                            const CvfOptions& options, Executor& executor,
                            ImageView<float> disparity, CvfStats* stats = nullptr);

// Checks options against an image of width x height; the same checks StereoCvf makes.
PARVIS_API Status CheckCvfOptions(const CvfOptions& options, int width, int height);

namespace ref {
// Plain scalar reference in double precision, single-threaded, the oracle for StereoCvf.
PARVIS_API Status StereoCvf(ImageView<const Rgb8> left, ImageView<const Rgb8> right,
                            const CvfOptions& options, ImageView<float> disparity,
                            CvfStats* stats = nullptr);
}  // namespace ref

// Name of the Highway target StereoCvf dispatch to on this CPU ("AVX3", "SVE2", "NEON", ...),
// as the run-time dispatch itself reports it: the best target that is both compiled into the
// kernel and supported by the CPU. Thread-safe.
PARVIS_API const char* CvfSimdTarget();

}  // namespace parvis
