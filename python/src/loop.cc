// The managed loop from Python (pipeline/paced_loop.h): the kernels as loop kernels (their
// options by keyword, as the functions take them), a kernel whose frame is a Python function,
// and parvis.Loop, which pushes frames a Python program hands it (a generator, cv2.VideoCapture
// frames) into the library's PacedLoop with a per-frame Python callback.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <csignal>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "convert.h"
#include "parvis/pipeline/harris_kernel.h"
#include "parvis/pipeline/hog_kernel.h"
#include "parvis/pipeline/machine.h"
#include "parvis/pipeline/paced_loop.h"
#include "parvis/pipeline/registration_kernel.h"
#include "parvis/pipeline/stereo_kernels.h"
#include "parvis/pipeline/trace_sink.h"
#include "parvis/runtime/clock.h"
#include "sections.h"

namespace parvis::py_bindings {
namespace {

// Options structs from keyword arguments: a table of (name, setter) per struct; ValueError for
// an unknown name, listing the known ones. The kernel's Prepare checks the values.
template <typename O>
struct Field {
  const char* name;
  std::function<void(O&, const py::handle&)> set;
};
template <typename O, typename V>
Field<O> F(const char* name, V O::*member) {
  return {name, [member](O& o, const py::handle& v) { o.*member = v.cast<V>(); }};
}
// O{} keeps the C++ defaults (default member initialisers); only what was passed is set.
template <typename O>
O OptionsFrom(const py::dict& kw, const std::vector<Field<O>>& fields, const char* kernel) {
  O o{};
  for (const auto& [k, v] : kw) {
    const std::string key = py::str(k);
    bool known = false;
    for (const Field<O>& f : fields) {
      if (key == f.name) {
        f.set(o, v);
        known = true;
      }
    }
    if (!known) {
      std::string names;
      for (const Field<O>& f : fields) names += (names.empty() ? "" : ", ") + std::string(f.name);
      throw py::value_error(std::string(kernel) + ": unknown option \"" + key.substr(0, 64) +
                            "\" (known: " + names + ")");
    }
  }
  return o;
}

CvfOptions CvfOptionsFrom(const py::dict& kw) {
  return OptionsFrom<CvfOptions>(
      kw,
      {F("num_disparities", &CvfOptions::num_disparities), F("alpha", &CvfOptions::alpha),
       F("tc", &CvfOptions::tc), F("tg", &CvfOptions::tg), F("radius", &CvfOptions::radius),
       F("eps", &CvfOptions::eps), F("lr_check", &CvfOptions::lr_check),
       F("median_radius", &CvfOptions::median_radius), F("sigma_s", &CvfOptions::sigma_s),
       F("sigma_c", &CvfOptions::sigma_c), F("subpixel", &CvfOptions::subpixel)},
      "CvfKernel");
}
SsdOptions SsdOptionsFrom(const py::dict& kw) {
  return OptionsFrom<SsdOptions>(
      kw,
      {F("num_disparities", &SsdOptions::num_disparities), F("window", &SsdOptions::window),
       F("multi_window", &SsdOptions::multi_window), F("lr_check", &SsdOptions::lr_check),
       F("fill", &SsdOptions::fill)},
      "SsdKernel");
}
HarrisOptions HarrisOptionsFrom(const py::dict& kw) {
  return OptionsFrom<HarrisOptions>(
      kw,
      {F("window", &HarrisOptions::window), F("k", &HarrisOptions::k),
       F("threshold", &HarrisOptions::threshold),
       F("relative_threshold", &HarrisOptions::relative_threshold),
       F("nms_radius", &HarrisOptions::nms_radius), F("max_corners", &HarrisOptions::max_corners),
       F("subpixel", &HarrisOptions::subpixel)},
      "HarrisKernel");
}
HogDetectOptions HogOptionsFrom(const py::dict& kw) {
  return OptionsFrom<HogDetectOptions>(
      kw,
      {F("scale_step", &HogDetectOptions::scale_step), F("upscale", &HogDetectOptions::upscale),
       F("hit_threshold", &HogDetectOptions::hit_threshold),
       F("max_levels", &HogDetectOptions::max_levels),
       F("group_threshold", &HogDetectOptions::group_threshold),
       F("group_eps", &HogDetectOptions::group_eps),
       F("person_box", &HogDetectOptions::person_box)},
      "HogKernel");
}

// A kernel whose frame is a Python function fn(left, right) (right None for mono), given
// read-only numpy views of the frame's pixels that are valid during the call only.
class PythonKernel final : public Kernel {
 public:
  PythonKernel(py::function fn, bool stereo) : fn_(std::move(fn)), stereo_(stereo) {}
  const char* name() const override { return "python"; }
  bool stereo() const override { return stereo_; }
  Status Prepare(int width, int height) override {
    width_ = width, height_ = height;
    return Status::Ok();
  }
  Status Run(const FrameView& frame, Executor& executor) override {
    (void)executor;
    PARVIS_RETURN_IF_ERROR(CheckFrameFits(frame, "python", stereo_, width_, height_));
    py::gil_scoped_acquire gil;
    try {
      fn_(PlaneArray(frame.left), stereo_ ? PlaneArray(frame.right) : py::object(py::none()));
    } catch (py::error_already_set& e) {
      error = std::move(e);
      return InternalError("the Python kernel raised an exception");
    }
    return Status::Ok();
  }
  Result<std::vector<std::string>> WriteOutputs(const std::string&) const override {
    return std::vector<std::string>{};
  }
  std::optional<py::error_already_set> error;

