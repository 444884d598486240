// The shared, scalar parts of P-RANSAC (homography_internal.h) and the public helpers
// CheckHomographyInput, FitHomography and MeanCornerErrorPx.
#include <Eigen/Dense>
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "geometry/homography_internal.h"
#include "parvis/core/message_text.h"

namespace parvis {
namespace homography_internal {
namespace {

// Twice the signed area of the triangle (a, b, c).
double Cross(double ax, double ay, double bx, double by, double cx, double cy) {
  return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
}

// Similarity T (centroid to 0, root-mean-square distance to sqrt(2)) of n points: Hartley's
// normalisation, which makes the DLT's normal equations well conditioned for pixel coordinates,
// with the RMS distance in place of the mean distance (the same conditioning, Hartley, "In
// defence of the 8-point algorithm", PAMI 1997, section 6: the exact scale does not matter)
// because it needs one square root instead of one per point.
struct Similarity {
  double s = 1, tx = 0, ty = 0;  // x' = s x + tx
};

// H = T2^-1 Hn T1.
// H = T2^-1 Hn T1 written out: T1 = [s 0 tx; 0 s ty; 0 0 1], T2^-1 rows (r - t2 row 3) / s2.
Homography Denormalise(const double* hn, const Similarity& t1, const Similarity& t2) {
  double a[9];  // Hn T1
  for (int r = 0; r < 3; ++r) {
    a[3 * r + 0] = hn[3 * r + 0] * t1.s;
    a[3 * r + 1] = hn[3 * r + 1] * t1.s;
    a[3 * r + 2] = hn[3 * r + 0] * t1.tx + hn[3 * r + 1] * t1.ty + hn[3 * r + 2];
  }
  Homography H;
  const double is2 = 1 / t2.s;
  for (int c = 0; c < 3; ++c) {
    H[0 + c] = (a[0 + c] - t2.tx * a[6 + c]) * is2;
    H[3 + c] = (a[3 + c] - t2.ty * a[6 + c]) * is2;
    H[6 + c] = a[6 + c];
  }
  return H;
}

// Sum of squared transfer errors over the mask, and the 8x8 Gauss-Newton system (h8 = 1).
double TransferCost(const PointCorrespondences& m, const std::vector<uint8_t>& mask,
                    const Homography& H, Eigen::Matrix<double, 8, 8>* JtJ,
                    Eigen::Matrix<double, 8, 1>* Jtr) {
  double cost = 0;
  if (JtJ) JtJ->setZero(), Jtr->setZero();
  for (size_t i = 0; i < m.size(); ++i) {
    if (!mask[i]) continue;
    const double x = m.x1[i], y = m.y1[i];
    const double u = H[0] * x + H[1] * y + H[2];
    const double v = H[3] * x + H[4] * y + H[5];
    const double w = H[6] * x + H[7] * y + H[8];
    const double iw = 1.0 / w;
    const double px = u * iw, py = v * iw;
    const double rx = px - m.x2[i], ry = py - m.y2[i];
    cost += rx * rx + ry * ry;
    if (JtJ) {
      Eigen::Matrix<double, 8, 1> jx, jy;
      jx << x * iw, y * iw, iw, 0, 0, 0, -x * px * iw, -y * px * iw;
      jy << 0, 0, 0, x * iw, y * iw, iw, -x * py * iw, -y * py * iw;
      JtJ->selfadjointView<Eigen::Upper>().rankUpdate(jx);
      JtJ->selfadjointView<Eigen::Upper>().rankUpdate(jy);
      *Jtr += jx * rx + jy * ry;
    }
  }
  return cost;
}

// Levenberg-Marquardt on the forward transfer error of the masked points (parameters h0..h7,
// h8 = 1). Keeps H when no step lowers the cost. At most 20 iterations: the refit starts within
// a fraction of a pixel, and it stops after 2-4 on the synthetic benchmark.
void Refine(const PointCorrespondences& m, const std::vector<uint8_t>& mask, Homography& H) {
  if (!(std::abs(H[8]) > 1e-8)) return;
  Homography h = H;
  for (double& v : h) v /= H[8];
  Eigen::Matrix<double, 8, 8> JtJ;
  Eigen::Matrix<double, 8, 1> Jtr;
  double cost = TransferCost(m, mask, h, &JtJ, &Jtr);
  JtJ.triangularView<Eigen::StrictlyLower>() = JtJ.transpose();
  double lambda = 1e-3;
  for (int it = 0; it < 20 && std::isfinite(cost); ++it) {
    Eigen::Matrix<double, 8, 8> A = JtJ;
    for (int d = 0; d < 8; ++d) A(d, d) *= 1 + lambda;
    const Eigen::Matrix<double, 8, 1> step = A.ldlt().solve(-Jtr);
    if (!step.allFinite()) break;
    Homography trial = h;
    for (int d = 0; d < 8; ++d) trial[d] += step[d];
    Eigen::Matrix<double, 8, 8> JtJ2;
    Eigen::Matrix<double, 8, 1> Jtr2;
    const double c2 = TransferCost(m, mask, trial, &JtJ2, &Jtr2);
    JtJ2.triangularView<Eigen::StrictlyLower>() = JtJ2.transpose();
    if (std::isfinite(c2) && c2 < cost) {
      // A relative gain under 1e-6 moves the corners by far less than the noise: stop.
      const bool converged = cost - c2 < 1e-6 * cost;
      h = trial, cost = c2, JtJ = JtJ2, Jtr = Jtr2;
      lambda = std::max(lambda * 0.1, 1e-12);
      if (converged) break;
    } else {
      lambda *= 10;
      if (lambda > 1e8) break;
    }
  }
  H = h;
}

}  // namespace

SplitMix64 HypothesisStream(uint64_t seed, int64_t k) {
  SplitMix64 a(seed);
  const uint64_t s = a.Next();
  SplitMix64 b(s ^ (static_cast<uint64_t>(k) * 0xD1B54A32D192ED03ull));
  b.Next();
  return b;
}

uint64_t LoStream(uint64_t seed, int stage) {
  SplitMix64 a(seed ^ 0x6C6F72616E736163ull);  // a constant apart from HypothesisStream's
  const uint64_t s = a.Next();
  return s ^ (static_cast<uint64_t>(stage) * 0xA24BAED4963EE407ull);
}

bool DegenerateSample(const PointCorrespondences& m, const std::array<int, 4>& idx) {
  // Triples (0,1,2), (0,1,3), (0,2,3), (1,2,3). A triple is "collinear" when the sine of the
  // angle at its first vertex is below 1e-3 (0.06 degrees): the 4-point DLT is singular or
  // close to it there. A ratio of lengths: the same verdict at any image scale.
  constexpr int kTriples[4][3] = {{0, 1, 2}, {0, 1, 3}, {0, 2, 3}, {1, 2, 3}};
  constexpr double kMinSine = 1e-3;
  double px[2][4], py[2][4];
  for (int j = 0; j < 4; ++j) {
    px[0][j] = m.x1[idx[j]], py[0][j] = m.y1[idx[j]];
    px[1][j] = m.x2[idx[j]], py[1][j] = m.y2[idx[j]];
  }
  // The verdict is an OR over the triples and tests, so the order is free: the orientation
  // test first, which rejects most samples that hold an outlier after one or two triples.
  double c[4][2];
  for (int k = 0; k < 4; ++k) {
    const int* t = kTriples[k];
    for (int img = 0; img < 2; ++img) {
      c[k][img] = Cross(px[img][t[0]], py[img][t[0]], px[img][t[1]], py[img][t[1]], px[img][t[2]],
                        py[img][t[2]]);
    }
    if ((c[k][0] > 0) != (c[k][1] > 0)) return true;  // orientation not kept
  }
  for (int k = 0; k < 4; ++k) {
    const int* t = kTriples[k];
    for (int img = 0; img < 2; ++img) {
      const double ax = px[img][t[0]], ay = py[img][t[0]];
      const double bx = px[img][t[1]], by = py[img][t[1]];
      const double cx = px[img][t[2]], cy = py[img][t[2]];
      // |cross| > sin * |ab| |ac|, squared (no square roots: this runs for every draw).
      const double lab2 = (bx - ax) * (bx - ax) + (by - ay) * (by - ay);
      const double lac2 = (cx - ax) * (cx - ax) + (cy - ay) * (cy - ay);
      if (!(c[k][img] * c[k][img] > kMinSine * kMinSine * lab2 * lac2)) return true;
    }
  }
  return false;
}

bool DrawSample(const PointCorrespondences& m, uint64_t seed, int64_t k, std::array<int, 4>& idx) {
  SplitMix64 rng = HypothesisStream(seed, k);
  const uint32_t n = static_cast<uint32_t>(m.size());
  for (int j = 0; j < 4; ++j) {
    bool again = true;
    while (again) {
      idx[j] = static_cast<int>(rng.Below(n));
      again = false;
      for (int i = 0; i < j; ++i) again = again || idx[i] == idx[j];
    }
  }
  return !DegenerateSample(m, idx);
}

bool NormaliseH(Homography& H) {
  double norm2 = 0;
  for (double v : H) norm2 += v * v;
  if (!(norm2 > 0) || !std::isfinite(norm2)) return false;
  // |H[8]| > 1e-10 |H|, squared: the square root only where the norm is the divisor.
  const bool by_h8 = H[8] * H[8] > 1e-20 * norm2;
  const double inv = 1 / (by_h8 ? H[8] : std::sqrt(norm2));  // one division instead of nine
  bool finite = true;
  for (double& v : H) v *= inv, finite = finite && std::isfinite(v);
  if (by_h8) H[8] = 1;  // x (1 / x) can miss 1 by an ulp (it did on AArch64)
  return finite;
}

namespace {
// adj(A) (the inverse up to the factor det(A)), row-major 3x3.
void Adjugate(const double* a, double* r) {
  r[0] = a[4] * a[8] - a[5] * a[7], r[1] = a[2] * a[7] - a[1] * a[8], r[2] = a[1] * a[5] - a[2] * a[4];
  r[3] = a[5] * a[6] - a[3] * a[8], r[4] = a[0] * a[8] - a[2] * a[6], r[5] = a[2] * a[3] - a[0] * a[5];
  r[6] = a[3] * a[7] - a[4] * a[6], r[7] = a[1] * a[6] - a[0] * a[7], r[8] = a[0] * a[4] - a[1] * a[3];
}

// The projective basis map: B e1..e3 ~ q0..q2 and B (1,1,1) ~ q3 (Heckbert, "Fundamentals of
// texture mapping and image warping", 1989, section 2.2.3): B = [q0 q1 q2] diag(l) with
// l = [q0 q1 q2]^-1 q3 (up to scale, so the adjugate stands in for the inverse).
void BasisMap(const std::vector<float>& X, const std::vector<float>& Y, const std::array<int, 4>& idx,
              double ox, double oy, double* B) {
  double Q[9];
  for (int c = 0; c < 3; ++c) {
    Q[c] = X[idx[c]] - ox, Q[3 + c] = Y[idx[c]] - oy, Q[6 + c] = 1;
  }
  double adj[9];
  Adjugate(Q, adj);
  const double q3[3] = {X[idx[3]] - ox, Y[idx[3]] - oy, 1};
  double l[3];
  for (int r = 0; r < 3; ++r) l[r] = adj[3 * r] * q3[0] + adj[3 * r + 1] * q3[1] + adj[3 * r + 2] * q3[2];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) B[3 * r + c] = Q[3 * r + c] * l[c];
}
}  // namespace

bool SolveMinimal(const PointCorrespondences& m, const std::array<int, 4>& idx, Homography& H) {
  // H = B2 B1^-1 with the basis maps of both images, about the first sample point of each
  // (translating the origin there keeps the products near unit magnitude). Exact for 4 points
  // like the 8x8 DLT, ~50 ns instead of ~280 ns (AMD EPYC, -O2, measured in isolation).
  const double ox1 = m.x1[idx[0]], oy1 = m.y1[idx[0]];
  const double ox2 = m.x2[idx[0]], oy2 = m.y2[idx[0]];
  double B1[9], B2[9], A1[9], Hc[9];
  BasisMap(m.x1, m.y1, idx, ox1, oy1, B1);
  BasisMap(m.x2, m.y2, idx, ox2, oy2, B2);
  Adjugate(B1, A1);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      Hc[3 * r + c] = B2[3 * r] * A1[c] + B2[3 * r + 1] * A1[3 + c] + B2[3 * r + 2] * A1[6 + c];
  // Undo the translations: H = T2^-1 Hc T1, T1 = [1 0 -ox1; 0 1 -oy1; 0 0 1].
  double a[9];
  for (int r = 0; r < 3; ++r) {
    a[3 * r] = Hc[3 * r], a[3 * r + 1] = Hc[3 * r + 1];
    a[3 * r + 2] = Hc[3 * r + 2] - ox1 * Hc[3 * r] - oy1 * Hc[3 * r + 1];
  }
  for (int c = 0; c < 3; ++c) {
    H[c] = a[c] + ox2 * a[6 + c];
    H[3 + c] = a[3 + c] + oy2 * a[6 + c];
    H[6 + c] = a[6 + c];
  }
  return NormaliseH(H);
}

std::array<float, 9> ToFloatModel(const Homography& H) {
  std::array<float, 9> f;
  for (int i = 0; i < 9; ++i) f[i] = static_cast<float>(H[i]);
  return f;
}

int StagesNeeded(int64_t inliers, int64_t n, double confidence, int stage_hypotheses,
                 int max_stages) {
  if (inliers <= 0 || n <= 0) return max_stages;
  const double w = static_cast<double>(inliers) / static_cast<double>(n);
  const double p = w * w * w * w;  // all four samples inliers
  if (p >= 1) return 1;
  const double denom = std::log1p(-p);
  if (!(denom < 0)) return max_stages;  // p too small to register: never confident
  const double hyps = std::log1p(-confidence) / denom;
  const double stages = std::ceil(hyps / stage_hypotheses);
  if (!(stages < max_stages)) return max_stages;
  return std::max(1, static_cast<int>(stages));
}

namespace {

// A pair of the moment accumulation (a GCC/Clang vector extension: one SSE2 or NEON register, the
// baseline of both; a 4-wide type spills through the stack on SSE2 and was slower than scalar
// code). Its lanes are different moments, never different points, so every sum is added in point
// order whatever the vector width (where the compiler contracts the multiply-add into an FMA, as
// GCC may on AArch64, it does so for the fast path and ref:: alike: they share this code).
typedef double Moments2 __attribute__((vector_size(2 * sizeof(double))));

// The similarities of both images' selected points in one pass (lane 0 image 1, lane 1 image 2),
// the mean squared distance as E[x^2 + y^2] - |c|^2: pixel coordinates lose ~(extent / spread)^2
// ulps to the cancellation, far below what the conditioning needs. False when the points of an
// image coincide (no spread).
bool Normalisers(const PointCorrespondences& m, const std::vector<int>& sel, Similarity& t1,
                 Similarity& t2) {
  Moments2 sx = {}, sy = {}, sr = {};
  for (int i : sel) {
    const Moments2 x = {m.x1[i], m.x2[i]}, y = {m.y1[i], m.y2[i]};
    sx += x, sy += y, sr += x * x + y * y;
  }
  const double n = static_cast<double>(sel.size());
  for (int img = 0; img < 2; ++img) {
    const double cx = sx[img] / n, cy = sy[img] / n;
    const double d2 = sr[img] / n - (cx * cx + cy * cy);
    if (!(d2 > 0) || !std::isfinite(d2)) return false;
    Similarity& t = img == 0 ? t1 : t2;
    t.s = std::sqrt(2.0 / d2);
    t.tx = -t.s * cx, t.ty = -t.s * cy;
  }
  return true;
}

// Solves a x = b for the symmetric 8x8 `a` (lower triangle read and overwritten) by LDL^T without
// pivoting: the normal matrix is positive definite when the points determine H, and Cholesky-type
// factorisations of such matrices are stable without pivoting (Higham, "Accuracy and Stability
// of Numerical Algorithms", 2002, chapter 10); Eigen's pivoting LDLT spent its time on the
// permutations. False when a pivot is not above 1e-12 times the largest: the points do not pin
// the homography down.
bool SolveNormal8(double a[8][8], const double b[8], double x[8]) {
  // Right-looking (outer-product) order: the updates of the trailing block are independent of
  // each other, so they overlap in the pipeline, where the dot-product order chains every
  // operation of a column on the previous one.
  double d[8];
  double d_max = 0;
  for (int j = 0; j < 8; ++j) {
    const double dj = a[j][j];
    if (!(dj > 0)) return false;
    d[j] = dj;
    d_max = std::max(d_max, dj);
    const double inv_dj = 1 / dj;
    double col[8];  // column j below the diagonal, before scaling
    for (int i = j + 1; i < 8; ++i) col[i] = a[i][j], a[i][j] *= inv_dj;
    for (int i = j + 1; i < 8; ++i)
      for (int c = j + 1; c <= i; ++c) a[i][c] -= a[i][j] * col[c];
  }
  for (int j = 0; j < 8; ++j) {
    if (!(d[j] > 1e-12 * d_max)) return false;
  }
  for (int i = 0; i < 8; ++i) x[i] = b[i];
  for (int k = 0; k < 8; ++k)  // L y = b, column by column
    for (int i = k + 1; i < 8; ++i) x[i] -= a[i][k] * x[k];
  for (int i = 0; i < 8; ++i) x[i] /= d[i];
  for (int k = 7; k >= 0; --k)  // L^T x = y
    for (int i = 0; i < k; ++i) x[i] -= a[k][i] * x[k];
  for (int i = 0; i < 8; ++i) {
    if (!std::isfinite(x[i])) return false;
  }
  return true;
}

}  // namespace

bool Dlt(const PointCorrespondences& m, const std::vector<int>& sel, Homography& H) {
  const int k = static_cast<int>(sel.size());
  Similarity t1, t2;
  if (!Normalisers(m, sel, t1, t2)) return false;
  // Normal equations of the DLT with h33 = 1 in normalised coordinates (the minimal solver's
  // parametrisation; the normalised origin is the centroid of image 1's points, which a
  // homography of these points never sends to infinity), solved as an 8x8 system instead of the
  // 9x9 eigen-decomposition of A^T A. Rows r1 = [x y 1 0 0 0 -xu -yu] (rhs u) and
  // r2 = [0 0 0 x y 1 -xv -yv] (rhs v): every entry of A^T A and A^T b is a sum of
  // f g with f in (x^2, xy, y^2, x, y, 1) and g in (1, u, v, u^2 + v^2), so one 6x4 block of
  // sums holds them all: 6 vector multiply-adds per point (a dense rank update of the rows costs
  // 128 operations per point).
  Moments2 lo[6] = {}, hi[6] = {};  // lanes (1, u) and (v, u^2 + v^2) of each f
  for (int j = 0; j < k; ++j) {
    const int i = sel[j];
    const double x = t1.s * m.x1[i] + t1.tx, y = t1.s * m.y1[i] + t1.ty;
    const double u = t2.s * m.x2[i] + t2.tx, v = t2.s * m.y2[i] + t2.ty;
    const Moments2 g_lo = {1.0, u}, g_hi = {v, u * u + v * v};
    const double f[6] = {x * x, x * y, y * y, x, y, 1.0};
    for (int r = 0; r < 6; ++r) lo[r] += f[r] * g_lo, hi[r] += f[r] * g_hi;
  }
  double acc[6][4];
  for (int r = 0; r < 6; ++r)
    acc[r][0] = lo[r][0], acc[r][1] = lo[r][1], acc[r][2] = hi[r][0], acc[r][3] = hi[r][1];
  enum { kXX, kXY, kYY, kX, kY, k1 };  // rows of acc
  enum { g1, gU, gV, gR2 };            // lanes
  double ata[8][8];
  const double blk[3][3] = {{acc[kXX][g1], acc[kXY][g1], acc[kX][g1]},
                            {acc[kXY][g1], acc[kYY][g1], acc[kY][g1]},
                            {acc[kX][g1], acc[kY][g1], acc[k1][g1]}};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) ata[r][c] = ata[3 + r][3 + c] = blk[r][c];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) ata[3 + r][c] = 0;
  // Rows 6, 7 (the -xu, -yu and -xv, -yv columns) against the first six: -(f x, f y, f) g.
  const int fx[3] = {kXX, kXY, kX}, fy[3] = {kXY, kYY, kY};
  for (int c = 0; c < 3; ++c) {
    ata[6][c] = -acc[fx[c]][gU], ata[7][c] = -acc[fy[c]][gU];
    ata[6][3 + c] = -acc[fx[c]][gV], ata[7][3 + c] = -acc[fy[c]][gV];
  }
  ata[6][6] = acc[kXX][gR2], ata[7][6] = acc[kXY][gR2], ata[7][7] = acc[kYY][gR2];
  const double atb[8] = {acc[kX][gU], acc[kY][gU], acc[k1][gU],   acc[kX][gV],
                         acc[kY][gV], acc[k1][gV], -acc[kX][gR2], -acc[kY][gR2]};
  double h[9];
  if (!SolveNormal8(ata, atb, h)) return false;
  h[8] = 1;
  H = Denormalise(h, t1, t2);
  return NormaliseH(H);
}

