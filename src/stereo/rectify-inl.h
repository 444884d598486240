// Highway body of the remap, compiled once per SIMD target (see rectify.cc). One call makes one
// destination row from the padded source copy (RemapPlan's layout): per lane a destination
// pixel; its 2x2 taps are fetched with 32-bit gathers at byte offsets (the top-left tap's
// offset and the row below), the bilinear blend is integer (rectify_internal.h: Blend), so the
// result equals the scalar tail and ref::Remap exactly.
//
// Gathers: grey, one per source row: bytes (p00 p01 . .). RGB, two per source row: bytes at the
// tap (r00 g00 b00 r01) and two further on (b00 r01 g01 b01). The padded copy has three zero
// columns on the right, so the 4-byte reads past the last tap stay inside it.

#if defined(PARVIS_STEREO_RECTIFY_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef PARVIS_STEREO_RECTIFY_INL_H_
#undef PARVIS_STEREO_RECTIFY_INL_H_
#else
#define PARVIS_STEREO_RECTIFY_INL_H_
#endif

#include <cstddef>
#include <cstdint>
#include <hwy/highway.h>

#include "stereo/rectify_internal.h"

HWY_BEFORE_NAMESPACE();
namespace parvis::rectify_internal::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

int64_t CompiledTarget() { return HWY_TARGET; }

namespace {

using DI = hn::ScalableTag<int32_t>;
using VI = hn::Vec<DI>;

HWY_INLINE VI Byte(VI v, int shift_bits) {
  return hn::And(hn::ShiftRightSame(v, shift_bits), hn::Set(DI(), 0xFF));
}

HWY_INLINE VI BlendV(VI p00, VI p01, VI p10, VI p11, VI fx, VI fy) {
  const DI d;
  const VI one = hn::Set(d, kFracOne);
  const VI fx0 = hn::Sub(one, fx), fy0 = hn::Sub(one, fy);
  const VI top = hn::Add(hn::Mul(p00, fx0), hn::Mul(p01, fx));
  const VI bottom = hn::Add(hn::Mul(p10, fx0), hn::Mul(p11, fx));
  return hn::ShiftRight<kWeightShift>(
      hn::Add(hn::Add(hn::Mul(top, fy0), hn::Mul(bottom, fy)), hn::Set(d, kWeightRound)));
}

template <int C>
void RemapRowT(const uint8_t* padded, size_t padded_row_bytes, const int32_t* index,
               const uint16_t* frac, int width, uint8_t* out) {
  const DI d;
  const hn::Rebind<uint16_t, DI> d16;
  const hn::Rebind<uint8_t, DI> d8;
  const int32_t* base = reinterpret_cast<const int32_t*>(padded);
  const int n = static_cast<int>(hn::Lanes(d));
  const VI below = hn::Set(d, static_cast<int32_t>(padded_row_bytes));
  int x = 0;
  for (; x + n <= width; x += n) {
    VI off = hn::LoadU(d, index + x);
    if (C == 3) off = hn::Add(off, hn::Add(off, off));
    const VI f = hn::BitCast(d, hn::PromoteTo(hn::RebindToUnsigned<DI>(), hn::LoadU(d16, frac + x)));
    const VI fx = hn::And(f, hn::Set(d, 0xFF));
    const VI fy = hn::ShiftRight<8>(f);
    const VI off_b = hn::Add(off, below);
    if (C == 1) {
      const VI t = hn::GatherOffset(d, base, off);
      const VI b = hn::GatherOffset(d, base, off_b);
      const VI r = BlendV(Byte(t, 0), Byte(t, 8), Byte(b, 0), Byte(b, 8), fx, fy);
      hn::StoreU(hn::DemoteTo(d8, r), d8, out + x);
    } else {
      const VI two = hn::Set(d, 2);
      const VI t0 = hn::GatherOffset(d, base, off);             // r00 g00 b00 r01
      const VI t1 = hn::GatherOffset(d, base, hn::Add(off, two));  // b00 r01 g01 b01
      const VI b0 = hn::GatherOffset(d, base, off_b);
      const VI b1 = hn::GatherOffset(d, base, hn::Add(off_b, two));
      const VI r = BlendV(Byte(t0, 0), Byte(t0, 24), Byte(b0, 0), Byte(b0, 24), fx, fy);
      const VI g = BlendV(Byte(t0, 8), Byte(t1, 16), Byte(b0, 8), Byte(b1, 16), fx, fy);
      const VI bl = BlendV(Byte(t0, 16), Byte(t1, 24), Byte(b0, 16), Byte(b1, 24), fx, fy);
      hn::StoreInterleaved3(hn::DemoteTo(d8, r), hn::DemoteTo(d8, g), hn::DemoteTo(d8, bl), d8,
                            out + 3 * x);
    }
  }
  for (; x < width; ++x) {
    const uint8_t* p = padded + static_cast<size_t>(index[x]) * C;
    const int fx = frac[x] & 0xFF, fy = frac[x] >> 8;
    for (int c = 0; c < C; ++c) {
      out[x * C + c] = static_cast<uint8_t>(Blend(p[c], p[C + c], p[padded_row_bytes + c],
                                                  p[padded_row_bytes + C + c], fx, fy));
    }
  }
}

}  // namespace

void RemapRow(const uint8_t* padded, size_t padded_row_bytes, const int32_t* index,
              const uint16_t* frac, int width, int channels, uint8_t* out) {
  if (channels == 1) {
    RemapRowT<1>(padded, padded_row_bytes, index, frac, width, out);
  } else {
    RemapRowT<3>(padded, padded_row_bytes, index, frac, width, out);
  }
}

}  // namespace parvis::rectify_internal::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // include guard
