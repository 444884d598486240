// OpenCV (calib3d + imgproc) as the oracle of parvis' rectification (parvis/stereo/rectify.h)
// and calibration files (parvis/io/calibration_file.h). Tolerances, as in docs/calibration.md:
//   stereoRectify: R1 R2 within 1e-9, P1 P2 within 1e-3 px, Q within 1e-6 relative;
//   maps: within 0.01 px of initUndistortRectifyMap (CV_32FC1);
//   remap: identical to cv::remap on the same float maps; with parvis' own maps within 1 grey
//   level of OpenCV's whole chain on >= 99.9 % of the samples;
//   a Middlebury pair un-rectified with a known calibration and rectified again: within 1 grey
//   level of OpenCV's rectification on >= 99 % of the pixels, and the CVF bad-pixel figure on
//   parvis' rectification within 0.5 points of the figure on OpenCV's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>

#include "parvis/io/calibration_file.h"
#include "parvis/io/image_io.h"
#include "parvis/stereo/cvf.h"
#include "parvis/stereo/evaluation.h"
#include "parvis/stereo/rectify.h"
#include "test_util.h"

namespace parvis {
namespace {

namespace fs = std::filesystem;

cv::Mat ToMat(const Mat3d& m) { return cv::Mat(3, 3, CV_64F, const_cast<double*>(m.data())).clone(); }
cv::Mat ToMat(const Distortion5& d) {
  return cv::Mat(1, 5, CV_64F, const_cast<double*>(d.data())).clone();
}

// A rig like a small USB stereo camera: 0.12 m baseline, a few tenths of a degree of rotation,
// barrel distortion.
StereoCalibration Rig(int w, int h, double f) {
  StereoCalibration c;
  c.K1 = {f, 0, w / 2.0 + 3.5, 0, f * 1.01, h / 2.0 - 2.5, 0, 0, 1};
  c.K2 = {f * 1.02, 0, w / 2.0 - 4, 0, f * 1.015, h / 2.0 + 3, 0, 0, 1};
  c.D1 = {-0.12, 0.04, 0.0008, -0.0012, 0.005};
  c.D2 = {-0.10, 0.03, -0.0006, 0.0009, 0};
  cv::Mat om = (cv::Mat_<double>(3, 1) << 0.004, -0.008, 0.003), R;
  cv::Rodrigues(om, R);
  for (int i = 0; i < 9; ++i) c.R[i] = R.at<double>(i);
  c.T = {-0.12, 0.0015, 0.0008};
  return c;
}

struct CvRectification {
  cv::Mat R1, R2, P1, P2, Q;
};

CvRectification OpenCvRectify(const StereoCalibration& c, int w, int h) {
  CvRectification r;
  cv::Mat T(3, 1, CV_64F, const_cast<double*>(c.T.data()));
  cv::stereoRectify(ToMat(c.K1), ToMat(c.D1), ToMat(c.K2), ToMat(c.D2), cv::Size(w, h),
                    ToMat(c.R), T, r.R1, r.R2, r.P1, r.P2, r.Q);
  return r;
}

double MaxAbsDiff(const double* a, const cv::Mat& b, int n) {
  double worst = 0;
  for (int i = 0; i < n; ++i) worst = std::max(worst, std::abs(a[i] - b.at<double>(i)));
  return worst;
}

TEST(RectifyOracle, StereoRectifyMatchesOpenCv) {
  for (auto [w, h] : {std::pair{640, 480}, std::pair{450, 375}}) {
    StereoCalibration c = Rig(w, h, 0.9 * w);
    ASSERT_TRUE(ComputeStereoRectification(c, w, h).ok());
    const CvRectification cv = OpenCvRectify(c, w, h);
    const double r1 = MaxAbsDiff(c.R1.data(), cv.R1, 9), r2 = MaxAbsDiff(c.R2.data(), cv.R2, 9);
    const double p1 = MaxAbsDiff(c.P1.data(), cv.P1, 12), p2 = MaxAbsDiff(c.P2.data(), cv.P2, 12);
    double q = 0;
    for (int i = 0; i < 16; ++i) {
      q = std::max(q, std::abs(c.Q[i] - cv.Q.at<double>(i)) / (1 + std::abs(cv.Q.at<double>(i))));
    }
    std::printf("stereoRectify %dx%d: |R1| %.2g |R2| %.2g |P1| %.2g px |P2| %.2g px |Q| %.2g rel\n",
                w, h, r1, r2, p1, p2, q);
    EXPECT_LE(r1, 1e-9);
    EXPECT_LE(r2, 1e-9);
    EXPECT_LE(p1, 1e-3);
    EXPECT_LE(p2, 1e-3);
    EXPECT_LE(q, 1e-6);
  }
}

template <class P>
Image<P> FromMat(const cv::Mat& m) {
  Image<P> img = std::move(Image<P>::Create(m.cols, m.rows).value());
  for (int y = 0; y < m.rows; ++y) std::memcpy(img.Row(y), m.ptr(y), m.cols * sizeof(P));
  return img;
}

template <class P>
cv::Mat ToMatImage(ImageView<const P> v) {
  cv::Mat m(v.height(), v.width(), PixelTraits<P>::kChannels == 3 ? CV_8UC3 : CV_8UC1);
  for (int y = 0; y < v.height(); ++y) std::memcpy(m.ptr(y), v.Row(y), v.width() * sizeof(P));
  return m;
}

cv::Mat RandomTexture(int w, int h, int type, uint32_t seed) {
  // Smooth random texture (blurred noise), the kind of content a camera sees.
  cv::Mat m(h, w, type);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(m, m, cv::Size(0, 0), 1.5);
  return m;
}

// Fraction of samples with |a - b| <= 1, and the largest difference.
std::pair<double, int> Within1(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  d = d.reshape(1);
  double worst = 0;
  cv::minMaxLoc(d, nullptr, &worst);
  const double within = cv::countNonZero(d <= 1) / static_cast<double>(d.total());
  return {within, static_cast<int>(worst)};
}

TEST(RectifyOracle, MapsWithin001PxRemapIdentical) {
  const int w = 640, h = 480;
  StereoCalibration c = Rig(w, h, 560);
  auto rect = StereoRectifier::Create(c, w, h);
  ASSERT_TRUE(rect.ok()) << rect.status().ToString();
  const CvRectification cvr = OpenCvRectify(c, w, h);
  auto ex = Executor::Create({.num_workers = 2});
  ASSERT_TRUE(ex.ok());
  for (int k = 0; k < 2; ++k) {
    cv::Mat mx, my;
    cv::initUndistortRectifyMap(ToMat(k ? c.K2 : c.K1), ToMat(k ? c.D2 : c.D1),
                                k ? cvr.R2 : cvr.R1, k ? cvr.P2 : cvr.P1, cv::Size(w, h),
                                CV_32FC1, mx, my);
    double worst = 0;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        worst = std::max({worst, std::abs(double{rect->map_x(k)(x, y)} - mx.at<float>(y, x)),
                          std::abs(double{rect->map_y(k)(x, y)} - my.at<float>(y, x))});
      }
    }
    std::printf("camera %d: maps within %.3g px of initUndistortRectifyMap\n", k, worst);
    EXPECT_LE(worst, 0.01);

