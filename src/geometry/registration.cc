// The registration front end (parvis/geometry/registration.h): pyramid, Harris corners per
// level, orientation, rotated BRIEF, Hamming matching, P-RANSAC. Scalar code parallel over
// fixed rows / keypoint chunks; the SIMD work is in HarrisCorners and the RANSAC scoring.
#include "parvis/geometry/registration.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <tuple>

#include "parvis/features/harris.h"
#include "parvis/core/message_text.h"

namespace parvis {
namespace {

using Clock = std::chrono::steady_clock;

// Corners keep this distance from the level border: the orientation disc (radius 15) and the
// rotated pattern (radius <= 13 + rounding) then never leave the level.
constexpr int kBorder = 16;
constexpr int kDiscRadius = 15;
constexpr int kPatternRadius = 13;
constexpr int kMinLevelSize = 2 * kBorder + 1;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

struct PatternPair {
  int8_t x1, y1, x2, y2;
};

// BRIEF G II pattern (Calonder et al., ECCV 2010): both points of each of the 256 tests i.i.d.
// Gaussian with sigma = S / 5 for a patch of S = 31, clipped to the disc of radius 13 (redrawn
// outside it) so that any rotation stays inside the level border. Drawn once from a fixed
// splitmix64 seed (Box-Muller); the seed is arbitrary and not tuned.
const std::array<PatternPair, 256>& Pattern() {
  static const std::array<PatternPair, 256> pattern = [] {
    std::array<PatternPair, 256> p{};
    uint64_t s = 0x5EED0F0B12EFull;
    auto next = [&s] {
      uint64_t z = (s += 0x9E3779B97F4A7C15ull);
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      return z ^ (z >> 31);
    };
    auto uniform = [&] { return (static_cast<double>(next() >> 11) + 0.5) * 0x1.0p-53; };
    auto point = [&](int8_t& x, int8_t& y) {
      const double sigma = 31.0 / 5.0;
      while (true) {
        const double r = std::sqrt(-2 * std::log(uniform())), t = 2 * M_PI * uniform();
        const long px = std::lround(sigma * r * std::cos(t)), py = std::lround(sigma * r * std::sin(t));
        if (px * px + py * py <= kPatternRadius * kPatternRadius) {
          x = static_cast<int8_t>(px), y = static_cast<int8_t>(py);
          return;
        }
      }
    };
    for (PatternPair& q : p) {
      do {
        point(q.x1, q.y1);
        point(q.x2, q.y2);
      } while (q.x1 == q.x2 && q.y1 == q.y2);
    }
    return p;
  }();
  return pattern;
}

// Bilinear resampling of src to dst (pixel centres aligned), rows in parallel.
void Resample(ImageView<const uint8_t> src, ImageView<uint8_t> dst, Executor& ex) {
  const double sx = static_cast<double>(src.width()) / dst.width();
  const double sy = static_cast<double>(src.height()) / dst.height();
  ex.ParallelForStripes(dst.height(), 16, [&](int y0, int y1, int) {
    for (int y = y0; y < y1; ++y) {
      const double fy = std::clamp((y + 0.5) * sy - 0.5, 0.0, src.height() - 1.0);
      const int iy = std::min(static_cast<int>(fy), src.height() - 2 < 0 ? 0 : src.height() - 2);
      const double wy = fy - iy;
      const uint8_t* r0 = src.Row(iy);
      const uint8_t* r1 = src.Row(std::min(iy + 1, src.height() - 1));
      uint8_t* out = dst.Row(y);
      for (int x = 0; x < dst.width(); ++x) {
        const double fx = std::clamp((x + 0.5) * sx - 0.5, 0.0, src.width() - 1.0);
        const int ix = std::min(static_cast<int>(fx), std::max(src.width() - 2, 0));
        const int ix1 = std::min(ix + 1, src.width() - 1);
        const double wx = fx - ix;
        const double top = r0[ix] + wx * (r0[ix1] - r0[ix]);
        const double bot = r1[ix] + wx * (r1[ix1] - r1[ix]);
        out[x] = static_cast<uint8_t>(std::lround(top + wy * (bot - top)));
      }
    }
  });
}

// Binomial [1 6 15 20 15 6 1] / 64 along rows then columns, clamped borders (exact integers,
// one rounding at the end).
void Smooth(ImageView<const uint8_t> src, ImageView<uint8_t> dst, ImageView<int32_t> tmp,
            Executor& ex) {
  constexpr int kW[7] = {1, 6, 15, 20, 15, 6, 1};
  const int w = src.width(), h = src.height();
  ex.ParallelForStripes(h, 16, [&](int y0, int y1, int) {
    for (int y = y0; y < y1; ++y) {
      const uint8_t* in = src.Row(y);
      int32_t* out = tmp.Row(y);
      for (int x = 0; x < w; ++x) {
        int s = 0;
        for (int k = -3; k <= 3; ++k) s += kW[k + 3] * in[std::clamp(x + k, 0, w - 1)];
        out[x] = s;
      }
    }
  });
  ex.ParallelForStripes(h, 16, [&](int y0, int y1, int) {
    for (int y = y0; y < y1; ++y) {
      uint8_t* out = dst.Row(y);
      for (int x = 0; x < w; ++x) {
        int s = 0;
        for (int k = -3; k <= 3; ++k) s += kW[k + 3] * tmp.Row(std::clamp(y + k, 0, h - 1))[x];
        out[x] = static_cast<uint8_t>((s + 2048) >> 12);
      }
    }
  });
}

#if defined(__x86_64__) || defined(__i386__)
__attribute__((target("popcnt"))) int HammingPopcnt(const BinaryDescriptor& a,
                                                    const BinaryDescriptor& b) {
  return __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) +
         __builtin_popcountll(a[2] ^ b[2]) + __builtin_popcountll(a[3] ^ b[3]);
}
#endif
int HammingPortable(const BinaryDescriptor& a, const BinaryDescriptor& b) {
  return std::popcount(a[0] ^ b[0]) + std::popcount(a[1] ^ b[1]) + std::popcount(a[2] ^ b[2]) +
         std::popcount(a[3] ^ b[3]);
}

// Nearest and second-nearest of each query among `train`, queries in parallel chunks.
struct Nearest {
  int index = -1, d1 = std::numeric_limits<int>::max(), d2 = std::numeric_limits<int>::max();
};

template <typename Dist>
void NearestAll(const std::vector<BinaryDescriptor>& query, const std::vector<BinaryDescriptor>& train,
                Executor& ex, std::vector<Nearest>& out, Dist dist) {
  out.assign(query.size(), Nearest{});
  constexpr int kChunk = 32;
  const int64_t n = static_cast<int64_t>(query.size());
  ex.ParallelFor(0, (n + kChunk - 1) / kChunk, [&](int64_t t, int) {
    const int64_t end = std::min(n, (t + 1) * kChunk);
    for (int64_t i = t * kChunk; i < end; ++i) {
      Nearest b;
      for (size_t j = 0; j < train.size(); ++j) {
        const int d = dist(query[i], train[j]);
        if (d < b.d1) {
          b.d2 = b.d1, b.d1 = d, b.index = static_cast<int>(j);
        } else if (d < b.d2) {
          b.d2 = d;
        }
      }
      out[i] = b;
    }
  });
}

void NearestAll(const std::vector<BinaryDescriptor>& query, const std::vector<BinaryDescriptor>& train,
                Executor& ex, std::vector<Nearest>& out) {
#if defined(__x86_64__) || defined(__i386__)
  if (__builtin_cpu_supports("popcnt")) return NearestAll(query, train, ex, out, HammingPopcnt);
#endif
  NearestAll(query, train, ex, out, HammingPortable);
}

// A view of the top-left width x height of `img`, reallocating it only when it is too small.
template <typename T>
Status EnsureView(Image<T>& img, int width, int height, ImageView<T>& view) {
  if (img.width() < width || img.height() < height) {
    auto grown = Image<T>::Create(std::max(width, img.width()), std::max(height, img.height()));
    if (!grown.ok()) return grown.status();
    img = std::move(*grown);
  }
  auto v = img.view().SubView(0, 0, width, height);
  if (!v.ok()) return v.status();
  view = *v;
  return Status::Ok();
}

}  // namespace

