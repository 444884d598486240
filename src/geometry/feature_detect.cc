// The registration front end's detector and descriptor (parvis/geometry/registration.h), in
// its stages: the pyramid (the core resize), Harris corners per level and their share of the
// budget, the smoothed level, the intensity-centroid orientation and the rotated BRIEF
// descriptor. Scalar code parallel over fixed rows / keypoint chunks; the SIMD work is in
// HarrisCorners.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "parvis/core/message_text.h"
#include "parvis/core/resize.h"
#include "parvis/features/harris.h"
#include "parvis/geometry/registration.h"

namespace parvis {
namespace {

// Corners keep this distance from the level border: the orientation disc (radius 15) and the
// rotated pattern (radius <= 13 + rounding) then never leave the level.
constexpr int kBorder = 16;
constexpr int kDiscRadius = 15;
constexpr int kPatternRadius = 13;
constexpr int kMinLevelSize = 2 * kBorder + 1;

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
        const long px = std::lround(sigma * r * std::cos(t)),
                   py = std::lround(sigma * r * std::sin(t));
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

// The first `want` corners (strongest first) whose rounded position keeps kBorder from the
// level's edges.
void KeepInside(const std::vector<HarrisCorner>& corners, int want, int lw, int lh,
                std::vector<HarrisCorner>& kept) {
  kept.clear();
  for (const HarrisCorner& c : corners) {
    if (static_cast<int>(kept.size()) >= want) break;
    const int x = static_cast<int>(std::lround(c.x)), y = static_cast<int>(std::lround(c.y));
    if (x >= kBorder && y >= kBorder && x < lw - kBorder && y < lh - kBorder) kept.push_back(c);
  }
}

// Orientation by the intensity centroid of the disc of radius kDiscRadius around (cx, cy).
double CentroidAngle(ImageView<const uint8_t> L, int cx, int cy) {
  int64_t m10 = 0, m01 = 0;
  for (int dy = -kDiscRadius; dy <= kDiscRadius; ++dy) {
    const uint8_t* row = L.Row(cy + dy);
    const int half = static_cast<int>(std::sqrt(kDiscRadius * kDiscRadius - dy * dy));
    for (int dx = -half; dx <= half; ++dx) {
      m10 += dx * row[cx + dx];
      m01 += dy * row[cx + dx];
    }
  }
  return std::atan2(static_cast<double>(m01), static_cast<double>(m10));
}

// Rotated BRIEF: bit b is set where the smoothed level is darker at the pattern's first point
// than at its second, both rotated by `angle` about (cx, cy) and rounded to pixels.
BinaryDescriptor RotatedBrief(ImageView<const uint8_t> S, int cx, int cy, double angle) {
  const std::array<PatternPair, 256>& pattern = Pattern();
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
  return d;
}

// Appends the keypoints of level `level` (corners `kept`, level-to-image scale sx, sy) and their
// descriptors, in fixed chunks of corners over the executor.
void Describe(ImageView<const uint8_t> L, ImageView<const uint8_t> S,
              const std::vector<HarrisCorner>& kept, int level, double sx, double sy, Executor& ex,
              Features& features) {
  const size_t base = features.keypoints.size();
  features.keypoints.resize(base + kept.size());
  features.descriptors.resize(base + kept.size());
  constexpr int kChunk = 64;
  const int64_t n = static_cast<int64_t>(kept.size());
  ex.ParallelFor(0, (n + kChunk - 1) / kChunk, [&](int64_t t, int) {
    for (int64_t i = t * kChunk; i < std::min(n, (t + 1) * kChunk); ++i) {
      const int cx = static_cast<int>(std::lround(kept[i].x));
      const int cy = static_cast<int>(std::lround(kept[i].y));
      const double angle = CentroidAngle(L, cx, cy);
      Keypoint& k = features.keypoints[base + i];
      k.x = static_cast<float>((kept[i].x + 0.5) * sx - 0.5);
      k.y = static_cast<float>((kept[i].y + 0.5) * sy - 0.5);
      k.angle_rad = static_cast<float>(angle);
      k.response = kept[i].response;
      k.level = level;
      features.descriptors[base + i] = RotatedBrief(S, cx, cy, angle);
    }
  });
}

}  // namespace

// Grown, never shrunk: each level is a sub-view of a buffer at least that large.
struct FeatureWorkspace::Impl {
  Image<uint8_t> level[2];  // ping-pong: level l - 1 is read while level l is written
  Image<uint8_t> smooth;
  Image<int32_t> tmp;  // the row pass of Smooth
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
    return InvalidArgumentError(
        "DetectFeatures: image must be at least " + std::to_string(kMinLevelSize) + "x" +
        std::to_string(kMinLevelSize) + ", got " + std::to_string(image.width()) + "x" +
        std::to_string(image.height()));
  }
  FeatureWorkspace::Impl& W = WorkspaceImpl(workspace);
  features.keypoints.clear();
  features.descriptors.clear();
  FeatureStats st;
  const double q = 1.0 / o.scale_factor;
  const double first_share = (1 - q) / (1 - std::pow(q, o.levels));
  ImageView<const uint8_t> prev;
  for (int l = 0; l < o.levels; ++l) {
    const double f = std::pow(o.scale_factor, l);
    const int lw = static_cast<int>(std::lround(image.width() / f));
    const int lh = static_cast<int>(std::lround(image.height() / f));
    if (lw < kMinLevelSize || lh < kMinLevelSize) break;
    // 1. The level: the image itself, or level l - 1 resized.
    ImageView<const uint8_t> L = image;
    if (l > 0) {
      ImageView<uint8_t> lev;
      PARVIS_RETURN_IF_ERROR(EnsureView(W.level[l % 2], lw, lh, lev));
      PARVIS_RETURN_IF_ERROR(ResizeBilinear(prev, lev, ex));
      L = lev;
    }
    // 2. Its share of the corners, strongest first.
    const int want = static_cast<int>(std::lround(o.max_features * first_share * std::pow(q, l)));
    PARVIS_RETURN_IF_ERROR(HarrisCorners(L, o.harris, ex, W.corners, W.harris));
    ++st.levels;
    st.corners += static_cast<int64_t>(W.corners.size());
    KeepInside(W.corners, want, lw, lh, W.kept);
    // 3. The smoothed level the descriptor tests compare.
    ImageView<uint8_t> smooth;
    ImageView<int32_t> tmp;
    PARVIS_RETURN_IF_ERROR(EnsureView(W.smooth, lw, lh, smooth));
    PARVIS_RETURN_IF_ERROR(EnsureView(W.tmp, lw, lh, tmp));
    Smooth(L, smooth, tmp, ex);
    // 4. Orientation and descriptor of each kept corner, in image coordinates.
    const double sx = static_cast<double>(image.width()) / lw;
    const double sy = static_cast<double>(image.height()) / lh;
    Describe(L, smooth, W.kept, l, sx, sy, ex, features);
    prev = L;
  }
  st.keypoints = static_cast<int>(features.keypoints.size());
  if (stats) *stats = st;
  return Status::Ok();
}

}  // namespace parvis
