// PFM (Pf grey, PF RGB; 32-bit float): DecodePfm (codecs.h) and the WritePfm overloads
// (image_io.h).
#include <charconv>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>

#include "io/codecs.h"
#include "io/netpbm.h"
#include "parvis/core/file_write.h"
#include "parvis/io/image_io.h"

namespace parvis {
namespace internal {
namespace {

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

}  // namespace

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

namespace {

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

}  // namespace
}  // namespace internal

Status WritePfm(const std::string& path, ImageView<const float> img) {
  return internal::WritePfmImpl(path, img);
}
Status WritePfm(const std::string& path, ImageView<const RgbF> img) {
  return internal::WritePfmImpl(path, img);
}

}  // namespace parvis