// Grown, never shrunk: each level is a sub-view of a buffer at least that large.
struct FeatureWorkspace::Impl {
  Image<uint8_t> level[2];  // ping-pong: level l - 1 is read while level l is written
  Image<uint8_t> smooth;
  Image<int32_t> tmp;       // the row pass of Smooth
  HarrisWorkspace harris;
  std::vector<HarrisCorner> corners, kept;
};

FeatureWorkspace::FeatureWorkspace() : impl_(std::make_unique<Impl>()) {}
FeatureWorkspace::~FeatureWorkspace() = default;
FeatureWorkspace::FeatureWorkspace(FeatureWorkspace&&) noexcept = default;
FeatureWorkspace& FeatureWorkspace::operator=(FeatureWorkspace&&) noexcept = default;
FeatureWorkspace::Impl& WorkspaceImpl(FeatureWorkspace& w) {
  if (!w.impl_) w.impl_ = std::make_unique<FeatureWorkspace::Impl>();  // a moved-from one
  return *w.impl_;
}

struct MatchWorkspace::Impl {
  std::vector<Nearest> fwd, bwd;
};

MatchWorkspace::MatchWorkspace() : impl_(std::make_unique<Impl>()) {}
MatchWorkspace::~MatchWorkspace() = default;
MatchWorkspace::MatchWorkspace(MatchWorkspace&&) noexcept = default;
MatchWorkspace& MatchWorkspace::operator=(MatchWorkspace&&) noexcept = default;
MatchWorkspace::Impl& WorkspaceImpl(MatchWorkspace& w) {
  if (!w.impl_) w.impl_ = std::make_unique<MatchWorkspace::Impl>();
  return *w.impl_;
}

