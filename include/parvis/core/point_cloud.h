// A coloured point cloud as plain data: what the stereo module makes from a disparity map
// (parvis/stereo/depth.h, ReprojectToPointCloud) and the io module writes (parvis/io/ply.h).
// It lives in core so that neither module depends on the other.
//
//   parvis::PointCloud cloud;
//   PARVIS_RETURN_IF_ERROR(parvis::ReprojectToPointCloud(disparity, left_rgb, Q, cloud));
//   PARVIS_RETURN_IF_ERROR(parvis::WritePly("cloud.ply", cloud));
#pragma once

#include <array>
#include <vector>

#include "parvis/core/image.h"

namespace parvis {

struct PointCloud {
  std::vector<std::array<float, 3>> xyz;  // X right, Y down, Z forward (camera 1, rectified)
  std::vector<Rgb8> rgb;                   // one colour per point (same size as xyz)
};

}  // namespace parvis
