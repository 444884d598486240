#include "convert.h"

#include <Python.h>

#include <limits>
#include <type_traits>
#include <utility>

#include "parvis/core/convert.h"

namespace parvis::py_bindings {

void ThrowIfError(const Status& status) {
  if (status.ok()) return;
  PyObject* type = PyExc_RuntimeError;
  switch (status.code()) {
    case StatusCode::kInvalidArgument: type = PyExc_ValueError; break;
    case StatusCode::kNotFound:
    case StatusCode::kDataLoss:
    case StatusCode::kIoError:
    case StatusCode::kPermissionDenied: type = PyExc_OSError; break;
    default: break;
  }
  PyErr_SetString(type, status.message().c_str());
  throw py::error_already_set();
}

std::string DtypeName(const py::dtype& dtype) {
  return py::str(static_cast<const py::handle&>(dtype)).cast<std::string>();
}

ColorOrder ParseColorOrder(const std::string& color) {
  if (color == "rgb") return ColorOrder::kRgb;
  if (color == "bgr") return ColorOrder::kBgr;
  throw py::value_error("color must be \"rgb\" or \"bgr\", got \"" + color.substr(0, 64) + "\"");
}

namespace {

std::string TypeName(const py::handle& obj) {
  return py::str(py::type::handle_of(obj).attr("__name__")).cast<std::string>();
}

std::string ShapeText(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) {
    if (i) s += ", ";
    s += std::to_string(a.shape(i));
  }
  return s + (a.ndim() == 1 ? ",)" : ")");
}

const py::array& AsArray(const py::handle& obj, const char* what, const char* expected) {
  if (obj.is_none() || !py::isinstance<py::array>(obj)) {
    throw py::type_error(std::string(what) + ": expected a numpy array (" + expected + "), got " +
                         (obj.is_none() ? std::string("None") : TypeName(obj)));
  }
  return static_cast<const py::array&>(obj);
}

// dtype kind 'u' size 1 (uint8) or 'f' size 4 (float32), native byte order.
void CheckDtype(const py::array& a, const char* what, char kind, int itemsize, const char* name) {
  const py::dtype dt = a.dtype();
  if (dt.kind() != kind || dt.itemsize() != itemsize || !dt.attr("isnative").cast<bool>()) {
    throw py::type_error(std::string(what) + ": dtype must be " + name + ", got " +
                         DtypeName(dt) +
                         " (convert with arr.astype(np." + name + "))");
  }
}

// The view of a checked array: pixels adjacent within a row, rows at a positive stride.
template <typename T>
ImageView<const T> ViewOf(const py::array& a, const char* what) {
  const py::ssize_t h = a.shape(0), w = a.shape(1);
  if (h > std::numeric_limits<int>::max() || w > std::numeric_limits<int>::max()) {
    throw py::value_error(std::string(what) + ": shape " + ShapeText(a) + " is too large");
  }
  ThrowIfError(CheckImageSize(w, h, what));
  const py::ssize_t pixel = static_cast<py::ssize_t>(sizeof(T));
  const int channels = PixelTraits<T>::kChannels;
  bool adjacent = a.strides(1) == pixel || w == 1;
  if (channels == 3) adjacent = adjacent && a.strides(2) == pixel / 3;
  py::ssize_t row = a.strides(0);
  if (h == 1) row = std::max<py::ssize_t>(row, w * pixel);  // numpy's stride of a length-1 axis is free
  if (!adjacent || row < w * pixel) {
    throw py::value_error(
        std::string(what) + ": the pixels of a row must be adjacent and rows at a positive stride "
        "of at least a row (strides " + std::to_string(a.strides(0)) + ", " +
        std::to_string(a.strides(1)) + (channels == 3 ? ", " + std::to_string(a.strides(2)) : "") +
        " bytes for shape " + ShapeText(a) + "); pass np.ascontiguousarray(...)");
  }
  if (!a.attr("flags").attr("aligned").cast<bool>()) {
    throw py::value_error(std::string(what) + ": the array is not aligned to its item size; "
                          "pass np.ascontiguousarray(...)");
  }
  return ImageView<const T>(static_cast<const T*>(a.data()), static_cast<int>(w),
                            static_cast<int>(h), row);
}

Image<Rgb8> SwapRb(ImageView<const Rgb8> bgr) {
  Image<Rgb8> out = ValueOrThrow(Image<Rgb8>::Create(bgr.width(), bgr.height()));
  for (int y = 0; y < bgr.height(); ++y) {
    const Rgb8* s = bgr.Row(y);
    Rgb8* d = out.Row(y);
    for (int x = 0; x < bgr.width(); ++x) d[x] = Rgb8{s[x].b, s[x].g, s[x].r};
  }
  return out;
}

constexpr const char* kImageKinds = "HxW grey or HxWx3 RGB, uint8";

}  // namespace

bool IsColourArray(const py::handle& obj, const char* what) {
  const py::array& a = AsArray(obj, what, kImageKinds);
  if (a.ndim() == 2) return false;
  if (a.ndim() == 3 && a.shape(2) == 3) return true;
  throw py::value_error(std::string(what) + ": shape must be (H, W) or (H, W, 3), got " +
                        ShapeText(a));
}