struct RegistrationWorkspace::Impl {
  FeatureWorkspace features;
  Features features1, features2;
  MatchWorkspace matching;
  std::vector<FeatureMatch> matches;
  PointCorrespondences correspondences;
  HomographyWorkspace ransac;
};

RegistrationWorkspace::RegistrationWorkspace() : impl_(std::make_unique<Impl>()) {}
RegistrationWorkspace::~RegistrationWorkspace() = default;
RegistrationWorkspace::RegistrationWorkspace(RegistrationWorkspace&&) noexcept = default;
RegistrationWorkspace& RegistrationWorkspace::operator=(RegistrationWorkspace&&) noexcept = default;
RegistrationWorkspace::Impl& WorkspaceImpl(RegistrationWorkspace& w) {
  if (!w.impl_) w.impl_ = std::make_unique<RegistrationWorkspace::Impl>();
  return *w.impl_;
}

Status CheckFeatureOptions(const FeatureOptions& o) {
  const std::string fn = "DetectFeatures: ";
  if (o.max_features < 1 || o.max_features > 100000) {
    return InvalidArgumentError(fn + "max_features must be in [1, 100000], got " +
                                std::to_string(o.max_features));
  }
  if (o.levels < 1 || o.levels > 16) {
    return InvalidArgumentError(fn + "levels must be in [1, 16], got " + std::to_string(o.levels));
  }
  if (!(o.scale_factor > 1 && o.scale_factor <= 2)) {
    return InvalidArgumentError(fn + "scale_factor must be in (1, 2], got " +
                                NumText(o.scale_factor));
  }
  if (Status st = CheckHarrisOptions(o.harris, kMinLevelSize, kMinLevelSize); !st.ok()) {
    return InvalidArgumentError(fn + "harris: " + st.message());
  }
  return Status::Ok();
}