 private:
  // A copy the function owns: it may keep it (a view would dangle once the loop reuses its
  // queue buffers).
  static py::object PlaneArray(const PlaneView& p) {
    if (p.format == PixelFormat::kGrey8) {
      Image<uint8_t> c = ValueOrThrow(Image<uint8_t>::Create(p.grey.width(), p.grey.height()));
      Image<uint8_t>::CopyPixels(p.grey, c.view());
      return ToArray(std::move(c));
    }
    Image<Rgb8> c = ValueOrThrow(Image<Rgb8>::Create(p.rgb.width(), p.rgb.height()));
    Image<Rgb8>::CopyPixels(p.rgb, c.view());
    return ToArray(std::move(c));
  }
  py::function fn_;
  bool stereo_;
  int width_ = 0, height_ = 0;
};

py::dict RecordDict(const FrameRecord& r) {
  py::dict d = SlotDict(r);
  d["frame"] = r.frame;
  d["file"] = r.file;
  d["near_disp_px"] = OrNone(r.near_disp_px);
  d["dropped"] = r.dropped;
  d["age_ms"] = OrNone(r.age_ms);
  return d;
}

py::dict SummaryDict(const LoopSummary& s) {
  py::dict d;
  d["width"] = s.width;
  d["height"] = s.height;
  d["frames"] = s.frames;
  d["dropped_frames"] = s.dropped_frames;
  d["late_frames"] = s.late_frames;
  d["train_frames"] = s.train_frames;
  d["stream_frames"] = s.stream_frames;
  d["achieved_fps"] = s.achieved_fps;
  d["mean_target_fps"] = s.mean_target_fps;
  d["deadline_miss_percent"] = s.deadline_miss_percent;
  d["mean_threads"] = s.mean_threads;
  d["mean_latency_ms"] = s.mean_latency_ms;
  d["mean_freq_mhz"] = OrNone(s.mean_freq_mhz);
  d["mean_power_w"] = OrNone(s.mean_power_w);
  d["energy_per_frame_j"] = OrNone(s.energy_per_frame_j);
  d["duration_s"] = s.duration_s;
  return d;
}

// parvis.Loop: owns the machine, the clock, the trace and the PacedLoop; holds the kernel.
class PyLoop {
 public:
  PyLoop(std::shared_ptr<Kernel> kernel, std::optional<double> target_fps,
         const std::string& policy, int threads, double headroom_percent,
         std::optional<double> power_cap_w, std::optional<rtm::Knobs> fixed,
         const std::string& overflow, int queue_frames, const std::string& trace,
         std::optional<py::function> on_frame, const std::string& sysfs_root,
         bool frequency_knob, const py::dict& manager)
      : kernel_(std::move(kernel)) {
    const rtm::PolicyKind kind = ValueOrThrow(rtm::ParsePolicyKind(policy));
    LoopOptions o;
    o.policy.kind = kind;
    o.policy.headroom_percent = headroom_percent;
    o.policy.power_cap_w = power_cap_w;
    if (fixed) o.policy.fixed = *fixed;
    o.policy.manager = ManagerOptionsFrom(manager);
    o.target.fps = target_fps;
    if (overflow == "wait") {
      o.overflow = Overflow::kWait;
    } else if (overflow == "drop-oldest") {
      o.overflow = Overflow::kDropOldest;
    } else {
      throw py::value_error("overflow must be \"wait\" or \"drop-oldest\", got \"" +
                            overflow.substr(0, 64) + "\"");
    }
    o.queue_frames = queue_frames;
    if (!trace.empty()) {
      trace_ = std::make_unique<CsvTraceSink>(trace, "trace");
      o.trace = trace_.get();
    }
    if (on_frame) {
      on_frame_ = *on_frame;
      o.on_frame = [this](const FrameRecord& r, const Kernel&) -> Status {
        py::gil_scoped_acquire gil;
        try {
          on_frame_(RecordDict(r), kernel_object_);
        } catch (py::error_already_set& e) {
          error_ = std::move(e);
          return InternalError("on_frame raised an exception");
        }
        return Status::Ok();
      };
    }
    machine_ = ValueOrThrow(Machine::Open({.sysfs_root = sysfs_root,
                                           .threads = threads,
                                           .want_frequency_knob = frequency_knob,
                                           .for_manager = kind == rtm::PolicyKind::kManager}));
    loop_ = ValueOrThrow(PacedLoop::Create(*kernel_, machine_, clock_, std::move(o)));
  }
  ~PyLoop() {
    // The trace keeps what was written, also when the loop was not finished.
    loop_.reset();
  }

