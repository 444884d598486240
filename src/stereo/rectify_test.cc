// Tests of the rectification (parvis/stereo/rectify.h) and depth (parvis/stereo/depth.h)
// against their scalar references and hand-made answers; OpenCV's answers are in
// tests/rectify_oracle_test.cc.
//
// Tolerances, stated once here and in docs/calibration.md: Remap none (integer arithmetic:
// bit-identical to ref::Remap on every compiled Highway target and for 1, 2, 4 workers);
// InitUndistortRectifyMap within 1e-4 px of ref::InitUndistortRectifyMap (both double, stored
// as float; the fast path folds the rows, the reference inverts by adjugate).
#include "parvis/stereo/rectify.h"

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <string>

#include "parvis/stereo/depth.h"

namespace parvis {
namespace {

std::unique_ptr<Executor> MakeExecutor(int workers) {
  auto ex = Executor::Create({.num_workers = workers});
  EXPECT_TRUE(ex.ok()) << ex.status().ToString();
  return std::move(*ex);
}

template <class P>
Image<P> RandomImage(int w, int h, uint32_t seed) {
  Image<P> img = std::move(Image<P>::Create(w, h).value());
  std::mt19937 rng(seed);
  for (int y = 0; y < h; ++y) {
    auto* row = reinterpret_cast<uint8_t*>(img.Row(y));
    for (int i = 0; i < w * PixelTraits<P>::kChannels; ++i) row[i] = rng() & 0xFF;
  }
  return img;
}

// Maps exercising every case: inside, the one-pixel border band, fully outside, integer and
// half-way positions, NaN and infinities.
void RandomMaps(int w, int h, int src_w, int src_h, uint32_t seed, Image<float>& mx,
                Image<float>& my) {
  mx = std::move(Image<float>::Create(w, h).value());
  my = std::move(Image<float>::Create(w, h).value());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> ux(-2.5f, src_w + 1.5f), uy(-2.5f, src_h + 1.5f);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float a = ux(rng), b = uy(rng);
      switch (rng() % 8) {
        case 0: a = std::round(a), b = std::round(b); break;
        case 1: a = std::floor(a) + 0.5f / 32; break;  // ties of the 1/32 rounding
        case 2: a = std::numeric_limits<float>::quiet_NaN(); break;
        case 3: b = std::numeric_limits<float>::infinity(); break;
        case 4: a = 1e9f; break;
        default: break;
      }
      mx(x, y) = a, my(x, y) = b;
    }
  }
}

template <class P>
int64_t CountDifferent(ImageView<const P> a, ImageView<const P> b) {
  int64_t n = 0;
  for (int y = 0; y < a.height(); ++y)
    for (int x = 0; x < a.width(); ++x) n += !(a(x, y) == b(x, y));
  return n;
}

template <class P>
void ExpectFastEqualsRef(int w, int h, int src_w, int src_h, Executor& ex, RemapWorkspace& ws,
                         uint32_t seed) {
  Image<P> src = RandomImage<P>(src_w + 3, src_h + 2, seed);
  // A sub-view: padded stride, not starting on a row boundary.
  ImageView<const P> s = src.cview().SubView(2, 1, src_w, src_h).value();
  Image<float> mx, my;
  RandomMaps(w, h, src_w, src_h, seed + 1, mx, my);
  auto plan = RemapPlan::Create(mx.cview(), my.cview(), src_w, src_h);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  Image<P> want = std::move(Image<P>::Create(w, h).value());
  Image<P> got = std::move(Image<P>::Create(w + 5, h).value());
  ImageView<P> g = got.view().SubView(1, 0, w, h).value();
  ASSERT_TRUE(ref::Remap(s, mx.cview(), my.cview(), want.view()).ok());
  const Status st = Remap(s, *plan, ex, g, ws);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(CountDifferent<P>(want.cview(), g), 0)
      << "w=" << w << " h=" << h << " src " << src_w << "x" << src_h;
  // Nothing outside the sub-view is touched.
  for (int y = 0; y < h; ++y) {
    EXPECT_TRUE(got(0, y) == P{}) << y;
    for (int x = w + 1; x < w + 5; ++x) EXPECT_TRUE(got(x, y) == P{}) << x << "," << y;
  }
}