    // cv::remap on OpenCV's own maps vs parvis' remap of the same maps: identical.
    Image<float> pmx = FromMat<float>(mx), pmy = FromMat<float>(my);
    auto plan = RemapPlan::Create(pmx.cview(), pmy.cview(), w, h);
    ASSERT_TRUE(plan.ok());
    for (int type : {CV_8UC1, CV_8UC3}) {
      const cv::Mat src = RandomTexture(w, h, type, 17 + k);
      cv::Mat want, ours;
      cv::remap(src, want, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar());
      RemapWorkspace ws;
      if (type == CV_8UC1) {
        Image<uint8_t> s = FromMat<uint8_t>(src), o = std::move(Image<uint8_t>::Create(w, h).value());
        ASSERT_TRUE(Remap(s.cview(), *plan, **ex, o.view(), ws).ok());
        ours = ToMatImage<uint8_t>(o.cview());
      } else {
        Image<Rgb8> s = FromMat<Rgb8>(src), o = std::move(Image<Rgb8>::Create(w, h).value());
        ASSERT_TRUE(Remap(s.cview(), *plan, **ex, o.view(), ws).ok());
        ours = ToMatImage<Rgb8>(o.cview());
      }
      const auto [within_same, worst_same] = Within1(want, ours);
      EXPECT_EQ(worst_same, 0) << "same maps, channels " << src.channels();
      // parvis' own maps against OpenCV's whole chain.
      cv::Mat own;
      if (type == CV_8UC1) {
        Image<uint8_t> s = FromMat<uint8_t>(src), o = std::move(Image<uint8_t>::Create(w, h).value());
        ASSERT_TRUE(Remap(s.cview(), rect->plan(k), **ex, o.view(), ws).ok());
        own = ToMatImage<uint8_t>(o.cview());
      } else {
        Image<Rgb8> s = FromMat<Rgb8>(src), o = std::move(Image<Rgb8>::Create(w, h).value());
        ASSERT_TRUE(Remap(s.cview(), rect->plan(k), **ex, o.view(), ws).ok());
        own = ToMatImage<Rgb8>(o.cview());
      }
      const auto [within, worst_own] = Within1(want, own);
      std::printf("camera %d, %d channel(s): remap on OpenCV's maps: max diff %d; on parvis' "
                  "maps: %.4f%% of samples within 1 level, max diff %d\n",
                  k, src.channels(), worst_same, 100 * within, worst_own);
      EXPECT_GE(within, 0.999);
    }
  }
}