// The local optimisation's constants, from the literature (never tuned on an evaluation set):
// kLoInnerIterations = 10 inner RANSAC repetitions and the inner sample size min(|I| / 2, 12) for
// homographies: Chum, Matas, Kittler (DAGM 2003), as in their reference implementation and as
// Lebeda, Matas, Chum (BMVC 2012) keep them in LO+; kLoSteps = 4 least-squares steps with the
// threshold shrinking linearly from kLoThresholdMultiplier = 3 times the threshold to the
// threshold, each fit on at most kLoLsqMax = 7 m = 28 of the inliers (m = 4, the minimal sample):
// LO+'s iterative least squares and its cap on the least-squares points, which keeps the cost of
// one LO independent of the number of inliers (Lebeda et al. 2012, section 3; OpenCV's USAC has
// the same cap, lo_iter_sample_size = 30). Each step re-selects the inliers of the previous fit
// (0/1 weights) at its threshold.
// (Tukey-biweight and sigma-marginalised weights were tried and dropped: commit message.)
constexpr int kLoInnerIterations = 10;
constexpr int kLoInnerSampleMax = 12;
constexpr int kLoSteps = 4;
constexpr double kLoThresholdMultiplier = 3.0;
constexpr int kLoLsqMax = 28;

namespace {

// The indices i with mask[i] != 0 (mask holds 0 or 1), in increasing order; branch-free (the
// masks of the local optimisation are ~half ones, a branch per point mispredicts).
void MaskIndices(const std::vector<uint8_t>& mask, std::vector<int>& out) {
  out.resize(mask.size());
  size_t c = 0;
  for (size_t i = 0; i < mask.size(); ++i) {
    out[c] = static_cast<int>(i);
    c += mask[i];
  }
  out.resize(c);
}

// `count` distinct entries of `pool` (partial Fisher-Yates with `rng`; pool is permuted) into out.
void SampleFrom(std::vector<int>& pool, int count, SplitMix64& rng, std::vector<int>& out) {
  out.resize(count);
  for (int j = 0; j < count; ++j) {
    const int r = j + static_cast<int>(rng.Below(static_cast<uint32_t>(pool.size() - j)));
    std::swap(pool[j], pool[r]);
    out[j] = pool[j];
  }
}

// Iterative least squares from `start`: kLoSteps DLTs on (at most kLoLsqMax of) the inliers of
// the previous fit at the shrinking thresholds; each result is scored and the best (highest gain)
// kept in H / s. A fit's scoring pass also selects the next step's points (the mask at the next
// step's threshold, ScoreFn), so a step costs one pass over the points, not two.
void IterateLeastSquares(const PointCorrespondences& m, double threshold_px, float t2,
                         const ScoreFn& score, SplitMix64& rng, const Homography& start,
                         Homography& H, ModelScore& s, std::vector<uint8_t>& mask,
                         std::vector<int>& pool, std::vector<int>& sel) {
  auto step_t2 = [&](int step) {
    const double mult =
        kLoThresholdMultiplier - (kLoThresholdMultiplier - 1) * step / (kLoSteps - 1);
    return static_cast<float>(mult * mult * threshold_px * threshold_px);
  };
  score(start, t2, &mask, step_t2(0));
  for (int step = 0; step < kLoSteps; ++step) {
    MaskIndices(mask, pool);
    if (pool.size() < 5) return;  // 4 would only reproduce a minimal model
    if (pool.size() > static_cast<size_t>(kLoLsqMax)) {
      SampleFrom(pool, kLoLsqMax, rng, sel);
    } else {
      sel = pool;
    }
    Homography fit;
    if (!Dlt(m, sel, fit)) return;
    const bool last = step + 1 == kLoSteps;
    const ModelScore fs = score(fit, t2, last ? nullptr : &mask, last ? t2 : step_t2(step + 1));
    if (fs.gain > s.gain) H = fit, s = fs;
  }
}

}  // namespace

