// libFuzzer target: the PNG decoder (DecodeImage with the PNG signature forced). docs/fuzzing.md.
#include <string>

#include "image_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static constexpr char kSig[8] = {'\x89', 'P', 'N', 'G', '\r', '\n', '\x1a', '\n'};
  std::string bytes(parvis::fuzz::AsText(data, size));
  // Shorter inputs keep their length (the "truncated signature" branch); longer ones get the
  // signature over their first 8 bytes, so mutations there are not wasted on other formats.
  for (size_t i = 0; i < bytes.size() && i < sizeof kSig; ++i) bytes[i] = kSig[i];
  if (bytes.empty()) bytes.assign(kSig, 1);
  // Deflate expands at most ~1032:1, a 1-bit palette index becomes 3 bytes (x24), and a 1-pixel
  // row becomes a 64-byte aligned stride: 65536 bytes per input byte is more than data can hold.
  parvis::fuzz::DecodeAndCheck(bytes, parvis::ImageFileFormat::kPng,
                               parvis::ImageFileFormat::kPng, /*max_alloc_per_byte=*/65536);
  return 0;
}
