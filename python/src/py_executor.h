// parvis.Executor: a worker pool plus the kernels' workspaces, so calls from Python reuse their
// buffers frame after frame as C++ callers do, and a lock, so two Python threads that share one
// executor take turns instead of breaking its one-owner rule (executor.h). Two threads with
// two executors run at once: every kernel call releases the GIL.
//
//   ex = parvis.Executor(threads=2)
//   d = parvis.stereo_cvf(left, right, executor=ex)      # executor=None: the module's default
#pragma once

#include <memory>
#include <mutex>

#include <pybind11/pybind11.h>

#include "parvis/core/executor.h"
#include "parvis/detect/hog.h"
#include "parvis/features/harris.h"
#include "parvis/geometry/homography.h"
#include "parvis/geometry/registration.h"
#include "parvis/stereo/cvf.h"
#include "parvis/stereo/ssd.h"

namespace parvis::py_bindings {

struct PyExecutor {
  std::unique_ptr<Executor> executor;
  std::mutex mutex;  // held (with the GIL released) for the duration of every kernel call
  CvfWorkspace cvf;
  SsdWorkspace ssd;
  HarrisWorkspace harris;
  HomographyWorkspace homography;
  RegistrationWorkspace registration;
  HogWorkspace hog;
};

// `threads` as ExecutorOptions::num_workers (0 = every CPU; ValueError when negative).
std::shared_ptr<PyExecutor> MakeExecutor(int threads);
// The executor a call with executor=None uses: one per process, all CPUs, made on first use.
std::shared_ptr<PyExecutor> DefaultExecutor();

// Runs f(executor) with the GIL released and the executor's lock held; `ex` null = the
// default executor. Call with the GIL held; f must not touch Python objects.
template <typename F>
Status RunLocked(PyExecutor* ex, F&& f) {
  std::shared_ptr<PyExecutor> keep;
  if (ex == nullptr) {
    keep = DefaultExecutor();
    ex = keep.get();
  }
  pybind11::gil_scoped_release release;
  std::lock_guard lock(ex->mutex);
  return f(*ex);
}

}  // namespace parvis::py_bindings
