// Pieces shared by the HOG fast path (hog.cc, hog-inl.h) and the reference (hog_ref.cc).
#pragma once

#include <cmath>
#include <cstdint>

namespace parvis::hog_internal {

inline constexpr int kBlockPixels = 16;
inline constexpr double kBlockSigma = 4.0;  // OpenCV winSigma default: (16 + 16) / 8
inline constexpr double kL2HysClip = 0.2;
// L2-Hys denominators: |v| + 0.1 * 36 before the clip (OpenCV normalizeBlockHistogram), then
// |v| + 1e-3 after it.
inline constexpr double kL2HysEps1 = 0.1 * 36;
inline constexpr double kL2HysEps2 = 1e-3;

// Weight of block position t in [0, 16) (along x or y) for cell c in {0, 1}: the bilinear
// weight in cell-centre coordinates (cell coordinate (t + 0.5) / 8 - 0.5, zero outside cells 0
// and 1) times the 1-D Gaussian exp(-(t - 8)^2 / (2 sigma^2)). The block weight of pixel (j, i)
// for cell (cx, cy) is AxisWeight(cx, j) * AxisWeight(cy, i).
inline double CellWeight(int c, int t) {
  const double cell = (t + 0.5) / 8.0 - 0.5;
  const double c0 = std::floor(cell);
  const double f = cell - c0;
  if (c == static_cast<int>(c0)) return 1.0 - f;
  if (c == static_cast<int>(c0) + 1) return f;
  return 0.0;
}
inline double GaussWeight(int t) {
  const double d = t - 8.0;
  return std::exp(-d * d / (2.0 * kBlockSigma * kBlockSigma));
}
inline double AxisWeight(int c, int t) { return CellWeight(c, t) * GaussWeight(t); }

// BORDER_REFLECT_101 for index i in [-1, n] of a line of n >= 2 samples.
inline int Reflect101(int i, int n) { return i < 0 ? -i : (i >= n ? 2 * n - 2 - i : i); }

}  // namespace parvis::hog_internal
