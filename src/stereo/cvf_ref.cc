// Scalar double-precision reference of cost-volume filtering stereo (see cvf.h for the
// contract). Written for clarity: whole planes, integral images, one slice at a time.
#include <algorithm>
#include <cmath>
#include <vector>

#include "parvis/stereo/cvf.h"

namespace parvis::ref {
namespace {

struct Plane {
  int w = 0, h = 0;
  std::vector<double> v;
  Plane() = default;
  Plane(int w_, int h_) : w(w_), h(h_), v(static_cast<size_t>(w_) * h_, 0.0) {}
  double& operator()(int x, int y) { return v[static_cast<size_t>(y) * w + x]; }
  double operator()(int x, int y) const { return v[static_cast<size_t>(y) * w + x]; }
};

// Mean over the (2r+1)^2 window clipped to the image, from a double integral image.
Plane BoxMean(const Plane& in, int r) {
  const int w = in.w, h = in.h;
  std::vector<double> s(static_cast<size_t>(w + 1) * (h + 1), 0.0);
  auto S = [&](int x, int y) -> double& { return s[static_cast<size_t>(y) * (w + 1) + x]; };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) S(x + 1, y + 1) = in(x, y) + S(x, y + 1) + S(x + 1, y) - S(x, y);
  Plane out(w, h);
  for (int y = 0; y < h; ++y) {
    const int y0 = std::max(0, y - r), y1 = std::min(h, y + r + 1);
    for (int x = 0; x < w; ++x) {
      const int x0 = std::max(0, x - r), x1 = std::min(w, x + r + 1);
      const double sum = S(x1, y1) - S(x0, y1) - S(x1, y0) + S(x0, y0);
      out(x, y) = sum / ((x1 - x0) * (y1 - y0));
    }
  }
  return out;
}

struct View {
  Plane c[3];  // R, G, B in [0, 1]
  Plane grad;  // x-gradient of the grey luminance
};

View MakeView(ImageView<const Rgb8> img) {
  const int w = img.width(), h = img.height();
  View v;
  for (auto& p : v.c) p = Plane(w, h);
  Plane grey(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const Rgb8 p = img(x, y);
      v.c[0](x, y) = p.r / 255.0;
      v.c[1](x, y) = p.g / 255.0;
      v.c[2](x, y) = p.b / 255.0;
      grey(x, y) = 0.299 * v.c[0](x, y) + 0.587 * v.c[1](x, y) + 0.114 * v.c[2](x, y);
    }
  }
  v.grad = Plane(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      v.grad(x, y) = 0.5 * (grey(std::min(x + 1, w - 1), y) - grey(std::max(x - 1, 0), y));
    }
  }
  return v;
}

// Guide statistics: per-pixel means of I and the inverse of (cov(I) + eps * identity).
struct Guide {
  Plane mean[3];
  Plane inv[6];  // symmetric inverse: rr, rg, rb, gg, gb, bb
};