  void SetKernelObject(py::object k) { kernel_object_ = std::move(k); }

  py::object Push(const py::handle& left, const py::handle& right, std::optional<int64_t> index,
                  int64_t capture_ns, int64_t dropped, const std::string& color) {
    // The frame's planes: grey or RGB as given (the kernel converts what it must).
    std::optional<InputImage<uint8_t>> gl, gr;
    std::optional<InputImage<Rgb8>> cl, cr;
    FrameView f;
    const bool stereo = !right.is_none();
    const ColorOrder order = ParseColorOrder(color);
    // A colour plane as given, or swapped into a buffer when it is BGR (cv2.VideoCapture).
    auto plane = [order](const py::handle& obj, const char* what,
                         std::optional<InputImage<uint8_t>>& grey,
                         std::optional<InputImage<Rgb8>>& rgb) {
      if (IsColourArray(obj, what)) {
        rgb = RgbOnlyInput(obj, what, order);
        return PlaneView::Rgb(rgb->view);
      }
      grey = TypedInput<uint8_t>(obj, what);
      return PlaneView::Grey(grey->view);
    };
    f.left = plane(left, "left", gl, cl);
    if (stereo) f.right = plane(right, "right", gr, cr);
    f.index = index.value_or(next_index_);
    next_index_ = f.index + 1;
    f.capture_ns = capture_ns;
    f.dropped = dropped;
    Result<PushResult> r = [&] {
      py::gil_scoped_release release;
      return loop_->Push(f);
    }();
    RethrowPython();
    const PushResult pr = ValueOrThrow(std::move(r));
    ThrowIfError(pr.frame_error);
    if (!pr.record) return py::none();
    return RecordDict(*pr.record);
  }

  void Finish() {
    const Status s = [&] {
      py::gil_scoped_release release;
      return loop_->Finish();
    }();
    RethrowPython();
    ThrowIfError(s);
  }
  py::dict Summary() const { return SummaryDict(loop_->summary()); }
  py::list Notes() const {
    py::list l;
    if (!machine_.knob_note.empty()) l.append("frequency knob: " + machine_.knob_note);
    if (!machine_.sensor_note.empty()) l.append("power sensor: " + machine_.sensor_note);
    for (const std::string& n : machine_.notes) l.append(n);
    return l;
  }

 private:
  void RethrowPython() {
    if (error_) {
      py::error_already_set e = std::move(*error_);
      error_.reset();
      throw e;
    }
    if (auto* pk = dynamic_cast<PythonKernel*>(kernel_.get()); pk != nullptr && pk->error) {
      py::error_already_set e = std::move(*pk->error);
      pk->error.reset();
      throw e;
    }
  }

