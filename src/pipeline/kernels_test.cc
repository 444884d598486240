// The kernel adapters of the pipeline module: each gives what its kernel gives on the same input,
// grey and RGB frames alike, checks sizes, and writes its outputs only after a frame.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "parvis/core/convert.h"
#include "parvis/io/image_io.h"
#include "parvis/pipeline/harris_kernel.h"
#include "parvis/pipeline/hog_kernel.h"
#include "parvis/pipeline/stereo_kernels.h"
#include "test_util.h"

namespace parvis {
namespace {

Image<uint8_t> Texture(int w, int h, int shift) {
  Image<uint8_t> img = std::move(*Image<uint8_t>::Create(w, h));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) img(x, y) = static_cast<uint8_t>(((x + shift) * 37 + y * 91) % 251);
  }
  return img;
}

bool SameDisparity(ImageView<const float> a, ImageView<const float> b) {
  for (int y = 0; y < a.height(); ++y) {
    for (int x = 0; x < a.width(); ++x) {
      const float u = a(x, y), v = b(x, y);
      if (!(u == v || (std::isnan(u) && std::isnan(v)))) return false;
    }
  }
  return true;
}

TEST(StereoKernels, GreyAndRgbPairsGiveTheKernelsOwnResult) {
  auto ex = Executor::Create({.num_workers = 2});
  ASSERT_TRUE(ex.ok());
  const Image<uint8_t> l = Texture(48, 24, 0), r = Texture(48, 24, 3);
  Image<Rgb8> lr = std::move(*Image<Rgb8>::Create(48, 24));
  Image<Rgb8> rr = std::move(*Image<Rgb8>::Create(48, 24));
  ASSERT_TRUE(GreyToRgb(l.cview(), lr.view()).ok() && GreyToRgb(r.cview(), rr.view()).ok());

  SsdKernel ssd({.num_disparities = 8});
  ASSERT_TRUE(ssd.Prepare(48, 24).ok());
  ASSERT_TRUE(ssd.Run(FrameView::Stereo(l.cview(), r.cview()), **ex).ok());
  Image<float> direct = std::move(*Image<float>::Create(48, 24));
  SsdWorkspace ws;
  ASSERT_TRUE(StereoSsd(l.cview(), r.cview(), ssd.options(), **ex, direct.view(), ws).ok());
  EXPECT_TRUE(SameDisparity(ssd.disparity(), direct.cview()));
  ASSERT_TRUE(ssd.Run(FrameView::Stereo(lr.cview(), rr.cview()), **ex).ok());
  EXPECT_TRUE(SameDisparity(ssd.disparity(), direct.cview()));  // grey replicated to RGB

  CvfKernel cvf({.num_disparities = 8});
  ASSERT_TRUE(cvf.Prepare(48, 24).ok());
  ASSERT_TRUE(cvf.Run(FrameView::Stereo(lr.cview(), rr.cview()), **ex).ok());
  ASSERT_TRUE(StereoCvf(lr.cview(), rr.cview(), cvf.options(), **ex, direct.view()).ok());
  EXPECT_TRUE(SameDisparity(cvf.disparity(), direct.cview()));
  ASSERT_TRUE(cvf.Run(FrameView::Stereo(l.cview(), r.cview()), **ex).ok());
  EXPECT_TRUE(SameDisparity(cvf.disparity(), direct.cview()));
  EXPECT_EQ(cvf.MaxDisparityPx(), 7);
  EXPECT_TRUE(cvf.NearDisparityPx(95).has_value());
}

TEST(StereoKernels, RefuseMonoFramesWrongSizesAndBadOptions) {
  auto ex = Executor::Create({.num_workers = 1});
  ASSERT_TRUE(ex.ok());
  CvfKernel cvf({.num_disparities = 8});
  EXPECT_FALSE(cvf.WriteOutputs("/tmp").ok());
  EXPECT_FALSE(cvf.Prepare(8, 8).ok());  // D >= width
  ASSERT_TRUE(cvf.Prepare(48, 24).ok());
  const Image<uint8_t> l = Texture(48, 24, 0), small = Texture(40, 24, 0);
  Status mono = cvf.Run(FrameView::Mono(l.cview()), **ex);
  EXPECT_NE(mono.message().find("no right image"), std::string::npos) << mono.message();
  Status wrong = cvf.Run(FrameView::Stereo(small.cview(), small.cview()), **ex);
  EXPECT_NE(wrong.message().find("40x24"), std::string::npos) << wrong.message();
  EXPECT_FALSE(cvf.NearDisparityPx(50).has_value());  // no frame yet
}

TEST(HarrisKernel, GreyFramesAreUsedAsTheyAreAndGiveTheKernelsCorners) {
  auto ex = Executor::Create({.num_workers = 2});
  ASSERT_TRUE(ex.ok());
  const Image<uint8_t> g = Texture(64, 48, 0);
  HarrisKernel k;
  ASSERT_TRUE(k.Prepare(64, 48).ok());
  ASSERT_TRUE(k.Run(FrameView::Mono(g.cview()), **ex).ok());
  std::vector<HarrisCorner> direct;
  HarrisWorkspace ws;
  ASSERT_TRUE(HarrisCorners(g.cview(), k.options(), **ex, direct, ws).ok());
  ASSERT_EQ(k.corners().size(), direct.size());
  for (size_t i = 0; i < direct.size(); ++i) EXPECT_EQ(k.corners()[i].x, direct[i].x);
  parvis::testing::TempDir dir;
  auto files = k.WriteOutputs(dir.path().string());
  ASSERT_TRUE(files.ok()) << files.status().message();
  EXPECT_EQ(files->size(), 2u);
}

TEST(HogKernel, ChecksSizesAndWritesPeople) {
  HogKernel k;
  Status st = k.Prepare(60, 100);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("64x128"), std::string::npos) << st.message();
  // A committed crop of TUD-Campus frame 8 holding one person (tests/data/README.md).
  const std::string frame_path =
      parvis::testing::FixtureDir() + "/people/tud_campus_000008_crop.jpg";
  auto img = ReadRgb8(frame_path);
  ASSERT_TRUE(img.ok()) << img.status().message();
  ASSERT_TRUE(k.Prepare(img->width(), img->height()).ok());
  EXPECT_FALSE(k.WriteOutputs("/tmp").ok());  // nothing processed yet
  auto ex = Executor::Create({.num_workers = 2});
  ASSERT_TRUE(ex.ok());
  const Image<Rgb8> wrong = std::move(*Image<Rgb8>::Create(64, 128));
  EXPECT_FALSE(k.Run(FrameView::Mono(wrong.cview()), **ex).ok());
  ASSERT_TRUE(k.Run(FrameView::Mono(img->cview()), **ex).ok());
  EXPECT_FALSE(k.detections().empty());
  parvis::testing::TempDir dir;
  auto files = k.WriteOutputs(dir.path().string());
  ASSERT_TRUE(files.ok()) << files.status().message();
  ASSERT_EQ(files->size(), 2u);
  std::ifstream csv((*files)[1]);
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "x,y,w,h,score");
  EXPECT_TRUE(ReadRgb8((*files)[0]).ok());
}

}  // namespace
}  // namespace parvis
