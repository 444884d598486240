#include "parvis/geometry/matches_csv.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <system_error>

#include "parvis/core/file_read.h"
#include "parvis/core/message_text.h"

namespace parvis {
namespace {

constexpr std::string_view kHeader = "x1,y1,x2,y2";
constexpr std::array<const char*, 4> kFieldNames = {"x1", "y1", "x2", "y2"};

std::string_view TrimBlanks(std::string_view s) {
  const size_t b = s.find_first_not_of(" \t");
  if (b == std::string_view::npos) return {};
  const size_t e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

// One line of `text` from `pos` (without its '\n' and a final '\r'); pos moves past it.
std::string_view NextLine(std::string_view text, size_t& pos) {
  const size_t nl = text.find('\n', pos);
  const size_t end = nl == std::string_view::npos ? text.size() : nl;
  std::string_view line = text.substr(pos, end - pos);
  pos = nl == std::string_view::npos ? text.size() : nl + 1;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  return line;
}

// The message prefix "<source>: line <n>: ".
std::string At(const std::string& source, size_t lineno) {
  return source + ": line " + std::to_string(lineno) + ": ";
}

// One coordinate field; `field` is already trimmed.
Result<float> ParseCoordinate(std::string_view field, const char* name, const std::string& source,
                              size_t lineno) {
  if (field.empty()) return DataLossError(At(source, lineno) + name + " is empty");
  std::string_view digits = field;
  // std::from_chars takes no leading '+'; a '+' before a sign stays and is refused below.
  if (digits.size() > 1 && digits[0] == '+' && digits[1] != '-' && digits[1] != '+') {
    digits.remove_prefix(1);
  }
  double v = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
  // Out of range or not, a field with bytes after the number is no number.
  if (ec == std::errc::invalid_argument || end != digits.data() + digits.size()) {
    return DataLossError(At(source, lineno) + name + " is not a number: " + QuoteForMessage(field));
  }
  if (ec == std::errc::result_out_of_range) {
    return DataLossError(At(source, lineno) + name + " = " + QuoteForMessage(field) +
                         " is out of the range of double");
  }
  if (ec != std::errc()) {
    return DataLossError(At(source, lineno) + name + " is not a number: " + QuoteForMessage(field));
  }
  if (!std::isfinite(v)) {
    return DataLossError(At(source, lineno) + name +
                         " is not a finite number: " + QuoteForMessage(field));
  }
  if (!(std::abs(v) <= std::numeric_limits<float>::max())) {
    return DataLossError(At(source, lineno) + name + " = " + QuoteForMessage(field) +
                         ": coordinates must be finite single-precision numbers (|v| <= " +
                         std::to_string(std::numeric_limits<float>::max()) + ")");
  }
  return static_cast<float>(v);
}

}  // namespace

Result<PointCorrespondences> ParseMatchesCsv(std::string_view text, const std::string& source) {
  if (text.empty()) return DataLossError(source + ": empty, expected the header x1,y1,x2,y2");
  size_t pos = 0;
  std::string_view first = NextLine(text, pos);
  constexpr std::string_view kBom = "\xEF\xBB\xBF";
  if (first.substr(0, kBom.size()) == kBom) first.remove_prefix(kBom.size());
  std::string header(first);
  header.erase(
      std::remove_if(header.begin(), header.end(), [](char c) { return c == ' ' || c == '\t'; }),
      header.end());
  if (header != kHeader) {
    return DataLossError(source + ": line 1 must be the header x1,y1,x2,y2, got " +
                         QuoteForMessage(first));
  }
  PointCorrespondences m;
  // One reservation from the line count (bounded by the row cap) instead of regrowing.
  const size_t lines = static_cast<size_t>(std::count(text.begin() + pos, text.end(), '\n')) + 1;
  const size_t rows = std::min(lines, kMaxMatchesCsvRows);
  for (auto* v : {&m.x1, &m.y1, &m.x2, &m.y2}) v->reserve(rows);
  for (size_t lineno = 2; pos < text.size(); ++lineno) {
    const std::string_view line = NextLine(text, pos);
    if (TrimBlanks(line).empty()) continue;
    std::array<std::string_view, 4> fields;
    size_t count = 0, start = 0;
    for (;;) {
      const size_t comma = line.find(',', start);
      const std::string_view f = line.substr(
          start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
      if (count < fields.size()) fields[count] = TrimBlanks(f);
      ++count;
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (count != fields.size()) {
      return DataLossError(At(source, lineno) +
                           "must hold 4 comma-separated numbers "
                           "x1,y1,x2,y2, got " +
                           std::to_string(count) + " field(s): " + QuoteForMessage(line));
    }
    std::array<float, 4> v{};
    for (size_t i = 0; i < v.size(); ++i) {
      auto c = ParseCoordinate(fields[i], kFieldNames[i], source, lineno);
      if (!c.ok()) return c.status();
      v[i] = *c;
    }
    if (m.size() >= kMaxMatchesCsvRows) {
      return DataLossError(At(source, lineno) + "more than " + std::to_string(kMaxMatchesCsvRows) +
                           " correspondences, the most a matches CSV may hold");
    }
    m.Add(v[0], v[1], v[2], v[3]);
  }
  return m;
}

Result<HomogrMatches> ParseHomogrMatches(std::string_view text, const std::string& source) {
  static constexpr std::array<const char*, 7> kNames = {"x1", "y1", "w1", "x2", "y2", "w2", "flag"};
  HomogrMatches out;
  size_t pos = 0, rows = 0;
  for (size_t lineno = 1; pos < text.size(); ++lineno) {
    const std::string_view line = NextLine(text, pos);
    std::array<float, 7> v{};
    size_t count = 0, i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      if (i == line.size()) break;
      size_t e = i;
      while (e < line.size() && line[e] != ' ' && line[e] != '\t') ++e;
      const std::string_view field = line.substr(i, e - i);
      if (count >= v.size()) {
        return DataLossError(
            At(source, lineno) +
            "must hold 7 fields x1 y1 1 x2 y2 1 flag, got more: " + QuoteForMessage(line));
      }
      auto c = ParseCoordinate(field, kNames[count], source, lineno);
      if (!c.ok()) return c.status();
      v[count++] = *c;
      i = e;
    }
    if (count == 0) continue;  // blank line
    if (count != v.size()) {
      return DataLossError(At(source, lineno) + "must hold 7 fields x1 y1 1 x2 y2 1 flag, got " +
                           std::to_string(count) + ": " + QuoteForMessage(line));
    }
    if (v[2] != 1 || v[5] != 1) {
      return DataLossError(At(source, lineno) + "the homogeneous fields 3 and 6 must be 1, got " +
                           QuoteForMessage(line));
    }
    if (v[6] != 0 && v[6] != 1) {
      return DataLossError(At(source, lineno) +
                           "flag must be 0 (tentative) or 1 (validation), "
                           "got " +
                           NumText(v[6], 9));
    }
    if (++rows > kMaxMatchesCsvRows) {
      return DataLossError(At(source, lineno) + "more than " + std::to_string(kMaxMatchesCsvRows) +
                           " rows, the most a matches file may hold");
    }
    (v[6] == 0 ? out.tentative : out.validation).Add(v[0], v[1], v[3], v[4]);
  }
  return out;
}

Result<HomogrMatches> ReadHomogrMatches(const std::string& path) {
  auto text = ReadFileBounded(path, kMaxTextFileBytes, "homogr matches");
  if (!text.ok()) return text.status();
  return ParseHomogrMatches(*text, path);
}

Result<PointCorrespondences> ReadMatchesCsv(const std::string& path) {
  auto text = ReadFileBounded(path, kMaxTextFileBytes, "matches CSV");
  if (!text.ok()) return text.status();
  return ParseMatchesCsv(*text, path);
}

}  // namespace parvis
