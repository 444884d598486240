// numpy arrays <-> parvis images, and parvis Status -> Python exceptions: the one place where
// the module decides what it accepts without a copy (docs/python.md, "Arrays").
//
//   InputImage<uint8_t> grey = GreyInput(obj, "image");        // zero-copy view or TypeError
//   py::array out = ToArray(std::move(image));                  // the array owns the Image
//   ThrowIfError(status);                                       // ValueError / OSError / RuntimeError
//
// Accepted without a copy: uint8 (float32 for float images) arrays of shape HxW (grey) or HxWx3
// (RGB) whose pixels are adjacent within a row (element stride = the item size, and 3 items
// for RGB) and whose row stride is positive; rows may be padded (a slice arr[y0:y1, x0:x1] of a
// bigger image is a view). Copied, and said so in the docstrings: BGR input (color="bgr": the
// channels are swapped into a new buffer) and the conversions a kernel needs (RGB to grey for
// SSD/Harris/registration, grey to RGB for CVF: the CLI's conversions). Refused with TypeError
// (a wrong type: None, a list, a wrong dtype) or ValueError (a wrong shape or layout), with a
// message naming the argument, the rule and what was given.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <optional>
#include <string>

#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis::py_bindings {

namespace py = pybind11;

// Raises the Python exception for a failed status: InvalidArgument -> ValueError; NotFound,
// DataLoss, IoError, PermissionDenied -> OSError (I/O: a file missing, corrupt or refused);
// everything else -> RuntimeError. The message is the status's, unchanged.
void ThrowIfError(const Status& status);
template <typename T>
T ValueOrThrow(Result<T> r) {
  if (!r.ok()) ThrowIfError(r.status());
  return std::move(r).value();
}

// "uint8", "float64", ... for messages.
std::string DtypeName(const py::dtype& dtype);

// A C++ optional as Python: its value, or None.
template <typename T>
py::object OrNone(const std::optional<T>& v) {
  return v ? py::cast(*v) : py::none();
}

enum class ColorOrder { kRgb, kBgr };
// "rgb" or "bgr"; ValueError naming `color` otherwise.
ColorOrder ParseColorOrder(const std::string& color);

// A view of the caller's pixels (or of `converted`, when a conversion was needed), valid while
// this object lives: it holds a reference to the array.
template <typename T>
struct InputImage {
  py::array array;                        // keeps the caller's buffer alive
  std::optional<Image<T>> converted;      // set when the input had to be converted
  ImageView<const T> view;
};

// Whether `obj` is a 2-D array (grey) or 3-D with 3 channels (colour); TypeError/ValueError
// naming `what` for anything else.
bool IsColourArray(const py::handle& obj, const char* what);

// uint8 HxW as is; uint8 HxWx3 converted to grey (RgbToGrey, after a BGR swap if asked).
InputImage<uint8_t> GreyInput(const py::handle& obj, const char* what,
                              ColorOrder order = ColorOrder::kRgb);
// uint8 HxWx3 as is (RGB) or swapped (BGR, a copy); uint8 HxW replicated (GreyToRgb, a copy).
InputImage<Rgb8> RgbInput(const py::handle& obj, const char* what,
                          ColorOrder order = ColorOrder::kRgb);
// uint8 HxWx3 only (no grey): for the kernels that take colour or grey natively (HOG), which
// call GreyInput for 2-D arrays.
InputImage<Rgb8> RgbOnlyInput(const py::handle& obj, const char* what, ColorOrder order);

// Any pixel type as stored (uint8, uint16, float32; HxW or HxWx3 as T says), without a copy:
// the image writers' input.
template <typename T>
InputImage<T> TypedInput(const py::handle& obj, const char* what);

// A caller's float32 HxW array to write a result into (numpy's `out=`): writeable, pixels
// adjacent in a row, exactly width x height; TypeError/ValueError naming `what` otherwise.
ImageView<float> FloatOutput(const py::handle& obj, int width, int height, const char* what);

// An array that owns `image` (moved into a capsule): shape HxW or HxWx3, the image's strides.
template <typename T>
py::array ToArray(Image<T> image);

}  // namespace parvis::py_bindings
