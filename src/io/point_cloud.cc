// PLY writer (contract in include/parvis/io/ply.h).
#include <bit>
#include <cmath>
#include <cstring>

#include "parvis/core/file_write.h"
#include "parvis/io/ply.h"

namespace parvis {

Status WritePly(const std::string& path, const PointCloud& cloud) {
  if (cloud.xyz.size() != cloud.rgb.size()) {
    return InvalidArgumentError(path + ": point cloud has " + std::to_string(cloud.xyz.size()) +
                                " points but " + std::to_string(cloud.rgb.size()) + " colours");
  }
  const std::string header = "ply\nformat binary_little_endian 1.0\ncomment written by parvis\n"
                             "element vertex " + std::to_string(cloud.xyz.size()) +
                             "\nproperty float x\nproperty float y\nproperty float z\n"
                             "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                             "end_header\n";
  constexpr size_t kVertexBytes = 3 * sizeof(float) + 3;
  std::string bytes = header;
  bytes.resize(header.size() + cloud.xyz.size() * kVertexBytes);
  char* out = bytes.data() + header.size();
  for (size_t i = 0; i < cloud.xyz.size(); ++i, out += kVertexBytes) {
    for (int k = 0; k < 3; ++k) {
      const float v = cloud.xyz[i][k];
      if (!std::isfinite(v)) {
        return InvalidArgumentError(path + ": point " + std::to_string(i) +
                                    " has a non-finite coordinate");
      }
      uint32_t u = std::bit_cast<uint32_t>(v);
      if constexpr (std::endian::native == std::endian::big) u = __builtin_bswap32(u);
      std::memcpy(out + 4 * k, &u, 4);
    }
    out[12] = static_cast<char>(cloud.rgb[i].r);
    out[13] = static_cast<char>(cloud.rgb[i].g);
    out[14] = static_cast<char>(cloud.rgb[i].b);
  }
  return WriteFileAtomic(path, bytes);
}

}  // namespace parvis
