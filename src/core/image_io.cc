#include "parvis/core/image_io.h"

#include "parvis/core/file_read.h"
#include "core/errno_text.h"

// <cstdio> must precede <jpeglib.h>, which uses FILE and size_t without including anything.
#include <cstdio>
// clang-format off
#include <jpeglib.h>
#include <jerror.h>
// clang-format on
#include <fcntl.h>
#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <csetjmp>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace parvis {
namespace {

// ---------------------------------------------------------------------------------------------
// Shared helpers

constexpr bool kHostLittleEndian = std::endian::native == std::endian::little;

using internal::ErrnoText;

std::string SizeText(int64_t w, int64_t h) { return std::to_string(w) + "x" + std::to_string(h); }

template <typename T>
constexpr int kChannelsOf = PixelTraits<T>::kChannels;
template <typename T>
constexpr int kBitsOf = std::is_same_v<typename PixelTraits<T>::Channel, float>
                            ? 32
                            : static_cast<int>(8 * sizeof(typename PixelTraits<T>::Channel));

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

Status CheckFileImageSize(const std::string& path, int64_t w, int64_t h) {
  // CheckImageSize starts its message with `what`, so naming the path satisfies the rule that
  // every message starts with the path.
  return CheckImageSize(w, h, path);
}

template <typename T>
Status CheckWritable(const std::string& path, const ImageView<const T>& img) {
  if (img.empty()) {
    return InvalidArgumentError(path + ": cannot write an empty image (" +
                                SizeText(img.width(), img.height()) +
                                (img.data() == nullptr ? ", no data" : "") + ")");
  }
  return CheckImageSize(img.width(), img.height(), path);
}

// ---------------------------------------------------------------------------------------------
// PNG
//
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
bool AllGrey(const ImageView<const Rgb<C>>& v) {
  for (int y = 0; y < v.height(); ++y) {
    const Rgb<C>* row = v.Row(y);
    for (int x = 0; x < v.width(); ++x) {
      if (row[x].r != row[x].g || row[x].r != row[x].b) return false;
    }
  }
  return true;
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

// ---------------------------------------------------------------------------------------------
// JPEG
//
// Same scheme as PNG: error_exit longjmps back into JpegReadStart or JpegReadPixels, whose
// locals are trivially destructible; the message is formatted into a buffer before the jump.

// Warnings that mean the pixels are (partly) invented by libjpeg: it fills the missing or
// unreadable part of the scan with grey and carries on, which parvis must not pass off as data.
bool IsCorruptDataWarning(int code) {
  switch (code) {
    case JWRN_JPEG_EOF:
    case JWRN_HIT_MARKER:
    case JWRN_HUFF_BAD_CODE:
    case JWRN_ARITH_BAD_CODE:
    case JWRN_MUST_RESYNC:
    case JWRN_NOT_SEQUENTIAL:
    case JWRN_BOGUS_PROGRESSION:
      return true;
    default:
      return false;
  }
}

struct JpegErrorMgr {
  jpeg_error_mgr pub;  // first member: libjpeg hands back &pub as cinfo->err
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
  char warning[JMSG_LENGTH_MAX];  // the first corrupt-data warning, if any
  int warning_code;
  bool has_warning;
};

struct JpegReader {
  jpeg_decompress_struct cinfo;
  JpegErrorMgr err;
  jpeg_progress_mgr progress;
  bool created;
  bool cmyk;
  const unsigned char* data;
  size_t size;
};
static_assert(std::is_trivially_destructible_v<JpegReader>);

[[noreturn]] void JpegErrorExit(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<JpegErrorMgr*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
  std::longjmp(e->jump, 1);
}

void JpegEmitMessage(j_common_ptr cinfo, int msg_level) {
  if (msg_level >= 0) return;  // trace messages
  auto* e = reinterpret_cast<JpegErrorMgr*>(cinfo->err);
  ++e->pub.num_warnings;
  if (!e->has_warning && IsCorruptDataWarning(e->pub.msg_code)) {
    (*cinfo->err->format_message)(cinfo, e->warning);
    e->warning_code = e->pub.msg_code;
    e->has_warning = true;
  }
}

// The library prints nothing.
void JpegOutputMessage(j_common_ptr /*cinfo*/) {}

// Every scan of a progressive (or multi-scan) file is a pass over the whole coefficient buffer
// (an AC scan codes a run of up to 32767 empty blocks in a few bits), so a small file with
// thousands of scans costs thousands of passes. cjpeg -progressive writes 10 scans; even full
// successive approximation of 3 components stays well under 100. The limit bounds the work to
// kMaxJpegScans passes over an image whose size CheckJpegDataBound has already bounded.
constexpr int kMaxJpegScans = 500;

// libjpeg calls this before each chunk of input it absorbs, with the number of the scan being
// read; the jump is the same one error_exit takes.
void JpegProgress(j_common_ptr cinfo) {
  if (!cinfo->is_decompressor) return;
  const int scan = reinterpret_cast<j_decompress_ptr>(cinfo)->input_scan_number;
  if (scan <= kMaxJpegScans) return;
  auto* e = reinterpret_cast<JpegErrorMgr*>(cinfo->err);
  std::snprintf(e->message, sizeof e->message, "more than %d scans", kMaxJpegScans);
  std::longjmp(e->jump, 1);
}

bool JpegReadStart(JpegReader* r) {
  if (setjmp(r->err.jump)) return false;
  jpeg_create_decompress(&r->cinfo);
  r->created = true;
  r->progress.progress_monitor = JpegProgress;
  r->cinfo.progress = &r->progress;
  jpeg_mem_src(&r->cinfo, r->data, static_cast<unsigned long>(r->size));
  jpeg_read_header(&r->cinfo, TRUE);
  if (r->cinfo.jpeg_color_space == JCS_CMYK || r->cinfo.jpeg_color_space == JCS_YCCK) {
    r->cmyk = true;
    return true;
  }
  r->cinfo.out_color_space = r->cinfo.num_components == 1 ? JCS_GRAYSCALE : JCS_RGB;
  jpeg_calc_output_dimensions(&r->cinfo);
  return true;
}

bool JpegReadPixels(JpegReader* r, JSAMPARRAY rows) {
  if (setjmp(r->err.jump)) return false;
  jpeg_start_decompress(&r->cinfo);
  while (r->cinfo.output_scanline < r->cinfo.output_height) {
    jpeg_read_scanlines(&r->cinfo, rows + r->cinfo.output_scanline,
                        r->cinfo.output_height - r->cinfo.output_scanline);
  }
  jpeg_finish_decompress(&r->cinfo);
  return true;
}

Status JpegFailure(const std::string& path, const JpegReader& r, bool error) {
  const bool truncated = r.err.has_warning && r.err.warning_code == JWRN_JPEG_EOF;
  std::string detail = error ? r.err.message : r.err.warning;
  if (error && r.err.has_warning) detail = std::string(r.err.warning) + "; " + detail;
  return DataLossError(
      path + (truncated ? ": truncated JPEG data (libjpeg: " : ": corrupt JPEG data (libjpeg: ") +
      detail + ")");
}

// Huffman codes are 1 to 16 bits long, and every scan that holds a component's DC codes one
// per block of it (a DC difference, plus in a sequential scan an end-of-block), so a complete
// file holds at least 1 bit for each 8x8 block of each component (blocks of the subsampled
// component planes, MCU padding not counted): at most 8 blocks per byte of file. Arithmetic
// coding has no such floor (a block can cost far less than a bit) and is refused instead:
// it is rare (no web browser decodes it) and would leave the declared size unbounded.
// Checked after the header and before anything is allocated for the pixels.
Status CheckJpegDataBound(const std::string& path, const JpegReader& r, size_t file_bytes) {
  const jpeg_decompress_struct& c = r.cinfo;
  if (c.arith_code) {
    return DataLossError(path +
                         ": arithmetic-coded JPEG is not supported (only Huffman coding, "
                         "whose data size bounds the image size)");
  }
  uint64_t blocks = 0;
  for (int i = 0; i < c.num_components; ++i) {
    blocks += uint64_t{c.comp_info[i].width_in_blocks} * c.comp_info[i].height_in_blocks;
  }
  const uint64_t needed_bytes = (blocks + 7) / 8;
  if (needed_bytes <= file_bytes) return Status::Ok();
  return DataLossError(path + ": truncated JPEG data: the header declares " +
                       SizeText(c.image_width, c.image_height) + " with " +
                       std::to_string(c.num_components) + " components (" + std::to_string(blocks) +
                       " 8x8 blocks), which needs at least " + std::to_string(needed_bytes) +
                       " bytes (1 bit per block); the file has " + std::to_string(file_bytes));
}

// libjpeg keeps the whole image's DCT coefficients (64 x 2 bytes per block, MCU-padded) for
// progressive and multi-scan files; it asks jpeg_mem_available before allocating them, and
// libjpeg-turbo's answer is max_memory_to_use minus what is already allocated (no backing
// store: more fails with "Backing store not supported"). The limit is what the declared size
// needs: the coefficients, plus 64 MiB and 512 bytes per column and component for the tables
// and the few MCU rows of sample buffers allocated before them.
void LimitJpegMemory(JpegReader* r) {
  jpeg_decompress_struct& c = r->cinfo;
  uint64_t coefficient_bytes = 0;
  for (int i = 0; i < c.num_components; ++i) {
    const jpeg_component_info& ci = c.comp_info[i];
    const uint64_t bw =
        (ci.width_in_blocks + ci.h_samp_factor - 1) / ci.h_samp_factor * ci.h_samp_factor;
    const uint64_t bh =
        (ci.height_in_blocks + ci.v_samp_factor - 1) / ci.v_samp_factor * ci.v_samp_factor;
    coefficient_bytes += bw * bh * sizeof(JBLOCK);
  }
  const uint64_t limit =
      coefficient_bytes + (uint64_t{64} << 20) + uint64_t{512} * c.image_width * c.num_components;
  c.mem->max_memory_to_use =
      static_cast<long>(std::min<uint64_t>(limit, std::numeric_limits<long>::max()));
}

template <typename T>
Result<Image<T>> JpegDecodeAs(const std::string& path, JpegReader* r) {
  auto img = Image<T>::Create(static_cast<int>(r->cinfo.output_width),
                              static_cast<int>(r->cinfo.output_height));
  if (!img.ok()) return img.status().WithContext(path);
  std::vector<JSAMPROW> rows(r->cinfo.output_height);
  for (JDIMENSION y = 0; y < r->cinfo.output_height; ++y) {
    rows[y] = reinterpret_cast<JSAMPROW>(img->Row(static_cast<int>(y)));
  }
  if (!JpegReadPixels(r, rows.data())) return JpegFailure(path, *r, /*error=*/true);
  if (r->err.has_warning) return JpegFailure(path, *r, /*error=*/false);
  return img;
}

Result<AnyImage> DecodeJpeg(const std::string& path, std::string_view bytes) {
  JpegReader r{};
  r.data = reinterpret_cast<const unsigned char*>(bytes.data());
  r.size = bytes.size();
  r.cinfo.err = jpeg_std_error(&r.err.pub);
  r.err.pub.error_exit = JpegErrorExit;
  r.err.pub.emit_message = JpegEmitMessage;
  r.err.pub.output_message = JpegOutputMessage;
  struct Destroy {
    JpegReader* r;
    ~Destroy() {
      if (r->created) jpeg_destroy_decompress(&r->cinfo);
    }
  } destroy{&r};

  if (!JpegReadStart(&r)) return JpegFailure(path, r, /*error=*/true);
  if (r.cmyk) return DataLossError(path + ": CMYK/YCCK JPEG is not supported");
  PARVIS_RETURN_IF_ERROR(CheckFileImageSize(path, r.cinfo.output_width, r.cinfo.output_height));
  PARVIS_RETURN_IF_ERROR(CheckJpegDataBound(path, r, bytes.size()));
  LimitJpegMemory(&r);

  AnyImage out;
  out.format = ImageFileFormat::kJpeg;
  if (r.cinfo.output_components == 1) {
    auto img = JpegDecodeAs<uint8_t>(path, &r);
    if (!img.ok()) return img.status();
    out.image = std::move(img).value();
  } else if (r.cinfo.output_components == 3) {
    auto img = JpegDecodeAs<Rgb8>(path, &r);
    if (!img.ok()) return img.status();
    out.image = std::move(img).value();
  } else {
    return DataLossError(path + ": unsupported JPEG with " +
                         std::to_string(r.cinfo.output_components) + " components");
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// PNM (P5/P6) and PFM (Pf/PF) headers

bool IsSpace(unsigned char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

class HeaderParser {
 public:
  HeaderParser(const std::string& path, std::string_view bytes, bool comments)
      : path_(path),
        p_(reinterpret_cast<const unsigned char*>(bytes.data())),
        begin_(p_),
        end_(p_ + bytes.size()),
        comments_(comments) {}

  // Skips the two magic bytes, which the caller has already recognised.
  void SkipMagic() { p_ += 2; }

  // Whitespace (at least one character) and, in PNM, '#' comments up to the end of the line.
  Status SkipSeparator(const char* before) {
    const unsigned char* start = p_;
    for (;;) {
      if (p_ < end_ && IsSpace(*p_)) {
        ++p_;
      } else if (comments_ && p_ < end_ && *p_ == '#') {
        while (p_ < end_ && *p_ != '\n' && *p_ != '\r') ++p_;
      } else {
        break;
      }
    }
    if (p_ == end_) return Truncated(before);
    if (p_ == start) return Bad(std::string("expected whitespace before ") + before);
    return Status::Ok();
  }

  Status ReadInt(const char* name, int64_t* value) {
    if (p_ == end_) return Truncated(name);
    if (*p_ < '0' || *p_ > '9') return Bad(std::string("expected a number for ") + name);
    int64_t v = 0;
    while (p_ < end_ && *p_ >= '0' && *p_ <= '9') {
      // Saturate: anything this large is refused later, and must not overflow first.
      v = v > (int64_t{1} << 40) ? v : v * 10 + (*p_ - '0');
      ++p_;
    }
    *value = v;
    return Status::Ok();
  }

  Status ReadToken(const char* name, std::string_view* tok) {
    if (p_ == end_) return Truncated(name);
    const unsigned char* start = p_;
    while (p_ < end_ && !IsSpace(*p_)) ++p_;
    *tok = std::string_view(reinterpret_cast<const char*>(start), p_ - start);
    return Status::Ok();
  }

  // Exactly one whitespace character separates the header from the samples.
  Status EndHeader(const char* after) {
    if (p_ == end_) return Truncated("the pixel data");
    if (!IsSpace(*p_)) return Bad(std::string("expected one whitespace character after ") + after);
    ++p_;
    return Status::Ok();
  }

  const unsigned char* pos() const { return p_; }
  size_t remaining() const { return static_cast<size_t>(end_ - p_); }
  size_t offset() const { return static_cast<size_t>(p_ - begin_); }

  Status Bad(const std::string& what) const {
    return DataLossError(path_ + ": bad header: " + what + " at byte " + std::to_string(offset()) +
                         (p_ < end_ ? " (found '" + Printable(*p_) + "')" : ""));
  }
  Status Truncated(const std::string& what) const {
    return DataLossError(path_ + ": truncated: the file ends in the header, before " + what);
  }

 private:
  static std::string Printable(unsigned char c) {
    if (c >= 0x20 && c < 0x7f) return std::string(1, static_cast<char>(c));
    char buf[8];
    std::snprintf(buf, sizeof buf, "\\x%02x", c);
    return buf;
  }

  const std::string& path_;
  const unsigned char* p_;
  const unsigned char* begin_;
  const unsigned char* end_;
  bool comments_;
};

template <typename T>
void ReadPnmSamples(const unsigned char* src, ImageView<T> img) {
  using C = typename PixelTraits<T>::Channel;
  const size_t row_samples = static_cast<size_t>(img.width()) * kChannelsOf<T>;
  for (int y = 0; y < img.height(); ++y) {
    C* d = reinterpret_cast<C*>(img.Row(y));
    if constexpr (sizeof(C) == 1) {
      std::memcpy(d, src, row_samples);
      src += row_samples;
    } else {
      for (size_t i = 0; i < row_samples; ++i, src += 2) {
        d[i] = static_cast<C>(src[0] << 8 | src[1]);
      }
    }
  }
}

template <typename T>
Result<AnyImage> MakePnm(const std::string& path, const unsigned char* src, int w, int h) {
  auto img = Image<T>::Create(w, h);
  if (!img.ok()) return img.status().WithContext(path);
  ReadPnmSamples(src, img->view());
  AnyImage out;
  out.format = ImageFileFormat::kPnm;
  out.image = std::move(img).value();
  return out;
}

Result<AnyImage> DecodePnm(const std::string& path, std::string_view bytes) {
  const bool rgb = bytes[1] == '6';
  HeaderParser hp(path, bytes, /*comments=*/true);
  hp.SkipMagic();
  int64_t w = 0, h = 0, maxval = 0;
  PARVIS_RETURN_IF_ERROR(hp.SkipSeparator("the width"));
  PARVIS_RETURN_IF_ERROR(hp.ReadInt("the width", &w));
  PARVIS_RETURN_IF_ERROR(hp.SkipSeparator("the height"));
  PARVIS_RETURN_IF_ERROR(hp.ReadInt("the height", &h));
  // Before anything else may allocate, and before the truncation check, so a header claiming
  // 100000 x 100000 is refused for its size, not for the missing gigabytes.
  PARVIS_RETURN_IF_ERROR(CheckFileImageSize(path, w, h));
  PARVIS_RETURN_IF_ERROR(hp.SkipSeparator("maxval"));
  PARVIS_RETURN_IF_ERROR(hp.ReadInt("maxval", &maxval));
  if (maxval < 1 || maxval > 65535) {
    return DataLossError(path + ": bad header: maxval must be in 1..65535, got " +
                         std::to_string(maxval));
  }
  PARVIS_RETURN_IF_ERROR(hp.EndHeader("maxval"));
  const int64_t sample_bytes = maxval > 255 ? 2 : 1;
  const int64_t expected = w * h * (rgb ? 3 : 1) * sample_bytes;
  if (static_cast<int64_t>(hp.remaining()) < expected) {
    return DataLossError(path + ": truncated: expected " + std::to_string(expected) +
                         " bytes of pixel data after the header, found " +
                         std::to_string(hp.remaining()));
  }
  const int wi = static_cast<int>(w), hi = static_cast<int>(h);
  if (sample_bytes == 1) {
    return rgb ? MakePnm<Rgb8>(path, hp.pos(), wi, hi) : MakePnm<uint8_t>(path, hp.pos(), wi, hi);
  }
  return rgb ? MakePnm<Rgb16>(path, hp.pos(), wi, hi) : MakePnm<uint16_t>(path, hp.pos(), wi, hi);
}

uint32_t ByteSwap32(uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0xff00u) | ((v << 8) & 0xff0000u) | (v << 24);
}

template <typename T>
Result<AnyImage> MakePfm(const std::string& path, const unsigned char* src, int w, int h,
                         bool file_little_endian) {
  auto img = Image<T>::Create(w, h);
  if (!img.ok()) return img.status().WithContext(path);
  const bool swap = file_little_endian != kHostLittleEndian;
  const size_t row_floats = static_cast<size_t>(w) * kChannelsOf<T>;
  for (int i = 0; i < h; ++i) {
    // Bit copies, not float arithmetic, so NaN payloads and -0 survive.
    float* d = reinterpret_cast<float*>(img->Row(h - 1 - i));
    for (size_t k = 0; k < row_floats; ++k, src += 4) {
      uint32_t bits;
      std::memcpy(&bits, src, 4);
      if (swap) bits = ByteSwap32(bits);
      std::memcpy(&d[k], &bits, 4);
    }
  }
  AnyImage out;
  out.format = ImageFileFormat::kPfm;
  out.image = std::move(img).value();
  return out;
}

Result<AnyImage> DecodePfm(const std::string& path, std::string_view bytes) {
  const bool rgb = bytes[1] == 'F';
  HeaderParser hp(path, bytes, /*comments=*/false);
  hp.SkipMagic();
  int64_t w = 0, h = 0;
  std::string_view scale_text;
  PARVIS_RETURN_IF_ERROR(hp.SkipSeparator("the width"));
  PARVIS_RETURN_IF_ERROR(hp.ReadInt("the width", &w));
  PARVIS_RETURN_IF_ERROR(hp.SkipSeparator("the height"));
  PARVIS_RETURN_IF_ERROR(hp.ReadInt("the height", &h));
  PARVIS_RETURN_IF_ERROR(CheckFileImageSize(path, w, h));
  PARVIS_RETURN_IF_ERROR(hp.SkipSeparator("the scale"));
  PARVIS_RETURN_IF_ERROR(hp.ReadToken("the scale", &scale_text));
  // from_chars: locale-independent, unlike strtod. It takes no leading '+'.
  std::string_view digits = scale_text;
  if (!digits.empty() && digits[0] == '+') digits.remove_prefix(1);
  double scale = 0.0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), scale);
  if (ec != std::errc() || end != digits.data() + digits.size() || digits.empty() ||
      !(scale == scale) || scale == 0.0 || scale > 1e300 || scale < -1e300) {
    return DataLossError(path + ": bad header: the scale must be a finite non-zero number " +
                         "(negative = little-endian), got '" + std::string(scale_text) + "'");
  }
  PARVIS_RETURN_IF_ERROR(hp.EndHeader("the scale"));
  const int64_t expected = w * h * (rgb ? 3 : 1) * 4;
  if (static_cast<int64_t>(hp.remaining()) < expected) {
    return DataLossError(path + ": truncated: expected " + std::to_string(expected) +
                         " bytes of float data after the header, found " +
                         std::to_string(hp.remaining()));
  }
  const int wi = static_cast<int>(w), hi = static_cast<int>(h);
  const bool little = scale < 0;
  return rgb ? MakePfm<RgbF>(path, hp.pos(), wi, hi, little)
             : MakePfm<float>(path, hp.pos(), wi, hi, little);
}

// ---------------------------------------------------------------------------------------------
// PNM / PFM writers

std::string NetpbmHeader(const char* magic, int w, int h, const char* last) {
  return std::string(magic) + "\n" + std::to_string(w) + " " + std::to_string(h) + "\n" + last +
         "\n";
}

template <typename T>
Status WritePnmImpl(const std::string& path, ImageView<const T> img) {
  PARVIS_RETURN_IF_ERROR(CheckWritable(path, img));
  using C = typename PixelTraits<T>::Channel;
  const char* magic = kChannelsOf<T> == 3 ? "P6" : "P5";
  std::string bytes =
      NetpbmHeader(magic, img.width(), img.height(), sizeof(C) == 1 ? "255" : "65535");
  const size_t header = bytes.size();
  const size_t row_samples = static_cast<size_t>(img.width()) * kChannelsOf<T>;
  bytes.resize(header + row_samples * sizeof(C) * img.height());
  unsigned char* d = reinterpret_cast<unsigned char*>(bytes.data()) + header;
  for (int y = 0; y < img.height(); ++y) {
    const C* s = reinterpret_cast<const C*>(img.Row(y));
    if constexpr (sizeof(C) == 1) {
      std::memcpy(d, s, row_samples);
      d += row_samples;
    } else {
      for (size_t i = 0; i < row_samples; ++i) {
        *d++ = static_cast<unsigned char>(s[i] >> 8);
        *d++ = static_cast<unsigned char>(s[i] & 0xff);
      }
    }
  }
  return WriteFileAtomic(path, bytes);
}

template <typename T>
Status WritePfmImpl(const std::string& path, ImageView<const T> img) {
  PARVIS_RETURN_IF_ERROR(CheckWritable(path, img));
  std::string bytes =
      NetpbmHeader(kChannelsOf<T> == 3 ? "PF" : "Pf", img.width(), img.height(), "-1");
  const size_t header = bytes.size();
  const size_t row_floats = static_cast<size_t>(img.width()) * kChannelsOf<T>;
  bytes.resize(header + row_floats * 4 * img.height());
  unsigned char* d = reinterpret_cast<unsigned char*>(bytes.data()) + header;
  for (int y = img.height() - 1; y >= 0; --y) {
    const float* s = reinterpret_cast<const float*>(img.Row(y));
    for (size_t k = 0; k < row_floats; ++k, d += 4) {
      uint32_t bits;
      std::memcpy(&bits, &s[k], 4);
      if (!kHostLittleEndian) bits = ByteSwap32(bits);
      std::memcpy(d, &bits, 4);
    }
  }
  return WriteFileAtomic(path, bytes);
}

// ---------------------------------------------------------------------------------------------
// Typed readers on top of ReadImage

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

Status WritePng(const std::string& path, ImageView<const uint8_t> img) {
  return WritePngImpl(path, img);
}
Status WritePng(const std::string& path, ImageView<const uint16_t> img) {
  return WritePngImpl(path, img);
}
Status WritePng(const std::string& path, ImageView<const Rgb8> img) {
  return WritePngImpl(path, img);
}
Status WritePng(const std::string& path, ImageView<const Rgb16> img) {
  return WritePngImpl(path, img);
}

Status WritePnm(const std::string& path, ImageView<const uint8_t> img) {
  return WritePnmImpl(path, img);
}
Status WritePnm(const std::string& path, ImageView<const uint16_t> img) {
  return WritePnmImpl(path, img);
}
Status WritePnm(const std::string& path, ImageView<const Rgb8> img) {
  return WritePnmImpl(path, img);
}
Status WritePnm(const std::string& path, ImageView<const Rgb16> img) {
  return WritePnmImpl(path, img);
}

Status WritePfm(const std::string& path, ImageView<const float> img) {
  return WritePfmImpl(path, img);
}
Status WritePfm(const std::string& path, ImageView<const RgbF> img) {
  return WritePfmImpl(path, img);
}

namespace {

// Unique enough across threads and processes; O_EXCL makes a collision a retry, not a clash.
std::string TempSuffix() {
  static std::atomic<uint64_t> counter{0};
  uint64_t x = counter.fetch_add(1, std::memory_order_relaxed) * 0x9e3779b97f4a7c15ull;
  x ^= static_cast<uint64_t>(::getpid()) << 32;
  x ^= static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
  // splitmix64 finaliser: spreads the bits so names look random and rarely share a prefix.
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  x ^= x >> 31;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(x));
  return buf;
}

}  // namespace

Status WriteFileAtomic(const std::string& path, const std::string& bytes) {
  if (path.empty()) return InvalidArgumentError("WriteFileAtomic: path is empty");
  std::string tmp;
  int fd = -1;
  int err = 0;
  for (int attempt = 0; attempt < 16 && fd < 0; ++attempt) {
    tmp = path + ".tmp." + TempSuffix();
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    err = errno;
    if (fd < 0 && err != EEXIST) break;
  }
  if (fd < 0) {
    return IoError(path + ": cannot create the temporary file " + tmp + ": " + ErrnoText(err));
  }
  auto fail = [&](const char* step) {
    const int e = errno;
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    return IoError(path + ": " + step + " failed: " + ErrnoText(e));
  };
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail("write");
    }
    done += static_cast<size_t>(n);
  }
  // Without fsync a crash soon after the rename can leave an empty file under the final name.
  if (::fsync(fd) != 0) return fail("fsync");
  const int rc = ::close(fd);
  fd = -1;
  if (rc != 0) return fail("close");
  if (::rename(tmp.c_str(), path.c_str()) != 0) return fail("rename");
  return Status::Ok();
}

}  // namespace parvis
