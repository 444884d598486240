// JPEG through libjpeg(-turbo): DecodeJpeg (codecs.h). parvis writes no JPEG.

// <cstdio> must precede <jpeglib.h>, which uses FILE and size_t without including anything.
#include <cstdio>
// clang-format off
#include <jpeglib.h>
#include <jerror.h>
// clang-format on

#include <algorithm>
#include <csetjmp>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "io/codecs.h"
#include "parvis/io/image_io.h"

namespace parvis {
namespace internal {
namespace {

// Same scheme as PNG (png.cc): error_exit longjmps back into JpegReadStart or JpegReadPixels, whose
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

}  // namespace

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
}  // namespace internal
}  // namespace parvis
