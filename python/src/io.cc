// parvis.read_image and the writers (io/image_io.h). Decoded images are returned without a copy
// (the array owns the decoded Image); arrays are written from where they lie.
#include <pybind11/pybind11.h>

#include <string>
#include <variant>

#include "convert.h"
#include "parvis/core/convert.h"
#include "parvis/io/image_io.h"
#include "sections.h"

namespace parvis::py_bindings {
namespace {

py::array ReadImagePy(const std::string& path, const std::string& mode) {
  // Decoding releases the GIL: another thread's kernel runs meanwhile.
  auto released = [](auto read) {
    py::gil_scoped_release release;
    return read();
  };
  if (mode == "any") {
    AnyImage img = ValueOrThrow(released([&] { return ReadImage(path); }));
    return std::visit([](auto& i) { return ToArray(std::move(i)); }, img.image);
  }
  if (mode == "grey") return ToArray(ValueOrThrow(released([&] { return ReadGrey8(path); })));
  if (mode == "rgb") return ToArray(ValueOrThrow(released([&] { return ReadRgb8(path); })));
  throw py::value_error("mode must be \"any\", \"grey\" or \"rgb\", got \"" + mode.substr(0, 64) +
                        "\"");
}

// Writes `obj` with the writer overload that takes its dtype and channel count (the allowed
// dtypes are template arguments: a writer has no overload for the others).
template <bool kU8, bool kU16, bool kF32, typename W>
void WriteAs(const py::handle& obj, const char* what, W&& write) {
  const bool colour = IsColourArray(obj, what);
  const py::array& a = static_cast<const py::array&>(obj);
  const char kind = a.dtype().kind();
  const auto size = a.dtype().itemsize();
  if constexpr (kU8) {
    if (kind == 'u' && size == 1) {
      ThrowIfError(colour ? write(TypedInput<Rgb8>(obj, what).view)
                          : write(TypedInput<uint8_t>(obj, what).view));
      return;
    }
  }
  if constexpr (kU16) {
    if (kind == 'u' && size == 2) {
      ThrowIfError(colour ? write(TypedInput<Rgb16>(obj, what).view)
                          : write(TypedInput<uint16_t>(obj, what).view));
      return;
    }
  }
  if constexpr (kF32) {
    if (kind == 'f' && size == 4) {
      ThrowIfError(colour ? write(TypedInput<RgbF>(obj, what).view)
                          : write(TypedInput<float>(obj, what).view));
      return;
    }
  }
  throw py::type_error(std::string(what) + ": dtype must be " +
                       (kF32 ? "float32" : "uint8 or uint16") + ", got " + DtypeName(a.dtype()));
}

}  // namespace

void RegisterIo(py::module_& m) {
  m.def("read_image", &ReadImagePy, R"doc(
Decodes a PNG, JPEG, PGM/PPM or PFM file (the format from its first bytes, io/image_io.h).
mode="any": the type closest to the file (uint8/uint16/float32, HxW or HxWx3 RGB); "grey":
HxW uint8 (colour files only when every pixel is grey); "rgb": HxWx3 uint8 (grey replicated).
OSError naming the file for a missing, truncated or corrupt file.)doc",
        py::arg("path"), py::arg("mode") = "any");
  m.def(
      "rgb_to_grey",
      [](const py::handle& image, const std::string& color) {
        InputImage<uint8_t> g = GreyInput(image, "image", ParseColorOrder(color));
        if (g.converted) return ToArray(std::move(*g.converted));
        Image<uint8_t> copy = ValueOrThrow(Image<uint8_t>::Create(g.view.width(), g.view.height()));
        Image<uint8_t>::CopyPixels(g.view, copy.view());
        return ToArray(std::move(copy));
      },
      "Grey of an HxWx3 uint8 RGB (or BGR) image: (9798 R + 19235 G + 3735 B + 16384) >> 15 "
      "(BT.601, OpenCV's COLOR_RGB2GRAY bit for bit), the conversion every grey kernel applies "
      "to colour input (core/convert.h). A grey image is copied.",
      py::arg("image"), py::arg("color") = "rgb");
  m.def(
      "write_png",
      [](const std::string& path, const py::handle& image) {
        WriteAs<true, true, false>(image, "image", [&](auto v) { return WritePng(path, v); });
      },
      "Writes HxW or HxWx3 uint8/uint16 as PNG, atomically (a failed write leaves nothing).",
      py::arg("path"), py::arg("image"));
  m.def(
      "write_pnm",
      [](const std::string& path, const py::handle& image) {
        WriteAs<true, true, false>(image, "image", [&](auto v) { return WritePnm(path, v); });
      },
      "Writes HxW or HxWx3 uint8/uint16 as PGM/PPM (P5/P6), atomically.", py::arg("path"),
      py::arg("image"));
  m.def(
      "write_pfm",
      [](const std::string& path, const py::handle& image) {
        WriteAs<false, false, true>(image, "image", [&](auto v) { return WritePfm(path, v); });
      },
      "Writes HxW or HxWx3 float32 as little-endian PFM, atomically.", py::arg("path"),
      py::arg("image"));
}

}  // namespace parvis::py_bindings
