#include "parvis/pipeline/overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "parvis/pipeline/kernel.h"

namespace parvis {
namespace {

void Put(ImageView<Rgb8> img, int64_t x, int64_t y, Rgb8 c) {
  if (x >= 0 && y >= 0 && x < img.width() && y < img.height()) {
    img.Row(static_cast<int>(y))[x] = c;
  }
}

}  // namespace

void DrawCross(ImageView<Rgb8> img, int x, int y, int half_px, Rgb8 color) {
  for (int d = -half_px; d <= half_px; ++d) {
    Put(img, int64_t{x} + d, y, color);
    Put(img, x, int64_t{y} + d, color);
  }
}

void DrawRect(ImageView<Rgb8> img, int x0, int y0, int x1, int y1, Rgb8 color) {
  // Only the part of each edge inside the image is walked.
  const int64_t xa = std::max<int64_t>(x0, -1), xb = std::min<int64_t>(x1, img.width());
  const int64_t ya = std::max<int64_t>(y0, -1), yb = std::min<int64_t>(y1, img.height());
  for (int64_t x = xa; x <= xb; ++x) Put(img, x, y0, color), Put(img, x, y1, color);
  for (int64_t y = ya; y <= yb; ++y) Put(img, x0, y, color), Put(img, x1, y, color);
}

void DrawLine(ImageView<Rgb8> img, double x0, double y0, double x1, double y1, Rgb8 color) {
  if (!std::isfinite(x0) || !std::isfinite(y0) || !std::isfinite(x1) || !std::isfinite(y1)) return;
  constexpr double kFar = 1 << 20;
  auto r = [&](double v) { return static_cast<int64_t>(std::lround(std::clamp(v, -kFar, kFar))); };
  int64_t xa = r(x0), ya = r(y0);
  const int64_t xb = r(x1), yb = r(y1);
  const int64_t dx = std::llabs(xb - xa), dy = -std::llabs(yb - ya);
  const int64_t sx = xa < xb ? 1 : -1, sy = ya < yb ? 1 : -1;
  int64_t err = dx + dy;
  // A clamped line can be 2^21 steps long; stop once it has left the image for good.
  for (int64_t steps = 0; steps <= 4 * kFar; ++steps) {
    Put(img, xa, ya, color);
    if (xa == xb && ya == yb) break;
    const int64_t e2 = 2 * err;
    if (e2 >= dy) err += dy, xa += sx;
    if (e2 <= dx) err += dx, ya += sy;
  }
}

Status FitRgb(Image<Rgb8>& img, int width, int height) {
  if (img.width() == width && img.height() == height) return Status::Ok();
  auto fresh = Image<Rgb8>::Create(width, height);
  if (!fresh.ok()) return fresh.status();
  img = std::move(*fresh);
  return Status::Ok();
}

Status Kernel::Render(Image<Rgb8>& out) const {
  (void)out;
  return InvalidArgumentError(std::string(name()) + ": draws no picture of its results");
}

}  // namespace parvis
