// Evaluation of box detections against ground truth: precision, recall and average precision
// at an IoU threshold, with greedy matching by score (PASCAL VOC style). Used by
// `parvis eval detect` and by the OpenCV oracle in bench/ so both are scored by the same code.
//
//   std::vector<parvis::ImageDetections> per_image = ...;   // detections + ground truth
//   auto m = parvis::EvaluateDetections(per_image, 0.5);      // Result<DetectionMetrics>
//
// Matching: all detections of all images sorted by score descending (ties: image index, then
// the order given); each takes the unmatched ground-truth box of its image with the largest
// IoU >= iou_threshold (true positive) or else is a false positive. Precision = TP / detections,
// recall = TP / ground-truth boxes (0 when a denominator is 0). AP = area under the precision-
// recall curve after making precision monotone (VOC 2010+ "all points"): sum over recall steps
// of (r_i - r_{i-1}) * max_{j >= i} p_j.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/core/status.h"

namespace parvis {

struct Box {
  double x = 0, y = 0, w = 0, h = 0;  // top-left corner and size, pixels
};

struct ScoredBox {
  Box box;
  double score = 0;
};

struct ImageDetections {
  std::vector<ScoredBox> detections;
  std::vector<Box> ground_truth;
};

struct DetectionMetrics {
  int images = 0;
  int gt_boxes = 0;
  int detections = 0;
  int true_positives = 0;
  double precision = 0;
  double recall = 0;
  double average_precision = 0;
};

// Intersection over union; 0 when either box has no area.
PARVIS_API double BoxIou(const Box& a, const Box& b);

// Fails on iou_threshold outside (0, 1], a box with negative or non-finite size, or a
// non-finite score.
PARVIS_API Result<DetectionMetrics> EvaluateDetections(const std::vector<ImageDetections>& images,
                                                       double iou_threshold = 0.5);

// Annotations CSV: `file,x,y,w,h` rows (a first line starting with "file" is a header and
// skipped; blank lines skipped; "\r\n" accepted): for each file the list of its boxes, files in
// order of first appearance. Rules: exactly 5 cells; file 1..4096 bytes, no control characters;
// x, y, w, h finite numbers (strtod syntax, spaces around allowed), w, h >= 0. DataLoss on a
// broken rule, naming `source`, the line, the cell and its value (quoted, cut at 64 bytes);
// NaN, inf and overflowing values are "not a finite number". Never throws; thread-safe.
struct AnnotatedFile {
  std::string file;
  std::vector<Box> boxes;
};
PARVIS_API Result<std::vector<AnnotatedFile>> ParseBoxAnnotations(std::string_view csv_text,
                                                                  const std::string& source);
// ReadFileBounded(csv_path, kMaxTextFileBytes) then ParseBoxAnnotations: NotFound for a missing
// file, InvalidArgument for one that is not a regular file or too large.
PARVIS_API Result<std::vector<AnnotatedFile>> ReadBoxAnnotations(const std::string& csv_path);

}  // namespace parvis
