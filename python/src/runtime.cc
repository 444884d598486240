// The run-time manager from Python (runtime/*.h): Knobs, KnobSpace, the Manager a Python loop
// drives itself (decide -> apply -> observe), the simulated platforms, scenarios, and
// RunScenario over a simulated platform or a workload written in Python.
#include <pybind11/operators.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <optional>
#include <string>

#include "convert.h"
#include "parvis/runtime/manager.h"
#include "parvis/runtime/policy.h"
#include "parvis/runtime/scenario.h"
#include "parvis/runtime/simulator.h"
#include "sections.h"

namespace parvis::py_bindings {
namespace {

using rtm::Knobs;
using rtm::KnobSpace;

py::dict MeasurementDict(const rtm::FrameMeasurement& m) {
  py::dict d;
  d["latency_ms"] = m.latency_ms;
  d["energy_j"] = OrNone(m.energy_j);
  d["power_w"] = OrNone(m.power_w);
  return d;
}

py::dict ManagerStatsDict(const rtm::ManagerStats& s) {
  py::dict d;
  d["train_frames"] = s.train_frames;
  d["learnings"] = s.learnings;
  d["learn_us"] = s.learn_us;
  d["adapt_us"] = s.adapt_us;
  d["adapt_us_max"] = s.adapt_us_max;
  d["adaptations"] = s.adaptations;
  d["probes"] = s.probes;
  d["settle_ms"] = s.settle_ms;
  d["has_power_model"] = s.has_power_model;
  return d;
}

// A workload written in Python: an object with space() -> KnobSpace and run_frame(knobs) ->
// latency_ms (float) or a dict {"latency_ms", optional "energy_j", "power_w"}; optionally
// idle(seconds) -> joules or None. Called with the GIL taken; the first Python exception
// stops the run and is raised again by the caller (Rethrow).
class PyWorkload final : public rtm::Workload {
 public:
  explicit PyWorkload(py::object obj) : obj_(std::move(obj)) {
    space_ = obj_.attr("space")().cast<KnobSpace>();
    has_idle_ = py::hasattr(obj_, "idle");
  }
  KnobSpace Space() const override { return space_; }
  Result<rtm::FrameMeasurement> RunFrame(const Knobs& knobs) override {
    py::gil_scoped_acquire gil;
    try {
      py::object r = obj_.attr("run_frame")(knobs);
      rtm::FrameMeasurement m;
      if (py::isinstance<py::dict>(r)) {
        const auto d = r.cast<py::dict>();
        m.latency_ms = d["latency_ms"].cast<double>();
        if (d.contains("energy_j") && !d["energy_j"].is_none()) m.energy_j = d["energy_j"].cast<double>();
        if (d.contains("power_w") && !d["power_w"].is_none()) m.power_w = d["power_w"].cast<double>();
      } else {
        m.latency_ms = r.cast<double>();
      }
      return m;
    } catch (py::error_already_set& e) {
      error_ = std::move(e);
    } catch (const py::cast_error& e) {
      cast_error_ = std::string("run_frame must return latency_ms (a float) or a dict with "
                                "\"latency_ms\": ") + e.what();
    }
    return InternalError("the Python workload raised an exception");
  }
  Result<std::optional<double>> Idle(double seconds) override {
    if (!has_idle_) return std::optional<double>();
    py::gil_scoped_acquire gil;
    try {
      py::object r = obj_.attr("idle")(seconds);
      if (r.is_none()) return std::optional<double>();
      return std::optional<double>(r.cast<double>());
    } catch (py::error_already_set& e) {
      error_ = std::move(e);
    } catch (const py::cast_error& e) {
      cast_error_ = std::string("idle must return joules (a float) or None: ") + e.what();
    }
    return InternalError("the Python workload raised an exception");
  }
  // With the GIL held: the exception the workload raised, if any.
  void Rethrow() {
    if (error_) {
      py::error_already_set e = std::move(*error_);
      error_.reset();
      throw e;
    }
    if (cast_error_) throw py::type_error(*cast_error_);
  }

