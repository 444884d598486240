// The image decoder targets (fuzz_png, fuzz_jpeg, fuzz_pnm): DecodeImage on bytes whose first
// bytes are forced to one format's magic, so each target stays in its decoder, then the contract
// of include/parvis/io/image_io.h.
#pragma once

#include <unistd.h>

#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>

#include "fuzz_util.h"
#include "parvis/core/image.h"
#include "parvis/io/image_io.h"

namespace parvis::fuzz {

inline const char* FormatName(ImageFileFormat f) {
  switch (f) {
    case ImageFileFormat::kPng: return "PNG";
    case ImageFileFormat::kJpeg: return "JPEG";
    case ImageFileFormat::kPnm: return "PNM";
    case ImageFileFormat::kPfm: return "PFM";
  }
  return "?";
}

// Reads every pixel (ASan then checks that each row lies in a live allocation) and returns a
// checksum so the reads are not optimised away. Images over 4 Mpixel are only sampled.
template <typename T>
uint64_t TouchPixels(const Image<T>& img) {
  uint64_t sum = 0;
  const int64_t pixels = int64_t{img.width()} * img.height();
  const int step_y = pixels > (int64_t{1} << 22) ? 97 : 1;
  for (int y = 0; y < img.height(); y += step_y) {
    const unsigned char* row = reinterpret_cast<const unsigned char*>(img.Row(y));
    for (size_t i = 0; i < sizeof(T) * static_cast<size_t>(img.width()); ++i) sum += row[i];
  }
  const unsigned char* last = reinterpret_cast<const unsigned char*>(img.Row(img.height() - 1));
  return sum + last[sizeof(T) * static_cast<size_t>(img.width()) - 1];
}

// Writes `img` with the library's own writer for `format` and decodes it again: the same pixel
// type, size and bytes must come back (PNG/PNM/PFM are lossless; there is no JPEG writer).
template <typename T>
void CheckRoundTrip(const Image<T>& img, ImageFileFormat format) {
  static const std::string path = [] {
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir && *dir ? dir : "/tmp") + "/parvis_fuzz_roundtrip_" +
           std::to_string(getpid());
  }();
  Status st;
  if (format == ImageFileFormat::kPng) {
    if constexpr (std::is_same_v<T, float> || std::is_same_v<T, RgbF>) return;
    else st = WritePng(path, img.cview());
  } else if (format == ImageFileFormat::kPnm) {
    if constexpr (std::is_same_v<T, float> || std::is_same_v<T, RgbF>) return;
    else st = WritePnm(path, img.cview());
  } else if (format == ImageFileFormat::kPfm) {
    if constexpr (std::is_same_v<T, float> || std::is_same_v<T, RgbF>) st = WritePfm(path, img.cview());
    else return;
  } else {
    return;
  }
  FUZZ_CHECK(st.ok(), "writing a decoded image failed: " + st.message());
  auto again = ReadImage(path);
  std::remove(path.c_str());
  FUZZ_CHECK(again.ok(), "re-reading a written image failed: " + again.status().message());
  FUZZ_CHECK(again->format == format, "written and re-read format differ");
  const Image<T>* back = std::get_if<Image<T>>(&again->image);
  FUZZ_CHECK(back != nullptr, "re-read image has another pixel type");
  FUZZ_CHECK(back->width() == img.width() && back->height() == img.height(),
             "re-read image has another size");
  for (int y = 0; y < img.height(); ++y) {
    FUZZ_CHECK(std::memcmp(back->Row(y), img.Row(y), sizeof(T) * img.width()) == 0,
               "re-read pixels differ in row " + std::to_string(y));
  }
}

// `bytes` with its first bytes already set to the magic of `expected`. max_alloc_per_byte > 0:
// no single allocation during the decode may exceed 16 MiB + max_alloc_per_byte * bytes.size(),
// i.e. memory must be backed by data (0: no such bound, for JPEG, where progressive end-of-band
// runs let a few bytes stand for any number of blocks).
inline void DecodeAndCheck(std::string_view bytes, ImageFileFormat expected,
                           ImageFileFormat expected_alt, uint64_t max_alloc_per_byte) {
  static const std::string kName = "fuzz-input.img";
  Result<AnyImage> r = [&] {
    LargestAllocation largest;
    Result<AnyImage> decoded = DecodeImage(bytes, kName);
    const uint64_t bound = (uint64_t{16} << 20) + max_alloc_per_byte * bytes.size();
    FUZZ_CHECK(max_alloc_per_byte == 0 || largest.bytes() <= bound,
               "decoding " + std::to_string(bytes.size()) + " bytes allocated " +
                   std::to_string(largest.bytes()) + " bytes at once (bound " +
                   std::to_string(bound) + ")");
    return decoded;
  }();
  if (!r.ok()) {
    CheckError(r.status(), kName);
    FUZZ_CHECK(r.status().message().rfind(kName, 0) == 0,
               "error message does not start with the name: " + r.status().message());
    return;
  }
  const AnyImage& any = *r;
  FUZZ_CHECK(any.format == expected || any.format == expected_alt,
             std::string("decoded as ") + FormatName(any.format) + ", not as " +
                 FormatName(expected));
  const int64_t w = any.width(), h = any.height();
  FUZZ_CHECK(w >= 1 && h >= 1 && w * h <= kMaxImagePixels,
             "decoded size " + std::to_string(w) + "x" + std::to_string(h) + " out of limits");
  FUZZ_CHECK(any.channels() == 1 || any.channels() == 3,
             "channels " + std::to_string(any.channels()));
  const int depth = any.bit_depth();
  switch (any.format) {
    case ImageFileFormat::kJpeg:
      FUZZ_CHECK(depth == 8, "JPEG bit depth " + std::to_string(depth));
      break;
    case ImageFileFormat::kPng:
    case ImageFileFormat::kPnm:
      FUZZ_CHECK(depth == 8 || depth == 16, "bit depth " + std::to_string(depth));
      break;
    case ImageFileFormat::kPfm:
      FUZZ_CHECK(depth == 32, "PFM bit depth " + std::to_string(depth));
      break;
  }
  std::visit(
      [&](const auto& img) {
        FUZZ_CHECK(img.width() == w && img.height() == h && !img.empty(),
                   "AnyImage accessors disagree with the image");
        FUZZ_CHECK(img.stride_bytes() >= static_cast<ptrdiff_t>(sizeof(img(0, 0)) * w),
                   "stride smaller than a row");
        volatile uint64_t sum = TouchPixels(img);
        (void)sum;
        if (w * h <= 4096) CheckRoundTrip(img, any.format);
      },
      any.image);
}

}  // namespace parvis::fuzz
