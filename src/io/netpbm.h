// The Netpbm-style text headers shared by PNM (P5/P6, pnm.cc) and PFM (Pf/PF, pfm.cc), private
// to the io module: HeaderParser reads "magic, whitespace, width, height, last field, one
// whitespace" and words its errors as image_io.h promises ("<path>: bad header: ... at byte N",
// "<path>: truncated: the file ends in the header, before ..."); NetpbmHeader writes one.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "parvis/core/status.h"

namespace parvis::internal {

inline bool IsSpace(unsigned char c) {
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

inline std::string NetpbmHeader(const char* magic, int w, int h, const char* last) {
  return std::string(magic) + "\n" + std::to_string(w) + " " + std::to_string(h) + "\n" + last +
         "\n";
}

}  // namespace parvis::internal