Guide MakeGuide(const View& v, int r, double eps) {
  Guide g;
  for (int c = 0; c < 3; ++c) g.mean[c] = BoxMean(v.c[c], r);
  const int w = v.c[0].w, h = v.c[0].h;
  Plane prod[6];
  const int pairs[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  for (int k = 0; k < 6; ++k) {
    Plane p(w, h);
    for (size_t i = 0; i < p.v.size(); ++i) p.v[i] = v.c[pairs[k][0]].v[i] * v.c[pairs[k][1]].v[i];
    prod[k] = BoxMean(p, r);
  }
  for (auto& p : g.inv) p = Plane(w, h);
  for (size_t i = 0; i < prod[0].v.size(); ++i) {
    const double m0 = g.mean[0].v[i], m1 = g.mean[1].v[i], m2 = g.mean[2].v[i];
    const double a = prod[0].v[i] - m0 * m0 + eps, b = prod[1].v[i] - m0 * m1,
                 c = prod[2].v[i] - m0 * m2, d = prod[3].v[i] - m1 * m1 + eps,
                 e = prod[4].v[i] - m1 * m2, f = prod[5].v[i] - m2 * m2 + eps;
    // Inverse of [[a b c] [b d e] [c e f]] by cofactors.
    const double i00 = d * f - e * e, i01 = c * e - b * f, i02 = b * e - c * d;
    const double i11 = a * f - c * c, i12 = b * c - a * e, i22 = a * d - b * b;
    const double det = a * i00 + b * i01 + c * i02;
    g.inv[0].v[i] = i00 / det;
    g.inv[1].v[i] = i01 / det;
    g.inv[2].v[i] = i02 / det;
    g.inv[3].v[i] = i11 / det;
    g.inv[4].v[i] = i12 / det;
    g.inv[5].v[i] = i22 / det;
  }
  return g;
}

Plane GuidedFilter(const View& v, const Guide& g, const Plane& p, int r) {
  const int w = p.w, h = p.h;
  const Plane mean_p = BoxMean(p, r);
  Plane mean_ip[3];
  for (int c = 0; c < 3; ++c) {
    Plane ip(w, h);
    for (size_t i = 0; i < ip.v.size(); ++i) ip.v[i] = v.c[c].v[i] * p.v[i];
    mean_ip[c] = BoxMean(ip, r);
  }
  Plane a[3] = {Plane(w, h), Plane(w, h), Plane(w, h)}, b(w, h);
  for (size_t i = 0; i < p.v.size(); ++i) {
    double cov[3];
    for (int c = 0; c < 3; ++c) cov[c] = mean_ip[c].v[i] - g.mean[c].v[i] * mean_p.v[i];
    const double* inv[6];
    for (int k = 0; k < 6; ++k) inv[k] = &g.inv[k].v[i];
    a[0].v[i] = *inv[0] * cov[0] + *inv[1] * cov[1] + *inv[2] * cov[2];
    a[1].v[i] = *inv[1] * cov[0] + *inv[3] * cov[1] + *inv[4] * cov[2];
    a[2].v[i] = *inv[2] * cov[0] + *inv[4] * cov[1] + *inv[5] * cov[2];
    b.v[i] = mean_p.v[i] - a[0].v[i] * g.mean[0].v[i] - a[1].v[i] * g.mean[1].v[i] -
             a[2].v[i] * g.mean[2].v[i];
  }
  Plane q = BoxMean(b, r);
  for (int c = 0; c < 3; ++c) {
    const Plane ma = BoxMean(a[c], r);
    for (size_t i = 0; i < q.v.size(); ++i) q.v[i] += ma.v[i] * v.c[c].v[i];
  }
  return q;
}

// Cost slice of `ref` against `other` at disparity d; the matching pixel is x + sign * d.
Plane CostSlice(const View& ref, const View& other, int d, int sign, const CvfOptions& o) {
  const int w = ref.grad.w, h = ref.grad.h;
  const double max_cost = (1.0 - o.alpha) * double{o.tc} + o.alpha * double{o.tg};
  Plane cost(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      int xo = x + sign * d;
      if (xo < 0 || xo >= w) {
        if (o.border == CvfBorder::kTruncated) {
          cost(x, y) = max_cost;
          continue;
        }
        xo = std::clamp(xo, 0, w - 1);
      }
      double m = 0;
      for (int c = 0; c < 3; ++c) m += std::fabs(ref.c[c](x, y) - other.c[c](xo, y));
      if (o.color_mode == CvfColorMode::kMean) m /= 3.0;
      const double g = std::fabs(ref.grad(x, y) - other.grad(xo, y));
      cost(x, y) =
          (1.0 - o.alpha) * std::min(double{o.tc}, m) + o.alpha * std::min(double{o.tg}, g);
    }
  }
  return cost;
}

// Filtered cost volume of one view, slice-major; WTA into disp.
void FilterAndSelect(const View& ref, const View& other, int sign, const CvfOptions& o,
                     std::vector<int>& disp, std::vector<double>* volume) {
  const int w = ref.grad.w, h = ref.grad.h, n = w * h;
  const Guide guide = MakeGuide(ref, o.radius, o.eps);
  std::vector<double> best(n, INFINITY);
  disp.assign(n, 0);
  if (volume) volume->assign(static_cast<size_t>(n) * o.num_disparities, 0.0);
  for (int d = 0; d < o.num_disparities; ++d) {
    const Plane q = GuidedFilter(ref, guide, CostSlice(ref, other, d, sign, o), o.radius);
    for (int i = 0; i < n; ++i) {
      if (q.v[i] < best[i]) {
        best[i] = q.v[i];
        disp[i] = d;
      }
    }
    if (volume) std::copy(q.v.begin(), q.v.end(), volume->begin() + static_cast<size_t>(d) * n);
  }
}

}  // namespace

