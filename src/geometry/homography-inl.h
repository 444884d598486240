// Highway body of the P-RANSAC scoring, compiled once per SIMD target (homography.cc): the
// forward transfer error of every correspondence under one model, compared with threshold^2.
// The operations are exactly those of ref::CountInliers in the same order (Mul and Add, never
// MulAdd: an FMA would round differently), so the counts agree bit for bit on every target.

#if defined(PARVIS_GEOMETRY_HOMOGRAPHY_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef PARVIS_GEOMETRY_HOMOGRAPHY_INL_H_
#undef PARVIS_GEOMETRY_HOMOGRAPHY_INL_H_
#else
#define PARVIS_GEOMETRY_HOMOGRAPHY_INL_H_
#endif

#include <hwy/highway.h>

#include <cstddef>
#include <cstdint>

#include "geometry/homography_internal.h"

HWY_BEFORE_NAMESPACE();
namespace parvis::homography_internal::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// The target this copy of the bodies is compiled for; dispatching it names the target every
// other export of the file dispatches to.
int64_t CompiledTarget() { return HWY_TARGET; }

// The squared forward transfer error of the vector of points at i under the broadcast model
// h0..h8 (the contract's operations in their order; vectors as parameters, not captured or held
// in a struct: SVE vectors are sizeless).
template <class D, class V>
HWY_INLINE V TransferError2(D d, V h0, V h1, V h2, V h3, V h4, V h5, V h6, V h7, V h8,
                            const float* x1, const float* y1, const float* x2, const float* y2,
                            size_t i) {
  const V x = hn::Load(d, x1 + i), y = hn::Load(d, y1 + i);
  const V u = hn::Add(hn::Add(hn::Mul(h0, x), hn::Mul(h1, y)), h2);
  const V v = hn::Add(hn::Add(hn::Mul(h3, x), hn::Mul(h4, y)), h5);
  const V w = hn::Add(hn::Add(hn::Mul(h6, x), hn::Mul(h7, y)), h8);
  const V ex = hn::Sub(hn::Div(u, w), hn::Load(d, x2 + i));
  const V ey = hn::Sub(hn::Div(v, w), hn::Load(d, y2 + i));
  return hn::Add(hn::Mul(ex, ex), hn::Mul(ey, ey));
}

// x1..y2: padded_n floats each, padded_n a multiple of 64 (>= any vector length), aligned;
// padding lanes hold NaN and never count. h: the float model, row-major. mask (may be null):
// padded_n bytes, 1 where e2 < mask_threshold2 (the local optimisation asks for the inliers at the
// next, wider threshold of its least-squares iteration in the same pass as the gain at threshold2).
// Returns the inlier count; *gain gets the MSAC gain (homography_internal.h: integer per point, so
// the lane order of the sum does not matter).
int ScoreModel(const float* h, const float* x1, const float* y1, const float* x2, const float* y2,
               size_t padded_n, float threshold2, float msac_scale, uint8_t* mask,
               float mask_threshold2, int64_t* gain) {
  const hn::ScalableTag<float> d;
  const hn::RebindToSigned<decltype(d)> di;
  const size_t N = hn::Lanes(d);
  const auto h0 = hn::Set(d, h[0]), h1 = hn::Set(d, h[1]), h2 = hn::Set(d, h[2]);
  const auto h3 = hn::Set(d, h[3]), h4 = hn::Set(d, h[4]), h5 = hn::Set(d, h[5]);
  const auto h6 = hn::Set(d, h[6]), h7 = hn::Set(d, h[7]), h8 = hn::Set(d, h[8]);
  const auto t2 = hn::Set(d, threshold2);
  const auto tm = hn::Set(d, mask_threshold2);
  const auto scale = hn::Set(d, msac_scale);
  const auto levels = hn::Set(di, kMsacLevels);
  size_t count = 0;
  int64_t total = 0;
  const hn::Rebind<uint8_t, decltype(di)> du8;
  const auto one = hn::Set(di, 1);
  HWY_ALIGN int32_t acc_lanes[hn::MaxLanes(di)];
  auto acc = hn::Zero(di);
  size_t since_flush = 0;
  auto flush = [&] {
    hn::Store(acc, di, acc_lanes);
    for (size_t j = 0; j < N; ++j) total += acc_lanes[j];
    acc = hn::Zero(di);
    since_flush = 0;
  };
  for (size_t i = 0; i < padded_n; i += N) {
    const auto e2 = TransferError2(d, h0, h1, h2, h3, h4, h5, h6, h7, h8, x1, y1, x2, y2, i);
    const auto in = hn::Lt(e2, t2);  // NaN (padding, w = 0) compares false
    count += hn::CountTrue(d, in);
    // Zero the outliers before the conversion (NaN has no integer value); inliers have
    // 0 <= e2 * scale <= kMsacLevels, so the truncation is exact and target-independent. For
    // such values trunc = floor, and floor(q) + 2^23 is exact with the integer in its low
    // mantissa bits: two exact operations instead of ConvertTo's conversion and its fix-up of
    // out-of-range lanes (five more instructions per vector on AVX-512).
    const auto magic = hn::Set(d, 8388608.0f);  // 2^23
    const auto qf = hn::Floor(hn::Mul(hn::IfThenElseZero(in, e2), scale));
    const auto q = hn::Sub(hn::BitCast(di, hn::Add(qf, magic)), hn::BitCast(di, magic));
    acc = hn::Add(acc, hn::IfThenElseZero(hn::RebindMask(di, in), hn::Sub(levels, q)));
    if (++since_flush == static_cast<size_t>(kMsacFlushVectors)) flush();
    if (mask) {
      const auto in_mask = hn::RebindMask(di, hn::Lt(e2, tm));
      hn::StoreU(hn::DemoteTo(du8, hn::IfThenElseZero(in_mask, one)), du8, mask + i);
    }
  }
  flush();
  *gain = total;
  return static_cast<int>(count);
}

// The inlier count alone (ScoreModel's test, the same operations): the preemptive subset pass
// needs no gain and no mask.
int CountModelInliers(const float* h, const float* x1, const float* y1, const float* x2,
                      const float* y2, size_t padded_n, float threshold2) {
  const hn::ScalableTag<float> d;
  const size_t N = hn::Lanes(d);
  const auto h0 = hn::Set(d, h[0]), h1 = hn::Set(d, h[1]), h2 = hn::Set(d, h[2]);
  const auto h3 = hn::Set(d, h[3]), h4 = hn::Set(d, h[4]), h5 = hn::Set(d, h[5]);
  const auto h6 = hn::Set(d, h[6]), h7 = hn::Set(d, h[7]), h8 = hn::Set(d, h[8]);
  const auto t2 = hn::Set(d, threshold2);
  size_t count = 0;
  for (size_t i = 0; i < padded_n; i += N) {
    const auto e2 = TransferError2(d, h0, h1, h2, h3, h4, h5, h6, h7, h8, x1, y1, x2, y2, i);
    count += hn::CountTrue(d, hn::Lt(e2, t2));  // NaN (padding, w = 0) compares false
  }
  return static_cast<int>(count);
}

}  // namespace parvis::homography_internal::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // PARVIS_GEOMETRY_HOMOGRAPHY_INL_H_ toggle
