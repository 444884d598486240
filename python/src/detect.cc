// parvis.hog_detect and parvis.HogModel: HogDetect (detect/hog.h) with its options as keywords.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <memory>
#include <string>

#include "convert.h"
#include "parvis/detect/hog.h"
#include "py_executor.h"
#include "sections.h"

namespace parvis::py_bindings {
namespace {

HogSchedule ParseSchedule(const std::string& s) {
  if (s == "bfdh") return HogSchedule::kBfdh;
  if (s == "scale-by-scale") return HogSchedule::kScaleByScale;
  throw py::value_error("schedule must be \"bfdh\" or \"scale-by-scale\", got \"" +
                        s.substr(0, 64) + "\"");
}

py::object HogDetectPy(const py::handle& image_obj, double scale_step, double upscale,
                       double hit_threshold, int max_levels, int group_threshold,
                       double group_eps, bool person_box, const std::string& schedule,
                       const HogModel* model, const std::string& color, PyExecutor* executor,
                       bool return_stats) {
  const HogDetectOptions opt{.scale_step = scale_step, .upscale = upscale,
                             .hit_threshold = hit_threshold, .max_levels = max_levels,
                             .group_threshold = group_threshold, .group_eps = group_eps,
                             .person_box = person_box, .schedule = ParseSchedule(schedule)};
  const HogModel& svm = model != nullptr ? *model : DefaultPeopleHogModel();
  const ColorOrder order = ParseColorOrder(color);
  std::vector<HogDetection> found;
  HogStats stats;
  Status s;
  // Colour and grey are both native to the kernel: neither is converted.
  if (IsColourArray(image_obj, "image")) {
    InputImage<Rgb8> image = RgbOnlyInput(image_obj, "image", order);
    s = RunLocked(executor, [&](PyExecutor& ex) {
      return HogDetect(image.view, svm, opt, *ex.executor, found, ex.hog, &stats);
    });
  } else {
    InputImage<uint8_t> image = GreyInput(image_obj, "image");
    s = RunLocked(executor, [&](PyExecutor& ex) {
      return HogDetect(image.view, svm, opt, *ex.executor, found, ex.hog, &stats);
    });
  }
  ThrowIfError(s);
  const auto n = static_cast<py::ssize_t>(found.size());
  py::array_t<double> boxes({n, py::ssize_t{4}});
  py::array_t<double> scores(n);
  auto b = boxes.mutable_unchecked<2>();
  auto sc = scores.mutable_unchecked<1>();
  for (py::ssize_t i = 0; i < n; ++i) {
    const HogDetection& d = found[static_cast<size_t>(i)];
    b(i, 0) = d.x, b(i, 1) = d.y, b(i, 2) = d.w, b(i, 3) = d.h;
    sc(i) = d.score;
  }
  if (!return_stats) return py::make_tuple(boxes, scores);
  py::dict d;
  d["levels"] = stats.levels;
  d["windows"] = stats.windows;
  d["hits"] = stats.hits;
  d["rounds"] = stats.rounds;
  return py::make_tuple(boxes, scores, d);
}

}  // namespace

void RegisterDetect(py::module_& m) {
  py::class_<HogModel, std::shared_ptr<HogModel>>(m, "HogModel", R"doc(
A linear SVM over the 3780-value HOG descriptor. HogModel.load(path) reads a model file
(docs/hog.md); HogModel.default_people() is the INRIA people detector shipped with OpenCV.)doc")
      .def_static(
          "load", [](const std::string& path) {
            return std::make_shared<HogModel>(ValueOrThrow(LoadHogModel(path)));
          },
          py::arg("path"), "Reads a model file: OSError for a missing or corrupt file.")
      .def_static(
          "default_people", [] { return std::make_shared<HogModel>(DefaultPeopleHogModel()); },
          "The embedded INRIA people detector.")
      .def_property_readonly("bias", [](const HogModel& h) { return h.bias; })
      .def_property_readonly("weights", [](const HogModel& h) {
        return py::array_t<float>(static_cast<py::ssize_t>(h.weights.size()), h.weights.data());
      });
  const HogDetectOptions o;
  m.def("hog_detect", &HogDetectPy, R"doc(
Multi-scale HOG pedestrian detection (HogDetect, docs/hog.md). image: HxWx3 uint8 RGB (BGR with
color="bgr", swapped into a copy) or HxW uint8 grey, read without a copy; at least 64 x 128
after upscale. model: a HogModel (default: the INRIA people detector). Returns (boxes, scores):
boxes N x 4 float64 (x, y, w, h in pixels), scores N float64, sorted by score descending;
return_stats=True adds a dict. Bit-identical for any thread count and either schedule.)doc",
        py::arg("image"), py::kw_only(), py::arg("scale_step") = o.scale_step,
        py::arg("upscale") = o.upscale, py::arg("hit_threshold") = o.hit_threshold,
        py::arg("max_levels") = o.max_levels, py::arg("group_threshold") = o.group_threshold,
        py::arg("group_eps") = o.group_eps, py::arg("person_box") = o.person_box,
        py::arg("schedule") = "bfdh", py::arg("model") = py::none(), py::arg("color") = "rgb",
        py::arg("executor") = py::none(), py::arg("return_stats") = false);
}

}  // namespace parvis::py_bindings
