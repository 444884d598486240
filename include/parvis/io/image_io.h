// Reading and writing image files: PNG, JPEG (read only), PGM/PPM (P5/P6) and PFM. The io
// module (target parvis::io); the codecs (libpng, libjpeg) are private to it.
//
//   auto left = parvis::ReadRgb8("scene/left.png");           // Result<Image<Rgb8>>
//   if (!left.ok()) { /* left.status().message() names the file and the reason */ }
//   PARVIS_RETURN_IF_ERROR(parvis::WritePfm("disp.pfm", disparity.cview()));
//
// The format is taken from the file's first bytes, not from its name. Every error message starts
// with the path and says what is wrong ("a.png: truncated: ...", "b.pfm: not found").
//
// Reading:
//  - PNG: 1/2/4/8/16-bit grey, palette (expanded to RGB, or to grey when every entry used is a
//    grey R = G = B, as in the Middlebury masks), RGB; an alpha channel is dropped. Low-bit grey
//    is scaled to 8 bits as libpng does (1-bit 1 -> 255, 2-bit v -> v * 85, 4-bit v -> v * 17).
//  - JPEG: 8-bit grey or colour (YCbCr/RGB), baseline or progressive, Huffman-coded; CMYK and
//    arithmetic coding are refused.
//  - PNM: P5 (grey) and P6 (RGB) with maxval 1..65535; maxval > 255 means 16-bit big-endian
//    samples. Samples are returned as stored (not rescaled to the full range).
//  - PFM: "Pf" (grey) and "PF" (RGB), little-endian (negative scale) or big-endian (positive
//    scale); rows are stored bottom-to-top in the file and returned top-to-bottom. +inf marks an
//    invalid pixel and is kept as +inf.
//  Refused with InvalidArgument/DataLoss: zero width or height, more than kMaxImagePixels pixels
//  (checked before any allocation), truncated or corrupt data. A missing file is NotFound.
//  The declared size must also fit the data present, checked from the header before the
//  pixels are allocated (DataLoss "truncated ...", naming the declared size, the bytes needed
//  and the bytes present; reasoning in docs/core.md):
//   - PNG: the inflated rows (1 filter byte + packed samples per row, per Adam7 pass if
//     interlaced) <= 1032 x the IDAT bytes present: deflate expands at most 1032:1.
//   - JPEG: 8x8 blocks of all components <= 8 x the file size: each block costs at least one
//     1-bit Huffman code. At most 500 scans; libjpeg's memory is capped at what the declared
//     size needs.
//   - PNM/PFM: width x height x channels x sample bytes <= the bytes after the header.
//
// Writing: encoded in memory, then written with WriteFileAtomic (parvis/core/file_write.h): to
// "<path>.tmp.<random>" in the same directory, then renamed over <path>, so a reader never sees
// a half-written file and a failed write leaves nothing behind (IoError otherwise).
//
// Thread-safety: all functions are reentrant; concurrent calls on different paths are safe.
#pragma once

#include <string>
#include <string_view>
#include <variant>

#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis {

enum class ImageFileFormat { kPng, kJpeg, kPnm, kPfm };

// Any decoded image, in the type closest to the file's samples.
struct PARVIS_API AnyImage {
  std::variant<Image<uint8_t>, Image<uint16_t>, Image<float>, Image<Rgb8>, Image<Rgb16>,
               Image<RgbF>>
      image;
  ImageFileFormat format = ImageFileFormat::kPng;
  int channels() const;   // 1 or 3
  int bit_depth() const;  // 8, 16 or 32 (float)
  int width() const;
  int height() const;
};

// Decodes any supported file: a regular file of at most kMaxImageFileBytes (file_read.h).
PARVIS_API Result<AnyImage> ReadImage(const std::string& path);
// Decodes the bytes of a file already in memory; `name` starts every message (the path, or
// "<stdin>"). Same formats and errors as ReadImage. Never reads past `bytes`.
PARVIS_API Result<AnyImage> DecodeImage(std::string_view bytes, const std::string& name);

// 8-bit grey. Accepts 8-bit (or lower) grey files, and colour files whose every pixel has
// R = G = B (palette greys); any other colour file is refused ("expected 1 channel") rather
// than silently converted: use ReadRgb8 + RgbToGrey for that.
PARVIS_API Result<Image<uint8_t>> ReadGrey8(const std::string& path);
// 16-bit grey: 16-bit grey files, or 8-bit ones widened (value unchanged).
PARVIS_API Result<Image<uint16_t>> ReadGrey16(const std::string& path);
// 8-bit RGB: 8-bit colour files, grey files replicated to R = G = B. 16-bit files are refused.
PARVIS_API Result<Image<Rgb8>> ReadRgb8(const std::string& path);
// One-channel float PFM ("Pf"); a 3-channel "PF" is refused.
PARVIS_API Result<Image<float>> ReadPfm(const std::string& path);

PARVIS_API Status WritePng(const std::string& path, ImageView<const uint8_t> img);
PARVIS_API Status WritePng(const std::string& path, ImageView<const uint16_t> img);
PARVIS_API Status WritePng(const std::string& path, ImageView<const Rgb8> img);
PARVIS_API Status WritePng(const std::string& path, ImageView<const Rgb16> img);

// P5/P6; 16-bit images are written with maxval 65535, big-endian.
PARVIS_API Status WritePnm(const std::string& path, ImageView<const uint8_t> img);
PARVIS_API Status WritePnm(const std::string& path, ImageView<const uint16_t> img);
PARVIS_API Status WritePnm(const std::string& path, ImageView<const Rgb8> img);
PARVIS_API Status WritePnm(const std::string& path, ImageView<const Rgb16> img);

// Little-endian PFM (scale -1), bottom-to-top as the format requires.
PARVIS_API Status WritePfm(const std::string& path, ImageView<const float> img);
PARVIS_API Status WritePfm(const std::string& path, ImageView<const RgbF> img);

}  // namespace parvis
