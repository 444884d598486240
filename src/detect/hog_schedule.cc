// Task splits and the BFDH packing of HOG's levels (contract in hog_schedule.h).
#include "detect/hog_schedule.h"

#include <algorithm>
#include <cmath>

namespace parvis::hog_internal {

void Split(int level, int rows, int parts, std::vector<Task>& out) {
  parts = std::max(1, std::min(parts, rows));
  for (int p = 0; p < parts; ++p) {
    const int r0 = static_cast<int>(int64_t{rows} * p / parts);
    const int r1 = static_cast<int>(int64_t{rows} * (p + 1) / parts);
    if (r1 > r0) out.push_back({level, r0, r1});
  }
}

std::vector<Round> PackBfdh(const std::vector<LevelCost>& levels, int workers) {
  double total = 0;
  for (const LevelCost& l : levels) total += l.pixels;
  struct Item {
    int level, width;
    double height;
  };
  std::vector<Item> items;
  for (int i = 0; i < static_cast<int>(levels.size()); ++i) {
    const double t = levels[i].pixels;
    int width = static_cast<int>(std::ceil(2.0 * workers * t / total - 1e-9));
    width = std::clamp(width, 1, std::min(workers, levels[i].window_rows));
    items.push_back({i, width, t / width});
  }
  std::stable_sort(items.begin(), items.end(),
                   [](const Item& a, const Item& b) { return a.height > b.height; });
  std::vector<Round> rounds;
  std::vector<int> free_width;
  for (const Item& it : items) {
    int best = -1;
    for (int s = 0; s < static_cast<int>(rounds.size()); ++s) {
      if (free_width[s] >= it.width && (best < 0 || free_width[s] < free_width[best])) best = s;
    }
    if (best < 0) {
      rounds.push_back({});
      free_width.push_back(workers);
      best = static_cast<int>(rounds.size()) - 1;
    }
    rounds[best].items.push_back({it.level, it.width});
    free_width[best] -= it.width;
  }
  return rounds;
}

}  // namespace parvis::hog_internal