void PreemptSubset(const std::vector<int>& orig, int64_t n_distinct, uint64_t seed,
                   std::vector<int>& pool, std::vector<int>& subset) {
  subset.clear();
  if (n_distinct < kPreemptMinDistinct) return;
  pool.resize(orig.size());
  size_t c = 0;
  for (size_t i = 0; i < orig.size(); ++i) {  // branch-free: the first occurrences
    pool[c] = static_cast<int>(i);
    c += orig[i] == static_cast<int>(i);
  }
  pool.resize(c);
  SplitMix64 rng(seed ^ 0x707265656d707421ull);  // a constant apart from the other streams
  rng.Next();
  SampleFrom(pool, kPreemptPoints, rng, subset);  // in draw order: a count does not need another
}

int64_t FirstOccurrences(const PointCorrespondences& m, std::vector<int>& orig) {
  // Open addressing over a power-of-two table of at least 2n slots, inserted in index order, so
  // the first occurrence owns its slot: O(n), ~3 us for 1024 points (a sort took ~25 us).
  const size_t n = m.size();
  orig.resize(n);
  size_t slots = 16;
  while (slots < 2 * n) slots *= 2;
  std::vector<int> table(slots, -1);
  auto bits = [](float v) {
    uint32_t u;
    v += 0.0f;  // -0 -> +0: equal values hash alike
    std::memcpy(&u, &v, sizeof u);
    return static_cast<uint64_t>(u);
  };
  int64_t distinct = 0;
  for (size_t i = 0; i < n; ++i) {
    uint64_t h = (bits(m.x1[i]) | bits(m.y1[i]) << 32) * 0x9E3779B97F4A7C15ull;
    h ^= (bits(m.x2[i]) | bits(m.y2[i]) << 32) * 0xC2B2AE3D27D4EB4Full;
    h ^= h >> 29;
    size_t slot = static_cast<size_t>(h) & (slots - 1);
    orig[i] = static_cast<int>(i);
    for (;;) {
      const int j = table[slot];
      if (j < 0) {
        table[slot] = static_cast<int>(i);
        ++distinct;
        break;
      }
      if (m.x1[j] == m.x1[i] && m.y1[j] == m.y1[i] && m.x2[j] == m.x2[i] && m.y2[j] == m.y2[i]) {
        orig[i] = j;
        break;
      }
      slot = (slot + 1) & (slots - 1);
    }
  }
  return distinct;
}