Status DetectFeatures(ImageView<const uint8_t> image, const FeatureOptions& o, Executor& ex,
                      Features& features, FeatureWorkspace& workspace, FeatureStats* stats) {
  PARVIS_RETURN_IF_ERROR(CheckFeatureOptions(o));
  if (image.empty() || image.width() < kMinLevelSize || image.height() < kMinLevelSize) {
    return InvalidArgumentError("DetectFeatures: image must be at least " +
                                std::to_string(kMinLevelSize) + "x" +
                                std::to_string(kMinLevelSize) + ", got " +
                                std::to_string(image.width()) + "x" +
                                std::to_string(image.height()));
  }
  FeatureWorkspace::Impl& W = WorkspaceImpl(workspace);
  features.keypoints.clear();
  features.descriptors.clear();
  FeatureStats st;
  const double q = 1.0 / o.scale_factor;
  const double first_share = (1 - q) / (1 - std::pow(q, o.levels));
  const std::array<PatternPair, 256>& pattern = Pattern();
  std::vector<HarrisCorner>& corners = W.corners;
  std::vector<HarrisCorner>& kept = W.kept;
  ImageView<const uint8_t> prev;
  for (int l = 0; l < o.levels; ++l) {
    const double f = std::pow(o.scale_factor, l);
    const int lw = static_cast<int>(std::lround(image.width() / f));
    const int lh = static_cast<int>(std::lround(image.height() / f));
    if (lw < kMinLevelSize || lh < kMinLevelSize) break;
    // Level 0 is the image itself; level l is resampled from level l - 1.
    ImageView<const uint8_t> L = image;
    if (l > 0) {
      ImageView<uint8_t> lev;
      PARVIS_RETURN_IF_ERROR(EnsureView(W.level[l % 2], lw, lh, lev));
      Resample(prev, lev, ex);
      L = lev;
    }
    const int want = static_cast<int>(std::lround(o.max_features * first_share * std::pow(q, l)));
    PARVIS_RETURN_IF_ERROR(HarrisCorners(L, o.harris, ex, corners, W.harris));
    ++st.levels;
    st.corners += static_cast<int64_t>(corners.size());
    kept.clear();
    for (const HarrisCorner& c : corners) {
      if (static_cast<int>(kept.size()) >= want) break;
      const int x = static_cast<int>(std::lround(c.x)), y = static_cast<int>(std::lround(c.y));
      if (x >= kBorder && y >= kBorder && x < lw - kBorder && y < lh - kBorder) kept.push_back(c);
    }
    ImageView<uint8_t> smooth;
    ImageView<int32_t> tmp;
    PARVIS_RETURN_IF_ERROR(EnsureView(W.smooth, lw, lh, smooth));
    PARVIS_RETURN_IF_ERROR(EnsureView(W.tmp, lw, lh, tmp));
    Smooth(L, smooth, tmp, ex);
    const size_t base = features.keypoints.size();
    features.keypoints.resize(base + kept.size());
    features.descriptors.resize(base + kept.size());
    const double sx = static_cast<double>(image.width()) / lw;
    const double sy = static_cast<double>(image.height()) / lh;
    const ImageView<const uint8_t> S = smooth;
    constexpr int kChunk = 64;
    const int64_t n = static_cast<int64_t>(kept.size());
    ex.ParallelFor(0, (n + kChunk - 1) / kChunk, [&](int64_t t, int) {
      for (int64_t i = t * kChunk; i < std::min(n, (t + 1) * kChunk); ++i) {
        const int cx = static_cast<int>(std::lround(kept[i].x));
        const int cy = static_cast<int>(std::lround(kept[i].y));
        int64_t m10 = 0, m01 = 0;
        for (int dy = -kDiscRadius; dy <= kDiscRadius; ++dy) {
          const uint8_t* row = L.Row(cy + dy);
          const int half = static_cast<int>(std::sqrt(kDiscRadius * kDiscRadius - dy * dy));
          for (int dx = -half; dx <= half; ++dx) {
            m10 += dx * row[cx + dx];
            m01 += dy * row[cx + dx];
          }
        }
        const double angle = std::atan2(static_cast<double>(m01), static_cast<double>(m10));
        const double ca = std::cos(angle), sa = std::sin(angle);
        BinaryDescriptor d{};
        for (int b = 0; b < 256; ++b) {
          const PatternPair& p = pattern[b];
          const int ax = cx + static_cast<int>(std::lround(ca * p.x1 - sa * p.y1));
          const int ay = cy + static_cast<int>(std::lround(sa * p.x1 + ca * p.y1));
          const int bx = cx + static_cast<int>(std::lround(ca * p.x2 - sa * p.y2));
          const int by = cy + static_cast<int>(std::lround(sa * p.x2 + ca * p.y2));
          if (S(ax, ay) < S(bx, by)) d[b >> 6] |= uint64_t{1} << (b & 63);
        }
        Keypoint& k = features.keypoints[base + i];
        k.x = static_cast<float>((kept[i].x + 0.5) * sx - 0.5);
        k.y = static_cast<float>((kept[i].y + 0.5) * sy - 0.5);
        k.angle_rad = static_cast<float>(angle);
        k.response = kept[i].response;
        k.level = l;
        features.descriptors[base + i] = d;
      }
    });
    prev = L;
  }
  st.keypoints = static_cast<int>(features.keypoints.size());
  if (stats) *stats = st;
  return Status::Ok();
}

