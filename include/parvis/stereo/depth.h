// Depth and 3-D points from a disparity map of a rectified pair, through the reprojection
// matrix Q of the rectification (parvis/stereo/rectify.h; cv::stereoRectify's Q):
//   (X, Y, Z, W) = Q (x, y, d, 1);  point = (X, Y, Z) / W, in the unit of the baseline T.
// For a CALIB_ZERO_DISPARITY rectification Z / W = f' * baseline / d.
//
//   PARVIS_RETURN_IF_ERROR(parvis::DepthFromDisparity(disparity, rect.calibration().Q, depth));
//   parvis::PointCloud cloud;
//   PARVIS_RETURN_IF_ERROR(parvis::ReprojectToPointCloud(disparity, left, Q, cloud));
//
// Invalid: a disparity that is not finite or <= 0, or a point with W <= 0 (behind the camera),
// gives depth +inf and no point (also a point beyond float range). Thread-safety: reentrant.
#pragma once

#include "parvis/core/calibration.h"
#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/point_cloud.h"
#include "parvis/core/status.h"

namespace parvis {

// depth(x, y) = Z / W in metres (the calibration's unit); depth has the disparity's size.
// InvalidArgument for a size mismatch or a Q that is not finite.
PARVIS_API Status DepthFromDisparity(ImageView<const float> disparity, const Mat4d& Q,
                                     ImageView<float> depth);

// One point per valid pixel, in row-major order, coloured from `colour` (the rectified left
// image, the disparity's size). `cloud` is cleared first. Same errors as DepthFromDisparity.
PARVIS_API Status ReprojectToPointCloud(ImageView<const float> disparity,
                                        ImageView<const Rgb8> colour, const Mat4d& Q,
                                        PointCloud& cloud);

}  // namespace parvis