void LocalOptimise(const PointCorrespondences& m, double threshold_px, uint64_t rng_state,
                   const ScoreFn& score, Homography& H, ModelScore& s) {
  const float t2 = static_cast<float>(threshold_px * threshold_px);
  SplitMix64 rng(rng_state);
  std::vector<uint8_t> mask;
  std::vector<int> pool, sel, inliers, sample;
  IterateLeastSquares(m, threshold_px, t2, score, rng, Homography(H), H, s, mask, pool, sel);
  score(H, t2, &mask, t2);
  MaskIndices(mask, inliers);
  const int sample_size = std::min<int>(static_cast<int>(inliers.size()) / 2, kLoInnerSampleMax);
  if (sample_size < 5) return;  // too few inliers for a non-minimal sample
  // Inner RANSAC; the iterative least squares then runs from its best sample (one run instead of
  // one per sample: the samples are cheap, the iterations are not).
  Homography inner_best{};
  ModelScore inner_score;
  bool have_inner = false;
  for (int it = 0; it < kLoInnerIterations; ++it) {
    SampleFrom(inliers, sample_size, rng, sample);
    Homography fit;
    if (!Dlt(m, sample, fit)) continue;
    const ModelScore fs = score(fit, t2, nullptr, t2);
    if (!have_inner || fs.gain > inner_score.gain) inner_best = fit, inner_score = fs;
    have_inner = true;
  }
  if (!have_inner) return;
  if (inner_score.gain > s.gain) H = inner_best, s = inner_score;
  IterateLeastSquares(m, threshold_px, t2, score, rng, inner_best, H, s, mask, pool, sel);
}

