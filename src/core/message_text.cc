#include "parvis/core/message_text.h"

#include <algorithm>
#include <cstdio>

namespace parvis {

std::string QuoteForMessage(std::string_view text, size_t max_bytes) {
  std::string out = "\"";
  const size_t shown = text.size() < max_bytes ? text.size() : max_bytes;
  for (size_t i = 0; i < shown; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (c < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\x%02x", c);
          out += buf;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  if (shown < text.size()) {
    out += "...\" (" + std::to_string(text.size()) + " bytes)";
  } else {
    out += '"';
  }
  return out;
}

std::string NumText(double v, int significant) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*g", std::clamp(significant, 1, 17), v);
  return buf;
}

std::string SizeText(int64_t width, int64_t height) {
  return std::to_string(width) + "x" + std::to_string(height);
}

std::string ListForMessage(const std::vector<std::string>& items, size_t max_bytes) {
  std::string out;
  size_t shown = 0;
  while (shown < items.size() && out.size() + 1 + items[shown].size() <= max_bytes) {
    out += " " + items[shown++];
  }
  if (shown < items.size()) out += " and " + std::to_string(items.size() - shown) + " more";
  return out;
}

}  // namespace parvis
