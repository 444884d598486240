// Corner repeatability under a homography, and the Oxford homography file reader.
#include "parvis/geometry/repeatability.h"

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>

#include "parvis/core/file_read.h"
#include "parvis/core/message_text.h"

namespace parvis {

Result<Homography> ReadHomography(const std::string& path) {
  // 9 numbers: 64 KiB leaves room for any formatting and comments-free padding, and bounds what
  // a wrong --h argument (a FIFO, /dev/zero, a video file) can cost.
  constexpr uint64_t kMaxHomographyFileBytes = uint64_t{64} << 10;
  Result<std::string> text = ReadFileBounded(path, kMaxHomographyFileBytes, "homography file");
  if (!text.ok()) return text.status();
  Homography h{};
  std::istringstream in(*text);
  std::string token;
  int n = 0;
  while (in >> token) {
    if (n == 9) return DataLossError(path + ": more than 9 numbers (expected a 3x3 matrix)");
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (end == token.c_str() || *end != '\0' || !std::isfinite(v)) {
      return DataLossError(path + ": number " + std::to_string(n + 1) + ": " +
                           QuoteForMessage(token) + " is not a finite number");
    }
    h[n++] = v;
  }
  if (n != 9) {
    return DataLossError(path + ": expected 9 numbers (a 3x3 matrix), got " + std::to_string(n));
  }
  if (h[8] == 0.0) return DataLossError(path + ": H[2][2] must not be 0");
  return h;
}

Status CheckRepeatabilityOptions(const RepeatabilityOptions& o) {
  if (!(o.tolerance_px > 0.0) || !std::isfinite(o.tolerance_px)) {
    return InvalidArgumentError("CornerRepeatability: tolerance_px must be finite and > 0, got " +
                                std::to_string(o.tolerance_px));
  }
  return Status::Ok();
}

Result<Repeatability> CornerRepeatability(const CornerImage& image1, const CornerImage& image_n,
                                          const Homography& H, const RepeatabilityOptions& o) {
  const int w1 = image1.width, h1 = image1.height, wn = image_n.width, hn = image_n.height;
  if (w1 < 1 || h1 < 1 || wn < 1 || hn < 1) {
    return InvalidArgumentError("CornerRepeatability: image sizes must be >= 1x1, got " +
                                std::to_string(w1) + "x" + std::to_string(h1) + " and " +
                                std::to_string(wn) + "x" + std::to_string(hn));
  }
  PARVIS_RETURN_IF_ERROR(CheckRepeatabilityOptions(o));
  const double tol = o.tolerance_px;
  Repeatability r;
  const double tol2 = tol * tol;
  for (const HarrisCorner& p : image1.corners) {
    const double x = p.x, y = p.y;
    const double wz = H[6] * x + H[7] * y + H[8];
    if (!(std::abs(wz) > 1e-12)) continue;
    const double u = (H[0] * x + H[1] * y + H[2]) / wz;
    const double v = (H[3] * x + H[4] * y + H[5]) / wz;
    if (!(u >= 0 && u <= wn - 1 && v >= 0 && v <= hn - 1)) continue;
    ++r.visible;
    for (const HarrisCorner& q : image_n.corners) {
      const double dx = q.x - u, dy = q.y - v;
      if (dx * dx + dy * dy <= tol2) {
        ++r.repeated;
        break;
      }
    }
  }
  r.repeatability = r.visible > 0 ? double(r.repeated) / r.visible : 0.0;
  return r;
}

}  // namespace parvis