void Finish(const PointCorrespondences& m, const std::vector<int>& orig, const RansacOptions& o,
            const Homography& best, const ScoreFn& score, HomographyEstimate& est) {
  const float t2 = static_cast<float>(o.threshold_px * o.threshold_px);
  Homography H = best;
  std::vector<uint8_t> mask;
  ModelScore s = score(H, t2, &mask, t2);
  // Least squares on all the inliers (the LO fits use at most kLoLsqMax of them), kept when it
  // raises the gain: OpenCV USAC's least-squares polisher.
  std::vector<int> sel;
  MaskIndices(mask, sel);
  Homography fit;
  if (sel.size() >= 5 && Dlt(m, sel, fit)) {
    std::vector<uint8_t> mask2;
    const ModelScore s2 = score(fit, t2, &mask2, t2);
    if (s2.gain > s.gain) H = fit, mask = std::move(mask2), s = s2;
  }
  if (o.refine && s.inliers >= 5) {
    Homography r = H;
    Refine(m, mask, r);
    if (NormaliseH(r)) {
      std::vector<uint8_t> mask2;
      const ModelScore s2 = score(r, t2, &mask2, t2);
      if (s2.gain > s.gain) H = r, mask = std::move(mask2), s = s2;
    }
  }
  // A repeat is an inlier with its first occurrence (the contract's test gives the same answer).
  int inliers = 0;
  for (size_t i = 0; i < mask.size(); ++i) {
    if (orig[i] != static_cast<int>(i)) mask[i] = mask[orig[i]];
    inliers += mask[i];
  }
  est.found = inliers >= o.min_inliers;
  if (!est.found) {
    NoConsensus(o, static_cast<int64_t>(m.size()), est);
    return;
  }
  est.H = H;
  est.inliers = inliers;
  est.inlier_mask = std::move(mask);
}

