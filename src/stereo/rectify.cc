// Rectification (contract in include/parvis/stereo/rectify.h): the rectifying transforms, the
// maps, the remap plans, argument checks and the stripes over the executor. The SIMD rows are
// in rectify-inl.h.
#include "parvis/stereo/rectify.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <string>

#include "parvis/core/message_text.h"
#include "stereo/rectify_internal.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "stereo/rectify-inl.h"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "stereo/rectify-inl.h"

#if HWY_ONCE
namespace parvis {
namespace rectify_internal {
HWY_EXPORT(RemapRow);
HWY_EXPORT(CompiledTarget);
}  // namespace rectify_internal

namespace {

using namespace rectify_internal;  // NOLINT: the constants of the fixed-point rule

// ---- small 3x3 algebra in double ----
using Vec3 = std::array<double, 3>;

Mat3d Mul(const Mat3d& a, const Mat3d& b) {
  Mat3d c{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) c[i * 3 + j] += a[i * 3 + k] * b[k * 3 + j];
  return c;
}
Mat3d Transpose(const Mat3d& a) { return {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]}; }
Vec3 Mul(const Mat3d& a, const Vec3& v) {
  return {a[0] * v[0] + a[1] * v[1] + a[2] * v[2], a[3] * v[0] + a[4] * v[1] + a[5] * v[2],
          a[6] * v[0] + a[7] * v[1] + a[8] * v[2]};
}
double Norm(const Vec3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

// Rotation vector -> matrix (Rodrigues' formula).
Mat3d RotationFromVector(const Vec3& om) {
  const double theta = Norm(om);
  if (theta < DBL_EPSILON) return {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const double c = std::cos(theta), s = std::sin(theta), c1 = 1 - c;
  const double x = om[0] / theta, y = om[1] / theta, z = om[2] / theta;
  return {c + c1 * x * x,     c1 * x * y - s * z, c1 * x * z + s * y,
          c1 * x * y + s * z, c + c1 * y * y,     c1 * y * z - s * x,
          c1 * x * z - s * y, c1 * y * z + s * x, c + c1 * z * z};
}

// Rotation matrix -> vector, for the rotations CheckStereoCalibration accepts (as
// cv::Rodrigues, without its SVD re-orthogonalisation: R is orthonormal to 1e-6 already).
Vec3 VectorFromRotation(const Mat3d& R) {
  Vec3 r = {R[7] - R[5], R[2] - R[6], R[3] - R[1]};
  const double s = std::sqrt((r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) * 0.25);
  double c = (R[0] + R[4] + R[8] - 1) * 0.5;
  c = std::clamp(c, -1.0, 1.0);
  const double theta = std::acos(c);
  if (s < 1e-5) {
    if (c > 0) return {0, 0, 0};
    // theta ~ pi: the axis from the diagonal of (R + I) / 2.
    Vec3 t = {std::sqrt(std::max((R[0] + 1) * 0.5, 0.0)), std::sqrt(std::max((R[4] + 1) * 0.5, 0.0)),
              std::sqrt(std::max((R[8] + 1) * 0.5, 0.0))};
    if (R[1] < 0) t[1] = -t[1];
    if (R[2] < 0) t[2] = -t[2];
    const double n = Norm(t);
    return {t[0] / n * theta, t[1] / n * theta, t[2] / n * theta};
  }
  const double k = theta / (2 * s);
  return {r[0] * k, r[1] * k, r[2] * k};
}

// cv::undistortPoints of one pixel with OpenCV's fixed 5 iterations (normalised coordinates).
std::array<double, 2> UndistortPoint(const Mat3d& K, const Distortion5& D, double u, double v) {
  const double fx = K[0], fy = K[4], cx = K[2], cy = K[5];
  double x = (u - cx) / fx, y = (v - cy) / fy;
  const double x0 = x, y0 = y;
  const double k1 = D[0], k2 = D[1], p1 = D[2], p2 = D[3], k3 = D[4];
  for (int j = 0; j < 5; ++j) {
    const double r2 = x * x + y * y;
    const double icdist = 1 / (1 + ((k3 * r2 + k2) * r2 + k1) * r2);
    if (icdist < 0) return {x0, y0};
    const double dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
    const double dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
    x = (x0 - dx) * icdist;
    y = (y0 - dy) * icdist;
  }
  return {x, y};
}

// 3x3 inverse by cofactors; false when singular.
bool Invert(const Mat3d& a, Mat3d& inv) {
  const double c00 = a[4] * a[8] - a[5] * a[7], c01 = a[5] * a[6] - a[3] * a[8],
               c02 = a[3] * a[7] - a[4] * a[6];
  const double det = a[0] * c00 + a[1] * c01 + a[2] * c02;
  if (!std::isfinite(det) || std::abs(det) < 1e-300) return false;
  const double id = 1 / det;
  inv = {c00 * id, (a[2] * a[7] - a[1] * a[8]) * id, (a[1] * a[5] - a[2] * a[4]) * id,
         c01 * id, (a[0] * a[8] - a[2] * a[6]) * id, (a[2] * a[3] - a[0] * a[5]) * id,
         c02 * id, (a[1] * a[6] - a[0] * a[7]) * id, (a[0] * a[4] - a[1] * a[3]) * id};
  return true;
}

Mat3d Left3x3(const Mat34d& P) { return {P[0], P[1], P[2], P[4], P[5], P[6], P[8], P[9], P[10]}; }

Status CheckMaps(const char* fn, ImageView<float> map_x, ImageView<float> map_y) {
  if (map_x.empty() || map_x.width() != map_y.width() || map_x.height() != map_y.height()) {
    return InvalidArgumentError(std::string(fn) + ": map_x (" +
                                SizeText(map_x.width(), map_x.height()) + ") and map_y (" +
                                SizeText(map_y.width(), map_y.height()) +
                                ") must be non-empty and of the same size");
  }
  return Status::Ok();
}

template <class P>
Status CheckRemap(ImageView<const P> src, const RemapPlan& plan, ImageView<P> dst) {
  if (plan.width() == 0) return InvalidArgumentError("Remap: the plan is empty (use Create)");
  if (src.width() != plan.src_width() || src.height() != plan.src_height()) {
    return InvalidArgumentError("Remap: src size " + SizeText(src.width(), src.height()) +
                                " must equal the plan's source size " +
                                SizeText(plan.src_width(), plan.src_height()));
  }
  if (dst.width() != plan.width() || dst.height() != plan.height()) {
    return InvalidArgumentError("Remap: dst size " + SizeText(dst.width(), dst.height()) +
                                " must equal the plan's size " +
                                SizeText(plan.width(), plan.height()));
  }
  return Status::Ok();
}

template <class P>
Status RemapImpl(ImageView<const P> src, const RemapPlan& plan, Executor& ex, ImageView<P> dst,
                 RemapWorkspace& ws) {
  PARVIS_RETURN_IF_ERROR(CheckRemap(src, plan, dst));
  constexpr int C = PixelTraits<P>::kChannels;
  const int pw = plan.padded_width(), ph = plan.padded_height();
  const size_t row_bytes = static_cast<size_t>(pw) * C;
  if (ws.padded_width != pw || ws.padded_height != ph || ws.channels != C) {
    // Zero once: the border rows and columns are never written afterwards.
    ws.padded.assign(row_bytes * ph, 0);
    ws.padded_width = pw, ws.padded_height = ph, ws.channels = C;
  }
  uint8_t* padded = ws.padded.data();
  const int w = src.width();
  ex.ParallelForStripes(src.height(), kStripeRows, [&](int y0, int y1, int) {
    for (int y = y0; y < y1; ++y) {
      std::memcpy(padded + (y + 1) * row_bytes + C, src.Row(y), static_cast<size_t>(w) * C);
    }
  });
  const int dw = plan.width();
  ex.ParallelForStripes(plan.height(), kStripeRows, [&](int y0, int y1, int) {
    for (int y = y0; y < y1; ++y) {
      const size_t at = static_cast<size_t>(y) * dw;
      HWY_DYNAMIC_DISPATCH(RemapRow)(padded, row_bytes, plan.index() + at, plan.frac() + at, dw,
                                     C, reinterpret_cast<uint8_t*>(dst.Row(y)));
    }
  });
  return Status::Ok();
}

}  // namespace

Status ComputeStereoRectification(StereoCalibration& c, int width, int height) {
  PARVIS_RETURN_IF_ERROR(CheckImageSize(width, height, "ComputeStereoRectification: image"));
  {
    StereoCalibration plain = c;
    plain.has_rectification = false;
    plain.has_q = false;
    PARVIS_RETURN_IF_ERROR(CheckStereoCalibration(plain, "calibration"));
  }
  // Half the rotation on each camera, then the rotation taking the baseline onto the x axis.
  Vec3 om = VectorFromRotation(c.R);
  for (double& v : om) v *= -0.5;
  const Mat3d r_r = RotationFromVector(om);
  Vec3 t = Mul(r_r, c.T);
  if (!(std::abs(t[0]) > std::abs(t[1]))) {
    return InvalidArgumentError("calibration: key T: the baseline must be horizontal after the "
                                "rotation (|Tx| > |Ty|), got T' = " + NumText(t[0]) + " " +
                                NumText(t[1]) + " " + NumText(t[2]) +
                                "; parvis matches along rows only");
  }
  const double cx_sign = t[0] > 0 ? 1 : -1;
  const double nt = Norm(t);
  // ww = t x (sign, 0, 0), scaled to the angle between t and the x axis.
  Vec3 ww = {0, t[2] * cx_sign, -t[1] * cx_sign};
  const double nw = Norm(ww);
  if (nw > 0) {
    const double k = std::acos(std::abs(t[0]) / nt) / nw;
    for (double& v : ww) v *= k;
  }
  const Mat3d wR = RotationFromVector(ww);
  c.R1 = Mul(wR, Transpose(r_r));
  c.R2 = Mul(wR, r_r);
  t = Mul(c.R2, c.T);

  // f' from the vertical focal lengths (OpenCV 4.6: their mean at newImageSize = imageSize).
  const double fc = (c.K1[4] + c.K2[4]) * 0.5;
  double ccx[2], ccy[2];
  for (int k = 0; k < 2; ++k) {
    const Mat3d& K = k == 0 ? c.K1 : c.K2;
    const Distortion5& D = k == 0 ? c.D1 : c.D2;
    const Mat3d& Rk = k == 0 ? c.R1 : c.R2;
    double sx = 0, sy = 0;
    for (int i = 0; i < 4; ++i) {
      // OpenCV keeps these corner points in float between its steps.
      const float u = static_cast<float>((i % 2) * (width - 1));
      const float v = static_cast<float>((i < 2 ? 0 : 1) * (height - 1));
      const auto n = UndistortPoint(K, D, u, v);
      const Vec3 p = Mul(Rk, Vec3{static_cast<float>(n[0]), static_cast<float>(n[1]), 1.0});
      sx += static_cast<float>(fc * p[0] / p[2]);
      sy += static_cast<float>(fc * p[1] / p[2]);
    }
    ccx[k] = (width - 1) / 2.0 - sx / 4;
    ccy[k] = (height - 1) / 2.0 - sy / 4;
  }
  // CALIB_ZERO_DISPARITY: one principal point for both.
  const double cx = (ccx[0] + ccx[1]) * 0.5, cy = (ccy[0] + ccy[1]) * 0.5;
  c.P1 = {fc, 0, cx, 0, 0, fc, cy, 0, 0, 0, 1, 0};
  c.P2 = {fc, 0, cx, t[0] * fc, 0, fc, cy, 0, 0, 0, 1, 0};
  c.Q = QFromProjections(c.P1, c.P2);
  c.has_rectification = true;
  c.has_q = true;
  return Status::Ok();
}

Status InitUndistortRectifyMap(const Mat3d& K, const Distortion5& D, const Mat3d& R,
                               const Mat34d& P, ImageView<float> map_x, ImageView<float> map_y) {
  PARVIS_RETURN_IF_ERROR(CheckMaps("InitUndistortRectifyMap", map_x, map_y));
  Mat3d ir;
  if (!Invert(Mul(Left3x3(P), R), ir)) {
    return InvalidArgumentError("InitUndistortRectifyMap: P[:, :3] R is singular");
  }
  const double fx = K[0], skew = K[1], cx = K[2], fy = K[4], cy = K[5];
  const double k1 = D[0], k2 = D[1], p1 = D[2], p2 = D[3], k3 = D[4];
  for (int v = 0; v < map_x.height(); ++v) {
    float* mx = map_x.Row(v);
    float* my = map_y.Row(v);
    const double bx = v * ir[1] + ir[2], by = v * ir[4] + ir[5], bw = v * ir[7] + ir[8];
    for (int u = 0; u < map_x.width(); ++u) {
      const double w = 1 / (bw + u * ir[6]);
      const double x = (bx + u * ir[0]) * w, y = (by + u * ir[3]) * w;
      const double x2 = x * x, y2 = y * y, r2 = x2 + y2, xy2 = 2 * x * y;
      const double kr = 1 + ((k3 * r2 + k2) * r2 + k1) * r2;
      const double xd = x * kr + p1 * xy2 + p2 * (r2 + 2 * x2);
      const double yd = y * kr + p1 * (r2 + 2 * y2) + p2 * xy2;
      mx[u] = static_cast<float>(fx * xd + skew * yd + cx);
      my[u] = static_cast<float>(fy * yd + cy);
    }
  }
  return Status::Ok();
}

Result<RemapPlan> RemapPlan::Create(ImageView<const float> map_x, ImageView<const float> map_y,
                                    int src_width, int src_height) {
  if (map_x.empty() || map_x.width() != map_y.width() || map_x.height() != map_y.height()) {
    return InvalidArgumentError("RemapPlan::Create: map_x (" +
                                SizeText(map_x.width(), map_x.height()) + ") and map_y (" +
                                SizeText(map_y.width(), map_y.height()) +
                                ") must be non-empty and of the same size");
  }
  PARVIS_RETURN_IF_ERROR(CheckImageSize(src_width, src_height, "RemapPlan::Create: source"));
  const int64_t pw = int64_t{src_width} + 4, ph = int64_t{src_height} + 3;
  if (pw * ph * 3 >= (int64_t{1} << 31)) {
    return InvalidArgumentError("RemapPlan::Create: source " + SizeText(src_width, src_height) +
                                " is too large for 32-bit offsets ((w + 4) (h + 3) 3 < 2^31)");
  }
  RemapPlan plan;
  plan.width_ = map_x.width(), plan.height_ = map_x.height();
  plan.src_width_ = src_width, plan.src_height_ = src_height;
  const size_t n = static_cast<size_t>(plan.width_) * plan.height_;
  plan.index_.resize(n);
  plan.frac_.resize(n);
  // Fully outside: two zero rows at the bottom-left of the padded copy.
  const int32_t outside = static_cast<int32_t>((ph - 2) * pw);
  for (int y = 0; y < plan.height_; ++y) {
    const float* mx = map_x.Row(y);
    const float* my = map_y.Row(y);
    for (int x = 0; x < plan.width_; ++x) {
      const size_t i = static_cast<size_t>(y) * plan.width_ + x;
      int64_t fx = 0, fy = 0;
      if (!FixedPoint(mx[x], fx) || !FixedPoint(my[x], fy)) {
        plan.index_[i] = outside, plan.frac_[i] = 0;
        continue;
      }
      const int64_t x0 = fx >> kFracBits, y0 = fy >> kFracBits;  // floor
      if (x0 < -1 || x0 > src_width - 1 || y0 < -1 || y0 > src_height - 1) {
        plan.index_[i] = outside, plan.frac_[i] = 0;
        continue;
      }
      plan.index_[i] = static_cast<int32_t>((y0 + 1) * pw + (x0 + 1));
      plan.frac_[i] = static_cast<uint16_t>((fx & (kFracOne - 1)) | (fy & (kFracOne - 1)) << 8);
    }
  }
  return plan;
}

Status Remap(ImageView<const uint8_t> src, const RemapPlan& plan, Executor& ex,
             ImageView<uint8_t> dst, RemapWorkspace& workspace) {
  return RemapImpl(src, plan, ex, dst, workspace);
}
Status Remap(ImageView<const Rgb8> src, const RemapPlan& plan, Executor& ex, ImageView<Rgb8> dst,
             RemapWorkspace& workspace) {
  return RemapImpl(src, plan, ex, dst, workspace);
}

Result<StereoRectifier> StereoRectifier::Create(const StereoCalibration& calibration, int width,
                                                int height) {
  PARVIS_RETURN_IF_ERROR(CheckImageSize(width, height, "StereoRectifier: frame"));
  PARVIS_RETURN_IF_ERROR(CheckStereoCalibration(calibration, "calibration"));
  if ((calibration.image_width != 0 || calibration.image_height != 0) &&
      (calibration.image_width != width || calibration.image_height != height)) {
    return InvalidArgumentError(
        "calibration: key image_width/image_height: the calibration is for " +
        SizeText(calibration.image_width, calibration.image_height) + " images but the frames are " +
        SizeText(width, height));
  }
  StereoRectifier r;
  r.calibration_ = calibration;
  r.width_ = width, r.height_ = height;
  if (!r.calibration_.has_rectification) {
    PARVIS_RETURN_IF_ERROR(ComputeStereoRectification(r.calibration_, width, height));
  } else if (!r.calibration_.has_q) {
    r.calibration_.Q = QFromProjections(r.calibration_.P1, r.calibration_.P2);
    r.calibration_.has_q = true;
  }
  const StereoCalibration& c = r.calibration_;
  for (int k = 0; k < 2; ++k) {
    for (Image<float>& m : r.maps_[k]) {
      auto img = Image<float>::Create(width, height);
      if (!img.ok()) return img.status();
      m = std::move(*img);
    }
    PARVIS_RETURN_IF_ERROR(InitUndistortRectifyMap(k == 0 ? c.K1 : c.K2, k == 0 ? c.D1 : c.D2,
                                                   k == 0 ? c.R1 : c.R2, k == 0 ? c.P1 : c.P2,
                                                   r.maps_[k][0].view(), r.maps_[k][1].view()));
    auto plan = RemapPlan::Create(r.maps_[k][0].cview(), r.maps_[k][1].cview(), width, height);
    if (!plan.ok()) return plan.status();
    r.plans_[k] = std::move(*plan);
  }
  return r;
}

namespace {
template <class P>
Status RectifyPair(const RemapPlan* plans, RemapWorkspace& ws, ImageView<const P> left,
                   ImageView<const P> right, Executor& ex, ImageView<P> left_out,
                   ImageView<P> right_out) {
  Status st = Remap(left, plans[0], ex, left_out, ws);
  if (!st.ok()) return st.WithContext("StereoRectifier::Rectify: left");
  st = Remap(right, plans[1], ex, right_out, ws);
  if (!st.ok()) return st.WithContext("StereoRectifier::Rectify: right");
  return Status::Ok();
}
}  // namespace

Status StereoRectifier::Rectify(ImageView<const uint8_t> left, ImageView<const uint8_t> right,
                                Executor& ex, ImageView<uint8_t> left_out,
                                ImageView<uint8_t> right_out) {
  return RectifyPair(plans_, workspace_, left, right, ex, left_out, right_out);
}
Status StereoRectifier::Rectify(ImageView<const Rgb8> left, ImageView<const Rgb8> right,
                                Executor& ex, ImageView<Rgb8> left_out,
                                ImageView<Rgb8> right_out) {
  return RectifyPair(plans_, workspace_, left, right, ex, left_out, right_out);
}

const char* RectifySimdTarget() {
  return hwy::TargetName(HWY_DYNAMIC_DISPATCH(rectify_internal::CompiledTarget)());
}

}  // namespace parvis
#endif  // HWY_ONCE
