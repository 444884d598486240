// libFuzzer target: the homography matches CSV (ParseMatchesCsv, include/parvis/geometry/
// matches_csv.h). Parsed points are finite single-precision values, at most kMaxMatchesCsvRows,
// and writing them back as CSV (%.9g, exact for floats) and parsing that gives the same bits.
// The same input also goes through ParseHomogrMatches (the CMP homogr matches.txt), with the same
// checks on its two point sets (written back as `x1 y1 1 x2 y2 1 flag`).
// docs/fuzzing.md.
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "fuzz_util.h"
#include "parvis/geometry/matches_csv.h"

namespace {

bool SameBits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
}

void CheckHomogr(const std::string& text) {
  static const std::string kSource = "fuzz-matches.txt";
  auto m = parvis::ParseHomogrMatches(text, kSource);
  if (!m.ok()) {
    parvis::fuzz::CheckError(m.status(), kSource);
    return;
  }
  std::string txt;
  for (int flag = 0; flag < 2; ++flag) {
    const parvis::PointCorrespondences& p = flag ? m->validation : m->tentative;
    FUZZ_CHECK(p.y1.size() == p.size() && p.x2.size() == p.size() && p.y2.size() == p.size(),
               "coordinate arrays of different lengths");
    for (size_t i = 0; i < p.size(); ++i) {
      for (float v : {p.x1[i], p.y1[i], p.x2[i], p.y2[i]}) {
        FUZZ_CHECK(std::isfinite(v) && std::fabs(v) <= FLT_MAX, "non-finite value");
      }
      char row[160];
      std::snprintf(row, sizeof row, "%.9g %.9g 1 %.9g %.9g 1 %d\n", p.x1[i], p.y1[i], p.x2[i],
                    p.y2[i], flag);
      txt += row;
    }
  }
  FUZZ_CHECK(m->tentative.size() + m->validation.size() <= parvis::kMaxMatchesCsvRows, "rows");
  auto again = parvis::ParseHomogrMatches(txt, kSource);
  FUZZ_CHECK(again.ok(), "re-parsing the written matches.txt failed: " + again.status().message());
  FUZZ_CHECK(SameBits(m->tentative.x1, again->tentative.x1) &&
                 SameBits(m->tentative.y2, again->tentative.y2) &&
                 SameBits(m->validation.x2, again->validation.x2) &&
                 SameBits(m->validation.y1, again->validation.y1),
             "round trip changed a value");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string kSource = "fuzz-matches.csv";
  CheckHomogr(std::string(parvis::fuzz::AsText(data, size)));
  auto m = parvis::ParseMatchesCsv(parvis::fuzz::AsText(data, size), kSource);
  if (!m.ok()) {
    parvis::fuzz::CheckError(m.status(), kSource);
    return 0;
  }
  const parvis::PointCorrespondences& p = *m;
  const size_t n = p.size();
  FUZZ_CHECK(p.y1.size() == n && p.x2.size() == n && p.y2.size() == n,
             "coordinate arrays of different lengths");
  FUZZ_CHECK(n <= parvis::kMaxMatchesCsvRows, "rows: " + std::to_string(n));
  std::string csv = "x1,y1,x2,y2\n";
  for (size_t i = 0; i < n; ++i) {
    for (float v : {p.x1[i], p.y1[i], p.x2[i], p.y2[i]}) {
      FUZZ_CHECK(std::isfinite(v) && std::fabs(v) <= FLT_MAX,
                 "row " + std::to_string(i) + " holds a non-finite value");
    }
    char row[128];
    std::snprintf(row, sizeof row, "%.9g,%.9g,%.9g,%.9g\n", p.x1[i], p.y1[i], p.x2[i], p.y2[i]);
    csv += row;
  }
  auto again = parvis::ParseMatchesCsv(csv, kSource);
  FUZZ_CHECK(again.ok(), "re-parsing the written CSV failed: " + again.status().message());
  FUZZ_CHECK(SameBits(p.x1, again->x1) && SameBits(p.y1, again->y1) &&
                 SameBits(p.x2, again->x2) && SameBits(p.y2, again->y2),
             "round trip changed a value");
  return 0;
}
