// The geometric verification of a registration (parvis/geometry/registration.h): the
// inlier count against the overlap (Brown & Lowe 2007), the outline of the mapped image, and
// inliers that lie on a line.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "geometry/registration_internal.h"
#include "parvis/core/message_text.h"
#include "parvis/geometry/registration.h"

namespace parvis {

Status CheckVerificationOptions(const VerificationOptions& v, const std::string& fn) {
  if (!(v.alpha >= 0 && std::isfinite(v.alpha))) {
    return InvalidArgumentError(fn + "verification.alpha must be finite and >= 0, got " +
                                NumText(v.alpha));
  }
  if (!(v.beta >= 0 && v.beta <= 1)) {
    return InvalidArgumentError(fn + "verification.beta must be in [0, 1], got " + NumText(v.beta));
  }
  return Status::Ok();
}

namespace {

struct Point2 {
  double x, y;
};

double Cross(const Point2& o, const Point2& a, const Point2& b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

// The width of a point set: the smallest distance between two parallel lines enclosing it (0
// for fewer than 3 non-collinear points). Convex hull (Andrew's monotone chain), then, since
// the narrowest strip of a convex polygon has one side along an edge, the least over the edges
// of the farthest vertex from the edge's line (O(h^2), h hull vertices: tens).
double Width(std::vector<Point2> p) {
  std::sort(p.begin(), p.end(), [](const Point2& a, const Point2& b) {
    return a.x < b.x || (a.x == b.x && a.y < b.y);
  });
  p.erase(std::unique(p.begin(), p.end(),
                      [](const Point2& a, const Point2& b) { return a.x == b.x && a.y == b.y; }),
          p.end());
  if (p.size() < 3) return 0;
  std::vector<Point2> hull(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {  // lower hull
    while (k >= 2 && Cross(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i-- > 0;) {  // upper hull
    while (k >= t && Cross(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  hull.resize(k - 1);  // the last point is the first
  if (hull.size() < 3) return 0;
  double width = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < hull.size(); ++i) {
    const Point2& a = hull[i];
    const Point2& b = hull[(i + 1) % hull.size()];
    const double len = std::hypot(b.x - a.x, b.y - a.y);
    double far = 0;
    for (const Point2& q : hull) far = std::max(far, std::abs(Cross(a, b, q)) / len);
    width = std::min(width, far);
  }
  return width;
}

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

}  // namespace

const char* RegistrationRejectionName(RegistrationRejection r) {
  switch (r) {
    case RegistrationRejection::kNone:
      return "none";
    case RegistrationRejection::kTooFewMatches:
      return "too_few_matches";
    case RegistrationRejection::kNoConsensus:
      return "no_consensus";
    case RegistrationRejection::kInlierCount:
      return "inlier_count";
    case RegistrationRejection::kOutline:
      return "outline";
    case RegistrationRejection::kInliersOnALine:
      return "inliers_on_a_line";
  }
  return "unknown";
}

Status VerifyRegistration(const PointCorrespondences& m, const HomographyEstimate& e, int width1,
                          int height1, int width2, int height2, double threshold_px,
                          const VerificationOptions& o, RegistrationRejection& rejection,
                          std::string& reason, int* overlap_matches) {
  const std::string fn = "VerifyRegistration: ";
  PARVIS_RETURN_IF_ERROR(CheckVerificationOptions(o, fn));
  for (const auto& [w, h, which] : {std::tuple{width1, height1, "1"}, {width2, height2, "2"}}) {
    if (w < 2 || h < 2) {
      return InvalidArgumentError(fn + "image " + which + " must be at least 2x2, got " +
                                  std::to_string(w) + "x" + std::to_string(h));
    }
  }
  if (!(threshold_px > 0 && threshold_px <= 1e4)) {
    return InvalidArgumentError(fn + "threshold_px must be in (0, 10000], got " +
                                NumText(threshold_px));
  }
  const size_t n = m.size();
  if (m.y1.size() != n || m.x2.size() != n || m.y2.size() != n) {
    return InvalidArgumentError(fn + "x1, y1, x2, y2 must have the same length");
  }
  if (!e.found || e.inlier_mask.size() != n) {
    return InvalidArgumentError(fn + "needs a found estimate with one inlier_mask entry per " +
                                "match (found " + std::to_string(e.found) + ", mask " +
                                std::to_string(e.inlier_mask.size()) + ", matches " +
                                std::to_string(n) + ")");
  }
  rejection = RegistrationRejection::kNone;
  reason.clear();
  const Homography& H = e.H;
  // H is defined up to scale (and sign): orient it so that image 1's corner (0, 0) has w > 0.
  const double w00 = H[8];
  const double sign = w00 < 0 ? -1.0 : 1.0;
  auto map = [&](double x, double y, Point2& q) {
    const double w = sign * (H[6] * x + H[7] * y + H[8]);
    q = {sign * (H[0] * x + H[1] * y + H[2]) / w, sign * (H[3] * x + H[4] * y + H[5]) / w};
    return w;
  };
  // n_f of the count rule: the matches in the overlap, i.e. whose image-1 point lands inside
  // image 2 in front of the camera (w > 0); an inlier always counts (n_i <= n_f).
  int overlap = 0;
  for (size_t i = 0; i < n; ++i) {
    Point2 q;
    const double w = map(m.x1[i], m.y1[i], q);
    overlap += e.inlier_mask[i] ||
               (w > 0 && q.x >= 0 && q.y >= 0 && q.x <= width2 - 1.0 && q.y <= height2 - 1.0);
  }
  if (overlap_matches) *overlap_matches = overlap;
  if (o.check_geometry) {
    // (a) The outline. w is affine in (x, y), so w > 0 at the four corners means w > 0 on all of
    // image 1: no pixel maps through the line at infinity (to the far side of camera 2), and
    // the image of the convex outline is a bounded convex quadrilateral. Its turns must keep
    // image 1's orientation (all positive in y-down pixel order): a mirrored or folded outline
    // is no view of a plane's front, the rule the sampler applies to each minimal sample.
    const Point2 corners[4] = {
        {0, 0}, {width1 - 1.0, 0}, {width1 - 1.0, height1 - 1.0}, {0, height1 - 1.0}};
    Point2 q[4];
    for (int i = 0; i < 4; ++i) {
      const Point2& c = corners[i];
      const double w = map(c.x, c.y, q[i]);
      const std::string at = "image 1's corner (" + NumText(c.x) + ", " + NumText(c.y) + ")";
      if (!(w > 0)) {
        rejection = RegistrationRejection::kOutline;
        reason = at + " maps through the line at infinity (w = " + NumText(sign * w) + " there, " +
                 NumText(w00) + " at (0, 0)): image 1's outline is not mapped to a " +
                 "bounded quadrilateral";
        return Status::Ok();
      }
      if (!std::isfinite(q[i].x) || !std::isfinite(q[i].y)) {
        rejection = RegistrationRejection::kOutline;
        reason = at + " maps to a point that is not finite";
        return Status::Ok();
      }
    }
    for (int i = 0; i < 4; ++i) {
      const double turn = Cross(q[i], q[(i + 1) % 4], q[(i + 2) % 4]);
      if (!(turn > 0)) {
        rejection = RegistrationRejection::kOutline;
        reason = "image 1's outline maps to a " +
                 std::string(turn < 0 ? "folded or mirrored" : "degenerate") +
                 " quadrilateral (turn " + NumText(turn) + " at mapped corner " +
                 std::to_string((i + 1) % 4) + "; a view of a plane keeps the orientation)";
        return Status::Ok();
      }
    }
  }
  // (b) Brown & Lowe's count test on the overlap.
  const double need = o.alpha + o.beta * overlap;
  if (!(e.inliers > need)) {
    rejection = RegistrationRejection::kInlierCount;
    reason =
        std::to_string(e.inliers) + " inliers of " + std::to_string(overlap) +
        " matches in the overlap (" + std::to_string(n) +
        " in all): an image match needs more than alpha + beta * overlap = " + NumText(o.alpha) +
        " + " + NumText(o.beta) + " * " + std::to_string(overlap) + " = " + Fixed(need, 1) +
        " (Brown & Lowe 2007)";
    return Status::Ok();
  }
  if (!o.check_geometry) return Status::Ok();
  // (c) The inliers' spread: points within a strip narrower than the inlier threshold cannot
  // pin a homography down within the noise the threshold allows (the rule the sampler applies
  // to each minimal sample's triangles, here for the whole consensus set).
  for (int image = 1; image <= 2; ++image) {
    const std::vector<float>& xs = image == 1 ? m.x1 : m.x2;
    const std::vector<float>& ys = image == 1 ? m.y1 : m.y2;
    std::vector<Point2> pts;
    pts.reserve(static_cast<size_t>(std::max(e.inliers, 0)));
    for (size_t i = 0; i < n; ++i) {
      if (e.inlier_mask[i]) pts.push_back({xs[i], ys[i]});
    }
    const double width = Width(std::move(pts));
    if (!(width >= threshold_px)) {
      rejection = RegistrationRejection::kInliersOnALine;
      reason = "the " + std::to_string(e.inliers) + " inliers in image " + std::to_string(image) +
               " lie within a strip " + Fixed(width, 2) +
               " px wide, narrower than the inlier threshold " + NumText(threshold_px) + " px";
      return Status::Ok();
    }
  }
  return Status::Ok();
}

}  // namespace parvis
