// Drawing on RGB frames: what the kernels' outputs show (corners.png, people.png) and what
// `parvis run --out-video` writes (Kernel::Render). Every shape is clipped to the image; nothing
// outside [0, width) x [0, height) is touched.
//
//   parvis::DrawCross(rgb.view(), 40, 30, 3, {255, 0, 0});         // a 7x7 red cross
//   parvis::DrawRect(rgb.view(), 10, 10, 73, 137, {0, 255, 0});    // corners inclusive
//   parvis::DrawLine(rgb.view(), 0.0, 0.0, 99.5, 20.2, {0, 255, 0});
//
// Thread-safety: plain functions over the caller's view.
#pragma once

#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis {

// The pixels (x + d, y) and (x, y + d) for |d| <= half_px.
PARVIS_API void DrawCross(ImageView<Rgb8> img, int x, int y, int half_px, Rgb8 color);
// The outline of the rectangle with corners (x0, y0) and (x1, y1), both inclusive.
PARVIS_API void DrawRect(ImageView<Rgb8> img, int x0, int y0, int x1, int y1, Rgb8 color);
// A one-pixel line between the rounded end points (Bresenham); non-finite ends draw nothing,
// ends far outside the image are clamped to +-2^20 first.
PARVIS_API void DrawLine(ImageView<Rgb8> img, double x0, double y0, double x1, double y1,
                         Rgb8 color);
// (Re)allocates `img` to width x height when its size differs.
PARVIS_API Status FitRgb(Image<Rgb8>& img, int width, int height);

}  // namespace parvis