bool HitStageCap(int64_t inliers, int64_t n, const RansacOptions& o, int stages) {
  if (stages < o.max_stages) return false;
  const int capped = o.max_stages < 100000 ? o.max_stages + 1 : o.max_stages;
  return StagesNeeded(inliers, n, o.confidence, o.stage_hypotheses, capped) > o.max_stages ||
         inliers <= 0;
}

bool DegenerateInput(const PointCorrespondences& m, HomographyEstimate& est) {
  const size_t n = m.size();
  if (n < 4) {
    est.failure = HomographyFailure::kTooFewCorrespondences;
    est.failure_reason = "at least 4 correspondences are needed, got " + std::to_string(n);
    return true;
  }
  for (int img = 0; img < 2; ++img) {
    const std::vector<float>& X = img == 0 ? m.x1 : m.x2;
    const std::vector<float>& Y = img == 0 ? m.y1 : m.y2;
    bool all_same = true;
    for (size_t i = 1; i < n && all_same; ++i) all_same = X[i] == X[0] && Y[i] == Y[0];
    if (all_same) {
      est.failure = HomographyFailure::kIdenticalPoints;
      est.failure_reason = "the points of image " + std::to_string(img + 1) +
                           " are all identical (" + NumText(X[0], 17) + ", " + NumText(Y[0], 17) +
                           "): no homography is defined";
      return true;
    }
  }
  return false;
}

