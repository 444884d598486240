// errno as text, reentrant: the one helper core's file readers and writers share (private header).
#pragma once

#include <cstring>
#include <string>

namespace parvis::internal {

// GNU strerror_r returns the message, XSI strerror_r fills the buffer; accept either, because
// plain strerror is not thread-safe and the I/O functions promise reentrancy.
[[maybe_unused]] inline const char* StrerrorResult(int /*rc*/, const char* buf) { return buf; }
[[maybe_unused]] inline const char* StrerrorResult(const char* msg, const char* /*buf*/) {
  return msg;
}

inline std::string ErrnoText(int err) {
  if (err == 0) return "unknown error";
  char buf[256] = "";
  return StrerrorResult(strerror_r(err, buf, sizeof buf), buf);
}

}  // namespace parvis::internal
