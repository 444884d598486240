// How HOG's pyramid levels are cut into tasks and placed on workers: the near-equal split of a
// level's rows, and the paper's best-fit decreasing height (BFDH) packing of levels onto
// shelves of workers.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

namespace parvis::hog_internal {

// One unit of parallel work: block rows or window rows [r0, r1) of a level.
struct Task {
  int level, r0, r1;
};

// Appends [0, rows) of `level` split into `parts` near-equal tasks (parts clipped to [1, rows]).
void Split(int level, int rows, int parts, std::vector<Task>& out);

// What the packing needs of a level: its pixel count (its time, up to a constant) and its
// window rows (the most workers it can use).
struct LevelCost {
  double pixels;
  int window_rows;
};

// The rounds (shelves) of the schedule: each lists (level, workers) items run side by side.
struct Round {
  std::vector<std::pair<int, int>> items;
};

// BFDH (paper, Fig. 4): level i is a rectangle of width w_i (workers) and height t_i / w_i,
// t_i = its pixel count. w_i = ceil(2 P t_i / sum t), clipped to [1, min(P, window rows)]: the
// fewest workers that bring the level's height down to half of a worker's fair share of the
// frame (a longer item would leave the other workers idle at the end). The rectangles, by
// decreasing height (stable), go to the shelf with the least free width that holds them (best
// fit), or open a new shelf. Deterministic: depends only on the costs and P = workers.
std::vector<Round> PackBfdh(const std::vector<LevelCost>& levels, int workers);

}  // namespace parvis::hog_internal
