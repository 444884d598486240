// PNG through libpng: DecodePng (codecs.h) and the WritePng overloads (image_io.h).
#include <png.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "io/codecs.h"
#include "parvis/core/file_write.h"
#include "parvis/io/image_io.h"

namespace parvis {
namespace internal {
namespace {

// libpng reports errors by longjmp. Everything that can longjmp runs inside PngReadHeader,
// PngSetUpTransforms, PngReadPixels or PngEncode, whose locals are all trivially destructible,
// so no C++ object is skipped by the jump; the owning objects (images, row arrays, the output
// string) live in their callers.

constexpr size_t kPngMessageBytes = 256;

[[noreturn]] void PngErrorFn(png_structp png, png_const_charp msg) {
  char* buf = static_cast<char*>(png_get_error_ptr(png));
  std::snprintf(buf, kPngMessageBytes, "%s", msg != nullptr ? msg : "unknown error");
  png_longjmp(png, 1);
}

// Warnings concern ancillary chunks (bad sRGB profiles, text) and never change the pixels.
void PngWarningFn(png_structp /*png*/, png_const_charp /*msg*/) {}

struct PngReader {
  png_structp png;
  png_infop info;
  const unsigned char* data;
  size_t size;
  size_t pos;
  bool truncated;  // the decoder asked for bytes past the end of the file
  char message[kPngMessageBytes];
  png_uint_32 width;
  png_uint_32 height;
  int file_bit_depth;
  int file_color_type;
  int file_channels;  // samples per pixel as stored (palette: 1 index)
  int interlace_type;
  int channels;   // after transforms
  int bit_depth;  // after transforms
  size_t rowbytes;
};
static_assert(std::is_trivially_destructible_v<PngReader>);

void PngReadFn(png_structp png, png_bytep out, size_t n) {
  auto* r = static_cast<PngReader*>(png_get_io_ptr(png));
  if (n > r->size - r->pos) {
    r->truncated = true;
    png_error(png, "unexpected end of file");
  }
  std::memcpy(out, r->data + r->pos, n);
  r->pos += n;
}

bool PngReadHeader(PngReader* r) {
  if (setjmp(png_jmpbuf(r->png))) return false;
  // libpng's default 1e6 limit per side would refuse a valid 2e6 x 1 image; parvis's own
  // pixel-count rule (CheckImageSize) is applied by the caller, before PngSetUpTransforms lets
  // libpng allocate row buffers.
  png_set_user_limits(r->png, PNG_UINT_31_MAX, PNG_UINT_31_MAX);
  // libpng allocates the length an ancillary chunk declares before it reads the chunk: 161 bytes
  // with an iTXt claiming 0x40404040 bytes took 1 GB (fuzz/regressions/png/). The chunks parvis
  // never uses (text, ICC profile, suggested palettes, Exif) are skipped unread, and no chunk
  // buffer may be larger than the file, which cannot hold a longer chunk.
  static constexpr png_byte kSkippedChunks[] = {
      'i', 'T', 'X', 't', '\0', 'z', 'T', 'X', 't', '\0', 't', 'E', 'X', 't', '\0',
      'i', 'C', 'C', 'P', '\0', 's', 'P', 'L', 'T', '\0', 'e', 'X', 'I', 'f', '\0'};
  png_set_keep_unknown_chunks(r->png, PNG_HANDLE_CHUNK_NEVER, kSkippedChunks,
                              static_cast<int>(sizeof kSkippedChunks / 5));
  png_set_chunk_malloc_max(r->png, std::max<png_alloc_size_t>(r->size, 1 << 16));
  png_set_read_fn(r->png, r, PngReadFn);
  png_read_info(r->png, r->info);
  r->width = png_get_image_width(r->png, r->info);
  r->height = png_get_image_height(r->png, r->info);
  r->file_bit_depth = png_get_bit_depth(r->png, r->info);
  r->file_color_type = png_get_color_type(r->png, r->info);
  r->file_channels = png_get_channels(r->png, r->info);
  r->interlace_type = png_get_interlace_type(r->png, r->info);
  return true;
}

// Deflate cannot expand its input more than 1032:1: the most a code can produce is a 258-byte
// match, and a match costs at least 2 bits (a length code and a distance code of >= 1 bit
// each), so 1 bit yields at most 129 bytes (a literal yields 1). zlib states the same limit.
constexpr uint64_t kDeflateMaxExpansion = 1032;

// Bytes of IDAT chunk data present in the file (a chunk cut by the end of the file counts what
// is there). The walk only reads chunk lengths and types; libpng checks everything else.
uint64_t PngIdatBytes(std::string_view bytes) {
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  const uint64_t n = bytes.size();
  uint64_t pos = 8, idat = 0;  // after the signature
  while (pos + 8 <= n) {
    const uint64_t length = uint64_t{b[pos]} << 24 | uint64_t{b[pos + 1]} << 16 |
                            uint64_t{b[pos + 2]} << 8 | b[pos + 3];
    const bool is_idat = std::memcmp(b + pos + 4, "IDAT", 4) == 0;
    const uint64_t data = pos + 8;
    if (is_idat) idat += std::min(length, n - data);
    if (std::memcmp(b + pos + 4, "IEND", 4) == 0) break;
    pos = data + length + 4;  // length < 2^32, so no overflow
  }
  return idat;
}

// The zlib stream's inflated size: one filter byte plus the packed samples per row of each
// interlace pass (Adam7: 7 sub-images, passes of zero width or height hold no rows).
uint64_t PngRawBytes(const PngReader& r) {
  const uint64_t bits_per_pixel = static_cast<uint64_t>(r.file_channels) * r.file_bit_depth;
  auto image_bytes = [&](uint64_t w, uint64_t h) {
    return w == 0 || h == 0 ? 0 : h * ((w * bits_per_pixel + 7) / 8 + 1);
  };
  if (r.interlace_type != PNG_INTERLACE_ADAM7) return image_bytes(r.width, r.height);
  static constexpr int kX0[7] = {0, 4, 0, 2, 0, 1, 0}, kDx[7] = {8, 8, 4, 4, 2, 2, 1};
  static constexpr int kY0[7] = {0, 0, 4, 0, 2, 0, 1}, kDy[7] = {8, 8, 8, 4, 4, 2, 2};
  uint64_t total = 0;
  for (int p = 0; p < 7; ++p) {
    const uint64_t pw =
        r.width > static_cast<uint64_t>(kX0[p]) ? (r.width - kX0[p] + kDx[p] - 1) / kDx[p] : 0;
    const uint64_t ph =
        r.height > static_cast<uint64_t>(kY0[p]) ? (r.height - kY0[p] + kDy[p] - 1) / kDy[p] : 0;
    total += image_bytes(pw, ph);
  }
  return total;
}

// The rule checked before the pixels are allocated: the declared image must fit in what the
// IDAT data present can inflate to, so a 69-byte file cannot claim 1.6 GB of pixels.
Status CheckPngDataBound(const std::string& path, const PngReader& r, std::string_view bytes) {
  const uint64_t raw = PngRawBytes(r);
  const uint64_t idat = PngIdatBytes(bytes);
  if (raw <= kDeflateMaxExpansion * idat) return Status::Ok();
  return DataLossError(
      path + ": truncated PNG data: the header declares " + SizeText(r.width, r.height) + " (" +
      std::to_string(raw) + " bytes of filtered rows), which needs at least " +
      std::to_string((raw + kDeflateMaxExpansion - 1) / kDeflateMaxExpansion) +
      " bytes of IDAT data (deflate expands at most 1032:1); the file has " + std::to_string(idat));
}

bool PngSetUpTransforms(PngReader* r) {
  if (setjmp(png_jmpbuf(r->png))) return false;
  if (r->file_color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(r->png);
  if (r->file_color_type == PNG_COLOR_TYPE_GRAY && r->file_bit_depth < 8) {
    png_set_expand_gray_1_2_4_to_8(r->png);
  }
  png_set_strip_alpha(r->png);
  if (r->file_bit_depth == 16 && kHostLittleEndian) png_set_swap(r->png);
  png_set_interlace_handling(r->png);
  png_read_update_info(r->png, r->info);
  r->channels = png_get_channels(r->png, r->info);
  r->bit_depth = png_get_bit_depth(r->png, r->info);
  r->rowbytes = png_get_rowbytes(r->png, r->info);
  return true;
}

bool PngReadPixels(PngReader* r, png_bytepp rows) {
  if (setjmp(png_jmpbuf(r->png))) return false;
  png_read_image(r->png, rows);
  // Reading up to IEND catches a file cut after the last IDAT and CRC errors in later chunks.
  png_read_end(r->png, nullptr);
  return true;
}

Status PngFailure(const std::string& path, const PngReader& r) {
  return DataLossError(
      path + (r.truncated ? ": truncated PNG data (libpng: " : ": corrupt PNG data (libpng: ") +
      r.message + ")");
}

template <typename T>
Result<Image<T>> PngDecodeAs(const std::string& path, PngReader* r) {
  if (r->rowbytes != static_cast<size_t>(r->width) * sizeof(T)) {
    return InternalError(path + ": libpng row size " + std::to_string(r->rowbytes) +
                         " does not match " + std::to_string(r->width) + " pixels of " +
                         std::to_string(sizeof(T)) + " bytes");
  }
  auto img = Image<T>::Create(static_cast<int>(r->width), static_cast<int>(r->height));
  if (!img.ok()) return img.status().WithContext(path);
  std::vector<png_bytep> rows(r->height);
  for (png_uint_32 y = 0; y < r->height; ++y) {
    rows[y] = reinterpret_cast<png_bytep>(img->Row(static_cast<int>(y)));
  }
  if (!PngReadPixels(r, rows.data())) return PngFailure(path, *r);
  return img;
}

template <typename C>
Image<C> RedChannel(const ImageView<const Rgb<C>>& v) {
  // Same size as an image that already exists, so Create cannot fail.
  Image<C> out = std::move(Image<C>::Create(v.width(), v.height()).value());
  for (int y = 0; y < v.height(); ++y) {
    const Rgb<C>* s = v.Row(y);
    C* d = out.Row(y);
    for (int x = 0; x < v.width(); ++x) d[x] = s[x].r;
  }
  return out;
}

}  // namespace

Result<AnyImage> DecodePng(const std::string& path, std::string_view bytes) {
  PngReader r{};
  r.data = reinterpret_cast<const unsigned char*>(bytes.data());
  r.size = bytes.size();
  r.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, r.message, PngErrorFn, PngWarningFn);
  if (r.png == nullptr) return InternalError(path + ": libpng: cannot create a read struct");
  r.info = png_create_info_struct(r.png);
  struct Destroy {
    PngReader* r;
    ~Destroy() { png_destroy_read_struct(&r->png, r->info ? &r->info : nullptr, nullptr); }
  } destroy{&r};
  if (r.info == nullptr) return InternalError(path + ": libpng: cannot create an info struct");