Status CheckMatchOptions(const MatchOptions& o) {
  if (!(o.ratio > 0 && o.ratio <= 1)) {
    return InvalidArgumentError("MatchFeatures: ratio must be in (0, 1], got " + NumText(o.ratio));
  }
  return Status::Ok();
}

Status MatchFeatures(const Features& f1, const Features& f2, const MatchOptions& o, Executor& ex,
                     std::vector<FeatureMatch>& matches, MatchWorkspace& workspace,
                     MatchStats* stats) {
  PARVIS_RETURN_IF_ERROR(CheckMatchOptions(o));
  for (const Features* f : {&f1, &f2}) {
    if (f->keypoints.size() != f->descriptors.size()) {
      return InvalidArgumentError("MatchFeatures: features" + std::string(f == &f1 ? "1" : "2") +
                                  " has " + std::to_string(f->keypoints.size()) +
                                  " keypoints but " + std::to_string(f->descriptors.size()) +
                                  " descriptors");
    }
  }
  matches.clear();
  MatchStats st;
  st.queries = static_cast<int>(f1.descriptors.size());
  if (f1.descriptors.empty() || f2.descriptors.empty()) {
    if (stats) *stats = st;
    return Status::Ok();
  }
  MatchWorkspace::Impl& W = WorkspaceImpl(workspace);
  std::vector<Nearest>&fwd = W.fwd, &bwd = W.bwd;
  NearestAll(f1.descriptors, f2.descriptors, ex, fwd);
  if (o.mutual) NearestAll(f2.descriptors, f1.descriptors, ex, bwd);
  for (size_t i = 0; i < fwd.size(); ++i) {
    const Nearest& b = fwd[i];
    if (b.index < 0) continue;
    // Ratio test; with one train feature there is no second nearest and it passes.
    if (o.ratio < 1 && b.d2 != std::numeric_limits<int>::max() &&
        !(b.d1 < o.ratio * b.d2)) {
      ++st.ratio_rejected;
      continue;
    }
    if (o.mutual && bwd[b.index].index != static_cast<int>(i)) {
      ++st.mutual_rejected;
      continue;
    }
    matches.push_back({static_cast<int>(i), b.index, b.d1});
  }
  if (stats) *stats = st;
  return Status::Ok();
}