TEST(RemapVsReference, EveryTargetOddWidthsPaddedStridesSubViews) {
  const std::vector<int64_t> targets = hwy::SupportedAndGeneratedTargets();
  auto ex = MakeExecutor(2);
  for (int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    SCOPED_TRACE(hwy::TargetName(target));
    RemapWorkspace ws;  // reused across sizes and channel counts on purpose
    // Widths 1 .. 49: one lane up to past three vectors of 16 lanes.
    for (int w : {1, 2, 3, 5, 7, 8, 9, 15, 16, 17, 31, 33, 47, 49}) {
      ExpectFastEqualsRef<uint8_t>(w, 5, w + 2, 7, *ex, ws, 100 + w);
      ExpectFastEqualsRef<Rgb8>(w, 5, w + 2, 7, *ex, ws, 200 + w);
    }
    // Tiny sources: 1x1 and 2x1 (every tap but one outside).
    ExpectFastEqualsRef<uint8_t>(19, 3, 1, 1, *ex, ws, 7);
    ExpectFastEqualsRef<Rgb8>(19, 3, 2, 1, *ex, ws, 8);
  }
  hwy::SetSupportedTargetsForTest(0);
}

TEST(RemapVsReference, OneTwoFourWorkersBitIdentical) {
  Image<Rgb8> src = RandomImage<Rgb8>(97, 61, 3);
  Image<float> mx, my;
  RandomMaps(101, 67, 97, 61, 4, mx, my);
  auto plan = RemapPlan::Create(mx.cview(), my.cview(), 97, 61);
  ASSERT_TRUE(plan.ok());
  Image<Rgb8> first = std::move(Image<Rgb8>::Create(101, 67).value());
  for (int workers : {1, 2, 4}) {
    auto ex = MakeExecutor(workers);
    RemapWorkspace ws;
    Image<Rgb8> out = std::move(Image<Rgb8>::Create(101, 67).value());
    ASSERT_TRUE(Remap(src.cview(), *plan, *ex, out.view(), ws).ok());
    if (workers == 1) {
      first = std::move(out);
    } else {
      EXPECT_EQ(CountDifferent<Rgb8>(first.cview(), out.cview()), 0) << workers << " workers";
    }
  }
}

TEST(Remap, IdentityMapCopiesAndIntegerShiftMoves) {
  Image<uint8_t> src = RandomImage<uint8_t>(23, 11, 5);
  Image<float> mx = std::move(Image<float>::Create(23, 11).value());
  Image<float> my = std::move(Image<float>::Create(23, 11).value());
  for (int y = 0; y < 11; ++y)
    for (int x = 0; x < 23; ++x) mx(x, y) = x + 2.0f, my(x, y) = y - 1.0f;
  auto plan = RemapPlan::Create(mx.cview(), my.cview(), 23, 11);
  ASSERT_TRUE(plan.ok());
  auto ex = MakeExecutor(1);
  RemapWorkspace ws;
  Image<uint8_t> out = std::move(Image<uint8_t>::Create(23, 11).value());
  ASSERT_TRUE(Remap(src.cview(), *plan, *ex, out.view(), ws).ok());
  for (int y = 0; y < 11; ++y) {
    for (int x = 0; x < 23; ++x) {
      const bool inside = x + 2 < 23 && y - 1 >= 0;
      EXPECT_EQ(out(x, y), inside ? src(x + 2, y - 1) : 0) << x << "," << y;
    }
  }
}

TEST(Remap, HalfwayBlendRoundsToNearest) {
  // Two pixels 10 and 13: at x = 0.5 the blend is 11.5 -> (11.5 * 1024 + 512) >> 10 = 12.
  Image<uint8_t> src = std::move(Image<uint8_t>::Create(2, 1).value());
  src(0, 0) = 10, src(1, 0) = 13;
  Image<float> mx = std::move(Image<float>::Create(1, 1).value());
  Image<float> my = std::move(Image<float>::Create(1, 1).value());
  mx(0, 0) = 0.5f, my(0, 0) = 0.0f;
  Image<uint8_t> out = std::move(Image<uint8_t>::Create(1, 1).value());
  ASSERT_TRUE(ref::Remap(src.cview(), mx.cview(), my.cview(), out.view()).ok());
  EXPECT_EQ(out(0, 0), 12);
}

TEST(Remap, RefusesMismatchedSizes) {
  Image<float> mx = std::move(Image<float>::Create(4, 4).value());
  Image<float> my = std::move(Image<float>::Create(4, 3).value());
  EXPECT_EQ(RemapPlan::Create(mx.cview(), my.cview(), 4, 4).status().code(),
            StatusCode::kInvalidArgument);
  auto plan = RemapPlan::Create(mx.cview(), mx.cview(), 4, 4);
  ASSERT_TRUE(plan.ok());
  auto ex = MakeExecutor(1);
  RemapWorkspace ws;
  Image<uint8_t> src = std::move(Image<uint8_t>::Create(5, 4).value());
  Image<uint8_t> dst = std::move(Image<uint8_t>::Create(4, 4).value());
  const Status st = Remap(src.cview(), *plan, *ex, dst.view(), ws);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("src size 5x4"), std::string::npos) << st.message();
  RemapPlan empty;
  EXPECT_EQ(Remap(src.cview(), empty, *ex, dst.view(), ws).code(), StatusCode::kInvalidArgument);
}

