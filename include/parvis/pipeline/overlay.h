// Drawing the kernels' results onto a frame a person watches (the GStreamer elements' in-place
// overlays, video output): crosses for corners, rectangles for detections, lines for the
// outline of a registered frame, and disparity as 16-bit fixed point.
//
//   parvis::DrawCross(rgb, 10, 20, 3, {255, 0, 0});
//   parvis::DrawRect(rgb, box.x, box.y, box.w, box.h, 2, {0, 255, 0});
//
// Contract: every shape is clipped to the view (any coordinates, also non-finite ones, are
// safe: non-finite shapes draw nothing); pixels are overwritten, not blended. Pure functions on
// the caller's view; thread-safe for distinct views.
#pragma once

#include <cstdint>

#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis {

// A '+' of arms `half` pixels long centred on (x, y) rounded to the nearest pixel.
PARVIS_API void DrawCross(ImageView<Rgb8> image, double x, double y, int half, Rgb8 color);
// The outline of the rectangle with top-left (x, y) and size w x h, `thickness` pixels wide
// inside it (thickness >= 1; a rectangle thinner than that is filled).
PARVIS_API void DrawRect(ImageView<Rgb8> image, double x, double y, double w, double h,
                         int thickness, Rgb8 color);
// A one-pixel line from (x0, y0) to (x1, y1), endpoints rounded (Bresenham).
PARVIS_API void DrawLine(ImageView<Rgb8> image, double x0, double y0, double x1, double y1,
                         Rgb8 color);

// Disparity in pixels as GRAY16 fixed point with 4 fraction bits: round(16 d), d clamped to
// [0, 4095.9375]; non-finite d (invalid) is 0. out must have disparity's size (InvalidArgument
// naming both sizes otherwise).
PARVIS_API Status DisparityToFixed16(ImageView<const float> disparity, ImageView<uint16_t> out);

}  // namespace parvis
