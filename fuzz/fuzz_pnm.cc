// libFuzzer target: the PGM/PPM (P5/P6) and PFM (Pf/PF) decoders. The first byte is forced to
// 'P' and the second to one of 5, 6, f, F (kept when it already is one, else chosen by its value),
// so every input reaches one of the four netpbm-family decoders. docs/fuzzing.md.
#include <cstring>
#include <string>

#include "image_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2) return 0;  // "P" alone is the unknown-format branch, not a netpbm decoder
  std::string bytes(parvis::fuzz::AsText(data, size));
  static constexpr char kTypes[4] = {'5', '6', 'f', 'F'};
  bytes[0] = 'P';
  if (std::memchr(kTypes, bytes[1], sizeof kTypes) == nullptr) {
    bytes[1] = kTypes[static_cast<unsigned char>(bytes[1]) % 4];
  }
  parvis::fuzz::DecodeAndCheck(bytes, parvis::ImageFileFormat::kPnm,
                               parvis::ImageFileFormat::kPfm,
                               // Raw samples: at most one 64-byte aligned row per sample byte.
                               /*max_alloc_per_byte=*/256);
  return 0;
}
