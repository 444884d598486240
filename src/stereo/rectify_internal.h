// Shared by rectify.cc (checks, plans, threading), rectify-inl.h (the SIMD rows) and
// rectify_ref.cc (the reference): the fixed-point rule of the remap.
#pragma once

#include <cmath>
#include <cstdint>

namespace parvis::rectify_internal {

// Map values are rounded to 1/32 px, as OpenCV's remap rounds float maps (INTER_BITS = 5).
inline constexpr int kFracBits = 5;
inline constexpr int kFracOne = 1 << kFracBits;
// Bilinear weights are products of two 5-bit weights: 10 bits, total 1024.
inline constexpr int kWeightShift = 2 * kFracBits;
inline constexpr int kWeightRound = 1 << (kWeightShift - 1);
// Destination rows per task handed to the executor.
inline constexpr int kStripeRows = 16;

// A map value in 1/32 px (round half to even, like cvRound / lrint); false when it is not
// finite or so far out that no tap can be inside (the caller then outputs 0).
inline bool FixedPoint(float v, int64_t& out) {
  if (!std::isfinite(v) || std::abs(v) > float{1 << 24}) return false;
  out = static_cast<int64_t>(std::nearbyint(static_cast<double>(v) * kFracOne));
  return true;
}

// The blend of the 2x2 taps p00 p01 (top row), p10 p11 with fractions fx, fy in [0, 31].
inline int Blend(int p00, int p01, int p10, int p11, int fx, int fy) {
  const int top = p00 * (kFracOne - fx) + p01 * fx;
  const int bottom = p10 * (kFracOne - fx) + p11 * fx;
  return (top * (kFracOne - fy) + bottom * fy + kWeightRound) >> kWeightShift;
}

}  // namespace parvis::rectify_internal
