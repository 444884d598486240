// The format dispatch of include/parvis/io/image_io.h: ReadImage/DecodeImage pick a decoder
// (codecs.h) by the first bytes; the typed readers (ReadGrey8, ReadGrey16, ReadRgb8, ReadPfm)
// convert or refuse what it returns; AnyImage's accessors.
#include "parvis/io/image_io.h"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>

#include "io/codecs.h"
#include "parvis/core/file_read.h"

namespace parvis {
namespace {

using internal::AllGrey;
using internal::DecodeJpeg;
using internal::DecodePfm;
using internal::DecodePng;
using internal::DecodePnm;
using internal::kBitsOf;
using internal::kChannelsOf;

const char* FormatName(ImageFileFormat f) {
  switch (f) {
    case ImageFileFormat::kPng:
      return "PNG";
    case ImageFileFormat::kJpeg:
      return "JPEG";
    case ImageFileFormat::kPnm:
      return "PNM";
    case ImageFileFormat::kPfm:
      return "PFM";
  }
  return "unknown";
}

std::string DescribeSamples(const AnyImage& any) {
  if (any.bit_depth() == 32) return "float samples (PFM)";
  return std::to_string(any.bit_depth()) + "-bit samples";
}

Status WrongChannels(const std::string& path, int expected, const AnyImage& any,
                     const std::string& hint) {
  return InvalidArgumentError(
      path + ": expected " + std::to_string(expected) + (expected == 1 ? " channel" : " channels") +
      ", the " + FormatName(any.format) + " file has " + std::to_string(any.channels()) + hint);
}

Status WrongDepth(const std::string& path, const std::string& expected, const AnyImage& any,
                  const std::string& hint) {
  return InvalidArgumentError(path + ": expected " + expected + ", the " + FormatName(any.format) +
                              " file has " + DescribeSamples(any) + hint);
}

template <typename C>
std::string FirstColourPixel(const ImageView<const Rgb<C>>& v) {
  for (int y = 0; y < v.height(); ++y) {
    for (int x = 0; x < v.width(); ++x) {
      const Rgb<C> p = v(x, y);
      if (p.r != p.g || p.r != p.b) {
        return " (pixel x=" + std::to_string(x) + " y=" + std::to_string(y) + " is (" +
               std::to_string(p.r) + "," + std::to_string(p.g) + "," + std::to_string(p.b) + "))";
      }
    }
  }
  return "";
}

template <typename D, typename S>
Image<D> Convert(const ImageView<const S>& v) {
  Image<D> out = std::move(Image<D>::Create(v.width(), v.height()).value());
  for (int y = 0; y < v.height(); ++y) {
    const S* s = v.Row(y);
    D* d = out.Row(y);
    for (int x = 0; x < v.width(); ++x) {
      if constexpr (std::is_same_v<D, Rgb8>) {
        d[x] = Rgb8{s[x], s[x], s[x]};
      } else if constexpr (std::is_same_v<S, Rgb8> || std::is_same_v<S, Rgb16>) {
        d[x] = static_cast<D>(s[x].r);
      } else {
        d[x] = static_cast<D>(s[x]);
      }
    }
  }
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Public API

namespace {
template <typename I>
using PixelOf = typename std::decay_t<I>::Pixel;
}  // namespace

int AnyImage::channels() const {
  return std::visit([](const auto& img) { return kChannelsOf<PixelOf<decltype(img)>>; }, image);
}

int AnyImage::bit_depth() const {
  return std::visit([](const auto& img) { return kBitsOf<PixelOf<decltype(img)>>; }, image);
}

int AnyImage::width() const {
  return std::visit([](const auto& img) { return img.width(); }, image);
}

int AnyImage::height() const {
  return std::visit([](const auto& img) { return img.height(); }, image);
}

Result<AnyImage> ReadImage(const std::string& path) {
  auto bytes = ReadFileBounded(path, kMaxImageFileBytes, "image file");
  if (!bytes.ok()) return bytes.status();
  return DecodeImage(*bytes, path);
}

Result<AnyImage> DecodeImage(std::string_view bytes, const std::string& name) {
  const std::string& path = name;
  if (bytes.empty()) return DataLossError(path + ": empty file");
  static constexpr unsigned char kPngSig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t n = bytes.size();
  if (std::memcmp(b, kPngSig, n < 8 ? n : 8) == 0) {
    if (n < 8) {
      return DataLossError(path + ": truncated PNG data (" + std::to_string(n) +
                           " bytes, shorter than the signature)");
    }
    return DecodePng(path, bytes);
  }
  if (b[0] == 0xff && (n == 1 || b[1] == 0xd8)) {
    if (n < 3) {
      return DataLossError(path + ": truncated JPEG data (" + std::to_string(n) + " bytes)");
    }
    return DecodeJpeg(path, bytes);
  }
  if (n >= 2 && b[0] == 'P') {
    if (b[1] == '5' || b[1] == '6') return DecodePnm(path, bytes);
    if (b[1] == 'f' || b[1] == 'F') return DecodePfm(path, bytes);
    if (b[1] >= '1' && b[1] <= '7') {
      return DataLossError(path + ": unsupported PNM type P" + std::string(1, b[1]) +
                           "; only binary P5 (grey) and P6 (RGB) are read");
    }
  }
  std::string head;
  for (size_t i = 0; i < n && i < 4; ++i) {
    char buf[4];
    std::snprintf(buf, sizeof buf, "%02x", b[i]);
    if (i > 0) head += ' ';
    head += buf;
  }
  return DataLossError(path + ": unknown image format (first bytes " + head +
                       "); supported: PNG, JPEG, PGM/PPM (P5/P6), PFM (Pf/PF)");
}

Result<Image<uint8_t>> ReadGrey8(const std::string& path) {
  auto any = ReadImage(path);
  if (!any.ok()) return any.status();
  auto& v = any->image;
  if (auto* g = std::get_if<Image<uint8_t>>(&v)) return std::move(*g);
  if (auto* c = std::get_if<Image<Rgb8>>(&v)) {
    if (AllGrey(c->cview())) return Convert<uint8_t>(c->cview());
    return WrongChannels(path, 1, *any,
                         FirstColourPixel(c->cview()) + "; use ReadRgb8 + RgbToGrey to convert");
  }
  return WrongDepth(path, "8-bit samples", *any,
                    any->bit_depth() == 16 ? "; use ReadGrey16" : "; use ReadPfm");
}

Result<Image<uint16_t>> ReadGrey16(const std::string& path) {
  auto any = ReadImage(path);
  if (!any.ok()) return any.status();
  auto& v = any->image;
  if (auto* g = std::get_if<Image<uint16_t>>(&v)) return std::move(*g);
  if (auto* g = std::get_if<Image<uint8_t>>(&v)) return Convert<uint16_t>(g->cview());
  if (auto* c = std::get_if<Image<Rgb8>>(&v)) {
    if (AllGrey(c->cview())) return Convert<uint16_t>(c->cview());
    return WrongChannels(path, 1, *any, FirstColourPixel(c->cview()));
  }
  if (auto* c = std::get_if<Image<Rgb16>>(&v)) {
    if (AllGrey(c->cview())) return Convert<uint16_t>(c->cview());
    return WrongChannels(path, 1, *any, FirstColourPixel(c->cview()));
  }
  return WrongDepth(path, "8- or 16-bit samples", *any, "; use ReadPfm");
}

Result<Image<Rgb8>> ReadRgb8(const std::string& path) {
  auto any = ReadImage(path);
  if (!any.ok()) return any.status();
  auto& v = any->image;
  if (auto* c = std::get_if<Image<Rgb8>>(&v)) return std::move(*c);
  if (auto* g = std::get_if<Image<uint8_t>>(&v)) return Convert<Rgb8>(g->cview());
  return WrongDepth(path, "8-bit samples", *any,
                    any->bit_depth() == 16 ? "; ReadRgb8 does not narrow 16-bit files (ReadImage "
                                             "returns them as they are)"
                                           : "; use ReadImage");
}

Result<Image<float>> ReadPfm(const std::string& path) {
  auto any = ReadImage(path);
  if (!any.ok()) return any.status();
  if (any->format != ImageFileFormat::kPfm) {
    return InvalidArgumentError(path + ": expected a PFM file, found " + FormatName(any->format));
  }
  if (auto* f = std::get_if<Image<float>>(&any->image)) return std::move(*f);
  return WrongChannels(path, 1, *any, " ('PF'); ReadPfm reads 1-channel 'Pf' files");
}

}  // namespace parvis
