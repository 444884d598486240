// parvis.stereo_cvf and parvis.stereo_ssd: StereoCvf / StereoSsd (stereo/cvf.h, ssd.h) with
// their options as keyword arguments and the C++ defaults.
#include <pybind11/pybind11.h>

#include <string>

#include "convert.h"
#include "parvis/stereo/cvf.h"
#include "parvis/stereo/ssd.h"
#include "py_executor.h"
#include "sections.h"

namespace parvis::py_bindings {
namespace {

CvfColorMode ParseColorMode(const std::string& s) {
  if (s == "mean") return CvfColorMode::kMean;
  if (s == "sum") return CvfColorMode::kSum;
  throw py::value_error("color_mode must be \"mean\" or \"sum\", got \"" + s.substr(0, 64) + "\"");
}

CvfBorder ParseBorder(const std::string& s) {
  if (s == "truncated") return CvfBorder::kTruncated;
  if (s == "replicate") return CvfBorder::kReplicate;
  throw py::value_error("border must be \"truncated\" or \"replicate\", got \"" + s.substr(0, 64) +
                        "\"");
}

// The disparity's destination: the caller's `out` array, or a new image the result will own.
struct Output {
  py::object given;
  Image<float> owned;
  ImageView<float> view;
  py::object Array() { return given.is_none() ? py::object(ToArray(std::move(owned))) : given; }
};

Output MakeOutput(const py::object& out, int width, int height) {
  Output o{out, {}, {}};
  if (out.is_none()) {
    o.owned = ValueOrThrow(Image<float>::Create(width, height));
    o.view = o.owned.view();
  } else {
    o.view = FloatOutput(out, width, height, "out");
  }
  return o;
}

py::object StereoCvfPy(const py::handle& left_obj, const py::handle& right_obj,
                       int num_disparities, float alpha, float tc, float tg,
                       const std::string& color_mode, const std::string& border, int radius,
                       float eps, bool lr_check, int median_radius, float sigma_s, float sigma_c,
                       bool subpixel, const std::string& color, PyExecutor* executor,
                       const py::object& out_obj, bool return_stats) {
  const ColorOrder order = ParseColorOrder(color);
  const CvfOptions opt{.num_disparities = num_disparities, .alpha = alpha, .tc = tc, .tg = tg,
                       .color_mode = ParseColorMode(color_mode), .border = ParseBorder(border),
                       .radius = radius, .eps = eps, .lr_check = lr_check,
                       .median_radius = median_radius, .sigma_s = sigma_s, .sigma_c = sigma_c,
                       .subpixel = subpixel};
  InputImage<Rgb8> left = RgbInput(left_obj, "left", order);
  InputImage<Rgb8> right = RgbInput(right_obj, "right", order);
  ThrowIfError(CheckCvfOptions(opt, left.view.width(), left.view.height()));
  Output out = MakeOutput(out_obj, left.view.width(), left.view.height());
  CvfStats stats;
  ThrowIfError(RunLocked(executor, [&](PyExecutor& ex) {
    return StereoCvf(left.view, right.view, opt, *ex.executor, out.view, ex.cvf, &stats);
  }));
  py::object result = out.Array();
  if (!return_stats) return result;
  py::dict d;
  d["inconsistent_pixels"] = stats.inconsistent_pixels;
  d["peak_workspace_bytes"] = stats.peak_workspace_bytes;
  return py::make_tuple(result, d);
}

py::object StereoSsdPy(const py::handle& left_obj, const py::handle& right_obj,
                       int num_disparities, int window, bool multi_window, bool lr_check,
                       bool fill, const std::string& color, PyExecutor* executor,
                       const py::object& out_obj, bool return_right, bool return_stats) {
  const ColorOrder order = ParseColorOrder(color);
  const SsdOptions opt{.num_disparities = num_disparities, .window = window,
                       .multi_window = multi_window, .lr_check = lr_check, .fill = fill};
  if (return_right && !lr_check) {
    throw py::value_error("return_right=True needs lr_check=True (the right view's map is made "
                          "by the left-right check)");
  }
  InputImage<uint8_t> left = GreyInput(left_obj, "left", order);
  InputImage<uint8_t> right = GreyInput(right_obj, "right", order);
  ThrowIfError(CheckSsdOptions(opt, left.view.width(), left.view.height()));
  const int w = left.view.width(), h = left.view.height();
  Output out = MakeOutput(out_obj, w, h);
  Image<float> right_disp;
  if (return_right) right_disp = ValueOrThrow(Image<float>::Create(w, h));
  SsdStats stats;
  ThrowIfError(RunLocked(executor, [&](PyExecutor& ex) {
    return StereoSsd(left.view, right.view, opt, *ex.executor, out.view, ex.ssd, &stats,
                     return_right ? right_disp.view() : ImageView<float>());
  }));
  py::list results;
  results.append(out.Array());
  if (return_right) results.append(ToArray(std::move(right_disp)));
  if (return_stats) {
    py::dict d;
    d["inconsistent_pixels"] = stats.inconsistent_pixels;
    results.append(d);
  }
  if (results.size() == 1) return results[0];
  return py::tuple(results);
}

}  // namespace

void RegisterStereo(py::module_& m) {
  const CvfOptions c;
  m.def("stereo_cvf", &StereoCvfPy, R"doc(
Disparity of a rectified pair by cost-volume filtering (StereoCvf, docs/stereo-cvf.md).

left, right: HxWx3 uint8 RGB (color="bgr" for OpenCV's order: swapped into a copy) or HxW uint8
grey (replicated to RGB, a copy), the same size; read without a copy otherwise. Disparities
0 .. num_disparities - 1 (x_right = x_left - d). Returns the left disparity, HxW float32 (pixels),
written into `out` when given (a writeable HxW float32 array, reused frame after frame);
with return_stats=True, (disparity, {"inconsistent_pixels": n, "peak_workspace_bytes": b}), b
the bytes the call's workspace held (CvfStats). Bit-identical to the C++ call
and `parvis stereo --method cvf` for any thread count. Raises ValueError for options out of
range or sizes that differ, TypeError for a wrong dtype or None.)doc",
        py::arg("left"), py::arg("right"), py::kw_only(),
        py::arg("num_disparities") = c.num_disparities, py::arg_v("alpha", c.alpha, "0.9"),
        py::arg_v("tc", c.tc, "0.028"), py::arg_v("tg", c.tg, "0.008"), py::arg("color_mode") = "mean",
        py::arg("border") = "truncated", py::arg("radius") = c.radius, py::arg_v("eps", c.eps, "0.0001"),
        py::arg("lr_check") = c.lr_check, py::arg("median_radius") = c.median_radius,
        py::arg("sigma_s") = c.sigma_s, py::arg_v("sigma_c", c.sigma_c, "0.1"),
        py::arg("subpixel") = c.subpixel, py::arg("color") = "rgb",
        py::arg("executor") = py::none(), py::arg("out") = py::none(),
        py::arg("return_stats") = false);
  const SsdOptions s;
  m.def("stereo_ssd", &StereoSsdPy, R"doc(
Disparity of a rectified pair by SSD block matching (StereoSsd, docs/stereo-ssd.md): plain,
multi_window (SSD_MW5) or lr_check (SSD_LR; fill=False leaves inconsistent pixels NaN).

left, right: HxW uint8 grey, read without a copy, or HxWx3 uint8 RGB/BGR (converted to grey as
the CLI does). Returns the left disparity, HxW float32 (integers; into `out` when given, as for
stereo_cvf); return_right=True (needs
lr_check) adds the right view's map, return_stats=True a dict {"inconsistent_pixels": n}, in
that order, as a tuple. Bit-identical to the C++ call for any thread count.)doc",
        py::arg("left"), py::arg("right"), py::kw_only(),
        py::arg("num_disparities") = s.num_disparities, py::arg("window") = s.window,
        py::arg("multi_window") = s.multi_window, py::arg("lr_check") = s.lr_check,
        py::arg("fill") = s.fill, py::arg("color") = "rgb", py::arg("executor") = py::none(),
        py::arg("out") = py::none(), py::arg("return_right") = false,
        py::arg("return_stats") = false);
}

}  // namespace parvis::py_bindings
