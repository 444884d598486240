#include "parvis/pipeline/colormap.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace parvis {
namespace {

uint8_t Channel(float v) {
  return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
}

}  // namespace

PARVIS_API Rgb8 ColorMap(float t) {
  if (std::isnan(t)) return {0, 0, 0};
  const float x = 4.0f * std::clamp(t, 0.0f, 1.0f);
  return {Channel(1.5f - std::fabs(x - 3.0f)), Channel(1.5f - std::fabs(x - 2.0f)),
          Channel(1.5f - std::fabs(x - 1.0f))};
}

Result<Image<Rgb8>> ColorizeDisparity(ImageView<const float> disparity, float max_disparity) {
  if (!std::isfinite(max_disparity) || max_disparity <= 0.0f) {
    return InvalidArgumentError("ColorizeDisparity: max_disparity must be finite and > 0, got " +
                                std::to_string(max_disparity));
  }
  if (disparity.empty()) {
    return InvalidArgumentError("ColorizeDisparity: the disparity image is empty");
  }
  auto out = Image<Rgb8>::Create(disparity.width(), disparity.height());
  if (!out.ok()) return out.status();
  for (int y = 0; y < disparity.height(); ++y) {
    const float* d = disparity.Row(y);
    Rgb8* o = out->Row(y);
    for (int x = 0; x < disparity.width(); ++x) {
      o[x] = std::isfinite(d[x]) ? ColorMap(d[x] / max_disparity) : Rgb8{0, 0, 0};
    }
  }
  return out;
}

}  // namespace parvis