void NoConsensus(const RansacOptions& o, int64_t n, HomographyEstimate& est) {
  est.found = false;
  est.H = Homography{};
  est.inliers = 0;
  est.inlier_mask.clear();
  if (est.degenerate == est.hypotheses) {
    est.failure = HomographyFailure::kDegenerateSamples;
    est.failure_reason = "every one of the " + std::to_string(est.hypotheses) +
                         " hypotheses drew a degenerate sample (collinear or repeated points, "
                         "or a triple whose orientation flips between the images) among " +
                         std::to_string(n) + " correspondences";
    return;
  }
  est.failure = HomographyFailure::kNoConsensus;
  est.failure_reason =
      "no consensus: the best model has " + std::to_string(est.ransac_inliers) + " inliers of " +
      std::to_string(n) +
      " correspondences, fewer than min_inliers = " + std::to_string(o.min_inliers);
}

}  // namespace homography_internal

const char* HomographyFailureName(HomographyFailure f) {
  switch (f) {
    case HomographyFailure::kNone:
      return "none";
    case HomographyFailure::kTooFewCorrespondences:
      return "too_few_correspondences";
    case HomographyFailure::kIdenticalPoints:
      return "identical_points";
    case HomographyFailure::kNoConsensus:
      return "no_consensus";
    case HomographyFailure::kDegenerateSamples:
      return "degenerate_samples";
  }
  return "unknown";
}

Status CheckRansacOptions(const RansacOptions& o) {
  const std::string fn = "EstimateHomography: ";
  if (!(o.threshold_px > 0 && o.threshold_px <= 1e4)) {
    return InvalidArgumentError(fn + "threshold_px must be in (0, 10000], got " +
                                NumText(o.threshold_px, 17));
  }
  if (!(o.confidence > 0 && o.confidence < 1)) {
    return InvalidArgumentError(fn + "confidence must be in (0, 1), got " +
                                NumText(o.confidence, 17));
  }
  if (o.stage_hypotheses < 1 || o.stage_hypotheses > 65536) {
    return InvalidArgumentError(fn + "stage_hypotheses must be in [1, 65536], got " +
                                std::to_string(o.stage_hypotheses));
  }
  if (o.max_stages < 1 || o.max_stages > 100000) {
    return InvalidArgumentError(fn + "max_stages must be in [1, 100000], got " +
                                std::to_string(o.max_stages));
  }
  if (o.min_inliers < 4) {
    return InvalidArgumentError(fn + "min_inliers must be >= 4, got " +
                                std::to_string(o.min_inliers));
  }
  return Status::Ok();
}

