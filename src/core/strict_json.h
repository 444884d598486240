// Strict JSON parsing for parvis' input files (private header: nlohmann types never reach the
// public headers). Used by the platform files (runtime), meta.json (stereo) and anything else
// that reads JSON an attacker may have written.
//
//   Result<nlohmann::json> j = parvis::internal::ParseStrictJson(text, path);
//   if (!j.ok()) return j.status();             // DataLoss naming `path`
//   ... JsonForMessage(value) in every message that echoes a value ...
//
// ParseStrictJson:
// - runs CheckJsonLimits first (depth and string length), so no later dump(), copy or compare
//   can recurse deep enough to overflow the stack;
// - refuses a key given twice in one object (nlohmann keeps the last one silently);
// - never lets an exception out: parse errors, number overflow (1e400 is out_of_range 406),
//   bad_alloc all become DataLoss with a length-capped message.
// Header-only so that each module that links nlohmann privately can use it without the core
// library depending on nlohmann.
#pragma once

#include <cstdint>
#include <exception>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <unordered_set>
#include <vector>

#include "parvis/core/json_limits.h"
#include "parvis/core/message_text.h"
#include "parvis/core/status.h"

namespace parvis::internal {

// A JSON value for an error message: compact, ASCII only (control bytes and non-ASCII escaped,
// invalid UTF-8 replaced), one line, cut after `max_bytes` with "... (N bytes)". Never throws.
inline std::string JsonForMessage(const nlohmann::json& v, size_t max_bytes = 64) {
  try {
    std::string s =
        v.dump(-1, ' ', /*ensure_ascii=*/true, nlohmann::json::error_handler_t::replace);
    if (s.size() > max_bytes) {
      const size_t n = s.size();
      s.resize(max_bytes);
      s += "... (" + std::to_string(n) + " bytes)";
    }
    return s;
  } catch (...) {
    return "(a value that cannot be shown)";
  }
}

// Parses `text` as one JSON document under `limits`; see the file comment. `source` names the
// text in messages (a path, "built-in platform ...").
inline Result<nlohmann::json> ParseStrictJson(std::string_view text, const std::string& source,
                                              const JsonLimits& limits = {}) {
  PARVIS_RETURN_IF_ERROR(CheckJsonLimits(text, limits, source));
  try {
    // One set of keys per open object; keys always belong to the innermost open object.
    std::vector<std::unordered_set<std::string>> open_objects;
    std::string duplicate;
    bool has_duplicate = false;
    auto callback = [&](int /*depth*/, nlohmann::json::parse_event_t event,
                        nlohmann::json& parsed) {
      using E = nlohmann::json::parse_event_t;
      if (event == E::object_start) {
        open_objects.emplace_back();
      } else if (event == E::object_end) {
        if (!open_objects.empty()) open_objects.pop_back();
      } else if (event == E::key && !open_objects.empty() && parsed.is_string()) {
        const std::string& key = parsed.get_ref<const std::string&>();
        if (!open_objects.back().insert(key).second && !has_duplicate) {
          has_duplicate = true;
          duplicate = key;
        }
      }
      return true;
    };
    nlohmann::json j = nlohmann::json::parse(text.begin(), text.end(), callback,
                                             /*allow_exceptions=*/true);
    if (has_duplicate) {
      return DataLossError(source + ": key " + QuoteForMessage(duplicate) +
                           " appears twice in one object (each key at most once)");
    }
    return j;
  } catch (const nlohmann::json::exception& e) {
    return DataLossError(source + ": not valid JSON: " + QuoteForMessage(e.what(), 160));
  } catch (const std::bad_alloc&) {
    return DataLossError(source + ": out of memory parsing the JSON text (" +
                         std::to_string(text.size()) + " bytes)");
  } catch (const std::exception& e) {
    return DataLossError(source + ": not valid JSON: " + QuoteForMessage(e.what(), 160));
  }
}

// The integer in `v` if it is a JSON integer in [lo, hi], checked before any conversion (so
// 4294967312 is refused, not wrapped to 16); false for floats (2.0 included), other types and
// out-of-range values.
inline bool JsonInteger(const nlohmann::json& v, int64_t lo, int64_t hi, int64_t* out) {
  if (v.is_number_unsigned()) {
    const uint64_t u = v.get<uint64_t>();
    if (hi < 0 || u > static_cast<uint64_t>(hi)) return false;
    const auto s = static_cast<int64_t>(u);
    if (s < lo) return false;
    *out = s;
    return true;
  }
  if (v.is_number_integer()) {
    const int64_t s = v.get<int64_t>();
    if (s < lo || s > hi) return false;
    *out = s;
    return true;
  }
  return false;
}

// "integer", "number", "string", ... for messages.
inline std::string JsonTypeName(const nlohmann::json& v) {
  if (v.is_number_integer()) return "integer";
  if (v.is_number()) return "number";
  return v.type_name();
}

}  // namespace parvis::internal
