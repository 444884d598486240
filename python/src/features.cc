// parvis.harris, parvis.homography (from correspondences) and parvis.register_images (from two
// images): HarrisCorners, EstimateHomography and RegisterImages with their options as keywords.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>

#include "convert.h"
#include "parvis/features/harris.h"
#include "parvis/geometry/homography.h"
#include "parvis/geometry/registration.h"
#include "py_executor.h"
#include "sections.h"

namespace parvis::py_bindings {
namespace {

py::object HarrisPy(const py::handle& image_obj, int window, double k, double threshold,
                    double relative_threshold, int nms_radius, int max_corners, bool subpixel,
                    const std::string& color, PyExecutor* executor, bool return_stats) {
  const HarrisOptions opt{.window = window, .k = k, .threshold = threshold,
                          .relative_threshold = relative_threshold, .nms_radius = nms_radius,
                          .max_corners = max_corners, .subpixel = subpixel};
  InputImage<uint8_t> image = GreyInput(image_obj, "image", ParseColorOrder(color));
  std::vector<HarrisCorner> corners;
  HarrisStats stats;
  ThrowIfError(RunLocked(executor, [&](PyExecutor& ex) {
    return HarrisCorners(image.view, opt, *ex.executor, corners, ex.harris, &stats);
  }));
  py::array_t<double> out({static_cast<py::ssize_t>(corners.size()), py::ssize_t{3}});
  auto o = out.mutable_unchecked<2>();
  for (size_t i = 0; i < corners.size(); ++i) {
    o(i, 0) = corners[i].x;
    o(i, 1) = corners[i].y;
    o(i, 2) = corners[i].response;
  }
  if (!return_stats) return out;
  py::dict d;
  d["max_response"] = stats.max_response;
  d["threshold"] = stats.threshold;
  d["above_threshold"] = stats.above_threshold;
  return py::make_tuple(out, d);
}

// N x 2 points (float32 or float64, any strides) into two coordinate vectors.
void ReadPoints(const py::handle& obj, const char* what, std::vector<float>& x,
                std::vector<float>& y) {
  if (obj.is_none() || !py::isinstance<py::array>(obj)) {
    throw py::type_error(std::string(what) + ": expected a numpy array of shape (N, 2), got " +
                         (obj.is_none() ? std::string("None")
                                        : py::str(py::type::handle_of(obj).attr("__name__"))
                                              .cast<std::string>()));
  }
  const auto a = py::reinterpret_borrow<py::array>(obj);
  if (a.ndim() != 2 || a.shape(1) != 2) {
    throw py::value_error(std::string(what) + ": shape must be (N, 2)");
  }
  if (a.dtype().kind() != 'f') {
    throw py::type_error(std::string(what) + ": dtype must be float32 or float64, got " +
                         DtypeName(a.dtype()));
  }
  // A copy is inherent: the kernel takes a structure of arrays.
  const auto p = py::array_t<float, py::array::forcecast>::ensure(a);
  const auto v = p.unchecked<2>();
  x.resize(static_cast<size_t>(v.shape(0)));
  y.resize(x.size());
  for (py::ssize_t i = 0; i < v.shape(0); ++i) {
    x[static_cast<size_t>(i)] = v(i, 0);
    y[static_cast<size_t>(i)] = v(i, 1);
  }
}

py::dict EstimateDict(const HomographyEstimate& e) {
  py::dict d;
  d["found"] = e.found;
  d["inliers"] = e.inliers;
  d["stages"] = e.stages;
  d["hypotheses"] = e.hypotheses;
  d["degenerate"] = e.degenerate;
  d["ransac_inliers"] = e.ransac_inliers;
  d["local_optimisations"] = e.local_optimisations;
  d["preempted"] = e.preempted;
  d["stage_cap_hit"] = e.stage_cap_hit;
  d["generation_ms"] = e.generation_ms;
  d["verification_ms"] = e.verification_ms;
  d["refinement_ms"] = e.refinement_ms;
  d["failure"] = HomographyFailureName(e.failure);
  d["failure_reason"] = e.failure_reason;
  return d;
}

}  // namespace

py::object HomographyOrNone(const HomographyEstimate& e) {
  if (!e.found) return py::none();
  py::array_t<double> h({py::ssize_t{3}, py::ssize_t{3}});
  std::copy(e.H.begin(), e.H.end(), h.mutable_data());
  return h;
}

namespace {

py::array MaskArray(const std::vector<uint8_t>& mask, size_t n) {
  py::array_t<bool> out(static_cast<py::ssize_t>(n));
  bool* o = out.mutable_data();
  for (size_t i = 0; i < n; ++i) o[i] = i < mask.size() && mask[i] != 0;
  return out;
}

RansacOptions MakeRansac(double threshold_px, double confidence, int stage_hypotheses,
                         int max_stages, uint64_t seed, int min_inliers, bool refine) {
  return {.threshold_px = threshold_px, .confidence = confidence,
          .stage_hypotheses = stage_hypotheses, .max_stages = max_stages, .seed = seed,
          .min_inliers = min_inliers, .refine = refine};
}

py::tuple HomographyPy(const py::handle& pts1, const py::handle& pts2, double threshold_px,
                       double confidence, int stage_hypotheses, int max_stages, uint64_t seed,
                       int min_inliers, bool refine, PyExecutor* executor) {
  PointCorrespondences m;
  ReadPoints(pts1, "pts1", m.x1, m.y1);
  ReadPoints(pts2, "pts2", m.x2, m.y2);
  if (m.x1.size() != m.x2.size()) {
    throw py::value_error("pts1 and pts2 must have the same number of points, got " +
                          std::to_string(m.x1.size()) + " and " + std::to_string(m.x2.size()));
  }
  const RansacOptions opt = MakeRansac(threshold_px, confidence, stage_hypotheses, max_stages,
                                       seed, min_inliers, refine);
  HomographyEstimate est;
  ThrowIfError(RunLocked(executor, [&](PyExecutor& ex) {
    return EstimateHomography(m, opt, *ex.executor, est, ex.homography);
  }));
  return py::make_tuple(HomographyOrNone(est), MaskArray(est.inlier_mask, m.size()), EstimateDict(est));
}

py::tuple RegisterPy(const py::handle& image1, const py::handle& image2, int max_features,
                     int levels, double scale_factor, double ratio, bool mutual,
                     double threshold_px, double confidence, int stage_hypotheses,
                     int max_stages, uint64_t seed, int min_inliers, bool refine, double alpha,
                     double beta, bool check_geometry, const std::string& color,
                     PyExecutor* executor) {
  const ColorOrder order = ParseColorOrder(color);
  RegistrationOptions opt;
  opt.features.max_features = max_features;
  opt.features.levels = levels;
  opt.features.scale_factor = scale_factor;
  opt.matching = {.ratio = ratio, .mutual = mutual};
  opt.ransac = MakeRansac(threshold_px, confidence, stage_hypotheses, max_stages, seed,
                          min_inliers, refine);
  opt.verification = {.alpha = alpha, .beta = beta, .check_geometry = check_geometry};
  InputImage<uint8_t> a = GreyInput(image1, "image1", order);
  InputImage<uint8_t> b = GreyInput(image2, "image2", order);
  RegistrationResult r;
  ThrowIfError(RunLocked(executor, [&](PyExecutor& ex) {
    return RegisterImages(a.view, b.view, opt, *ex.executor, r, ex.registration);
  }));
  py::dict d = EstimateDict(r.estimate);
  d["features1"] = r.features1;
  d["features2"] = r.features2;
  d["matches"] = r.matches;
  d["model_inliers"] = r.model_inliers;
  d["overlap_matches"] = r.overlap_matches;
  d["rejection"] = RegistrationRejectionName(r.rejection);
  d["rejected_reason"] = r.rejected_reason;
  d["detect_ms"] = r.detect_ms;
  d["match_ms"] = r.match_ms;
  d["ransac_ms"] = r.ransac_ms;
  return py::make_tuple(HomographyOrNone(r.estimate),
                        MaskArray(r.estimate.inlier_mask, static_cast<size_t>(r.matches)), d);
}

}  // namespace

void RegisterFeatures(py::module_& m) {
  const HarrisOptions h;
  m.def("harris", &HarrisPy, R"doc(
Harris corners (HarrisCorners, docs/harris.md): N x 3 float64 array of (x, y, response), sorted
by response descending. image: HxW uint8 grey (no copy) or HxWx3 RGB/BGR (converted to grey).
window 3 or 5; threshold is absolute, relative_threshold a fraction of the image's maximum
response; max_corners 0 keeps all. return_stats=True returns (corners, stats).)doc",
        py::arg("image"), py::kw_only(), py::arg("window") = h.window, py::arg("k") = h.k,
        py::arg("threshold") = h.threshold, py::arg("relative_threshold") = h.relative_threshold,
        py::arg("nms_radius") = h.nms_radius, py::arg("max_corners") = h.max_corners,
        py::arg("subpixel") = h.subpixel, py::arg("color") = "rgb",
        py::arg("executor") = py::none(), py::arg("return_stats") = false);
  const RansacOptions r;
  m.def("homography", &HomographyPy, R"doc(
P-RANSAC homography from correspondences (EstimateHomography, docs/homography.md): pts1, pts2
are N x 2 float arrays (copied into the kernel's layout). Returns (H, inlier_mask, stats): H a
3x3 float64 array mapping image-1 pixels to image 2 (H[2, 2] = 1), or None when no homography
was found (stats["failure"] and stats["failure_reason"] say why); inlier_mask N bools.
Deterministic for a seed, for any thread count.)doc",
        py::arg("pts1"), py::arg("pts2"), py::kw_only(),
        py::arg("threshold_px") = r.threshold_px, py::arg("confidence") = r.confidence,
        py::arg("stage_hypotheses") = r.stage_hypotheses, py::arg("max_stages") = r.max_stages,
        py::arg("seed") = r.seed, py::arg("min_inliers") = r.min_inliers,
        py::arg("refine") = r.refine, py::arg("executor") = py::none());
  const RegistrationOptions g;
  m.def("register_images", &RegisterPy, R"doc(
Homography between two images (RegisterImages, docs/homography.md): oriented binary features,
ratio-test matching, P-RANSAC and the verification rules. image1, image2: HxW uint8 grey (no
copy) or HxWx3 RGB/BGR (converted), at least 33 x 33. Returns (H, inlier_mask, stats): H 3x3
float64 (image 1 -> image 2) or None with stats["rejection"] / stats["rejected_reason"];
inlier_mask one bool per match.)doc",
        py::arg("image1"), py::arg("image2"), py::kw_only(),
        py::arg("max_features") = g.features.max_features, py::arg("levels") = g.features.levels,
        py::arg("scale_factor") = g.features.scale_factor, py::arg("ratio") = g.matching.ratio,
        py::arg("mutual") = g.matching.mutual, py::arg("threshold_px") = r.threshold_px,
        py::arg("confidence") = r.confidence, py::arg("stage_hypotheses") = r.stage_hypotheses,
        py::arg("max_stages") = r.max_stages, py::arg("seed") = r.seed,
        py::arg("min_inliers") = g.ransac.min_inliers, py::arg("refine") = g.ransac.refine,
        py::arg("alpha") = g.verification.alpha, py::arg("beta") = g.verification.beta,
        py::arg("check_geometry") = g.verification.check_geometry, py::arg("color") = "rgb",
        py::arg("executor") = py::none());
}

}  // namespace parvis::py_bindings
