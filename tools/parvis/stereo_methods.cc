#include "stereo_methods.h"

#include <algorithm>
#include <memory>

#include "parvis/core/convert.h"
#include "parvis/stereo/block_match_ref.h"
#include "parvis/stereo/cvf.h"
#include "parvis/stereo/ssd.h"
#include "parvis/pipeline/stereo_kernels.h"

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

SsdOptions SsdParams(const StereoParams& p, bool multi_window, bool lr_check) {
  return {.num_disparities = p.num_disparities, .window = p.window, .multi_window = multi_window,
          .lr_check = lr_check, .fill = p.fill};
}

using KernelFactory = std::function<Result<std::unique_ptr<::parvis::Kernel>>(const StereoParams&)>;

KernelFactory CvfFactory() {
  return [](const StereoParams& p) -> Result<std::unique_ptr<::parvis::Kernel>> {
    return std::unique_ptr<::parvis::Kernel>(std::make_unique<CvfKernel>(CvfParams(p)));
  };
}

KernelFactory SsdFactory(bool multi_window, bool lr_check) {
  return [=](const StereoParams& p) -> Result<std::unique_ptr<::parvis::Kernel>> {
    return std::unique_ptr<::parvis::Kernel>(
        std::make_unique<SsdKernel>(SsdParams(p, multi_window, lr_check)));
  };
}

// A runner over a kernel adapter: (re)made and prepared when the params or the size change,
// so repeated frames of one size reuse every buffer; the disparity is copied out.
struct KernelRunner {
  KernelFactory factory;
  std::unique_ptr<::parvis::Kernel> kernel;
  StereoParams params;
  int width = 0, height = 0;

  Status Run(ImageView<const Rgb8> l, ImageView<const Rgb8> r, const StereoParams& p, Executor& ex,
             ImageView<float> out, StereoRunInfo* info) {
    const bool same = kernel && p.num_disparities == params.num_disparities &&
                      p.subpixel == params.subpixel && p.window == params.window &&
                      p.fill == params.fill;
    if (!same) {
      auto k = factory(p);
      if (!k.ok()) return k.status();
      kernel = std::move(*k);
      params = p;
      width = height = 0;
    }
    if (l.width() != width || l.height() != height) {
      PARVIS_RETURN_IF_ERROR(kernel->Prepare(l.width(), l.height()));
      width = l.width(), height = l.height();
    }
    if (out.width() != width || out.height() != height) {
      return InvalidArgumentError("stereo: the disparity output is " + std::to_string(out.width()) +
                                  "x" + std::to_string(out.height()) + ", the images " +
                                  std::to_string(width) + "x" + std::to_string(height));
    }
    PARVIS_RETURN_IF_ERROR(kernel->Run(FrameView::Stereo(l, r), ex));
    if (const auto* cvf = dynamic_cast<const CvfKernel*>(kernel.get()); cvf && info) {
      info->peak_workspace_bytes = cvf->stats().peak_workspace_bytes;
    }
    const ImageView<const float> d = static_cast<const DisparityKernel&>(*kernel).disparity();
    for (int y = 0; y < height; ++y) std::copy(d.Row(y), d.Row(y) + width, out.Row(y));
    return Status::Ok();
  }
};

std::function<StereoFn()> RunnerFactory(KernelFactory factory) {
  return [factory]() -> StereoFn {
    auto runner = std::make_shared<KernelRunner>();
    runner->factory = factory;
    return [runner](ImageView<const Rgb8> l, ImageView<const Rgb8> r, const StereoParams& p,
                    Executor& ex, ImageView<float> out,
                    StereoRunInfo* info) { return runner->Run(l, r, p, ex, out, info); };
  };
}

// One-shot: a fresh runner per call (its scratch is freed on return).
StereoFn OneShot(KernelFactory factory) {
  return [factory](ImageView<const Rgb8> l, ImageView<const Rgb8> r, const StereoParams& p,
                   Executor& ex, ImageView<float> out, StereoRunInfo* info) {
    KernelRunner runner{factory, nullptr, {}, 0, 0};
    return runner.Run(l, r, p, ex, out, info);
  };
}

}  // namespace

const std::vector<StereoMethod>& StereoMethods() {
  static const std::vector<StereoMethod> methods = {
      {"cvf", "cost-volume filtering (guided filter), left-right check, fill, weighted median",
       OneShot(CvfFactory()), CvfFactory(), RunnerFactory(CvfFactory()),
       /*supports_subpixel=*/true, /*supports_window=*/false, /*supports_fill=*/false,
       {Kernel::kCvf}},
      {"cvf-ref", "scalar double-precision reference of cvf (slow)",
       [](ImageView<const Rgb8> l, ImageView<const Rgb8> r, const StereoParams& p, Executor&,
          ImageView<float> out,
          StereoRunInfo*) { return ref::StereoCvf(l, r, CvfParams(p), out); },
       nullptr, nullptr, /*supports_subpixel=*/true},
      {"ssd-lr",
       "SSD block matching with the left-right check; inconsistent pixels take the background "
       "disparity (--no-fill: NaN)",
       OneShot(SsdFactory(false, true)), SsdFactory(false, true),
       RunnerFactory(SsdFactory(false, true)), /*supports_subpixel=*/false,
       /*supports_window=*/true, /*supports_fill=*/true, {Kernel::kSsd}},
      {"ssd-mw5",
       "SSD with 5 windows: the centre window plus the best two of four diagonal corner windows",
       OneShot(SsdFactory(true, false)), SsdFactory(true, false),
       RunnerFactory(SsdFactory(true, false)), /*supports_subpixel=*/false,
       /*supports_window=*/true, /*supports_fill=*/false, {Kernel::kSsd}},
      {"ssd", "SSD block matching over w x w grey windows (--window), winner-takes-all; fastest",
       OneShot(SsdFactory(false, false)), SsdFactory(false, false),
       RunnerFactory(SsdFactory(false, false)), /*supports_subpixel=*/false,
       /*supports_window=*/true, /*supports_fill=*/false, {Kernel::kSsd}},
      {"ref-ssd", "scalar reference block matching, SSD over w x w grey windows, winner-takes-all",
       [](ImageView<const Rgb8> l, ImageView<const Rgb8> r, const StereoParams& p, Executor&,
          ImageView<float> out, StereoRunInfo*) {
         return RefBlockMatch(ref::BlockCost::kSsd, l, r, p.num_disparities, p.window, out);
       },
       nullptr, nullptr, /*supports_subpixel=*/false, /*supports_window=*/true},
      {"ref-sad", "scalar reference block matching, SAD over w x w grey windows, winner-takes-all",
       [](ImageView<const Rgb8> l, ImageView<const Rgb8> r, const StereoParams& p, Executor&,
          ImageView<float> out, StereoRunInfo*) {
         return RefBlockMatch(ref::BlockCost::kSad, l, r, p.num_disparities, p.window, out);
       },
       nullptr, nullptr, /*supports_subpixel=*/false, /*supports_window=*/true},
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
