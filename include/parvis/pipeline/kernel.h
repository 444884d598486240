// The kernel side of a paced loop: one frame in, the kernel's result kept until the next frame.
// Every kernel of parvis has a typed adapter taking its full options struct (cvf_kernel.h,
// ssd_kernel.h, harris_kernel.h, hog_kernel.h, registration_kernel.h); a loop holds any of them
// through this interface and never needs to know which.
//
//   parvis::CvfKernel kernel({.num_disparities = 60});
//   PARVIS_RETURN_IF_ERROR(kernel.Prepare(450, 375));         // sizes every buffer
//   PARVIS_RETURN_IF_ERROR(kernel.Run(frame, executor));       // no allocation after Prepare
//   ImageView<const float> d = kernel.disparity();
//
// Contract:
// - Prepare(width, height) checks the options against the frame size (InvalidArgument naming
//   the option, the rule and the value) and allocates everything Run needs; a paced loop calls
//   it before any timing, so the timed Run allocates nothing (a grey/RGB conversion goes into a
//   buffer sized here).
// - Run takes frames of the prepared size (InvalidArgument naming the frame otherwise), mono or
//   stereo as stereo() says; grey or RGB as the camera gives them.
// - The result of the last Run stays readable (typed accessors of each adapter) until the next.
// Thread-safety: one kernel per loop; Run is not reentrant (it owns its scratch).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/core/image.h"
#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/pipeline/frame.h"

namespace parvis {

class PARVIS_API Kernel {
 public:
  virtual ~Kernel() = default;
  virtual const char* name() const = 0;  // "stereo-cvf", "stereo-ssd", "harris", "hog", ...
  virtual bool stereo() const = 0;       // needs a pair
  virtual Status Prepare(int width, int height) = 0;
  virtual Status Run(const FrameView& frame, Executor& executor) = 0;
  // Content-driven targets: the `percentile` (0..100) of the last frame's disparities in pixels
  // (how near the nearest objects are); nullopt for kernels that measure no depth, or before
  // the first frame.
  virtual std::optional<double> NearDisparityPx(double percentile) const {
    (void)percentile;
    return std::nullopt;
  }
  // The largest value NearDisparityPx can return (stereo: D - 1); 0 where there is none.
  virtual double MaxDisparityPx() const { return 0; }
  // Writes the last frame's results into the existing folder `dir` (atomic writes) and returns
  // the paths; InvalidArgument before the first frame.
  virtual Result<std::vector<std::string>> WriteOutputs(const std::string& dir) const = 0;
  // The last frame as a person wants to watch it (`parvis run --out-video`): the colour
  // disparity (stereo), or the frame with the kernel's findings drawn on it (overlay.h), into
  // `out`, reallocated only when its size differs. InvalidArgument before the first frame and
  // for kernels that draw nothing (the default).
  virtual Status Render(Image<Rgb8>& out) const;
};

// InvalidArgument unless `frame` fits a kernel prepared for width x height: `stereo` kernels
// need a pair of that size, mono kernels a left image of it. Messages name the kernel and the
// frame.
PARVIS_API Status CheckFrameFits(const FrameView& frame, const char* kernel, bool stereo,
                                 int width, int height);

}  // namespace parvis
