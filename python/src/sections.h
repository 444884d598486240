// The parts of the module, one file each, registered by module.cc in this order.
#pragma once

#include <pybind11/pybind11.h>

#include "parvis/geometry/homography.h"
#include "parvis/runtime/manager.h"
#include "parvis/runtime/pacer.h"

namespace parvis::py_bindings {

void RegisterExecutor(pybind11::module_& m);  // py_executor.cc: Executor, simd_target
void RegisterIo(pybind11::module_& m);        // io.cc: read_image, write_png, write_pfm, ...
void RegisterStereo(pybind11::module_& m);    // stereo.cc: stereo_cvf, stereo_ssd
void RegisterFeatures(pybind11::module_& m);  // features.cc: harris, homography, register_images
void RegisterDetect(pybind11::module_& m);    // detect.cc: hog_detect, HogModel
void RegisterRuntime(pybind11::module_& m);   // runtime.cc: Manager, simulator, scenarios
void RegisterLoop(pybind11::module_& m);      // loop.cc: the managed loop and its kernels

// ManagerOptions from keyword arguments named as its fields (runtime.cc): ValueError for an
// unknown name or a value CheckManagerOptions refuses. Manager(), run_scenario and Loop use it.
rtm::ManagerOptions ManagerOptionsFrom(const pybind11::dict& options);

// H of a found estimate as a 3x3 float64 array, else None (features.cc).
pybind11::object HomographyOrNone(const HomographyEstimate& estimate);

// One paced frame as a dict (runtime.cc): the keys of `parvis run --trace`'s columns.
pybind11::dict SlotDict(const rtm::SlotRecord& record);

}  // namespace parvis::py_bindings
