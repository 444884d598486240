// Colour maps for showing disparity (and other scalar) images, used by `parvis stereo --color`.
//
//   parvis::Rgb8 c = parvis::ColorMap(0.5f);                 // green-ish
//   auto rgb = parvis::ColorizeDisparity(disp.cview(), 63);  // Result<Image<Rgb8>>
//
// The map is the classic "jet": t = 0 is dark blue (0, 0, 128), then blue, cyan, yellow, red,
// and t = 1 is dark red (128, 0, 0). Per channel, with x = 4 t:
//   R = clamp(1.5 - |x - 3|), G = clamp(1.5 - |x - 2|), B = clamp(1.5 - |x - 1|)
// (clamp to [0, 1]), scaled by 255 and rounded to nearest. Pure functions, thread-safe.
#pragma once

#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis {

// Jet colour of t in [0, 1]; t outside is clamped; NaN is black (0, 0, 0).
PARVIS_API Rgb8 ColorMap(float t);

// Colour image of a disparity view: pixel = ColorMap(d / max_disparity) (so 0 = far = dark
// blue, max_disparity = near = dark red, beyond it clamped); non-finite d (invalid) is black.
// max_disparity must be finite and > 0 (InvalidArgument otherwise); disparity must be
// non-empty.
PARVIS_API Result<Image<Rgb8>> ColorizeDisparity(ImageView<const float> disparity,
                                             float max_disparity);

}  // namespace parvis
