// Reading point correspondences from a CSV file (the input of `parvis homography --matches`).
//
//   auto m = parvis::ReadMatchesCsv("matches.csv");
//   if (!m.ok()) return m.status();  // names the file, the line, the rule and the value
//   PARVIS_RETURN_IF_ERROR(parvis::EstimateHomography(*m, {}, executor, estimate, workspace));
//
// Format (docs/homography.md):
//  - Line 1 is the header `x1,y1,x2,y2` (spaces, tabs and a final '\r' ignored; a UTF-8 byte
//    order mark before it is skipped).
//  - Every other line that is not blank holds exactly 4 comma-separated fields x1,y1,x2,y2:
//    pixels, 0-based, image 1 then image 2. A field is a decimal number as std::from_chars reads
//    it (locale-independent; a leading '+' is allowed), with spaces and tabs around it ignored.
//  - Lines end with '\n' or "\r\n"; the last line need not end.
//  - Every value must be finite and within single precision (|v| <= FLT_MAX): NaN, inf and
//    1e400 are refused, not turned into a point that poisons the estimate.
//  - At most kMaxMatchesCsvRows correspondences.
// Errors: DataLoss naming `source` (the path), the line number, the rule and the offending
// value (quoted with QuoteForMessage, so a huge or binary field is cut short); ReadMatchesCsv
// adds the errors of ReadFileBounded (NotFound; InvalidArgument for a directory, a FIFO or a
// file over kMaxTextFileBytes; IoError). Whether there are enough correspondences for a
// homography is not the reader's business: EstimateHomography answers found = false
// (HomographyFailure::kTooFewCorrespondences, kIdenticalPoints) for too few or identical points.
// Thread-safety: reentrant.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/geometry/homography.h"

namespace parvis {

// RegisterImages produces at most FeatureOptions::max_features (<= 100000) matches; ten times
// that is far beyond any real matcher output and keeps a hostile file's parse (and the RANSAC
// stages after it: each scores every correspondence 192 times) bounded. The byte cap of the file
// alone would allow ~8 million rows of "0,0,0,0".
inline constexpr size_t kMaxMatchesCsvRows = 1000000;

// Parses the CSV text; `source` names it in messages (a path, "stdin").
PARVIS_API Result<PointCorrespondences> ParseMatchesCsv(std::string_view csv_text,
                                                        const std::string& source);

// ReadFileBounded(path, kMaxTextFileBytes, "matches CSV"), then ParseMatchesCsv.
PARVIS_API Result<PointCorrespondences> ReadMatchesCsv(const std::string& path);

// The CMP "homogr" matches file (Lebeda, Matas, Chum, BMVC 2012; ../shared/data/MANIFEST.md):
// one row per point pair, `x1 y1 1 x2 y2 1 flag`, fields separated by spaces or tabs, lines by
// '\n' or "\r\n", blank lines ignored. flag 0: a tentative match (the estimator's input, with
// outliers); flag 1: a hand-annotated validation point (the measure). The two 1 fields are the
// homogeneous coordinate and must be 1; flag must be 0 or 1; coordinates as ParseMatchesCsv's
// (finite, single precision); at most kMaxMatchesCsvRows rows in all. Errors: DataLoss naming
// `source`, the line, the rule and the value. Thread-safety: reentrant.
struct HomogrMatches {
  PointCorrespondences tentative;   // flag 0
  PointCorrespondences validation;  // flag 1
};
PARVIS_API Result<HomogrMatches> ParseHomogrMatches(std::string_view text,
                                                    const std::string& source);
// ReadFileBounded(path, kMaxTextFileBytes, "homogr matches"), then ParseHomogrMatches.
PARVIS_API Result<HomogrMatches> ReadHomogrMatches(const std::string& path);

}  // namespace parvis
