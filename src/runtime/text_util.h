// Small text helpers shared by the runtime module's readers and messages (private header).
#pragma once

#include <string>

namespace parvis::rtm::internal {

// s without leading and trailing spaces, tabs and newlines (sysfs values end in '\n').
inline std::string Trim(const std::string& s) {
  const char* ws = " \t\r\n";
  const size_t b = s.find_first_not_of(ws);
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(ws);
  return s.substr(b, e - b + 1);
}

}  // namespace parvis::rtm::internal
