// The codecs behind include/parvis/io/image_io.h (private to the io module): one decoder per
// format (png.cc, jpeg.cc, pnm.cc, pfm.cc; image_io.cc picks one by the file's first bytes) and
// the helpers they share. The public writers (WritePng, WritePnm, WritePfm) live beside their
// decoder.
//
// Each decoder takes the whole file and the name that starts every message; it may assume the
// dispatch has checked the magic bytes (DecodePnm/DecodePfm: at least 2 bytes, "P5"/"P6" or
// "Pf"/"PF"; DecodePng: the 8-byte signature; DecodeJpeg: at least 3 bytes, FF D8), and applies
// every other rule of image_io.h itself. Reentrant, as the public functions.
#pragma once

#include <bit>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>

#include "parvis/core/image.h"
#include "parvis/core/status.h"
#include "parvis/io/image_io.h"
#include "parvis/core/message_text.h"

namespace parvis::internal {

Result<AnyImage> DecodePng(const std::string& path, std::string_view bytes);
Result<AnyImage> DecodeJpeg(const std::string& path, std::string_view bytes);
Result<AnyImage> DecodePnm(const std::string& path, std::string_view bytes);
Result<AnyImage> DecodePfm(const std::string& path, std::string_view bytes);

inline constexpr bool kHostLittleEndian = std::endian::native == std::endian::little;

template <typename T>
inline constexpr int kChannelsOf = PixelTraits<T>::kChannels;
template <typename T>
inline constexpr int kBitsOf = std::is_same_v<typename PixelTraits<T>::Channel, float>
                                   ? 32
                                   : static_cast<int>(8 * sizeof(typename PixelTraits<T>::Channel));

inline Status CheckFileImageSize(const std::string& path, int64_t w, int64_t h) {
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

// True when every pixel has R = G = B.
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

}  // namespace parvis::internal