TEST(RectifyOracle, CalibrationFilesWrittenByFileStorage) {
  const fs::path dir = fs::temp_directory_path() / ("parvis_rectify_oracle_" + std::to_string(getpid()));
  fs::create_directories(dir);
  StereoCalibration c = Rig(640, 480, 560);
  const CvRectification r = OpenCvRectify(c, 640, 480);
  cv::Mat T(3, 1, CV_64F, c.T.data());
  for (const char* name : {"c.yaml", "c.xml"}) {
    const std::string path = (dir / name).string();
    {
      cv::FileStorage fs(path, cv::FileStorage::WRITE);
      fs << "image_size" << cv::Size(640, 480) << "K1" << ToMat(c.K1) << "D1" << ToMat(c.D1)
         << "K2" << ToMat(c.K2) << "D2" << ToMat(c.D2) << "R" << ToMat(c.R) << "T" << T
         << "R1" << r.R1 << "R2" << r.R2 << "P1" << r.P1 << "P2" << r.P2 << "Q" << r.Q;
    }
    auto got = ReadStereoCalibration({path});
    ASSERT_TRUE(got.ok()) << got.status().ToString();
    EXPECT_EQ(got->K1, c.K1) << name;  // written with 17 digits: exact
    EXPECT_EQ(got->D2, c.D2) << name;
    EXPECT_EQ(got->T, c.T) << name;
    EXPECT_EQ(got->image_width, 640);
    EXPECT_EQ(MaxAbsDiff(got->P2.data(), r.P2, 12), 0) << name;
    EXPECT_EQ(MaxAbsDiff(got->Q.data(), r.Q, 16), 0) << name;
  }
  fs::remove_all(dir);
}

// Loads the bundled Middlebury `scene` (data/middlebury/, the shared copy's files).
bool LoadScene(const std::string& scene, StereoScene& out) {
  const std::string dir = parvis::testing::BundledDataDir() + "/middlebury/" + scene;
  auto s = LoadStereoScene(dir);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  if (!s.ok()) return false;
  out = std::move(*s);
  return true;
}

double CvfBadPercent(const StereoScene& scene, ImageView<const Rgb8> l, ImageView<const Rgb8> r,
                     Executor& ex) {
  Image<float> d = std::move(Image<float>::Create(l.width(), l.height()).value());
  EXPECT_TRUE(StereoCvf(l, r, {.num_disparities = scene.num_disparities}, ex, d.view()).ok());
  ImageView<const uint8_t> nonocc;
  for (const auto& m : scene.masks)
    if (m.name == "nonocc") nonocc = m.mask.cview();
  auto score = BadPixelPercent(d.cview(), scene.gt_px.cview(), nonocc,
                               {.threshold_px = scene.bad_threshold_px});
  EXPECT_TRUE(score.ok());
  return score.ok() ? score->bad_percent : 100;
}

