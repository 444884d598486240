// Limits checked on JSON text before it is parsed (platform files, meta.json, schedules).
//
//   PARVIS_RETURN_IF_ERROR(parvis::CheckJsonLimits(text, {}, path));
//   auto j = nlohmann::json::parse(text, nullptr, false);   // now bounded in depth and strings
//
// A parser's own recursion is not the only risk of a deeply nested document: printing a value
// (dump()), comparing or copying it recurses too, so 100k nested arrays overflow the stack far
// from the parser. The check is a plain scan of the text (no recursion, no allocation): nesting
// depth of [ and { outside strings, and the byte length of every string (key or value).
// Errors: DataLoss naming `source`, the limit and where (byte offset) it was passed.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "parvis/core/export.h"
#include "parvis/core/status.h"

namespace parvis {

struct JsonLimits {
  int max_depth = 32;                 // nested arrays/objects; parvis' own files need <= 4
  size_t max_string_bytes = 4096;     // one string's bytes between its quotes, escapes included
};

PARVIS_API Status CheckJsonLimits(std::string_view text, const JsonLimits& limits,
                                  const std::string& source);

}  // namespace parvis