InputImage<Rgb8> RgbOnlyInput(const py::handle& obj, const char* what, ColorOrder order) {
  const py::array& a = AsArray(obj, what, "HxWx3 RGB, uint8");
  if (a.ndim() != 3 || a.shape(2) != 3) {
    throw py::value_error(std::string(what) + ": shape must be (H, W, 3), got " + ShapeText(a));
  }
  CheckDtype(a, what, 'u', 1, "uint8");
  InputImage<Rgb8> in{a, std::nullopt, ViewOf<Rgb8>(a, what)};
  if (order == ColorOrder::kBgr) {
    in.converted = SwapRb(in.view);
    in.view = in.converted->cview();
  }
  return in;
}

InputImage<Rgb8> RgbInput(const py::handle& obj, const char* what, ColorOrder order) {
  if (IsColourArray(obj, what)) return RgbOnlyInput(obj, what, order);
  const py::array& a = static_cast<const py::array&>(obj);
  CheckDtype(a, what, 'u', 1, "uint8");
  const ImageView<const uint8_t> grey = ViewOf<uint8_t>(a, what);
  InputImage<Rgb8> in{a, ValueOrThrow(Image<Rgb8>::Create(grey.width(), grey.height())), {}};
  ThrowIfError(GreyToRgb(grey, in.converted->view()));
  in.view = in.converted->cview();
  return in;
}

InputImage<uint8_t> GreyInput(const py::handle& obj, const char* what, ColorOrder order) {
  if (!IsColourArray(obj, what)) {
    const py::array& a = static_cast<const py::array&>(obj);
    CheckDtype(a, what, 'u', 1, "uint8");
    return InputImage<uint8_t>{a, std::nullopt, ViewOf<uint8_t>(a, what)};
  }
  InputImage<Rgb8> rgb = RgbOnlyInput(obj, what, order);
  InputImage<uint8_t> in{rgb.array,
                         ValueOrThrow(Image<uint8_t>::Create(rgb.view.width(), rgb.view.height())),
                         {}};
  ThrowIfError(RgbToGrey(rgb.view, in.converted->view()));
  in.view = in.converted->cview();
  return in;
}


template <typename T>
InputImage<T> TypedInput(const py::handle& obj, const char* what) {
  using Channel = typename PixelTraits<T>::Channel;
  constexpr int kChannels = PixelTraits<T>::kChannels;
  const char* name = std::is_same_v<Channel, uint8_t>    ? "uint8"
                     : std::is_same_v<Channel, uint16_t> ? "uint16"
                                                         : "float32";
  const std::string expected = std::string(kChannels == 1 ? "HxW " : "HxWx3 ") + name;
  const py::array& a = AsArray(obj, what, expected.c_str());
  if (kChannels == 1 ? a.ndim() != 2 : (a.ndim() != 3 || a.shape(2) != 3)) {
    throw py::value_error(std::string(what) + ": shape must be " +
                          (kChannels == 1 ? "(H, W)" : "(H, W, 3)") + ", got " + ShapeText(a));
  }
  CheckDtype(a, what, std::is_same_v<Channel, float> ? 'f' : 'u', sizeof(Channel), name);
  return InputImage<T>{a, std::nullopt, ViewOf<T>(a, what)};
}

template InputImage<uint8_t> TypedInput(const py::handle&, const char*);
template InputImage<uint16_t> TypedInput(const py::handle&, const char*);
template InputImage<float> TypedInput(const py::handle&, const char*);
template InputImage<Rgb8> TypedInput(const py::handle&, const char*);
template InputImage<Rgb16> TypedInput(const py::handle&, const char*);
template InputImage<RgbF> TypedInput(const py::handle&, const char*);

ImageView<float> FloatOutput(const py::handle& obj, int width, int height, const char* what) {
  InputImage<float> in = TypedInput<float>(obj, what);
  if (in.view.width() != width || in.view.height() != height) {
    throw py::value_error(std::string(what) + ": shape must be (" + std::to_string(height) + ", " +
                          std::to_string(width) + "), the input's, got " + ShapeText(in.array));
  }
  if (!in.array.writeable()) throw py::value_error(std::string(what) + ": the array is read-only");
  return ImageView<float>(const_cast<float*>(in.view.data()), width, height,
                          in.view.stride_bytes());
}

template <typename T>
py::array ToArray(Image<T> image) {
  using Channel = typename PixelTraits<T>::Channel;
  constexpr int kChannels = PixelTraits<T>::kChannels;
  auto* owned = new Image<T>(std::move(image));
  py::capsule keep(owned, [](void* p) { delete static_cast<Image<T>*>(p); });
  const py::ssize_t h = owned->height(), w = owned->width(), stride = owned->stride_bytes();
  const void* data = owned->empty() ? nullptr : owned->cview().data();
  if constexpr (kChannels == 1) {
    return py::array_t<Channel>({h, w}, {stride, static_cast<py::ssize_t>(sizeof(T))},
                                static_cast<const Channel*>(data), keep);
  } else {
    return py::array_t<Channel>(
        {h, w, py::ssize_t{3}},
        {stride, static_cast<py::ssize_t>(sizeof(T)), static_cast<py::ssize_t>(sizeof(Channel))},
        static_cast<const Channel*>(data), keep);
  }
}

template py::array ToArray(Image<uint8_t>);
template py::array ToArray(Image<uint16_t>);
template py::array ToArray(Image<float>);
template py::array ToArray(Image<Rgb8>);
template py::array ToArray(Image<Rgb16>);
template py::array ToArray(Image<RgbF>);

}  // namespace parvis::py_bindings
