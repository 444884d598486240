// Overlays (contract in include/parvis/pipeline/overlay.h).
#include "parvis/pipeline/overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>

#include "parvis/core/message_text.h"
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
  // Liang-Barsky: clip the segment to the image grown by a pixel, so the walk below covers at
  // most the image's span whatever the end points.
  const double lo_x = -1, lo_y = -1, hi_x = img.width(), hi_y = img.height();
  double t0 = 0, t1 = 1;
  const double dx = x1 - x0, dy = y1 - y0;
  const double p[4] = {-dx, dx, -dy, dy};
  const double q[4] = {x0 - lo_x, hi_x - x0, y0 - lo_y, hi_y - y0};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return;  // parallel to this edge and outside it
      continue;
    }
    const double r = q[i] / p[i];
    if (p[i] < 0) {
      t0 = std::max(t0, r);
    } else {
      t1 = std::min(t1, r);
    }
    if (t0 > t1) return;
  }
  int64_t ax = std::lround(x0 + t0 * dx), ay = std::lround(y0 + t0 * dy);
  const int64_t bx = std::lround(x0 + t1 * dx), by = std::lround(y0 + t1 * dy);
  const int64_t ddx = std::llabs(bx - ax), ddy = -std::llabs(by - ay);
  const int64_t sx = ax < bx ? 1 : -1, sy = ay < by ? 1 : -1;
  int64_t err = ddx + ddy;
  while (true) {
    Put(img, ax, ay, color);
    if (ax == bx && ay == by) break;
    const int64_t e2 = 2 * err;
    if (e2 >= ddy) err += ddy, ax += sx;
    if (e2 <= ddx) err += ddx, ay += sy;
  }
}

Status FitRgb(Image<Rgb8>& img, int width, int height) {
  if (img.width() == width && img.height() == height) return Status::Ok();
  auto fresh = Image<Rgb8>::Create(width, height);
  if (!fresh.ok()) return fresh.status();
  img = std::move(*fresh);
  return Status::Ok();
}

Status DisparityToFixed16(ImageView<const float> disparity, ImageView<uint16_t> out) {
  if (disparity.width() != out.width() || disparity.height() != out.height() ||
      disparity.empty()) {
    return InvalidArgumentError("DisparityToFixed16: out " + SizeText(out.width(), out.height()) +
                                " must have the disparity's non-empty size " +
                                SizeText(disparity.width(), disparity.height()));
  }
  for (int y = 0; y < disparity.height(); ++y) {
    const float* in = disparity.Row(y);
    uint16_t* o = out.Row(y);
    for (int x = 0; x < disparity.width(); ++x) {
      const float d = in[x];
      o[x] = std::isfinite(d)
                 ? static_cast<uint16_t>(std::lround(std::clamp(d, 0.0f, 4095.9375f) * 16.0f))
                 : 0;
    }
  }
  return Status::Ok();
}

Status Kernel::Render(Image<Rgb8>& out) const {
  (void)out;
  return InvalidArgumentError(std::string(name()) + ": draws no picture of its results");
}

}  // namespace parvis