TEST(RectifyOracle, UnrectifiedMiddleburyPair) {
  StereoScene scene;
  ASSERT_TRUE(LoadScene("tsukuba", scene));
  const int w = scene.left.width(), h = scene.left.height();
  StereoCalibration calib = Rig(w, h, 0.9 * w);
  calib.image_width = w, calib.image_height = h;
  // The Middlebury pair is the rectified view of this rig: raw(u) = rectified(P R undistort(u)).
  const CvRectification cvr = OpenCvRectify(calib, w, h);
  cv::Mat raw[2];
  for (int k = 0; k < 2; ++k) {
    std::vector<cv::Point2f> pixels;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) pixels.emplace_back(static_cast<float>(x), static_cast<float>(y));
    std::vector<cv::Point2f> rectified;
    cv::undistortPoints(pixels, rectified, ToMat(k ? calib.K2 : calib.K1),
                        ToMat(k ? calib.D2 : calib.D1), k ? cvr.R2 : cvr.R1, k ? cvr.P2 : cvr.P1,
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 1e-9));
    cv::Mat mx(h, w, CV_32F), my(h, w, CV_32F);
    for (int i = 0; i < w * h; ++i) mx.at<float>(i) = rectified[i].x, my.at<float>(i) = rectified[i].y;
    const Image<Rgb8>& src = k ? scene.right : scene.left;
    cv::remap(ToMatImage<Rgb8>(src.cview()), raw[k], mx, my, cv::INTER_LINEAR,
              cv::BORDER_CONSTANT);
  }
  // OpenCV's rectification of the raw pair.
  cv::Mat cv_rect[2];
  for (int k = 0; k < 2; ++k) {
    cv::Mat mx, my;
    cv::initUndistortRectifyMap(ToMat(k ? calib.K2 : calib.K1), ToMat(k ? calib.D2 : calib.D1),
                                k ? cvr.R2 : cvr.R1, k ? cvr.P2 : cvr.P1, cv::Size(w, h),
                                CV_32FC1, mx, my);
    cv::remap(raw[k], cv_rect[k], mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  }
  // parvis' rectification from the bare calibration (K D R T: it computes R1 R2 P1 P2 itself).
  auto rect = StereoRectifier::Create(calib, w, h);
  ASSERT_TRUE(rect.ok()) << rect.status().ToString();
  auto ex = Executor::Create({.num_workers = 2});
  ASSERT_TRUE(ex.ok());
  Image<Rgb8> raw_l = FromMat<Rgb8>(raw[0]), raw_r = FromMat<Rgb8>(raw[1]);
  Image<Rgb8> pl = std::move(Image<Rgb8>::Create(w, h).value());
  Image<Rgb8> pr = std::move(Image<Rgb8>::Create(w, h).value());
  ASSERT_TRUE(rect->Rectify(raw_l.cview(), raw_r.cview(), **ex, pl.view(), pr.view()).ok());
  cv::Mat ours[2] = {ToMatImage<Rgb8>(pl.cview()), ToMatImage<Rgb8>(pr.cview())};
  for (int k = 0; k < 2; ++k) {
    // Per pixel: all three channels within 1 level.
    cv::Mat d;
    cv::absdiff(ours[k], cv_rect[k], d);
    std::vector<cv::Mat> ch;
    cv::split(d, ch);
    cv::Mat m = cv::max(cv::max(ch[0], ch[1]), ch[2]);
    const double within = cv::countNonZero(m <= 1) / static_cast<double>(m.total());
    std::printf("tsukuba %s: %.3f%% of pixels within 1 grey level of OpenCV's rectification\n",
                k ? "right" : "left", 100 * within);
    EXPECT_GE(within, 0.99);
  }
  Image<Rgb8> cl = FromMat<Rgb8>(cv_rect[0]), cr = FromMat<Rgb8>(cv_rect[1]);
  const double bad_parvis = CvfBadPercent(scene, pl.cview(), pr.cview(), **ex);
  const double bad_opencv = CvfBadPercent(scene, cl.cview(), cr.cview(), **ex);
  const double bad_original =
      CvfBadPercent(scene, scene.left.cview(), scene.right.cview(), **ex);
  std::printf("tsukuba CVF bad pixels (nonocc, > 1 px): parvis rectification %.2f%%, OpenCV "
              "rectification %.2f%% (original pair %.2f%%)\n",
              bad_parvis, bad_opencv, bad_original);
  EXPECT_LE(std::abs(bad_parvis - bad_opencv), 0.5);
}

