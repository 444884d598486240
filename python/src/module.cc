// The parvis Python module (docs/python.md): bindings only, every capability is the C++
// library's. The extension is parvis._parvis; the package parvis re-exports it.
#include <pybind11/pybind11.h>

#include "sections.h"

PYBIND11_MODULE(_parvis, m) {
  m.doc() = "parvis: fast parallel vision kernels (stereo, corners, homography, HOG) and a "
            "run-time manager that meets a frame-rate target at minimum power.";
  m.attr("__version__") = PARVIS_VERSION;
  parvis::py_bindings::RegisterExecutor(m);
  parvis::py_bindings::RegisterIo(m);
  parvis::py_bindings::RegisterStereo(m);
  parvis::py_bindings::RegisterFeatures(m);
  parvis::py_bindings::RegisterDetect(m);
  parvis::py_bindings::RegisterRuntime(m);
  parvis::py_bindings::RegisterLoop(m);
}
