// Drawing on RGB frames: what the kernels' outputs show (corners.png, people.png), what
// `parvis run --out-video` writes (Kernel::Render) and what the GStreamer elements draw in place;
// and disparity as 16-bit fixed point for video sinks. Every shape is clipped to the image;
// nothing outside [0, width) x [0, height) is touched; pixels are overwritten, not blended.
//
//   parvis::DrawCross(rgb.view(), 40, 30, 3, {255, 0, 0});         // a 7x7 red cross
//   parvis::DrawRect(rgb.view(), 10, 10, 73, 137, {0, 255, 0});    // corners inclusive
//   parvis::DrawLine(rgb.view(), 0.0, 0.0, 99.5, 20.2, {0, 255, 0});
//
// Thread-safety: plain functions over the caller's view.
#pragma once

#include <cstdint>

#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis {

// The pixels (x + d, y) and (x, y + d) for |d| <= half_px.
PARVIS_API void DrawCross(ImageView<Rgb8> img, int x, int y, int half_px, Rgb8 color);
// The outline of the rectangle with corners (x0, y0) and (x1, y1), both inclusive.
PARVIS_API void DrawRect(ImageView<Rgb8> img, int x0, int y0, int x1, int y1, Rgb8 color);
// A one-pixel line between the rounded end points (Bresenham), clipped to the image before it
// is walked, so far-away end points cost nothing; non-finite ends draw nothing.
PARVIS_API void DrawLine(ImageView<Rgb8> img, double x0, double y0, double x1, double y1,
                         Rgb8 color);
// (Re)allocates `img` to width x height when its size differs.
PARVIS_API Status FitRgb(Image<Rgb8>& img, int width, int height);

// Disparity in pixels as GRAY16 fixed point with 4 fraction bits: round(16 d), d clamped to
// [0, 4095.9375]; non-finite d (invalid) is 0. out must have disparity's non-empty size
// (InvalidArgument naming both sizes otherwise).
PARVIS_API Status DisparityToFixed16(ImageView<const float> disparity, ImageView<uint16_t> out);

}  // namespace parvis