#ifdef PARVIS_HAVE_CALIBRATE
// Renders a 9x6 (inner corners) chessboard of 0.04 m squares seen by camera k of `c` from board
// pose (rb, tb) in camera 1's frame: rays of every raw pixel (cv::undistortPoints, 2x
// supersampled) intersected with the board plane; white around the board.
cv::Mat RenderBoard(const StereoCalibration& c, int k, const cv::Mat& rays, int w, int h,
                    const cv::Mat& rb, const cv::Mat& tb) {
  cv::Mat R = ToMat(c.R), T(3, 1, CV_64F, const_cast<double*>(c.T.data()));
  const cv::Mat Rk = k ? cv::Mat(R * rb) : rb;
  const cv::Mat tk = k ? cv::Mat(R * tb + T) : tb;
  double rt[9], o[3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) rt[i * 3 + j] = Rk.at<double>(j, i);
  for (int i = 0; i < 3; ++i) {  // camera centre in board coordinates: -Rk^T tk
    o[i] = -(rt[i * 3] * tk.at<double>(0) + rt[i * 3 + 1] * tk.at<double>(1) +
             rt[i * 3 + 2] * tk.at<double>(2));
  }
  cv::Mat big(2 * h, 2 * w, CV_8U);
  const double sq = 0.04;
  const cv::Point2f* ray = rays.ptr<cv::Point2f>();
  for (int y = 0; y < 2 * h; ++y) {
    for (int x = 0; x < 2 * w; ++x) {
      const cv::Point2f r = ray[y * 2 * w + x];
      double d[3];
      for (int i = 0; i < 3; ++i) d[i] = rt[i * 3] * r.x + rt[i * 3 + 1] * r.y + rt[i * 3 + 2];
      const double s = -o[2] / d[2];
      const double bx = o[0] + s * d[0], by = o[1] + s * d[1];
      // Squares -1..9 by -1..6: 10 x 7 squares whose inner corners are the 9 x 6 grid.
      const int i = static_cast<int>(std::floor(bx / sq)) + 1, j = static_cast<int>(std::floor(by / sq)) + 1;
      const bool on_board = s > 0 && i >= 0 && i < 10 && j >= 0 && j < 7;
      big.at<uint8_t>(y, x) = on_board && (i + j) % 2 == 0 ? 30 : 225;
    }
  }
  cv::Mat out;
  cv::resize(big, out, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  return out;
}

TEST(CalibrateCli, RecoversFocalLengthAndBaselineFromSyntheticBoards) {
  const int w = 640, h = 480;
  StereoCalibration c = Rig(w, h, 520);
  parvis::testing::TempDir dir;
  fs::create_directories(dir.path() / "boards" / "left");
  fs::create_directories(dir.path() / "boards" / "right");
  cv::Mat rays[2];
  for (int k = 0; k < 2; ++k) {
    std::vector<cv::Point2f> px;
    for (int y = 0; y < 2 * h; ++y)
      for (int x = 0; x < 2 * w; ++x) px.emplace_back((x + 0.5f) / 2 - 0.5f, (y + 0.5f) / 2 - 0.5f);
    cv::undistortPoints(px, rays[k], ToMat(k ? c.K2 : c.K1), ToMat(k ? c.D2 : c.D1), cv::noArray(),
                        cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 1e-10));
    rays[k] = rays[k].reshape(2, 1);
  }
  // Ten poses, 0.7 to 1.1 m away, tilted up to about 0.45 rad, the board in both views.
  const double poses[][6] = {{0.0, 0.0, 0.0, -0.12, -0.10, 0.8},   {0.3, 0.1, 0.0, -0.15, -0.1, 0.9},
                             {-0.3, 0.2, 0.1, -0.1, -0.12, 0.85},  {0.1, -0.4, 0.0, -0.2, -0.08, 1.0},
                             {-0.2, 0.4, -0.1, -0.05, -0.1, 0.95}, {0.4, 0.0, 0.2, -0.15, -0.15, 1.1},
                             {0.0, 0.3, -0.2, -0.18, -0.05, 0.75}, {-0.4, -0.2, 0.1, -0.1, -0.14, 1.0},
                             {0.2, 0.2, 0.3, -0.2, -0.12, 0.9},    {-0.1, -0.3, -0.3, -0.08, -0.06, 0.8}};
  int n = 0;
  for (const auto& p : poses) {
    cv::Mat rb, om = (cv::Mat_<double>(3, 1) << p[0], p[1], p[2]);
    cv::Rodrigues(om, rb);
    const cv::Mat tb = (cv::Mat_<double>(3, 1) << p[3], p[4], p[5]);
    for (int k = 0; k < 2; ++k) {
      const cv::Mat img = RenderBoard(c, k, rays[k], w, h, rb, tb);
      Image<uint8_t> g = FromMat<uint8_t>(img);
      const std::string path = (dir.path() / "boards" / (k ? "right" : "left") /
                                ("pair" + std::to_string(n) + ".png")).string();
      ASSERT_TRUE(WritePng(path, g.cview()).ok());
    }
    ++n;
  }
  const std::string out = dir.File("stereo.yaml");
  auto r = parvis::testing::RunParvis("calibrate " + dir.File("boards") +
                                      " --board 9x6 --square-m 0.04 -o " + out + " --json");
  ASSERT_EQ(r.rc, 0) << r.err << r.out;
  std::printf("parvis calibrate: %s\n", r.out.c_str());
  auto got = ReadStereoCalibration({out});
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  const double baseline = std::sqrt(c.T[0] * c.T[0] + c.T[1] * c.T[1] + c.T[2] * c.T[2]);
  const double got_baseline =
      std::sqrt(got->T[0] * got->T[0] + got->T[1] * got->T[1] + got->T[2] * got->T[2]);
  std::printf("fx1 %.2f (true %.2f), fx2 %.2f (true %.2f), baseline %.5f m (true %.5f m)\n",
              got->K1[0], c.K1[0], got->K2[0], c.K2[0], got_baseline, baseline);
  EXPECT_NEAR(got->K1[0], c.K1[0], 0.01 * c.K1[0]);
  EXPECT_NEAR(got->K2[0], c.K2[0], 0.01 * c.K2[0]);
  EXPECT_NEAR(got_baseline, baseline, 0.01 * baseline);
  EXPECT_EQ(got->image_width, w);
#ifdef PARVIS_HAVE_VIDEO
  // The same boards as a lossless stereo video (FFV1, 10 fps): captured every 0.1 s of stream
  // time, and on ten Enter presses read from stdin; both calibrate as the folder does.
  for (const char* side : {"left", "right"}) {
    const std::string enc =
        "gst-launch-1.0 -q multifilesrc location=" + dir.File("boards") + "/" + side +
        "/pair%d.png index=0 stop-index=9 caps=image/png,framerate=10/1 ! pngdec ! videoconvert "
        "! video/x-raw,format=GRAY8 ! avenc_ffv1 ! matroskamux ! filesink location=" +
        dir.File(std::string(side) + ".mkv");
    ASSERT_EQ(std::system(enc.c_str()), 0) << enc;
  }
  parvis::testing::WriteText(dir.File("enters.txt"), std::string(10, '\n'));
  const std::string inputs = " --input-left " + dir.File("left.mkv") + " --input-right " +
                             dir.File("right.mkv") + " --board 9x6 --square-m 0.04 --pairs 10";
  for (const std::string& how :
       std::vector<std::string>{" --capture-every-s 0.1", " < " + dir.File("enters.txt")}) {
    const std::string out_v = dir.File("video.yaml");
    auto rv = parvis::testing::RunParvis("calibrate" + inputs + " -o " + out_v + " --json" + how);
    ASSERT_EQ(rv.rc, 0) << how << ": " << rv.err << rv.out;
    std::printf("parvis calibrate from video (%s): %s\n", how.c_str(), rv.out.c_str());
    auto gv = ReadStereoCalibration({out_v});
    ASSERT_TRUE(gv.ok()) << gv.status().ToString();
    const double gb = std::sqrt(gv->T[0] * gv->T[0] + gv->T[1] * gv->T[1] + gv->T[2] * gv->T[2]);
    EXPECT_NEAR(gv->K1[0], c.K1[0], 0.01 * c.K1[0]) << how;
    EXPECT_NEAR(gv->K2[0], c.K2[0], 0.01 * c.K2[0]) << how;
    EXPECT_NEAR(gb, baseline, 0.01 * baseline) << how;
  }
  // A mono video cannot be calibrated; DIR and a video together are refused.
  auto mono = parvis::testing::RunParvis("calibrate --input " + dir.File("left.mkv") +
                                         " --board 9x6 --square-m 0.04 -o " + out);
  EXPECT_EQ(mono.rc, 2);
  EXPECT_NE(mono.err.find("needs a stereo input"), std::string::npos) << mono.err;
  auto both = parvis::testing::RunParvis("calibrate " + dir.File("boards") + inputs + " -o " + out);
  EXPECT_EQ(both.rc, 2);
  EXPECT_NE(both.err.find("give the pairs once"), std::string::npos) << both.err;
#endif
  // Too few pairs: exit 2.
  fs::create_directories(dir.path() / "two" / "left");
  fs::create_directories(dir.path() / "two" / "right");
  for (const char* side : {"left", "right"})
    for (const char* f : {"pair0.png", "pair1.png"})
      fs::copy_file(dir.path() / "boards" / side / f, dir.path() / "two" / side / f);
  r = parvis::testing::RunParvis("calibrate " + dir.File("two") + " --board 9x6 --square-m 0.04 -o " + out);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("need at least 3"), std::string::npos) << r.err;
}
#endif  // PARVIS_HAVE_CALIBRATE

}  // namespace
}  // namespace parvis