  if (!PngReadHeader(&r)) return PngFailure(path, r);
  PARVIS_RETURN_IF_ERROR(CheckFileImageSize(path, r.width, r.height));
  PARVIS_RETURN_IF_ERROR(CheckPngDataBound(path, r, bytes));
  if (!PngSetUpTransforms(&r)) return PngFailure(path, r);

  AnyImage out;
  out.format = ImageFileFormat::kPng;
  const int layout = r.channels * 100 + r.bit_depth;
  if (layout == 108) {
    auto img = PngDecodeAs<uint8_t>(path, &r);
    if (!img.ok()) return img.status();
    out.image = std::move(img).value();
  } else if (layout == 116) {
    auto img = PngDecodeAs<uint16_t>(path, &r);
    if (!img.ok()) return img.status();
    out.image = std::move(img).value();
  } else if (layout == 308) {
    auto img = PngDecodeAs<Rgb8>(path, &r);
    if (!img.ok()) return img.status();
    // The Middlebury masks are palette files with grey entries; they are grey images.
    if (r.file_color_type == PNG_COLOR_TYPE_PALETTE && AllGrey(img->cview())) {
      out.image = RedChannel(img->cview());
    } else {
      out.image = std::move(img).value();
    }
  } else if (layout == 316) {
    auto img = PngDecodeAs<Rgb16>(path, &r);
    if (!img.ok()) return img.status();
    out.image = std::move(img).value();
  } else {
    return DataLossError(path + ": unsupported PNG layout: " + std::to_string(r.channels) +
                         " channels of " + std::to_string(r.bit_depth) + " bits after expansion");
  }
  return out;
}

namespace {

struct PngWriter {
  png_structp png;
  png_infop info;
  std::string* out;
  char message[kPngMessageBytes];
};
static_assert(std::is_trivially_destructible_v<PngWriter>);

void PngWriteFn(png_structp png, png_bytep data, size_t n) {
  auto* w = static_cast<PngWriter*>(png_get_io_ptr(png));
  // The exception must not cross libpng's C frames, and png_error must not longjmp out of a
  // catch block (that would leak the exception object), hence the flag.
  bool failed = false;
  try {
    w->out->append(reinterpret_cast<const char*>(data), n);
  } catch (...) {
    failed = true;
  }
  if (failed) png_error(png, "out of memory for the encoded PNG");
}

void PngFlushFn(png_structp /*png*/) {}

bool PngEncode(PngWriter* w, png_bytepp rows, png_uint_32 width, png_uint_32 height, int bit_depth,
               int color_type) {
  if (setjmp(png_jmpbuf(w->png))) return false;
  png_set_user_limits(w->png, PNG_UINT_31_MAX, PNG_UINT_31_MAX);  // as in PngReadHeader
  png_set_write_fn(w->png, w, PngWriteFn, PngFlushFn);
  png_set_IHDR(w->png, w->info, width, height, bit_depth, color_type, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(w->png, w->info);
  if (bit_depth == 16 && kHostLittleEndian) png_set_swap(w->png);
  png_write_image(w->png, rows);
  png_write_end(w->png, nullptr);
  return true;
}

template <typename T>
Status WritePngImpl(const std::string& path, ImageView<const T> img) {
  PARVIS_RETURN_IF_ERROR(CheckWritable(path, img));
  std::vector<png_bytep> rows(img.height());
  for (int y = 0; y < img.height(); ++y) {
    // libpng copies each row into its own buffer before transforming it; it never writes here.
    rows[y] = reinterpret_cast<png_bytep>(const_cast<T*>(img.Row(y)));
  }
  std::string bytes;
  PngWriter w{};
  w.out = &bytes;
  w.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, w.message, PngErrorFn, PngWarningFn);
  if (w.png == nullptr) return InternalError(path + ": libpng: cannot create a write struct");
  w.info = png_create_info_struct(w.png);
  struct Destroy {
    PngWriter* w;
    ~Destroy() { png_destroy_write_struct(&w->png, w->info ? &w->info : nullptr); }
  } destroy{&w};
  if (w.info == nullptr) return InternalError(path + ": libpng: cannot create an info struct");
  constexpr int kColorType = kChannelsOf<T> == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY;
  if (!PngEncode(&w, rows.data(), static_cast<png_uint_32>(img.width()),
                 static_cast<png_uint_32>(img.height()), kBitsOf<T>, kColorType)) {
    return IoError(path + ": PNG encoding failed (libpng: " + w.message + ")");
  }
  return WriteFileAtomic(path, bytes);
}

}  // namespace
}  // namespace internal

Status WritePng(const std::string& path, ImageView<const uint8_t> img) {
  return internal::WritePngImpl(path, img);
}
Status WritePng(const std::string& path, ImageView<const uint16_t> img) {
  return internal::WritePngImpl(path, img);
}
Status WritePng(const std::string& path, ImageView<const Rgb8> img) {
  return internal::WritePngImpl(path, img);
}
Status WritePng(const std::string& path, ImageView<const Rgb16> img) {
  return internal::WritePngImpl(path, img);
}

}  // namespace parvis
