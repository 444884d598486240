// Scalar references of the map and the remap (contract in include/parvis/stereo/rectify.h):
// written from the definitions, without the plan, the padded copy or the incremental rows of
// the fast path, so the tests compare two independent statements.
#include <cmath>
#include <string>

#include "parvis/core/message_text.h"
#include "parvis/stereo/rectify.h"
#include "stereo/rectify_internal.h"

namespace parvis::ref {
namespace {

using rectify_internal::Blend;
using rectify_internal::FixedPoint;
using rectify_internal::kFracBits;
using rectify_internal::kFracOne;

template <class P>
Status RemapRef(ImageView<const P> src, ImageView<const float> map_x,
                ImageView<const float> map_y, ImageView<P> dst) {
  if (src.empty() || map_x.empty() || map_x.width() != map_y.width() ||
      map_x.height() != map_y.height() || dst.width() != map_x.width() ||
      dst.height() != map_x.height()) {
    return InvalidArgumentError("ref::Remap: src must be non-empty and map_x, map_y, dst of one "
                                "size, got src " + SizeText(src.width(), src.height()) +
                                ", maps " + SizeText(map_x.width(), map_x.height()) + " / " +
                                SizeText(map_y.width(), map_y.height()) + ", dst " +
                                SizeText(dst.width(), dst.height()));
  }
  constexpr int C = PixelTraits<P>::kChannels;
  const int w = src.width(), h = src.height();
  // Tap (x, y) channel c, 0 outside the image (BORDER_CONSTANT).
  auto tap = [&](int64_t x, int64_t y, int c) -> int {
    if (x < 0 || y < 0 || x >= w || y >= h) return 0;
    return reinterpret_cast<const uint8_t*>(src.Row(static_cast<int>(y)))[x * C + c];
  };
  for (int y = 0; y < dst.height(); ++y) {
    uint8_t* out = reinterpret_cast<uint8_t*>(dst.Row(y));
    for (int x = 0; x < dst.width(); ++x) {
      int64_t X = 0, Y = 0;
      const bool finite = FixedPoint(map_x(x, y), X) && FixedPoint(map_y(x, y), Y);
      const int64_t x0 = X >> kFracBits, y0 = Y >> kFracBits;
      const int fx = static_cast<int>(X & (kFracOne - 1)), fy = static_cast<int>(Y & (kFracOne - 1));
      for (int c = 0; c < C; ++c) {
        out[x * C + c] = finite ? static_cast<uint8_t>(Blend(tap(x0, y0, c), tap(x0 + 1, y0, c),
                                                             tap(x0, y0 + 1, c),
                                                             tap(x0 + 1, y0 + 1, c), fx, fy))
                                : 0;
      }
    }
  }
  return Status::Ok();
}

}  // namespace

Status InitUndistortRectifyMap(const Mat3d& K, const Distortion5& D, const Mat3d& R,
                               const Mat34d& P, ImageView<float> map_x, ImageView<float> map_y) {
  if (map_x.empty() || map_x.width() != map_y.width() || map_x.height() != map_y.height()) {
    return InvalidArgumentError("ref::InitUndistortRectifyMap: maps must be non-empty and of "
                                "one size");
  }
  // M = P[:, :3] R; the ray of pixel (u, v) is M^-1 (u, v, 1), with M^-1 = adj(M) / det(M).
  double M[3][3] = {};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) M[i][j] += P[i * 4 + k] * R[k * 3 + j];
  double inv[3][3];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      // Cofactor of M[j][i] (the adjugate is the transposed cofactor matrix).
      const int r0 = (j + 1) % 3, r1 = (j + 2) % 3, c0 = (i + 1) % 3, c1 = (i + 2) % 3;
      inv[i][j] = M[r0][c0] * M[r1][c1] - M[r0][c1] * M[r1][c0];
    }
  }
  const double det = M[0][0] * inv[0][0] + M[0][1] * inv[1][0] + M[0][2] * inv[2][0];
  if (!(std::abs(det) > 1e-300)) {
    return InvalidArgumentError("ref::InitUndistortRectifyMap: P[:, :3] R is singular");
  }
  for (int y = 0; y < map_x.height(); ++y) {
    for (int x = 0; x < map_x.width(); ++x) {
      const double ray[3] = {inv[0][0] * x + inv[0][1] * y + inv[0][2],
                             inv[1][0] * x + inv[1][1] * y + inv[1][2],
                             inv[2][0] * x + inv[2][1] * y + inv[2][2]};
      const double xn = ray[0] / ray[2], yn = ray[1] / ray[2];  // det cancels
      const double r2 = xn * xn + yn * yn;
      const double radial = 1 + D[0] * r2 + D[1] * r2 * r2 + D[4] * r2 * r2 * r2;
      const double xd = xn * radial + 2 * D[2] * xn * yn + D[3] * (r2 + 2 * xn * xn);
      const double yd = yn * radial + D[2] * (r2 + 2 * yn * yn) + 2 * D[3] * xn * yn;
      map_x(x, y) = static_cast<float>(K[0] * xd + K[1] * yd + K[2]);
      map_y(x, y) = static_cast<float>(K[4] * yd + K[5]);
    }
  }
  return Status::Ok();
}

Status Remap(ImageView<const uint8_t> src, ImageView<const float> map_x,
             ImageView<const float> map_y, ImageView<uint8_t> dst) {
  return RemapRef(src, map_x, map_y, dst);
}
Status Remap(ImageView<const Rgb8> src, ImageView<const float> map_x,
             ImageView<const float> map_y, ImageView<Rgb8> dst) {
  return RemapRef(src, map_x, map_y, dst);
}

}  // namespace parvis::ref