Status CheckHomographyInput(const PointCorrespondences& m, const RansacOptions& o) {
  const std::string fn = "EstimateHomography: ";
  PARVIS_RETURN_IF_ERROR(CheckRansacOptions(o));
  const size_t n = m.x1.size();
  if (m.y1.size() != n || m.x2.size() != n || m.y2.size() != n) {
    return InvalidArgumentError(fn + "x1, y1, x2, y2 must have the same length, got " +
                                std::to_string(n) + ", " + std::to_string(m.y1.size()) + ", " +
                                std::to_string(m.x2.size()) + ", " + std::to_string(m.y2.size()));
  }
  if (n > (size_t{1} << 30)) {
    return InvalidArgumentError(fn + "at most 2^30 correspondences, got " + std::to_string(n));
  }
  // One branch-free integer pass first (a float is not finite iff its exponent bits are all
  // ones; integer ORs vectorise where float compares in a bool chain did not): the search for
  // the offending index runs only on bad input.
  uint32_t non_finite = 0;
  for (const std::vector<float>* v : {&m.x1, &m.y1, &m.x2, &m.y2}) {
    const float* p = v->data();
    for (size_t i = 0; i < n; ++i) {
      uint32_t b;
      std::memcpy(&b, p + i, sizeof b);
      non_finite |= static_cast<uint32_t>((b & 0x7f800000u) == 0x7f800000u);
    }
  }
  const bool all_finite = non_finite == 0;
  for (size_t i = 0; i < n && !all_finite; ++i) {
    if (!std::isfinite(m.x1[i]) || !std::isfinite(m.y1[i]) || !std::isfinite(m.x2[i]) ||
        !std::isfinite(m.y2[i])) {
      return InvalidArgumentError(fn + "coordinates must be finite, correspondence " +
                                  std::to_string(i) + " is (" + NumText(m.x1[i], 17) + ", " +
                                  NumText(m.y1[i], 17) + ") -> (" + NumText(m.x2[i], 17) + ", " +
                                  NumText(m.y2[i], 17) + ")");
    }
  }
  return Status::Ok();
}

Result<Homography> FitHomography(const PointCorrespondences& m, const std::vector<uint8_t>& mask) {
  using namespace homography_internal;
  const size_t n = m.x1.size();
  if (m.y1.size() != n || m.x2.size() != n || m.y2.size() != n) {
    return InvalidArgumentError("FitHomography: x1, y1, x2, y2 must have the same length");
  }
  if (!mask.empty() && mask.size() != n) {
    return InvalidArgumentError("FitHomography: mask must be empty or of length " +
                                std::to_string(n) + ", got " + std::to_string(mask.size()));
  }
  std::vector<int> sel;
  for (size_t i = 0; i < n; ++i) {
    if (mask.empty() || mask[i]) sel.push_back(static_cast<int>(i));
  }
  if (sel.size() < 4) {
    return InvalidArgumentError("FitHomography: at least 4 selected correspondences are "
                                "needed, got " + std::to_string(sel.size()));
  }
  for (int i : sel) {
    if (!std::isfinite(m.x1[i]) || !std::isfinite(m.y1[i]) || !std::isfinite(m.x2[i]) ||
        !std::isfinite(m.y2[i])) {
      return InvalidArgumentError("FitHomography: coordinates must be finite, correspondence " +
                                  std::to_string(i) + " is not");
    }
  }
  Homography H;
  if (!homography_internal::Dlt(m, sel, H)) {
    return InvalidArgumentError("FitHomography: degenerate points");
  }
  return H;
}

Result<double> MeanTransferErrorPx(const Homography& H, const PointCorrespondences& m) {
  const size_t n = m.x1.size();
  if (m.y1.size() != n || m.x2.size() != n || m.y2.size() != n) {
    return InvalidArgumentError("MeanTransferErrorPx: x1, y1, x2, y2 must have the same length");
  }
  if (n == 0) return InvalidArgumentError("MeanTransferErrorPx: no points");
  double sum = 0;
  for (size_t i = 0; i < n; ++i) {
    const double x = m.x1[i], y = m.y1[i];
    const double w = H[6] * x + H[7] * y + H[8];
    const double d = std::hypot((H[0] * x + H[1] * y + H[2]) / w - m.x2[i],
                                (H[3] * x + H[4] * y + H[5]) / w - m.y2[i]);
    if (!std::isfinite(d)) return INFINITY;
    sum += d;
  }
  return sum / static_cast<double>(n);
}

Result<double> MeanCornerErrorPx(const Homography& est, const Homography& truth, int width,
                                 int height) {
  if (width < 1 || height < 1) {
    return InvalidArgumentError("MeanCornerErrorPx: width and height must be >= 1, got " +
                                std::to_string(width) + "x" + std::to_string(height));
  }
  const double cx[4] = {0, width - 1.0, width - 1.0, 0};
  const double cy[4] = {0, 0, height - 1.0, height - 1.0};
  double sum = 0;
  for (int i = 0; i < 4; ++i) {
    double p[2][2];
    for (int k = 0; k < 2; ++k) {
      const Homography& H = k == 0 ? est : truth;
      const double w = H[6] * cx[i] + H[7] * cy[i] + H[8];
      p[k][0] = (H[0] * cx[i] + H[1] * cy[i] + H[2]) / w;
      p[k][1] = (H[3] * cx[i] + H[4] * cy[i] + H[5]) / w;
    }
    const double d = std::hypot(p[0][0] - p[1][0], p[0][1] - p[1][1]);
    if (!std::isfinite(d)) return INFINITY;
    sum += d;
  }
  return sum / 4;
}

}  // namespace parvis