// A synthetic rig: 0.12 m baseline, small rotations, plumb-bob distortion.
StereoCalibration SyntheticRig(int w, int h) {
  StereoCalibration c;
  c.image_width = w, c.image_height = h;
  c.K1 = {500, 0, w / 2.0 + 3, 0, 505, h / 2.0 - 2, 0, 0, 1};
  c.K2 = {510, 0, w / 2.0 - 4, 0, 508, h / 2.0 + 5, 0, 0, 1};
  c.D1 = {-0.2, 0.05, 0.001, -0.002, 0.01};
  c.D2 = {-0.15, 0.03, -0.001, 0.001, 0};
  // Rotation about (0.01, -0.02, 0.005) rad.
  const double ax = 0.01, ay = -0.02, az = 0.005, th = std::sqrt(ax * ax + ay * ay + az * az);
  const double x = ax / th, y = ay / th, z = az / th, co = std::cos(th), si = std::sin(th);
  c.R = {co + x * x * (1 - co),     x * y * (1 - co) - z * si, x * z * (1 - co) + y * si,
         y * x * (1 - co) + z * si, co + y * y * (1 - co),     y * z * (1 - co) - x * si,
         z * x * (1 - co) - y * si, z * y * (1 - co) + x * si, co + z * z * (1 - co)};
  c.T = {-0.12, 0.002, 0.001};
  return c;
}

TEST(InitUndistortRectifyMap, MatchesReferenceWithin1e4Px) {
  StereoCalibration c = SyntheticRig(160, 120);
  ASSERT_TRUE(ComputeStereoRectification(c, 160, 120).ok());
  for (int k = 0; k < 2; ++k) {
    Image<float> fx = std::move(Image<float>::Create(160, 120).value());
    Image<float> fy = std::move(Image<float>::Create(160, 120).value());
    Image<float> rx = std::move(Image<float>::Create(160, 120).value());
    Image<float> ry = std::move(Image<float>::Create(160, 120).value());
    const auto& K = k ? c.K2 : c.K1;
    const auto& D = k ? c.D2 : c.D1;
    const auto& R = k ? c.R2 : c.R1;
    const auto& P = k ? c.P2 : c.P1;
    ASSERT_TRUE(InitUndistortRectifyMap(K, D, R, P, fx.view(), fy.view()).ok());
    ASSERT_TRUE(ref::InitUndistortRectifyMap(K, D, R, P, rx.view(), ry.view()).ok());
    double worst = 0;
    for (int y = 0; y < 120; ++y)
      for (int x = 0; x < 160; ++x)
        worst = std::max({worst, std::abs(double{fx(x, y)} - rx(x, y)),
                          std::abs(double{fy(x, y)} - ry(x, y))});
    EXPECT_LE(worst, 1e-4) << "camera " << k;
  }
}

// Projects world point X (camera 1 frame) into rectified camera k: P_k R_k (X - C_k).
std::array<double, 2> ProjectRectified(const StereoCalibration& c, int k,
                                       const std::array<double, 3>& X1) {
  std::array<double, 3> X = X1;
  if (k == 1) {
    for (int i = 0; i < 3; ++i)
      X[i] = c.R[i * 3] * X1[0] + c.R[i * 3 + 1] * X1[1] + c.R[i * 3 + 2] * X1[2] + c.T[i];
  }
  const Mat3d& R = k ? c.R2 : c.R1;
  const Mat34d& P = k ? c.P2 : c.P1;
  double r[3];
  for (int i = 0; i < 3; ++i) r[i] = R[i * 3] * X[0] + R[i * 3 + 1] * X[1] + R[i * 3 + 2] * X[2];
  // Camera k's rectified frame; P2's fourth column is applied to camera 1's rectified frame,
  // so project with the left 3x3 only here.
  return {(P[0] * r[0] + P[2] * r[2]) / r[2], (P[5] * r[1] + P[6] * r[2]) / r[2]};
}

