// The HOG model: the text format (3780 weights of a 64x128 window, then the bias), the file
// loader and the embedded INRIA people model. Contract in include/parvis/detect/hog.h.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "parvis/core/file_read.h"
#include "parvis/core/message_text.h"
#include "parvis/detect/hog.h"
#include "parvis_hog_people_default.h"

namespace parvis {

Result<HogModel> ParseHogModel(const std::string& text, const std::string& what) {
  constexpr size_t kNumbers = static_cast<size_t>(kHogDescriptorSize) + 1;
  std::vector<float> values;
  values.reserve(kNumbers);
  std::istringstream in(text);
  std::string line;
  int64_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream tokens(line);
    std::string tok;
    while (tokens >> tok) {
      errno = 0;
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      const std::string at = what + ": line " + std::to_string(line_no) + ": ";
      // A float weight: a value beyond float's range would become inf in the cast below.
      if (end == tok.c_str() || *end != '\0' || !std::isfinite(v) ||
          std::fabs(v) > std::numeric_limits<float>::max()) {
        return DataLossError(at + QuoteForMessage(tok) + " is not a finite number");
      }
      // Stop at the first surplus number: a 64 MiB file of numbers must not become 64 M floats.
      if (values.size() == kNumbers) {
        return DataLossError(what + ": a HOG model must have " + std::to_string(kNumbers) +
                             " numbers (3780 weights of a 64x128 window, then the bias), line " +
                             std::to_string(line_no) + " holds one more");
      }
      values.push_back(static_cast<float>(v));
    }
  }
  if (values.size() != kNumbers) {
    return DataLossError(what + ": a HOG model must have " + std::to_string(kNumbers) +
                         " numbers (3780 weights of a 64x128 window, then the bias), got " +
                         std::to_string(values.size()));
  }
  HogModel m;
  m.bias = values.back();
  values.pop_back();
  m.weights = std::move(values);
  return m;
}

Result<HogModel> LoadHogModel(const std::string& path) {
  Result<std::string> text = ReadFileBounded(path, kMaxTextFileBytes, "HOG model");
  if (!text.ok()) {
    if (text.status().code() == StatusCode::kNotFound) {
      return NotFoundError("HOG model " + path + ": cannot open (no such file)");
    }
    return Status(text.status().code(), "HOG model " + text.status().message());
  }
  return ParseHogModel(*text, "HOG model " + path);
}

const HogModel& DefaultPeopleHogModel() {
  static const HogModel model = [] {
    auto m = ParseHogModel(hog_embedded::kHogPeopleDefault, "embedded HOG people model");
    // The embedded text is checked by the tests; a failure here is a build defect.
    if (!m.ok()) std::abort();
    return std::move(*m);
  }();
  return model;
}
}  // namespace parvis
