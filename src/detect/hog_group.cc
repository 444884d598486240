// Grouping of HOG window hits into detections (OpenCV groupRectangles: union of similar hits,
// the mean box of each group of more than group_threshold hits, groups inside a stronger one
// dropped). Contract in include/parvis/detect/hog.h.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "parvis/core/message_text.h"
#include "parvis/detect/hog.h"

namespace parvis {

Status CheckHogGroupOptions(const HogGroupOptions& o) {
  if (o.group_threshold < 0) {
    return InvalidArgumentError("GroupHogHits: group_threshold must be >= 0, got " +
                                std::to_string(o.group_threshold));
  }
  if (!(o.group_eps >= 0.0 && o.group_eps <= 1.0)) {
    return InvalidArgumentError("GroupHogHits: group_eps must be in [0, 1], got " +
                                NumText(o.group_eps));
  }
  return Status::Ok();
}

Status GroupHogHits(const std::vector<HogDetection>& hits, const HogGroupOptions& options,
                    std::vector<HogDetection>& groups) {
  PARVIS_RETURN_IF_ERROR(CheckHogGroupOptions(options));
  const int group_threshold = options.group_threshold;
  const double eps = options.group_eps;
  for (const HogDetection& h : hits) {
    if (!(std::isfinite(h.x) && std::isfinite(h.y) && h.w >= 0 && h.h >= 0 && std::isfinite(h.w) &&
          std::isfinite(h.h) && std::isfinite(h.score))) {
      return InvalidArgumentError(
          "GroupHogHits: hits must have finite coordinates and scores "
          "and sizes >= 0");
    }
  }
  groups.clear();
  auto by_score = [](const HogDetection& a, const HogDetection& b) {
    if (a.score != b.score) return a.score > b.score;
    if (a.y != b.y) return a.y < b.y;
    return a.x < b.x;
  };
  if (group_threshold == 0) {
    groups = hits;
    std::stable_sort(groups.begin(), groups.end(), by_score);
    return Status::Ok();
  }
  const int n = static_cast<int>(hits.size());
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  auto similar = [&](const HogDetection& a, const HogDetection& b) {
    const double delta = eps * (std::min(a.w, b.w) + std::min(a.h, b.h)) * 0.5;
    return std::abs(a.x - b.x) <= delta && std::abs(a.y - b.y) <= delta &&
           std::abs(a.x + a.w - b.x - b.w) <= delta && std::abs(a.y + a.h - b.y - b.h) <= delta;
  };
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (similar(hits[i], hits[j])) {
        const int a = find(i), b = find(j);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
      }
    }
  }
  // Clusters in order of their first hit; sums in hit order (deterministic).
  std::vector<int> cluster_of_root(n, -1);
  std::vector<HogDetection> mean;
  std::vector<int> count;
  for (int i = 0; i < n; ++i) {
    const int r = find(i);
    if (cluster_of_root[r] < 0) {
      cluster_of_root[r] = static_cast<int>(mean.size());
      mean.push_back({0, 0, 0, 0, hits[i].score});
      count.push_back(0);
    }
    HogDetection& m = mean[cluster_of_root[r]];
    m.x += hits[i].x, m.y += hits[i].y, m.w += hits[i].w, m.h += hits[i].h;
    m.score = std::max(m.score, hits[i].score);
    ++count[cluster_of_root[r]];
  }
  const int nc = static_cast<int>(mean.size());
  for (int c = 0; c < nc; ++c) {
    const double s = 1.0 / count[c];
    mean[c].x *= s, mean[c].y *= s, mean[c].w *= s, mean[c].h *= s;
  }
  for (int c = 0; c < nc; ++c) {
    const int n1 = count[c];
    if (n1 <= group_threshold) continue;
    const HogDetection& r1 = mean[c];
    bool inside = false;
    for (int k = 0; k < nc && !inside; ++k) {
      const int n2 = count[k];
      if (k == c || n2 <= group_threshold) continue;
      const HogDetection& r2 = mean[k];
      const double dx = r2.w * eps, dy = r2.h * eps;
      inside = r1.x >= r2.x - dx && r1.y >= r2.y - dy && r1.x + r1.w <= r2.x + r2.w + dx &&
               r1.y + r1.h <= r2.y + r2.h + dy && (n2 > std::max(3, n1) || n1 < 3);
    }
    if (!inside) groups.push_back(r1);
  }
  std::stable_sort(groups.begin(), groups.end(), by_score);
  return Status::Ok();
}
}  // namespace parvis
