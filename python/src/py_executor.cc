#include "py_executor.h"

#include <pybind11/pybind11.h>

#include "convert.h"
#include "parvis/core/simd.h"
#include "sections.h"

namespace parvis::py_bindings {

std::shared_ptr<PyExecutor> MakeExecutor(int threads) {
  auto ex = std::make_shared<PyExecutor>();
  ex->executor = ValueOrThrow(Executor::Create({.num_workers = threads}));
  return ex;
}

std::shared_ptr<PyExecutor> DefaultExecutor() {
  // Made under the GIL (every caller holds it), so once.
  static std::shared_ptr<PyExecutor> ex = MakeExecutor(0);
  return ex;
}

void RegisterExecutor(py::module_& m) {
  py::class_<PyExecutor, std::shared_ptr<PyExecutor>>(m, "Executor", R"doc(
A persistent worker pool: `threads` workers (0 = one per CPU this process may use), the calling
thread being one of them. Kernels called with this executor reuse its buffers from call to call.
One call at a time runs on an executor (a second Python thread waits); two threads with two
executors run at once, the GIL released. Results are identical for any thread count.)doc")
      .def(py::init(&MakeExecutor), py::arg("threads") = 0)
      .def_property_readonly(
          "threads", [](const PyExecutor& e) { return e.executor->NumWorkers(); },
          "Total workers, the calling thread included.")
      .def_property(
          "active_workers", [](const PyExecutor& e) { return e.executor->ActiveWorkers(); },
          [](PyExecutor& e, int n) {
            ThrowIfError(RunLocked(&e, [n](PyExecutor& ex) {
              return ex.executor->SetActiveWorkers(n);
            }));
          },
          "Workers the next call uses, 1..threads (the run-time manager's core knob).")
      .def("__repr__", [](const PyExecutor& e) {
        return "parvis.Executor(threads=" + std::to_string(e.executor->NumWorkers()) + ")";
      });
  m.def("simd_target", &SimdTargetName,
        "Name of the SIMD instruction set the kernels dispatch to on this CPU (\"AVX2\", "
        "\"AVX3\", \"NEON\", ...).");
  m.def("available_cpus", &AvailableCpuCount,
        "CPUs this process may run on (its affinity mask), at least 1.");
}

}  // namespace parvis::py_bindings
