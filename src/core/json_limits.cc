#include "parvis/core/json_limits.h"

namespace parvis {

Status CheckJsonLimits(std::string_view text, const JsonLimits& limits,
                       const std::string& source) {
  int depth = 0;
  bool in_string = false;
  size_t string_start = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;  // the escaped character cannot end the string
      } else if (c == '"') {
        in_string = false;
        continue;
      }
      // Bytes of the string so far, up to and including text[i].
      if (i + 1 - string_start > limits.max_string_bytes) {
        return DataLossError(source + ": a JSON string starting at byte " +
                             std::to_string(string_start) + " is longer than " +
                             std::to_string(limits.max_string_bytes) + " bytes");
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
      string_start = i + 1;
    } else if (c == '[' || c == '{') {
      if (++depth > limits.max_depth) {
        return DataLossError(source + ": JSON nested deeper than " +
                             std::to_string(limits.max_depth) + " levels (at byte " +
                             std::to_string(i) + ")");
      }
    } else if (c == ']' || c == '}') {
      // Unbalanced brackets are the parser's to report; a stray closer must not buy extra depth.
      if (depth > 0) --depth;
    }
  }
  return Status::Ok();
}

}  // namespace parvis