  std::shared_ptr<Kernel> kernel_;
  py::object kernel_object_;
  py::function on_frame_;
  std::optional<py::error_already_set> error_;
  std::unique_ptr<CsvTraceSink> trace_;
  Machine machine_;
  rtm::SteadyClock clock_;
  std::unique_ptr<PacedLoop> loop_;
  int64_t next_index_ = 0;
};

py::object DisparityOf(const DisparityKernel& k) {
  const ImageView<const float> d = k.disparity();
  if (d.empty()) return py::none();
  Image<float> copy = ValueOrThrow(Image<float>::Create(d.width(), d.height()));
  Image<float>::CopyPixels(d, copy.view());
  return ToArray(std::move(copy));
}

RegistrationOptions RegistrationOptionsFrom(const py::dict& kw) {
  using R = RegistrationOptions;
  auto f = [](const char* name, auto set) {
    return Field<R>{name, [set](R& o, const py::handle& v) { set(o, v); }};
  };
  return OptionsFrom<R>(
      kw,
      {f("max_features", [](R& o, const py::handle& v) { o.features.max_features = v.cast<int>(); }),
       f("levels", [](R& o, const py::handle& v) { o.features.levels = v.cast<int>(); }),
       f("scale_factor", [](R& o, const py::handle& v) { o.features.scale_factor = v.cast<double>(); }),
       f("ratio", [](R& o, const py::handle& v) { o.matching.ratio = v.cast<double>(); }),
       f("mutual", [](R& o, const py::handle& v) { o.matching.mutual = v.cast<bool>(); }),
       f("threshold_px", [](R& o, const py::handle& v) { o.ransac.threshold_px = v.cast<double>(); }),
       f("confidence", [](R& o, const py::handle& v) { o.ransac.confidence = v.cast<double>(); }),
       f("stage_hypotheses", [](R& o, const py::handle& v) { o.ransac.stage_hypotheses = v.cast<int>(); }),
       f("max_stages", [](R& o, const py::handle& v) { o.ransac.max_stages = v.cast<int>(); }),
       f("seed", [](R& o, const py::handle& v) { o.ransac.seed = v.cast<uint64_t>(); }),
       f("min_inliers", [](R& o, const py::handle& v) { o.ransac.min_inliers = v.cast<int>(); }),
       f("refine", [](R& o, const py::handle& v) { o.ransac.refine = v.cast<bool>(); }),
       f("alpha", [](R& o, const py::handle& v) { o.verification.alpha = v.cast<double>(); }),
       f("beta", [](R& o, const py::handle& v) { o.verification.beta = v.cast<double>(); }),
       f("check_geometry", [](R& o, const py::handle& v) { o.verification.check_geometry = v.cast<bool>(); })},
      "RegistrationKernel");
}

}  // namespace

void RegisterLoop(py::module_& m) {
  py::class_<Kernel, std::shared_ptr<Kernel>>(m, "Kernel",
                                              "A kernel the managed loop runs (pipeline/kernel.h).")
      .def_property_readonly("name", &Kernel::name)
      .def_property_readonly("stereo", &Kernel::stereo);
  py::class_<CvfKernel, Kernel, std::shared_ptr<CvfKernel>>(m, "CvfKernel", R"doc(
CVF stereo in the loop; options as stereo_cvf's (num_disparities, radius, eps, lr_check, ...).
disparity() is the last frame's disparity (a copy), or None before the first frame.)doc")
      .def(py::init([](const py::kwargs& kw) { return std::make_shared<CvfKernel>(CvfOptionsFrom(kw)); }))
      .def("disparity", [](const CvfKernel& k) { return DisparityOf(k); });
  py::class_<SsdKernel, Kernel, std::shared_ptr<SsdKernel>>(m, "SsdKernel",
                                                            "SSD stereo in the loop; options as stereo_ssd's.")
      .def(py::init([](const py::kwargs& kw) { return std::make_shared<SsdKernel>(SsdOptionsFrom(kw)); }))
      .def("disparity", [](const SsdKernel& k) { return DisparityOf(k); });
  py::class_<HarrisKernel, Kernel, std::shared_ptr<HarrisKernel>>(
      m, "HarrisKernel", "Harris corners in the loop; options as harris()'s.")
      .def(py::init([](const py::kwargs& kw) { return std::make_shared<HarrisKernel>(HarrisOptionsFrom(kw)); }))
      .def("corners", [](const HarrisKernel& k) {
        const auto& c = k.corners();
        py::array_t<double> out({static_cast<py::ssize_t>(c.size()), py::ssize_t{3}});
        auto o = out.mutable_unchecked<2>();
        for (size_t i = 0; i < c.size(); ++i) o(i, 0) = c[i].x, o(i, 1) = c[i].y, o(i, 2) = c[i].response;
        return out;
      });
  py::class_<HogKernel, Kernel, std::shared_ptr<HogKernel>>(
      m, "HogKernel", "HOG detection in the loop (the default people model); options as hog_detect()'s.")
      .def(py::init([](const py::kwargs& kw) { return std::make_shared<HogKernel>(HogOptionsFrom(kw)); }))
      .def("detections", [](const HogKernel& k) {
        const auto& d = k.detections();
        py::array_t<double> out({static_cast<py::ssize_t>(d.size()), py::ssize_t{5}});
        auto o = out.mutable_unchecked<2>();
        for (size_t i = 0; i < d.size(); ++i) {
          o(i, 0) = d[i].x, o(i, 1) = d[i].y, o(i, 2) = d[i].w, o(i, 3) = d[i].h, o(i, 4) = d[i].score;
        }
        return out;
      }, "N x 5 float64: x, y, w, h, score.");
  py::class_<RegistrationKernel, Kernel, std::shared_ptr<RegistrationKernel>>(
      m, "RegistrationKernel",
      "Frame-to-frame homography in the loop; options as register_images()'s.")
      .def(py::init([](const py::kwargs& kw) {
        return std::make_shared<RegistrationKernel>(RegistrationOptionsFrom(kw));
      }))
      .def("homography", [](const RegistrationKernel& k) { return HomographyOrNone(k.estimate()); },
           "The last frame's homography from the previous frame, or None.");
  py::class_<PythonKernel, Kernel, std::shared_ptr<PythonKernel>>(m, "PythonKernel", R"doc(
A loop kernel whose frame is fn(left, right): the Python program's own work, paced and managed
by the loop. left/right are copies of the frame's images (right None unless stereo=True) that
fn may keep. As every kernel, it runs the first frame twice: once untimed (the loop's warm-up),
then as frame 0. The cores the policy chose are in each record ("cores"); a Python kernel that
runs parvis kernels can pass an Executor sized to them.)doc")
      .def(py::init([](py::function fn, bool stereo) {
             return std::make_shared<PythonKernel>(std::move(fn), stereo);
           }),
           py::arg("fn"), py::arg("stereo") = false);

  py::class_<PyLoop>(m, "Loop", R"doc(
The managed real-time loop (PacedLoop, docs/pipeline.md): push frames one at a time; the loop
paces them to the target, applies the policy's knobs (the run-time manager by default), runs
the kernel with the GIL released and calls on_frame(record, kernel) after every frame.

    loop = parvis.Loop(parvis.CvfKernel(num_disparities=16), target_fps=10)
    for left, right in frames:
        record = loop.push(left, right)     # dict, or None when the frame was queued
    loop.finish(); print(loop.summary)

overflow="wait" (files: push blocks until the slot) or "drop-oldest" (live: the newest frame
wins, drops counted). trace: a CSV path (the format of `parvis run --trace`).)doc")
      .def(py::init([](py::object kernel, std::optional<double> target_fps,
                       const std::string& policy, int threads, double headroom_percent,
                       std::optional<double> power_cap_w, std::optional<rtm::Knobs> fixed,
                       const std::string& overflow, int queue_frames, const std::string& trace,
                       std::optional<py::function> on_frame, const std::string& sysfs_root,
                       bool frequency_knob, const py::dict& manager) {
             auto k = kernel.cast<std::shared_ptr<Kernel>>();
             auto loop = std::make_unique<PyLoop>(k, target_fps, policy, threads,
                                                  headroom_percent, power_cap_w, fixed, overflow,
                                                  queue_frames, trace, on_frame, sysfs_root,
                                                  frequency_knob, manager);
             loop->SetKernelObject(kernel);
             return loop;
           }),
           py::arg("kernel"), py::kw_only(), py::arg("target_fps") = py::none(),
           py::arg("policy") = "rtm", py::arg("threads") = 0, py::arg("headroom_percent") = 0.0,
           py::arg("power_cap_w") = py::none(), py::arg("fixed") = py::none(),
           py::arg("overflow") = "wait", py::arg("queue_frames") = 1, py::arg("trace") = "",
           py::arg("on_frame") = py::none(), py::arg("sysfs_root") = "/sys",
           py::arg("frequency_knob") = true, py::arg("manager") = py::dict())
      .def("push", &PyLoop::Push, py::arg("left"), py::arg("right") = py::none(), py::kw_only(),
           py::arg("index") = py::none(), py::arg("capture_ns") = 0, py::arg("dropped") = 0,
           py::arg("color") = "rgb",
           "Pushes one frame (HxW grey or HxWx3 RGB uint8, read without a copy; color=\"bgr\" "
           "for OpenCV's frames, swapped into a copy); returns its record, or None when it was "
           "queued (drop-oldest). Raises what the frame or on_frame raised.")
      .def("finish", &PyLoop::Finish, "Processes what is queued and closes the trace. Idempotent.")
      .def_property_readonly("summary", &PyLoop::Summary)
      .def_property_readonly("notes", &PyLoop::Notes,
                             "What the machine lacks (no frequency knob, no power sensor) and why.");
}

}  // namespace parvis::py_bindings