 private:
  py::object obj_;
  KnobSpace space_;
  bool has_idle_ = false;
  std::optional<py::error_already_set> error_;
  std::optional<std::string> cast_error_;
};

rtm::Scenario MakeScenario(const std::vector<std::pair<double, double>>& schedule,
                           double duration_s) {
  rtm::Scenario s;
  for (const auto& [t, fps] : schedule) s.schedule.push_back({t, fps});
  s.duration_s = duration_s;
  ThrowIfError(rtm::CheckTargetSchedule(s.schedule, "Scenario"));
  if (!(duration_s > 0) || !std::isfinite(duration_s)) {
    throw py::value_error("Scenario: duration_s must be finite and > 0, got " +
                          std::to_string(duration_s));
  }
  return s;
}

py::dict RunScenarioPy(py::object workload, const rtm::Scenario& scenario,
                       const std::string& policy, double headroom_percent,
                       std::optional<double> power_cap_w, std::optional<Knobs> fixed,
                       const py::dict& manager) {
  rtm::PolicyOptions po;
  po.kind = ValueOrThrow(rtm::ParsePolicyKind(policy));
  po.manager = ManagerOptionsFrom(manager);
  po.headroom_percent = headroom_percent;
  po.power_cap_w = power_cap_w;
  if (fixed) po.fixed = *fixed;
  rtm::Workload* w = nullptr;
  std::unique_ptr<PyWorkload> py_workload;
  if (py::isinstance<rtm::SimulatedPlatform>(workload)) {
    auto* sim = workload.cast<rtm::SimulatedPlatform*>();
    w = sim;
    // The truth of the platform's current state, refreshed when one of its events applies.
    po.truth = [sim](const Knobs& k) -> Result<rtm::TruePerf> {
      auto p = sim->TruePointNow(k);
      if (!p.ok()) return p.status();
      return rtm::TruePerf{p->fps, p->power_w};
    };
    po.truth_version = [sim] { return sim->events_applied(); };
  } else {
    py_workload = std::make_unique<PyWorkload>(workload);
    w = py_workload.get();
  }
  Result<rtm::RunResult> r = [&] {
    py::gil_scoped_release release;
    return rtm::RunScenario(*w, scenario, po);
  }();
  if (py_workload) py_workload->Rethrow();
  const rtm::RunResult res = ValueOrThrow(std::move(r));
  py::dict d;
  d["policy"] = rtm::PolicyKindName(res.policy);
  d["train_frames"] = res.train_frames;
  d["frames"] = res.frames;
  d["has_power"] = res.has_power;
  d["mean_power_w"] = res.mean_power_w;
  d["mean_energy_j"] = res.mean_energy_j;
  d["tracking_error_percent"] = res.tracking_error_percent;
  d["tracking_error_excl_overshoot_percent"] = res.tracking_error_excl_overshoot_percent;
  d["deadline_miss_percent"] = res.deadline_miss_percent;
  d["latency_p50_ms"] = res.latency_p50_ms;
  d["latency_p95_ms"] = res.latency_p95_ms;
  d["latency_p99_ms"] = res.latency_p99_ms;
  d["manager"] = ManagerStatsDict(res.manager);
  py::list trace;
  for (const rtm::SlotRecord& s : res.trace) trace.append(SlotDict(s));
  d["trace"] = trace;
  return d;
}

std::unique_ptr<rtm::SimulatedPlatform> MakeSimulated(rtm::PlatformModel model,
                                                      std::optional<uint64_t> seed) {
  return ValueOrThrow(rtm::SimulatedPlatform::Create(std::move(model), seed));
}

}  // namespace

py::dict SlotDict(const rtm::SlotRecord& r) {
  py::dict d;
  d["slot"] = r.slot;
  d["time_s"] = r.time_s;
  d["target_fps"] = r.target_fps;
  d["slot_ms"] = r.slot_ms;
  d["latency_ms"] = r.latency_ms;
  d["wait_ms"] = r.wait_ms;
  d["late"] = r.late;
  d["cores"] = r.knobs.cores;
  d["freq_khz"] = r.knobs.freq_khz;
  d["power_w"] = OrNone(r.power_w);
  d["energy_j"] = OrNone(r.energy_j);
  d["training"] = r.training;
  return d;
}

rtm::ManagerOptions ManagerOptionsFrom(const py::dict& kw) {
  rtm::ManagerOptions o;
  for (const auto& [key_obj, value] : kw) {
    const std::string key = py::str(key_obj);
    if (key == "core_train_points") o.core_train_points = value.cast<int>();
    else if (key == "freq_train_points") o.freq_train_points = value.cast<int>();
    else if (key == "use_gradient") o.use_gradient = value.cast<bool>();
    else if (key == "relearn_error") o.relearn_error = value.cast<double>();
    else if (key == "relearn_frames") o.relearn_frames = value.cast<int>();
    else if (key == "hysteresis") o.hysteresis = value.cast<double>();
    else if (key == "refine_online") o.refine_online = value.cast<bool>();
    else if (key == "local_correction") o.local_correction = value.cast<bool>();
    else if (key == "fps_tolerance_z") o.fps_tolerance_z = value.cast<double>();
    else if (key == "probes_per_target") o.probes_per_target = value.cast<int>();
    else if (key == "settle_frames") o.settle_frames = value.cast<int>();
    else if (key == "probe_frames") o.probe_frames = value.cast<int>();
    else if (key == "window_frames") o.window_frames = value.cast<int>();
    else if (key == "deadline_quantile") o.deadline_quantile = value.cast<double>();
    else {
      throw py::value_error(
          "unknown manager option \"" + key.substr(0, 64) +
          "\" (known: core_train_points, freq_train_points, use_gradient, relearn_error, "
          "relearn_frames, hysteresis, refine_online, local_correction, fps_tolerance_z, "
          "probes_per_target, settle_frames, probe_frames, window_frames, deadline_quantile)");
    }
  }
  ThrowIfError(rtm::CheckManagerOptions(o));
  return o;
}

void RegisterRuntime(py::module_& m) {
  py::class_<Knobs>(m, "Knobs", "One operating point: active cores and CPU frequency (kHz; 0 = no knob).")
      .def(py::init([](int cores, int freq_khz) { return Knobs{cores, freq_khz}; }),
           py::arg("cores") = 1, py::arg("freq_khz") = 0)
      .def_readwrite("cores", &Knobs::cores)
      .def_readwrite("freq_khz", &Knobs::freq_khz)
      .def(py::self == py::self)
      .def("__repr__", [](const Knobs& k) {
        return "parvis.Knobs(cores=" + std::to_string(k.cores) +
               ", freq_khz=" + std::to_string(k.freq_khz) + ")";
      });
  py::class_<KnobSpace>(m, "KnobSpace",
                        "What the manager may choose: 1..max_cores cores and the frequency levels "
                        "(kHz, ascending; empty: no frequency knob), with their voltages if known, "
                        "and the cores' relative throughput in the order they are added where "
                        "they differ (core_capacity; empty: alike).")
      .def(py::init([](int max_cores, std::vector<int> freq_khz, std::vector<double> volt,
                       std::vector<double> core_capacity) {
             return KnobSpace{max_cores, std::move(freq_khz), std::move(volt),
                              std::move(core_capacity)};
           }),
           py::arg("max_cores"), py::arg("freq_khz") = std::vector<int>{},
           py::arg("volt") = std::vector<double>{},
           py::arg("core_capacity") = std::vector<double>{})
      .def_readwrite("max_cores", &KnobSpace::max_cores)
      .def_readwrite("freq_khz", &KnobSpace::freq_khz)
      .def_readwrite("volt", &KnobSpace::volt)
      .def_readwrite("core_capacity", &KnobSpace::core_capacity);

  py::class_<rtm::Manager>(m, "Manager", R"doc(
The run-time manager (runtime/manager.h) for a loop the Python program runs itself:

    rtm = parvis.Manager(parvis.KnobSpace(max_cores=4), core_train_points=4)
    rtm.set_constraint(target_fps=10)
    while True:
        k = rtm.next_knobs()            # apply k.cores (and k.freq_khz) before the frame
        latency_ms = run_my_frame(k)
        rtm.observe(k, latency_ms)      # energy_j / power_w where a sensor exists

Options are ManagerOptions' fields as keywords (ValueError when out of range). It first runs a
training plan, fits latency (and, given power, power) models, then picks the cheapest point
meeting the target, re-learning when the workload changes. Not thread-safe: one owner.)doc")
      .def(py::init([](const KnobSpace& space, const py::kwargs& options) {
             return std::make_unique<rtm::Manager>(space, ManagerOptionsFrom(options));
           }),
           py::arg("space"))
      .def(
          "set_constraint",
          [](rtm::Manager& mgr, double target_fps, std::optional<double> power_cap_w) {
            ThrowIfError(mgr.SetConstraint({target_fps, power_cap_w}));
          },
          py::arg("target_fps"), py::arg("power_cap_w") = py::none())
      .def("next_knobs", &rtm::Manager::NextKnobs, "Knobs for the next frame.")
      .def(
          "observe",
          [](rtm::Manager& mgr, const Knobs& ran, double latency_ms, std::optional<double> energy_j,
             std::optional<double> power_w) {
            ThrowIfError(mgr.Observe(ran, {latency_ms, energy_j, power_w}));
          },
          py::arg("knobs"), py::arg("latency_ms"), py::arg("energy_j") = py::none(),
          py::arg("power_w") = py::none(),
          "What the frame run with `knobs` measured (ValueError for a latency that is not finite "
          "and > 0).")
      .def_property_readonly("training", &rtm::Manager::training)
      .def_property_readonly("choice",
                             [](const rtm::Manager& mgr) -> py::object {
                               if (!mgr.choice()) return py::none();
                               const rtm::Choice& c = *mgr.choice();
                               py::dict d;
                               d["knobs"] = c.knobs;
                               d["fps"] = c.fps;
                               d["power_w"] = OrNone(c.power_w);
                               d["feasible"] = c.feasible;
                               return d;
                             })
      .def_property_readonly("stats", [](const rtm::Manager& mgr) {
        return ManagerStatsDict(mgr.stats());
      });

  py::class_<rtm::SimulatedPlatform>(m, "SimulatedPlatform", R"doc(
A simulated many-core machine running the disparity workload (runtime/simulator.h,
docs/simulator.md): noisy latency and power per frame on a simulated clock.
SimulatedPlatform.builtin("xeon-phi") or SimulatedPlatform.load("platform.json"); seed overrides
the file's noise seed.)doc")
      .def_static(
          "builtin",
          [](const std::string& name, std::optional<uint64_t> seed) {
            return MakeSimulated(ValueOrThrow(rtm::BuiltinPlatform(name)), seed);
          },
          py::arg("name") = "xeon-phi", py::arg("seed") = py::none())
      .def_static(
          "load",
          [](const std::string& path, std::optional<uint64_t> seed) {
            return MakeSimulated(ValueOrThrow(rtm::LoadPlatformModel(path)), seed);
          },
          py::arg("path"), py::arg("seed") = py::none(),
          "Reads a platform JSON file: OSError for a missing file, ValueError for a bad one.")
      .def("space", &rtm::SimulatedPlatform::Space)
      .def(
          "run_frame",
          [](rtm::SimulatedPlatform& p, const Knobs& k) {
            return MeasurementDict(ValueOrThrow(p.RunFrame(k)));
          },
          py::arg("knobs"), "Runs one noisy frame: {latency_ms, energy_j, power_w}.")
      .def(
          "true_point",
          [](const rtm::SimulatedPlatform& p, const Knobs& k) {
            const rtm::OperatingPoint t = ValueOrThrow(p.TruePointNow(k));
            py::dict d;
            d["fps"] = t.fps;
            d["power_w"] = t.power_w;
            d["latency_ms"] = t.latency_ms;
            return d;
          },
          py::arg("knobs"),
          "The noise-free ground truth at `knobs` in the current state (the platform file's "
          "events up to now_s applied).")
      .def_property_readonly("now_s", &rtm::SimulatedPlatform::NowS)
      .def_property_readonly("frames", &rtm::SimulatedPlatform::frames)
      .def_property_readonly("name", [](const rtm::SimulatedPlatform& p) { return p.model().name; });
  m.def("builtin_platforms", &rtm::BuiltinPlatformNames, "Names of the built-in platforms.");

  py::class_<rtm::Scenario>(m, "Scenario",
                            "Targets over time: schedule [(time_s, target_fps), ...] starting at "
                            "time 0, run for duration_s seconds.")
      .def(py::init(&MakeScenario), py::arg("schedule"), py::arg("duration_s"))
      .def_property_readonly("schedule",
                             [](const rtm::Scenario& s) {
                               std::vector<std::pair<double, double>> out;
                               for (const auto& p : s.schedule) out.emplace_back(p.time_s, p.target_fps);
                               return out;
                             })
      .def_readonly("duration_s", &rtm::Scenario::duration_s);
  m.def("paper_fig9_scenario", &rtm::PaperFig9Scenario, py::arg("seed"),
        py::arg("min_fps") = 0.1, py::arg("max_fps") = 0.9, py::arg("total_s") = 300.0,
        "The reference paper's Figure 9 kind of scenario: targets held 20-40 s, drawn from seed.");
  m.def("run_scenario", &RunScenarioPy, R"doc(
Runs `scenario` on `workload` under a policy ("rtm", "dvfs-only", "dvfs-ideal", "performance",
"powersave", "fixed", "oracle") on simulated time (RunScenario, runtime/scenario.h). workload: a
SimulatedPlatform, or a Python object with space() -> KnobSpace and run_frame(knobs) ->
latency_ms or {"latency_ms", "energy_j", "power_w"} (and optionally idle(seconds) -> joules);
its exceptions stop the run and propagate. "oracle" and "dvfs-ideal" need a SimulatedPlatform.
`manager`: the manager's options by name (deadline_quantile=0.95 for the deadline mode). Returns a dict of the figures and the per-frame trace.)doc",
        py::arg("workload"), py::arg("scenario"), py::kw_only(), py::arg("policy") = "rtm",
        py::arg("headroom_percent") = 0.0, py::arg("power_cap_w") = py::none(),
        py::arg("fixed") = py::none(), py::arg("manager") = py::dict());
}

}  // namespace parvis::py_bindings