Status StereoCvf(ImageView<const Rgb8> left, ImageView<const Rgb8> right, const CvfOptions& o,
                 ImageView<float> disparity, CvfStats* stats) {
  if (left.empty()) return InvalidArgumentError("ref::StereoCvf: left image is empty");
  if (right.width() != left.width() || right.height() != left.height() ||
      disparity.width() != left.width() || disparity.height() != left.height()) {
    return InvalidArgumentError("ref::StereoCvf: left " + std::to_string(left.width()) + "x" +
                                std::to_string(left.height()) + ", right " +
                                std::to_string(right.width()) + "x" +
                                std::to_string(right.height()) + " and disparity " +
                                std::to_string(disparity.width()) + "x" +
                                std::to_string(disparity.height()) + " must have the same size");
  }
  PARVIS_RETURN_IF_ERROR(CheckCvfOptions(o, left.width(), left.height()));

  const int w = left.width(), h = left.height(), n = w * h, D = o.num_disparities;
  const View lv = MakeView(left), rv = MakeView(right);
  std::vector<int> dl, dr;
  std::vector<double> volume;
  FilterAndSelect(lv, rv, -1, o, dl, o.subpixel ? &volume : nullptr);
  if (!o.lr_check) {
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) disparity(x, y) = static_cast<float>(dl[y * w + x]);
    if (stats) *stats = CvfStats{};
    return Status::Ok();
  }
  FilterAndSelect(rv, lv, +1, o, dr, nullptr);

  std::vector<char> ok(n, 0);
  int64_t bad = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int d = dl[y * w + x], xr = x - d;
      ok[y * w + x] = xr >= 0 && dr[y * w + xr] == d;
      bad += !ok[y * w + x];
    }
  }
  if (stats) *stats = CvfStats{.inconsistent_pixels = bad};

  // Fill: the lower of the nearest consistent disparities to the left and right.
  std::vector<int> filled(dl);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (ok[y * w + x]) continue;
      int l = -1, r = -1;
      for (int xl = x - 1; xl >= 0; --xl)
        if (ok[y * w + xl]) { l = dl[y * w + xl]; break; }
      for (int xr = x + 1; xr < w; ++xr)
        if (ok[y * w + xr]) { r = dl[y * w + xr]; break; }
      filled[y * w + x] = l < 0 ? (r < 0 ? 0 : r) : (r < 0 ? l : std::min(l, r));
    }
  }

  // Weighted median of the filled map, at the filled pixels only.
  std::vector<double> out(n);
  for (int i = 0; i < n; ++i) out[i] = filled[i];
  std::vector<double> hist(D);
  const int mr = o.median_radius;
  const double inv_s2 = 1.0 / (double{o.sigma_s} * o.sigma_s);
  const double inv_c2 = 1.0 / (double{o.sigma_c} * o.sigma_c);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (ok[y * w + x] || mr == 0) continue;
      std::fill(hist.begin(), hist.end(), 0.0);
      double total = 0;
      for (int qy = std::max(0, y - mr); qy <= std::min(h - 1, y + mr); ++qy) {
        for (int qx = std::max(0, x - mr); qx <= std::min(w - 1, x + mr); ++qx) {
          double c2 = 0;
          for (int c = 0; c < 3; ++c) {
            const double dc = lv.c[c](qx, qy) - lv.c[c](x, y);
            c2 += dc * dc;
          }
          const double s2 = double((qx - x) * (qx - x) + (qy - y) * (qy - y));
          const double wgt = std::exp(-s2 * inv_s2 - c2 * inv_c2);
          hist[filled[qy * w + qx]] += wgt;
          total += wgt;
        }
      }
      double cum = 0;
      int med = D - 1;
      for (int d = 0; d < D; ++d) {
        cum += hist[d];
        if (cum >= 0.5 * total) { med = d; break; }
      }
      out[y * w + x] = med;
    }
  }

  if (o.subpixel) {
    for (int i = 0; i < n; ++i) {
      const int d = dl[i];
      if (!ok[i] || d == 0 || d == D - 1) continue;
      const double cm = volume[static_cast<size_t>(d - 1) * n + i];
      const double c0 = volume[static_cast<size_t>(d) * n + i];
      const double cp = volume[static_cast<size_t>(d + 1) * n + i];
      const double den = cm - 2 * c0 + cp;
      if (den > 0) out[i] = d + 0.5 * (cm - cp) / den;
    }
  }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) disparity(x, y) = static_cast<float>(out[y * w + x]);
  return Status::Ok();
}

}  // namespace parvis::ref
