#include "stereo_methods.h"

#include <memory>

#include "parvis/core/convert.h"
#include "parvis/stereo/block_match_ref.h"
#include "parvis/stereo/cvf.h"
#include "parvis/stereo/ssd.h"

namespace parvis::cli {
namespace {

Status RefBlockMatch(ref::BlockCost cost, ImageView<const Rgb8> left, ImageView<const Rgb8> right,
                     int num_disparities, int window, ImageView<float> disparity) {
  auto gl = Image<uint8_t>::Create(left.width(), left.height());
  if (!gl.ok()) return gl.status();
  auto gr = Image<uint8_t>::Create(right.width(), right.height());
  if (!gr.ok()) return gr.status();
  PARVIS_RETURN_IF_ERROR(RgbToGrey(left, gl->view()));
  PARVIS_RETURN_IF_ERROR(RgbToGrey(right, gr->view()));
  return ref::BlockMatch(gl->cview(), gr->cview(),
                         {.num_disparities = num_disparities, .window = window, .cost = cost},
                         disparity);
}

CvfOptions CvfParams(const StereoParams& p) {
  return {.num_disparities = p.num_disparities, .subpixel = p.subpixel};
}

// A cvf runner owning its workspace; shared_ptr because std::function must be copyable.
StereoFn MakeCvfRunner() {
  auto workspace = std::make_shared<CvfWorkspace>();
  return [workspace](ImageView<const Rgb8> l, ImageView<const Rgb8> r, const StereoParams& p,
                     Executor& ex, ImageView<float> out) {
    return StereoCvf(l, r, CvfParams(p), ex, out, *workspace);
  };
}

SsdOptions SsdParams(const StereoParams& p, bool multi_window, bool lr_check) {
  return {.num_disparities = p.num_disparities, .window = p.window, .multi_window = multi_window,
          .lr_check = lr_check, .fill = p.fill};
}

// Grey copies of the pair and the SSD workspace, kept between frames by a runner.
struct SsdState {
  Image<uint8_t> grey[2];
  SsdWorkspace workspace;

  Status Run(ImageView<const Rgb8> l, ImageView<const Rgb8> r, const SsdOptions& o, Executor& ex,
             ImageView<float> out) {
    const ImageView<const Rgb8> in[2] = {l, r};
    for (int i = 0; i < 2; ++i) {
      if (grey[i].width() != in[i].width() || grey[i].height() != in[i].height()) {
        auto g = Image<uint8_t>::Create(in[i].width(), in[i].height());
        if (!g.ok()) return g.status();
        grey[i] = std::move(*g);
      }
      PARVIS_RETURN_IF_ERROR(RgbToGrey(in[i], grey[i].view()));
    }
    return StereoSsd(grey[0].cview(), grey[1].cview(), o, ex, out, workspace);
  }
};

StereoFn SsdCompute(bool multi_window, bool lr_check) {
  return [=](ImageView<const Rgb8> l, ImageView<const Rgb8> r, const StereoParams& p,
             Executor& ex, ImageView<float> out) {
    SsdState state;
    return state.Run(l, r, SsdParams(p, multi_window, lr_check), ex, out);
  };
}

std::function<StereoFn()> SsdRunnerFactory(bool multi_window, bool lr_check) {
  return [=]() -> StereoFn {
    auto state = std::make_shared<SsdState>();
    return [state, multi_window, lr_check](ImageView<const Rgb8> l, ImageView<const Rgb8> r,
                                           const StereoParams& p, Executor& ex,
                                           ImageView<float> out) {
      return state->Run(l, r, SsdParams(p, multi_window, lr_check), ex, out);
    };
  };
}

}  // namespace

const std::vector<StereoMethod>& StereoMethods() {
  static const std::vector<StereoMethod> methods = {
      {"cvf", "cost-volume filtering (guided filter), left-right check, fill, weighted median",
       [](ImageView<const Rgb8> l, ImageView<const Rgb8> r, const StereoParams& p, Executor& ex,
          ImageView<float> out) { return StereoCvf(l, r, CvfParams(p), ex, out); },
       MakeCvfRunner, /*supports_subpixel=*/true, /*supports_window=*/false,
       /*supports_fill=*/false, {Kernel::kCvf}},
      {"cvf-ref", "scalar double-precision reference of cvf (slow)",
       [](ImageView<const Rgb8> l, ImageView<const Rgb8> r, const StereoParams& p, Executor&,
          ImageView<float> out) { return ref::StereoCvf(l, r, CvfParams(p), out); },
       nullptr, /*supports_subpixel=*/true},
      {"ssd-lr",
       "SSD block matching with the left-right check; inconsistent pixels take the background "
       "disparity (--no-fill: NaN)",
       SsdCompute(false, true), SsdRunnerFactory(false, true), /*supports_subpixel=*/false,
       /*supports_window=*/true, /*supports_fill=*/true, {Kernel::kSsd}},
      {"ssd-mw5",
       "SSD with 5 windows: the centre window plus the best two of four diagonal corner windows",
       SsdCompute(true, false), SsdRunnerFactory(true, false), /*supports_subpixel=*/false,
       /*supports_window=*/true, /*supports_fill=*/false, {Kernel::kSsd}},
      {"ssd", "SSD block matching over w x w grey windows (--window), winner-takes-all; fastest",
       SsdCompute(false, false), SsdRunnerFactory(false, false), /*supports_subpixel=*/false,
       /*supports_window=*/true, /*supports_fill=*/false, {Kernel::kSsd}},
      {"ref-ssd", "scalar reference block matching, SSD over w x w grey windows, winner-takes-all",
       [](ImageView<const Rgb8> l, ImageView<const Rgb8> r, const StereoParams& p, Executor&,
          ImageView<float> out) {
         return RefBlockMatch(ref::BlockCost::kSsd, l, r, p.num_disparities, p.window, out);
       },
       nullptr, /*supports_subpixel=*/false, /*supports_window=*/true},
      {"ref-sad", "scalar reference block matching, SAD over w x w grey windows, winner-takes-all",
       [](ImageView<const Rgb8> l, ImageView<const Rgb8> r, const StereoParams& p, Executor&,
          ImageView<float> out) {
         return RefBlockMatch(ref::BlockCost::kSad, l, r, p.num_disparities, p.window, out);
       },
       nullptr, /*supports_subpixel=*/false, /*supports_window=*/true},
  };
  return methods;
}

Result<const StereoMethod*> FindStereoMethod(const std::string& name) {
  std::string known;
  for (const auto& m : StereoMethods()) {
    if (m.name == name) return &m;
    known += (known.empty() ? "" : ", ") + m.name;
  }
  return InvalidArgumentError("--method: unknown stereo method \"" + name + "\" (known: " + known +
                              ")");
}

}  // namespace parvis::cli
