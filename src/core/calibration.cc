// Calibration rules (contract in include/parvis/core/calibration.h).
#include "parvis/core/calibration.h"

#include <cmath>

#include "parvis/core/image.h"
#include "parvis/core/message_text.h"

namespace parvis {
namespace {

template <size_t N>
Status CheckFinite(const std::array<double, N>& m, const std::string& source, const char* key) {
  for (size_t i = 0; i < N; ++i) {
    if (!std::isfinite(m[i])) {
      return InvalidArgumentError(source + ": key " + key + ": entry " + std::to_string(i) +
                                  " must be finite, got " + NumText(m[i]));
    }
  }
  return Status::Ok();
}

Status CheckCameraMatrix(const Mat3d& K, const std::string& source, const char* key) {
  PARVIS_RETURN_IF_ERROR(CheckFinite(K, source, key));
  if (!(K[0] > 0 && K[4] > 0)) {
    return InvalidArgumentError(source + ": key " + key + ": fx and fy must be > 0, got fx " +
                                NumText(K[0]) + ", fy " + NumText(K[4]));
  }
  if (K[3] != 0 || K[6] != 0 || K[7] != 0 || std::abs(K[8] - 1) > 1e-9) {
    return InvalidArgumentError(source + ": key " + key +
                                ": must be [fx s cx; 0 fy cy; 0 0 1], got second/third rows " +
                                NumText(K[3]) + " " + NumText(K[4]) + " " + NumText(K[5]) + "; " +
                                NumText(K[6]) + " " + NumText(K[7]) + " " + NumText(K[8]));
  }
  return Status::Ok();
}

Status CheckRotation(const Mat3d& R, const std::string& source, const char* key) {
  PARVIS_RETURN_IF_ERROR(CheckFinite(R, source, key));
  double worst = 0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      double dot = 0;
      for (int k = 0; k < 3; ++k) dot += R[k * 3 + i] * R[k * 3 + j];
      worst = std::max(worst, std::abs(dot - (i == j ? 1.0 : 0.0)));
    }
  }
  const double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                     R[2] * (R[3] * R[7] - R[4] * R[6]);
  if (worst > 1e-6 || det <= 0) {
    return InvalidArgumentError(source + ": key " + key +
                                ": must be a rotation (|R^T R - I| <= 1e-6, det > 0), got "
                                "|R^T R - I| = " + NumText(worst) + ", det " + NumText(det));
  }
  return Status::Ok();
}

Status CheckProjection(const Mat34d& P, const std::string& source, const char* key, bool first) {
  PARVIS_RETURN_IF_ERROR(CheckFinite(P, source, key));
  if (!(P[0] > 0 && P[5] > 0)) {
    return InvalidArgumentError(source + ": key " + key + ": fx' and fy' must be > 0, got " +
                                NumText(P[0]) + ", " + NumText(P[5]));
  }
  if (P[4] != 0 || P[8] != 0 || P[9] != 0 || std::abs(P[10] - 1) > 1e-9 || P[11] != 0) {
    return InvalidArgumentError(source + ": key " + key +
                                ": rows 2 and 3 must be [0 fy' cy' Ty; 0 0 1 0]");
  }
  if (first && (P[3] != 0 || P[7] != 0)) {
    return InvalidArgumentError(source + ": key " + key + ": the fourth column must be 0, got " +
                                NumText(P[3]) + ", " + NumText(P[7]));
  }
  return Status::Ok();
}

}  // namespace

Status CheckStereoCalibration(const StereoCalibration& c, const std::string& source) {
  if (c.image_width != 0 || c.image_height != 0) {
    Status st = CheckImageSize(c.image_width, c.image_height, "image size");
    if (!st.ok()) {
      return InvalidArgumentError(source + ": key image_width/image_height: " + st.message());
    }
  }
  PARVIS_RETURN_IF_ERROR(CheckCameraMatrix(c.K1, source, "K1"));
  PARVIS_RETURN_IF_ERROR(CheckCameraMatrix(c.K2, source, "K2"));
  PARVIS_RETURN_IF_ERROR(CheckFinite(c.D1, source, "D1"));
  PARVIS_RETURN_IF_ERROR(CheckFinite(c.D2, source, "D2"));
  PARVIS_RETURN_IF_ERROR(CheckRotation(c.R, source, "R"));
  PARVIS_RETURN_IF_ERROR(CheckFinite(c.T, source, "T"));
  if (c.T[0] == 0 && c.T[1] == 0 && c.T[2] == 0) {
    return InvalidArgumentError(source + ": key T: the baseline must not be 0");
  }
  if (c.has_rectification) {
    PARVIS_RETURN_IF_ERROR(CheckRotation(c.R1, source, "R1"));
    PARVIS_RETURN_IF_ERROR(CheckRotation(c.R2, source, "R2"));
    PARVIS_RETURN_IF_ERROR(CheckProjection(c.P1, source, "P1", true));
    PARVIS_RETURN_IF_ERROR(CheckProjection(c.P2, source, "P2", false));
    if (!(std::abs(c.P2[3]) > std::abs(c.P2[7]))) {
      return InvalidArgumentError(source + ": key P2: the baseline must be horizontal "
                                  "(|P2(0,3)| > |P2(1,3)|), got P2(0,3) " + NumText(c.P2[3]) +
                                  ", P2(1,3) " + NumText(c.P2[7]) +
                                  "; parvis matches along rows only");
    }
  }
  if (c.has_q) PARVIS_RETURN_IF_ERROR(CheckFinite(c.Q, source, "Q"));
  return Status::Ok();
}

Mat4d QFromProjections(const Mat34d& P1, const Mat34d& P2) {
  const double f = P1[0], cx1 = P1[2], cy1 = P1[6], cx2 = P2[2];
  const double tx = P2[3] / P2[0];
  return {1, 0, 0, -cx1, 0, 1, 0, -cy1, 0, 0, 0, f, 0, 0, -1 / tx, (cx1 - cx2) / tx};
}

}  // namespace parvis
