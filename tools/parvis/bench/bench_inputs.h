// Synthetic inputs of `parvis bench`: deterministic block textures (no data files), so the
// command runs anywhere and the same size always gets the same image.
#pragma once

#include <cstdint>

#include "parvis/core/image.h"
#include "parvis/geometry/homography.h"

namespace parvis::cli::bench {

// Grey blocks of 6x6 px with pseudo-random levels: every block corner is a Harris corner and a
// textured patch for block matching.
Image<uint8_t> GreyTexture(int width, int height, uint32_t seed);
// Three independent grey textures as R, G, B.
Image<Rgb8> RgbTexture(int width, int height, uint32_t seed);
// The view shifted left by `disparity` px (the last column repeated): the right image of a
// rectified pair whose true disparity is `disparity` everywhere.
template <class T>
Image<T> ShiftLeft(const Image<T>& left, int disparity);
// Paper 001 Table 5's case: 1024 correspondences in 640x480, half through a fixed homography
// with 0.5 px Gaussian noise, half uniform outliers.
PointCorrespondences RansacData(uint32_t seed);

}  // namespace parvis::cli::bench
