// Plain double-precision HOG reference, written from the contract in parvis/detect/hog.h: one
// window at a time, every pixel's vote computed directly into every block that holds it
// (no separable passes, no reuse between windows), so it checks the fast path's algebra too.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "detect/hog_internal.h"
#include "parvis/detect/hog.h"

namespace parvis::ref {
namespace {

using hog_internal::Reflect101;

template <class P>
double Sample(ImageView<const P> img, int x, int y, int c) {
  const auto* row = reinterpret_cast<const uint8_t*>(img.Row(y));
  return std::sqrt(static_cast<double>(row[x * PixelTraits<P>::kChannels + c]));
}

template <class P>
Status Descriptor(ImageView<const P> img, int x0, int y0, std::vector<double>& out) {
  if (img.empty() || x0 < 0 || y0 < 0 || int64_t{x0} + kHogWindowWidth > img.width() ||
      int64_t{y0} + kHogWindowHeight > img.height()) {
    return InvalidArgumentError("ref::HogDescriptor: the 64x128 window at x=" + std::to_string(x0) +
                                " y=" + std::to_string(y0) + " must lie inside the " +
                                std::to_string(img.width()) + "x" + std::to_string(img.height()) +
                                " image");
  }
  constexpr int C = PixelTraits<P>::kChannels;
  constexpr double kPi = 3.14159265358979323846;
  const int W = img.width(), H = img.height();
  // Per window pixel: magnitude, first bin and the fraction going to the next bin.
  std::vector<double> mag(kHogWindowWidth * kHogWindowHeight), frac(mag.size());
  std::vector<int> bin(mag.size());
  for (int j = 0; j < kHogWindowHeight; ++j) {
    for (int i = 0; i < kHogWindowWidth; ++i) {
      const int x = x0 + i, y = y0 + j;
      double best = -1, gx = 0, gy = 0;
      for (int c = 0; c < C; ++c) {
        const double dx =
            Sample(img, Reflect101(x + 1, W), y, c) - Sample(img, Reflect101(x - 1, W), y, c);
        const double dy =
            Sample(img, x, Reflect101(y + 1, H), c) - Sample(img, x, Reflect101(y - 1, H), c);
        if (dx * dx + dy * dy > best) best = dx * dx + dy * dy, gx = dx, gy = dy;
      }
      double theta = std::atan2(gy, gx);  // (-pi, pi]
      if (theta < 0) theta += kPi;
      if (theta >= kPi) theta -= kPi;  // unsigned: [0, pi)
      const double t = theta * kHogBins / kPi - 0.5;
      const double fl = std::floor(t);
      const size_t k = size_t(j) * kHogWindowWidth + i;
      mag[k] = std::sqrt(best);
      frac[k] = t - fl;
      bin[k] = (static_cast<int>(fl) + kHogBins) % kHogBins;
    }
  }
  out.assign(kHogDescriptorSize, 0.0);
  for (int bx = 0; bx < kHogBlocksX; ++bx) {
    for (int by = 0; by < kHogBlocksY; ++by) {
      double* h = out.data() + (bx * kHogBlocksY + by) * kHogBlockValues;
      for (int i = 0; i < 16; ++i) {    // row in block
        for (int j = 0; j < 16; ++j) {  // column in block
          const size_t k = size_t(8 * by + i) * kHogWindowWidth + 8 * bx + j;
          const double di = i - 8.0, dj = j - 8.0;
          const double g = std::exp(-(di * di + dj * dj) /
                                    (2 * hog_internal::kBlockSigma * hog_internal::kBlockSigma));
          const int k0 = bin[k], k1 = (k0 + 1) % kHogBins;
          for (int cx = 0; cx < 2; ++cx) {
            for (int cy = 0; cy < 2; ++cy) {
              const double w =
                  g * hog_internal::CellWeight(cx, j) * hog_internal::CellWeight(cy, i);
              double* cell = h + (cx * 2 + cy) * kHogBins;
              cell[k0] += w * mag[k] * (1.0 - frac[k]);
              cell[k1] += w * mag[k] * frac[k];
            }
          }
        }
      }
      double sum = 0;
      for (int v = 0; v < kHogBlockValues; ++v) sum += h[v] * h[v];
      double scale = 1.0 / (std::sqrt(sum) + hog_internal::kL2HysEps1);
      sum = 0;
      for (int v = 0; v < kHogBlockValues; ++v) {
        h[v] = std::min(h[v] * scale, hog_internal::kL2HysClip);
        sum += h[v] * h[v];
      }
      scale = 1.0 / (std::sqrt(sum) + hog_internal::kL2HysEps2);
      for (int v = 0; v < kHogBlockValues; ++v) h[v] *= scale;
    }
  }
  return Status::Ok();
}

}  // namespace

Status HogDescriptor(ImageView<const uint8_t> image, int x, int y, std::vector<double>& d) {
  return Descriptor(image, x, y, d);
}
Status HogDescriptor(ImageView<const Rgb8> image, int x, int y, std::vector<double>& d) {
  return Descriptor(image, x, y, d);
}

Result<double> HogScore(const HogModel& model, const std::vector<double>& d) {
  if (model.weights.size() != size_t(kHogDescriptorSize) ||
      d.size() != size_t(kHogDescriptorSize)) {
    return InvalidArgumentError("ref::HogScore: model weights and descriptor must have " +
                                std::to_string(kHogDescriptorSize) + " values, got " +
                                std::to_string(model.weights.size()) + " and " +
                                std::to_string(d.size()));
  }
  double s = model.bias;
  for (int i = 0; i < kHogDescriptorSize; ++i) s += double(model.weights[i]) * d[i];
  return s;
}

Status HogWindowScores(ImageView<const Rgb8> image, const HogModel& model,
                       ImageView<double> scores) {
  if (image.width() < kHogWindowWidth || image.height() < kHogWindowHeight) {
    return InvalidArgumentError("ref::HogWindowScores: image must be at least 64x128, got " +
                                std::to_string(image.width()) + "x" +
                                std::to_string(image.height()));
  }
  const int nwx = (image.width() - kHogWindowWidth) / 8 + 1;
  const int nwy = (image.height() - kHogWindowHeight) / 8 + 1;
  if (scores.width() != nwx || scores.height() != nwy) {
    return InvalidArgumentError(
        "ref::HogWindowScores: scores must be " + std::to_string(nwx) + "x" + std::to_string(nwy) +
        ", got " + std::to_string(scores.width()) + "x" + std::to_string(scores.height()));
  }
  std::vector<double> d;
  for (int j = 0; j < nwy; ++j) {
    for (int i = 0; i < nwx; ++i) {
      PARVIS_RETURN_IF_ERROR(Descriptor(image, 8 * i, 8 * j, d));
      auto s = HogScore(model, d);
      if (!s.ok()) return s.status();
      scores(i, j) = *s;
    }
  }
  return Status::Ok();
}

}  // namespace parvis::ref
