// Precision / recall / average precision of box detections (contract in detection_eval.h).
#include "parvis/detect/detection_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

namespace parvis {
namespace {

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

Result<std::vector<AnnotatedFile>> ReadBoxAnnotations(const std::string& path) {
  std::ifstream f(path);
  if (!f) return NotFoundError(path + ": cannot open annotations");
  std::vector<AnnotatedFile> files;
  std::map<std::string, size_t> index;
  std::string line;
  int line_no = 0;
  while (std::getline(f, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || (line_no == 1 && line.rfind("file", 0) == 0)) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (cells.size() != 5 || cells[0].empty()) {
      return DataLossError(path + ": line " + std::to_string(line_no) +
                           ": expected file,x,y,w,h, got '" + line + "'");
    }
    double v[4];
    for (int i = 0; i < 4; ++i) {
      char* end = nullptr;
      v[i] = std::strtod(cells[i + 1].c_str(), &end);
      if (end == cells[i + 1].c_str() || *end != '\0' || !std::isfinite(v[i]) ||
          (i >= 2 && v[i] < 0)) {
        return DataLossError(path + ": line " + std::to_string(line_no) + ": '" + cells[i + 1] +
                             "' is not a valid " + (i < 2 ? "coordinate" : "size (>= 0)"));
      }
    }
    auto [it, fresh] = index.try_emplace(cells[0], files.size());
    if (fresh) files.push_back({cells[0], {}});
    files[it->second].boxes.push_back({v[0], v[1], v[2], v[3]});
  }
  if (f.bad()) return IoError(path + ": read failed");
  return files;
}

}  // namespace parvis