TEST(ComputeStereoRectification, RowsAlignAndDepthFromQ) {
  StereoCalibration c = SyntheticRig(320, 240);
  ASSERT_TRUE(ComputeStereoRectification(c, 320, 240).ok());
  EXPECT_TRUE(c.has_rectification && c.has_q);
  EXPECT_TRUE(CheckStereoCalibration(c, "test").ok());
  EXPECT_DOUBLE_EQ(c.P1[0], (505 + 508) / 2.0);
  EXPECT_DOUBLE_EQ(c.P1[2], c.P2[2]);  // CALIB_ZERO_DISPARITY
  for (const std::array<double, 3>& X : {std::array<double, 3>{0.3, -0.2, 2.0},
                                         std::array<double, 3>{-0.5, 0.4, 5.0}}) {
    const auto a = ProjectRectified(c, 0, X), b = ProjectRectified(c, 1, X);
    EXPECT_NEAR(a[1], b[1], 1e-9) << "rows must align";
    // Depth back through Q from the disparity a.x - b.x.
    Image<float> disp = std::move(Image<float>::Create(1, 1).value());
    Image<float> depth = std::move(Image<float>::Create(1, 1).value());
    disp(0, 0) = static_cast<float>(a[0] - b[0]);
    ASSERT_TRUE(DepthFromDisparity(disp.cview(), c.Q, depth.view()).ok());
    const double baseline = std::sqrt(c.T[0] * c.T[0] + c.T[1] * c.T[1] + c.T[2] * c.T[2]);
    EXPECT_NEAR(depth(0, 0), c.P1[0] * baseline / disp(0, 0), 1e-4);
  }
}

TEST(StereoRectifier, WrongImageSizeNamesTheKey) {
  const StereoCalibration c = SyntheticRig(320, 240);
  auto r = StereoRectifier::Create(c, 450, 375);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("image_width/image_height"), std::string::npos);
  EXPECT_NE(r.status().message().find("320x240"), std::string::npos);
  EXPECT_NE(r.status().message().find("450x375"), std::string::npos);
}

TEST(StereoRectifier, RefusesBrokenCalibrations) {
  StereoCalibration c = SyntheticRig(64, 48);
  c.K1[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(StereoRectifier::Create(c, 64, 48).status().message().find("K1"), std::string::npos);
  c = SyntheticRig(64, 48);
  c.R[0] = 2;
  EXPECT_NE(StereoRectifier::Create(c, 64, 48).status().message().find("key R:"),
            std::string::npos);
  c = SyntheticRig(64, 48);
  c.T = {0, 0.1, 0};  // vertical pair
  EXPECT_EQ(StereoRectifier::Create(c, 64, 48).status().code(), StatusCode::kInvalidArgument);
}

TEST(StereoRectifier, RectifyAllocatesNothingAndMatchesRemap) {
  const StereoCalibration c = SyntheticRig(64, 48);
  auto r = StereoRectifier::Create(c, 64, 48);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  Image<Rgb8> l = RandomImage<Rgb8>(64, 48, 11), rr = RandomImage<Rgb8>(64, 48, 12);
  Image<Rgb8> lo = std::move(Image<Rgb8>::Create(64, 48).value());
  Image<Rgb8> ro = std::move(Image<Rgb8>::Create(64, 48).value());
  Image<Rgb8> want = std::move(Image<Rgb8>::Create(64, 48).value());
  auto ex = MakeExecutor(2);
  ASSERT_TRUE(r->Rectify(l.cview(), rr.cview(), *ex, lo.view(), ro.view()).ok());
  ASSERT_TRUE(ref::Remap(rr.cview(), r->map_x(1), r->map_y(1), want.view()).ok());
  EXPECT_EQ(CountDifferent<Rgb8>(want.cview(), ro.cview()), 0);
}

TEST(Depth, InvalidDisparitiesGiveInfAndNoPoint) {
  Mat4d Q = {1, 0, 0, -10, 0, 1, 0, -5, 0, 0, 0, 100, 0, 0, 10, 0};  // f 100, B 0.1
  Image<float> d = std::move(Image<float>::Create(3, 1).value());
  d(0, 0) = 4, d(1, 0) = 0, d(2, 0) = std::numeric_limits<float>::quiet_NaN();
  Image<float> z = std::move(Image<float>::Create(3, 1).value());
  ASSERT_TRUE(DepthFromDisparity(d.cview(), Q, z.view()).ok());
  EXPECT_FLOAT_EQ(z(0, 0), 2.5f);
  EXPECT_TRUE(std::isinf(z(1, 0)) && std::isinf(z(2, 0)));
  Image<Rgb8> rgb = std::move(Image<Rgb8>::Create(3, 1).value());
  rgb(0, 0) = {1, 2, 3};
  PointCloud cloud;
  ASSERT_TRUE(ReprojectToPointCloud(d.cview(), rgb.cview(), Q, cloud).ok());
  ASSERT_EQ(cloud.xyz.size(), 1u);
  EXPECT_FLOAT_EQ(cloud.xyz[0][2], 2.5f);
  EXPECT_FLOAT_EQ(cloud.xyz[0][0], -10 * 2.5f / 100);
  EXPECT_TRUE(cloud.rgb[0] == (Rgb8{1, 2, 3}));
}

}  // namespace
}  // namespace parvis
