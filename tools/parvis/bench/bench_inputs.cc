#include "bench/bench_inputs.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

namespace parvis::cli::bench {

Image<uint8_t> GreyTexture(int width, int height, uint32_t seed) {
  constexpr int kBlockPx = 6;
  Image<uint8_t> img = std::move(*Image<uint8_t>::Create(width, height));
  const int bw = (width + kBlockPx - 1) / kBlockPx, bh = (height + kBlockPx - 1) / kBlockPx;
  std::vector<uint8_t> level(size_t(bw) * bh);
  std::mt19937 rng(seed);
  for (uint8_t& v : level) v = static_cast<uint8_t>(rng() & 0xff);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) img(x, y) = level[size_t(y / kBlockPx) * bw + x / kBlockPx];
  return img;
}

Image<Rgb8> RgbTexture(int width, int height, uint32_t seed) {
  const Image<uint8_t> r = GreyTexture(width, height, seed),
                       g = GreyTexture(width, height, seed + 1),
                       b = GreyTexture(width, height, seed + 2);
  Image<Rgb8> img = std::move(*Image<Rgb8>::Create(width, height));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) img(x, y) = {r(x, y), g(x, y), b(x, y)};
  return img;
}

template <class T>
Image<T> ShiftLeft(const Image<T>& left, int disparity) {
  const int w = left.width(), h = left.height();
  Image<T> out = std::move(*Image<T>::Create(w, h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) out(x, y) = left(std::min(x + disparity, w - 1), y);
  return out;
}
template Image<uint8_t> ShiftLeft(const Image<uint8_t>&, int);
template Image<Rgb8> ShiftLeft(const Image<Rgb8>&, int);

PointCorrespondences RansacData(uint32_t seed) {
  constexpr int kWidth = 640, kHeight = 480, kCount = 1024;
  const double c = std::cos(0.3) * 0.9, s = std::sin(0.3) * 0.9;
  const double H[9] = {c, -s, 120, s, c, -40, 3e-4, -2e-4, 1};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0, kWidth), uy(0, kHeight);
  std::normal_distribution<double> noise(0, 0.5);
  PointCorrespondences m;
  for (int i = 0; i < kCount; ++i) {
    const double x = ux(rng), y = uy(rng);
    double u, v;
    if (i % 2) {
      u = ux(rng), v = uy(rng);
    } else {
      const double w = H[6] * x + H[7] * y + H[8];
      u = (H[0] * x + H[1] * y + H[2]) / w + noise(rng);
      v = (H[3] * x + H[4] * y + H[5]) / w + noise(rng);
    }
    m.Add(float(x), float(y), float(u), float(v));
  }
  return m;
}

}  // namespace parvis::cli::bench
