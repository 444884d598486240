// PLY point-cloud files (binary little-endian, the variant MeshLab, CloudCompare and Open3D
// read): x y z as float32, red green blue as uint8 per vertex, no faces.
//
//   PARVIS_RETURN_IF_ERROR(parvis::WritePly("cloud.ply", cloud));
//
// Written atomically (core/file_write.h). Errors: InvalidArgument when xyz and rgb differ in
// size or a coordinate is not finite (naming the point), IoError from the write.
// Thread-safety: reentrant.
#pragma once

#include <string>

#include "parvis/core/export.h"
#include "parvis/core/point_cloud.h"
#include "parvis/core/status.h"

namespace parvis {

PARVIS_API Status WritePly(const std::string& path, const PointCloud& cloud);

}  // namespace parvis
