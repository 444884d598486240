// Quoting untrusted text (a value from a file, a folder name) into an error message.
//
//   return DataLossError(path + ": line 3: expected a number, got " + QuoteForMessage(field));
//   // -> a.csv: line 3: expected a number, got "1e\n..." (wrapped into one line, cut short)
//
// The result is one printable line of bounded length whatever the input: it is double-quoted,
// '"' and '\' are escaped, control bytes and DEL become \n, \t, \r or \xNN, and text past
// `max_bytes` input bytes is cut with `..." (N bytes)` appended, so a 5 MB bad value in a file
// does not flood the terminal and a newline in it cannot fake a second message line. Bytes of
// 0x80 and above pass through unchanged, so UTF-8 names stay readable.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "parvis/core/export.h"

namespace parvis {

PARVIS_API std::string QuoteForMessage(std::string_view text, size_t max_bytes = 64);

}  // namespace parvis
