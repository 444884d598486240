// Text for error messages: quoting untrusted text (a value from a file, a folder name), and
// the numbers and sizes every message shows, written one way everywhere.
//
//   NumText(0.5) -> "0.5"; NumText(1e-300) -> "1e-300"; NumText(0.1, 17) -> "0.10000000000000001"
//   SizeText(640, 480) -> "640x480"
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
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "parvis/core/export.h"

namespace parvis {

PARVIS_API std::string QuoteForMessage(std::string_view text, size_t max_bytes = 64);

// v with `significant` significant digits, printf %.*g (the default 6 is what std::ostream
// prints); significant is clamped to [1, 17].
PARVIS_API std::string NumText(double v, int significant = 6);

// "WxH".
PARVIS_API std::string SizeText(int64_t width, int64_t height);

// `items` in order, each preceded by one space, as many as fit in `max_bytes`, then
// " and N more" for those left out; "" for none. However many hostile entries a folder holds and
// however long each is, the result stays under max_bytes + 32 bytes and on one line if the items
// are (quote untrusted text with QuoteForMessage first).
//   ListForMessage({"aa", "bb", "cc"}, 7) -> " aa bb and 1 more"
PARVIS_API std::string ListForMessage(const std::vector<std::string>& items,
                                      size_t max_bytes = 160);

}  // namespace parvis
