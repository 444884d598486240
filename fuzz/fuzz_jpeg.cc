// libFuzzer target: the JPEG decoder (DecodeImage with the SOI marker FF D8 forced).
// docs/fuzzing.md.
#include <string>

#include "image_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string bytes(parvis::fuzz::AsText(data, size));
  if (bytes.empty()) bytes.push_back('\xff');
  bytes[0] = '\xff';
  if (bytes.size() >= 2) bytes[1] = '\xd8';
  parvis::fuzz::DecodeAndCheck(bytes, parvis::ImageFileFormat::kJpeg,
                               parvis::ImageFileFormat::kJpeg, /*max_alloc_per_byte=*/0);
  return 0;
}
