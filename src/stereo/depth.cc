// Depth and points from disparity (contract in include/parvis/stereo/depth.h).
#include "parvis/stereo/depth.h"

#include <cmath>
#include <limits>
#include <string>

#include "parvis/core/message_text.h"

namespace parvis {
namespace {

Status CheckQ(const Mat4d& Q, const char* fn) {
  for (double v : Q) {
    if (!std::isfinite(v)) return InvalidArgumentError(std::string(fn) + ": Q must be finite");
  }
  return Status::Ok();
}

// (X, Y, Z) / W of pixel (x, y) at disparity d; false when invalid.
bool Reproject(const Mat4d& Q, int x, int y, float d, double out[3]) {
  if (!std::isfinite(d) || d <= 0) return false;
  double h[4];
  for (int i = 0; i < 4; ++i) h[i] = Q[i * 4] * x + Q[i * 4 + 1] * y + Q[i * 4 + 2] * d + Q[i * 4 + 3];
  if (!(h[3] > 0)) return false;
  for (int i = 0; i < 3; ++i) out[i] = h[i] / h[3];
  return std::isfinite(out[0]) && std::isfinite(out[1]) && std::isfinite(out[2]);
}

}  // namespace

Status DepthFromDisparity(ImageView<const float> disparity, const Mat4d& Q,
                          ImageView<float> depth) {
  PARVIS_RETURN_IF_ERROR(CheckQ(Q, "DepthFromDisparity"));
  if (disparity.empty() || depth.width() != disparity.width() ||
      depth.height() != disparity.height()) {
    return InvalidArgumentError("DepthFromDisparity: depth size " +
                                SizeText(depth.width(), depth.height()) +
                                " must equal the (non-empty) disparity size " +
                                SizeText(disparity.width(), disparity.height()));
  }
  for (int y = 0; y < disparity.height(); ++y) {
    for (int x = 0; x < disparity.width(); ++x) {
      double p[3];
      depth(x, y) = Reproject(Q, x, y, disparity(x, y), p) ? static_cast<float>(p[2])
                                                            : std::numeric_limits<float>::infinity();
    }
  }
  return Status::Ok();
}

Status ReprojectToPointCloud(ImageView<const float> disparity, ImageView<const Rgb8> colour,
                             const Mat4d& Q, PointCloud& cloud) {
  PARVIS_RETURN_IF_ERROR(CheckQ(Q, "ReprojectToPointCloud"));
  if (disparity.empty() || colour.width() != disparity.width() ||
      colour.height() != disparity.height()) {
    return InvalidArgumentError("ReprojectToPointCloud: colour size " +
                                SizeText(colour.width(), colour.height()) +
                                " must equal the (non-empty) disparity size " +
                                SizeText(disparity.width(), disparity.height()));
  }
  cloud.xyz.clear();
  cloud.rgb.clear();
  for (int y = 0; y < disparity.height(); ++y) {
    for (int x = 0; x < disparity.width(); ++x) {
      double p[3];
      if (!Reproject(Q, x, y, disparity(x, y), p)) continue;
      const std::array<float, 3> f = {static_cast<float>(p[0]), static_cast<float>(p[1]),
                                      static_cast<float>(p[2])};
      // A tiny disparity can put a point beyond float's range; it is no useful point.
      if (!std::isfinite(f[0]) || !std::isfinite(f[1]) || !std::isfinite(f[2])) continue;
      cloud.xyz.push_back(f);
      cloud.rgb.push_back(colour(x, y));
    }
  }
  return Status::Ok();
}

}  // namespace parvis
