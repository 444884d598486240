// PGM/PPM (binary P5/P6): DecodePnm (codecs.h) and the WritePnm overloads (image_io.h).
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <utility>

#include "io/codecs.h"
#include "io/netpbm.h"
#include "parvis/core/file_write.h"
#include "parvis/io/image_io.h"

namespace parvis {
namespace internal {
namespace {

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

}  // namespace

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

namespace {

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

}  // namespace
}  // namespace internal

Status WritePnm(const std::string& path, ImageView<const uint8_t> img) {
  return internal::WritePnmImpl(path, img);
}
Status WritePnm(const std::string& path, ImageView<const uint16_t> img) {
  return internal::WritePnmImpl(path, img);
}
Status WritePnm(const std::string& path, ImageView<const Rgb8> img) {
  return internal::WritePnmImpl(path, img);
}
Status WritePnm(const std::string& path, ImageView<const Rgb16> img) {
  return internal::WritePnmImpl(path, img);
}

}  // namespace parvis
