// Precision / recall / average precision of box detections (contract in detection_eval.h).
#include "parvis/detect/detection_eval.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <map>

#include "parvis/core/file_read.h"
#include "parvis/core/message_text.h"

namespace parvis {
namespace {

constexpr size_t kMaxAnnotatedFileNameBytes = 4096;

enum class NumberParse { kOk, kNotANumber, kNotFinite };

// A whole cell as a double (spaces and tabs around it allowed): kNotFinite for nan, inf and
// values that overflow a double (1e400), kNotANumber for anything else that is not all number.
NumberParse ParseFiniteDouble(std::string_view cell, double* out) {
  const size_t b = cell.find_first_not_of(" \t");
  if (b == std::string_view::npos) return NumberParse::kNotANumber;
  const size_t e = cell.find_last_not_of(" \t");
  const std::string text(cell.substr(b, e - b + 1));
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0') return NumberParse::kNotANumber;
  if (!std::isfinite(v)) return NumberParse::kNotFinite;
  *out = v;
  return NumberParse::kOk;
}

bool ValidBox(const Box& b) {
  return std::isfinite(b.x) && std::isfinite(b.y) && std::isfinite(b.w) && std::isfinite(b.h) &&
         b.w >= 0 && b.h >= 0;
}

}  // namespace

double BoxIou(const Box& a, const Box& b) {
  const double ix = std::max(0.0, std::min(a.x + a.w, b.x + b.w) - std::max(a.x, b.x));
  const double iy = std::max(0.0, std::min(a.y + a.h, b.y + b.h) - std::max(a.y, b.y));
  const double inter = ix * iy;
  const double uni = a.w * a.h + b.w * b.h - inter;
  return uni > 0 ? inter / uni : 0.0;
}

Result<DetectionMetrics> EvaluateDetections(const std::vector<ImageDetections>& images,
                                            double iou_threshold) {
  if (!(iou_threshold > 0.0 && iou_threshold <= 1.0)) {
    return InvalidArgumentError("EvaluateDetections: iou_threshold must be in (0, 1], got " +
                                std::to_string(iou_threshold));
  }
  struct Det {
    double score;
    int image, index;
  };
  std::vector<Det> all;
  DetectionMetrics m;
  m.images = static_cast<int>(images.size());
  for (int i = 0; i < m.images; ++i) {
    const ImageDetections& im = images[i];
    for (const Box& g : im.ground_truth) {
      if (!ValidBox(g)) {
        return InvalidArgumentError("EvaluateDetections: image " + std::to_string(i) +
                                    ": ground-truth boxes must have finite coordinates and "
                                    "sizes >= 0");
      }
    }
    for (int k = 0; k < static_cast<int>(im.detections.size()); ++k) {
      const ScoredBox& d = im.detections[k];
      if (!ValidBox(d.box) || !std::isfinite(d.score)) {
        return InvalidArgumentError("EvaluateDetections: image " + std::to_string(i) +
                                    ": detections must have finite coordinates and scores and "
                                    "sizes >= 0");
      }
      all.push_back({d.score, i, k});
    }
    m.gt_boxes += static_cast<int>(im.ground_truth.size());
  }
  std::stable_sort(all.begin(), all.end(), [](const Det& a, const Det& b) {
    if (a.score != b.score) return a.score > b.score;
    return a.image < b.image;
  });
  std::vector<std::vector<bool>> used(images.size());
  for (size_t i = 0; i < images.size(); ++i) used[i].assign(images[i].ground_truth.size(), false);
  std::vector<double> precision, recall;
  int tp = 0;
  for (size_t n = 0; n < all.size(); ++n) {
    const Det& d = all[n];
    const Box& box = images[d.image].detections[d.index].box;
    const auto& gt = images[d.image].ground_truth;
    int best = -1;
    double best_iou = iou_threshold;
    for (int g = 0; g < static_cast<int>(gt.size()); ++g) {
      if (used[d.image][g]) continue;
      const double iou = BoxIou(box, gt[g]);
      if (iou >= best_iou && (best < 0 || iou > best_iou)) best = g, best_iou = iou;
    }
    if (best >= 0) used[d.image][best] = true, ++tp;
    precision.push_back(static_cast<double>(tp) / (n + 1));
    recall.push_back(m.gt_boxes > 0 ? static_cast<double>(tp) / m.gt_boxes : 0.0);
  }
  m.detections = static_cast<int>(all.size());
  m.true_positives = tp;
  m.precision = m.detections > 0 ? static_cast<double>(tp) / m.detections : 0.0;
  m.recall = m.gt_boxes > 0 ? static_cast<double>(tp) / m.gt_boxes : 0.0;
  // All-points AP: monotone precision envelope from the right, summed over recall steps.
  for (int i = static_cast<int>(precision.size()) - 2; i >= 0; --i) {
    precision[i] = std::max(precision[i], precision[i + 1]);
  }
  double ap = 0, prev_recall = 0;
  for (size_t i = 0; i < precision.size(); ++i) {
    ap += (recall[i] - prev_recall) * precision[i];
    prev_recall = recall[i];
  }
  m.average_precision = ap;
  return m;
}

Result<std::vector<AnnotatedFile>> ParseBoxAnnotations(std::string_view csv_text,
                                                       const std::string& source) {
  std::vector<AnnotatedFile> files;
  std::map<std::string, size_t, std::less<>> index;
  int64_t line_no = 0;
  size_t pos = 0;
  while (pos < csv_text.size()) {
    size_t eol = csv_text.find('\n', pos);
    if (eol == std::string_view::npos) eol = csv_text.size();
    std::string_view line = csv_text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty() || (line_no == 1 && line.substr(0, 4) == "file")) continue;
    const std::string where = source + ": line " + std::to_string(line_no) + ": ";
    std::string_view cells[5];
    size_t n = 0, start = 0;
    for (;;) {
      const size_t comma = line.find(',', start);
      const std::string_view cell = line.substr(
          start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
      if (n < 5) cells[n] = cell;
      ++n;
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (n != 5 || cells[0].empty()) {
      return DataLossError(where + "expected 5 cells file,x,y,w,h, got " + std::to_string(n) +
                           " in " + QuoteForMessage(line));
    }
    if (cells[0].size() > kMaxAnnotatedFileNameBytes ||
        std::any_of(cells[0].begin(), cells[0].end(),
                    [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; })) {
      return DataLossError(where + "the file name must be 1.." +
                           std::to_string(kMaxAnnotatedFileNameBytes) +
                           " bytes without control characters, got " + QuoteForMessage(cells[0]));
    }
    static constexpr const char* kCell[] = {"x", "y", "w", "h"};
    double v[4];
    for (int i = 0; i < 4; ++i) {
      const std::string_view cell = cells[i + 1];
      const NumberParse p = ParseFiniteDouble(cell, &v[i]);
      if (p == NumberParse::kNotFinite) {
        return DataLossError(where + kCell[i] + " " + QuoteForMessage(cell) +
                             " is not a finite number");
      }
      if (p == NumberParse::kNotANumber) {
        return DataLossError(where + kCell[i] + " " + QuoteForMessage(cell) + " is not a number");
      }
      if (i >= 2 && v[i] < 0) {
        return DataLossError(where + kCell[i] + " " + QuoteForMessage(cell) +
                             " is not a valid size (>= 0)");
      }
    }
    auto it = index.find(cells[0]);
    if (it == index.end()) {
      it = index.emplace(std::string(cells[0]), files.size()).first;
      files.push_back({std::string(cells[0]), {}});
    }
    files[it->second].boxes.push_back({v[0], v[1], v[2], v[3]});
  }
  return files;
}

Result<std::vector<AnnotatedFile>> ReadBoxAnnotations(const std::string& path) {
  Result<std::string> text = ReadFileBounded(path, kMaxTextFileBytes, "annotations file");
  if (!text.ok()) return text.status();
  return ParseBoxAnnotations(*text, path);
}

}  // namespace parvis
