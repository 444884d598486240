// Overlays (contract in include/parvis/pipeline/overlay.h).
#include "parvis/pipeline/overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "parvis/core/message_text.h"

namespace parvis {
namespace {

// Coordinates far outside any image are clamped before the cast so the int arithmetic below
// cannot overflow; a shape that far out is clipped away anyway.
constexpr double kFar = 1 << 28;

bool ToPixel(double v, int64_t& out) {
  if (!std::isfinite(v)) return false;
  out = static_cast<int64_t>(std::lround(std::clamp(v, -kFar, kFar)));
  return true;
}

void Put(ImageView<Rgb8> image, int64_t x, int64_t y, Rgb8 color) {
  if (x >= 0 && y >= 0 && x < image.width() && y < image.height()) {
    image(static_cast<int>(x), static_cast<int>(y)) = color;
  }
}

void FillRect(ImageView<Rgb8> image, int64_t x0, int64_t y0, int64_t x1, int64_t y1,
              Rgb8 color) {  // [x0, x1) x [y0, y1), clipped
  x0 = std::max<int64_t>(x0, 0), y0 = std::max<int64_t>(y0, 0);
  x1 = std::min<int64_t>(x1, image.width()), y1 = std::min<int64_t>(y1, image.height());
  for (int64_t y = y0; y < y1; ++y) {
    Rgb8* row = image.Row(static_cast<int>(y));
    for (int64_t x = x0; x < x1; ++x) row[x] = color;
  }
}

}  // namespace

void DrawCross(ImageView<Rgb8> image, double x, double y, int half, Rgb8 color) {
  int64_t cx, cy;
  if (!ToPixel(x, cx) || !ToPixel(y, cy) || half < 0) return;
  FillRect(image, cx - half, cy, cx + half + 1, cy + 1, color);
  FillRect(image, cx, cy - half, cx + 1, cy + half + 1, color);
}

void DrawRect(ImageView<Rgb8> image, double x, double y, double w, double h, int thickness,
              Rgb8 color) {
  int64_t x0, y0, x1, y1;
  if (!ToPixel(x, x0) || !ToPixel(y, y0) || !ToPixel(x + w, x1) || !ToPixel(y + h, y1)) return;
  if (x1 <= x0 || y1 <= y0 || thickness < 1) return;
  const int64_t t = thickness;
  FillRect(image, x0, y0, x1, std::min(y0 + t, y1), color);      // top
  FillRect(image, x0, std::max(y1 - t, y0), x1, y1, color);      // bottom
  FillRect(image, x0, y0, std::min(x0 + t, x1), y1, color);      // left
  FillRect(image, std::max(x1 - t, x0), y0, x1, y1, color);      // right
}

void DrawLine(ImageView<Rgb8> image, double x0, double y0, double x1, double y1, Rgb8 color) {
  if (!std::isfinite(x0) || !std::isfinite(y0) || !std::isfinite(x1) || !std::isfinite(y1)) return;
  // Liang-Barsky: clip the segment to the image grown by a pixel, so the walk below covers at
  // most the image's span whatever the endpoints.
  const double lo_x = -1, lo_y = -1, hi_x = image.width(), hi_y = image.height();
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
    if (p[i] < 0) t0 = std::max(t0, r);
    else t1 = std::min(t1, r);
    if (t0 > t1) return;
  }
  int64_t ax = std::lround(x0 + t0 * dx), ay = std::lround(y0 + t0 * dy);
  const int64_t bx = std::lround(x0 + t1 * dx), by = std::lround(y0 + t1 * dy);
  const int64_t ddx = std::llabs(bx - ax), ddy = -std::llabs(by - ay);
  const int64_t sx = ax < bx ? 1 : -1, sy = ay < by ? 1 : -1;
  int64_t err = ddx + ddy;
  while (true) {
    Put(image, ax, ay, color);
    if (ax == bx && ay == by) break;
    const int64_t e2 = 2 * err;
    if (e2 >= ddy) err += ddy, ax += sx;
    if (e2 <= ddx) err += ddx, ay += sy;
  }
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

}  // namespace parvis