namespace {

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
    overlap += e.inlier_mask[i] || (w > 0 && q.x >= 0 && q.y >= 0 && q.x <= width2 - 1.0 &&
                                    q.y <= height2 - 1.0);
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
        reason = at + " maps through the line at infinity (w = " + NumText(sign * w) +
                 " there, " + NumText(w00) + " at (0, 0)): image 1's outline is not mapped to a " +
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
    reason = std::to_string(e.inliers) + " inliers of " + std::to_string(overlap) +
             " matches in the overlap (" + std::to_string(n) +
             " in all): an image match needs more than alpha + beta * overlap = " +
             NumText(o.alpha) + " + " + NumText(o.beta) + " * " + std::to_string(overlap) + " = " +
             Fixed(need, 1) + " (Brown & Lowe 2007)";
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

Status CheckRegistrationOptions(const RegistrationOptions& o) {
  PARVIS_RETURN_IF_ERROR(CheckFeatureOptions(o.features));
  if (!(o.matching.ratio > 0 && o.matching.ratio <= 1)) {
    return InvalidArgumentError("RegisterImages: matching.ratio must be in (0, 1], got " +
                                NumText(o.matching.ratio));
  }
  PARVIS_RETURN_IF_ERROR(CheckVerificationOptions(o.verification, "RegisterImages: "));
  return CheckRansacOptions(o.ransac);
}

Status RegisterImages(ImageView<const uint8_t> image1, ImageView<const uint8_t> image2,
                      const RegistrationOptions& o, Executor& ex, RegistrationResult& r,
                      RegistrationWorkspace& workspace) {
  PARVIS_RETURN_IF_ERROR(CheckRegistrationOptions(o));
  RegistrationWorkspace::Impl& W = WorkspaceImpl(workspace);
  r = RegistrationResult{};
  const auto t0 = Clock::now();
  Features &f1 = W.features1, &f2 = W.features2;
  PARVIS_RETURN_IF_ERROR(
      DetectFeatures(image1, o.features, ex, f1, W.features).WithContext("image1"));
  PARVIS_RETURN_IF_ERROR(
      DetectFeatures(image2, o.features, ex, f2, W.features).WithContext("image2"));
  const auto t1 = Clock::now();
  std::vector<FeatureMatch>& m = W.matches;
  PARVIS_RETURN_IF_ERROR(MatchFeatures(f1, f2, o.matching, ex, m, W.matching));
  const auto t2 = Clock::now();
  r.features1 = static_cast<int>(f1.keypoints.size());
  r.features2 = static_cast<int>(f2.keypoints.size());
  r.matches = static_cast<int>(m.size());
  r.detect_ms = Ms(t0, t1);
  r.match_ms = Ms(t1, t2);
  PointCorrespondences& pc = W.correspondences;
  for (auto* v : {&pc.x1, &pc.y1, &pc.x2, &pc.y2}) v->clear();
  for (const FeatureMatch& fm : m) {
    const Keypoint& a = f1.keypoints[fm.index1];
    const Keypoint& b = f2.keypoints[fm.index2];
    pc.Add(a.x, a.y, b.x, b.y);
  }
  PARVIS_RETURN_IF_ERROR(EstimateHomography(pc, o.ransac, ex, r.estimate, W.ransac));
  r.ransac_ms = Ms(t2, Clock::now());
  switch (r.estimate.failure) {
    case HomographyFailure::kNone:
      break;
    case HomographyFailure::kTooFewCorrespondences:
      r.rejection = RegistrationRejection::kTooFewMatches;
      r.rejected_reason =
          std::to_string(pc.size()) + " matches, fewer than the 4 a homography needs";
      return Status::Ok();
    case HomographyFailure::kIdenticalPoints:
      r.rejection = RegistrationRejection::kTooFewMatches;
      r.rejected_reason = "the matches do not determine a homography: EstimateHomography: " +
                          r.estimate.failure_reason;
      return Status::Ok();
    case HomographyFailure::kNoConsensus:
    case HomographyFailure::kDegenerateRefit:
      r.rejection = RegistrationRejection::kNoConsensus;
      r.rejected_reason =
          "no consensus: the best hypothesis has " + std::to_string(r.estimate.ransac_inliers) +
          " inliers of " + std::to_string(pc.size()) + " matches" +
          (r.estimate.ransac_inliers < o.ransac.min_inliers
               ? ", fewer than min_inliers = " + std::to_string(o.ransac.min_inliers)
               : ", but its least-squares refit kept fewer than min_inliers = " +
                     std::to_string(o.ransac.min_inliers) + " or was degenerate");
      return Status::Ok();
  }
  r.model_inliers = r.estimate.inliers;
  PARVIS_RETURN_IF_ERROR(VerifyRegistration(
      pc, r.estimate, image1.width(), image1.height(), image2.width(), image2.height(),
      o.ransac.threshold_px, o.verification, r.rejection, r.rejected_reason, &r.overlap_matches));
  if (r.rejection != RegistrationRejection::kNone) {
    // The HomographyEstimate contract for found = false; the counts and times stay.
    r.estimate.found = false;
    r.estimate.H = Homography{};
    r.estimate.inliers = 0;
    r.estimate.inlier_mask.clear();
  }
  return Status::Ok();
}

}  // namespace parvis
