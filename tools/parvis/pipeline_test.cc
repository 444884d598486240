#include "parvis/pipeline/stereo_kernels.h"
#include "pipeline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "parvis/core/convert.h"
#include "parvis/stereo/ssd.h"
#include "test_util.h"

namespace parvis::cli {
namespace {

// A small textured pair: the right image is the left shifted by 2 pixels.
Frame TinyStereoFrame(int w, int h) {
  Frame f;
  f.name = "tiny";
  f.left = std::move(*Image<Rgb8>::Create(w, h));
  f.right = std::move(*Image<Rgb8>::Create(w, h));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const uint8_t v = static_cast<uint8_t>((x * 37 + y * 11 + (x * y) % 7 * 19) & 255);
      f.left(x, y) = {v, static_cast<uint8_t>(255 - v), static_cast<uint8_t>(v / 2)};
    }
    for (int x = 0; x < w; ++x) f.right(x, y) = f.left(std::min(x + 2, w - 1), y);
  }
  return f;
}

TEST(Pipelines, RegistryKnowsStereoCvfAndRefusesUnknownNames) {
  ASSERT_FALSE(Pipelines().empty());
  auto p = FindPipeline("stereo-cvf");
  ASSERT_TRUE(p.ok());
  EXPECT_EQ((*p)->input, PipelineInput::kStereo);
  auto bad = FindPipeline("nope");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("stereo-cvf"), std::string::npos);  // lists known
}

TEST(StereoCvfPipeline, BadParametersAndFrames) {
  const PipelineInfo* info = *FindPipeline("stereo-cvf");
  EXPECT_FALSE(info->make({.max_disp = 0}).ok());
  EXPECT_FALSE(info->make({.max_disp = 1025}).ok());
  auto p = info->make({.max_disp = 8});
  ASSERT_TRUE(p.ok());
  Status st = (*p)->Prepare(8, 8);  // D must be < width
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("--max-disp"), std::string::npos);
  ASSERT_TRUE((*p)->Prepare(24, 16).ok());
  EXPECT_FALSE((*p)->WriteOutputs("/tmp").ok());  // nothing processed yet
  EXPECT_EQ((*p)->NearDisparityPx(95), std::nullopt);
  auto ex = Executor::Create({.num_workers = 2});
  ASSERT_TRUE(ex.ok());
  Frame mono = TinyStereoFrame(24, 16);
  mono.right = Image<Rgb8>();
  EXPECT_FALSE((*p)->Run(mono.view(), **ex).ok());
  Frame wrong = TinyStereoFrame(20, 16);
  EXPECT_FALSE((*p)->Run(wrong.view(), **ex).ok());
}

TEST(StereoCvfPipeline, ProcessesAndWritesOutputs) {
  auto p = (*FindPipeline("stereo-cvf"))->make({.max_disp = 8});
  ASSERT_TRUE(p.ok());
  ASSERT_TRUE((*p)->Prepare(24, 16).ok());
  auto ex = Executor::Create({.num_workers = 2});
  ASSERT_TRUE(ex.ok());
  const Frame f = TinyStereoFrame(24, 16);
  ASSERT_TRUE((*p)->Run(f.view(), **ex).ok());
  auto near = (*p)->NearDisparityPx(95);
  ASSERT_TRUE(near.has_value());
  EXPECT_GT(*near, 0);  // every pixel's true disparity is 2 (>= 0 could not fail)
  EXPECT_LE(*near, (*p)->MaxDisparityPx());
  EXPECT_EQ((*p)->MaxDisparityPx(), 7);
  parvis::testing::TempDir dir;
  auto files = (*p)->WriteOutputs(dir.path().string());
  ASSERT_TRUE(files.ok()) << files.status().message();
  ASSERT_EQ(files->size(), 2u);
  for (const std::string& file : *files) EXPECT_TRUE(std::filesystem::exists(file)) << file;
  EXPECT_FALSE((*p)->WriteOutputs("/nonexistent/parvis").ok());
}

TEST(StereoSsdPipeline, MatchesTheKernelAndRefusesBadInput) {
  const PipelineInfo* info = *FindPipeline("stereo-ssd");
  EXPECT_EQ(info->input, PipelineInput::kStereo);
  EXPECT_FALSE(info->make({.max_disp = 0}).ok());
  auto p = info->make({.max_disp = 8});
  ASSERT_TRUE(p.ok());
  EXPECT_FALSE((*p)->Prepare(8, 8).ok());  // D must be < width
  EXPECT_FALSE((*p)->Prepare(24, 6).ok());  // window 9 taller than the image
  ASSERT_TRUE((*p)->Prepare(24, 16).ok());
  EXPECT_FALSE((*p)->WriteOutputs("/tmp").ok());
  auto ex = Executor::Create({.num_workers = 2});
  ASSERT_TRUE(ex.ok());
  Frame mono = TinyStereoFrame(24, 16);
  mono.right = Image<Rgb8>();
  EXPECT_FALSE((*p)->Run(mono.view(), **ex).ok());
  EXPECT_FALSE((*p)->Run(TinyStereoFrame(20, 16).view(), **ex).ok());
  const Frame f = TinyStereoFrame(24, 16);
  ASSERT_TRUE((*p)->Run(f.view(), **ex).ok());
  EXPECT_EQ((*p)->MaxDisparityPx(), 7);
  // The same frame through the kernel directly, grey as the pipeline makes it.
  auto gl = Image<uint8_t>::Create(24, 16), gr = Image<uint8_t>::Create(24, 16);
  auto d = Image<float>::Create(24, 16);
  ASSERT_TRUE(gl.ok() && gr.ok() && d.ok());
  ASSERT_TRUE(RgbToGrey(f.left.cview(), gl->view()).ok());
  ASSERT_TRUE(RgbToGrey(f.right.cview(), gr->view()).ok());
  ASSERT_TRUE(StereoSsd(gl->cview(), gr->cview(), {.num_disparities = 8}, **ex, d->view()).ok());
  auto p95 = DisparityPercentile(d->cview(), 95);
  ASSERT_TRUE(p95.ok());
  EXPECT_EQ((*p)->NearDisparityPx(95), *p95);
  parvis::testing::TempDir dir;
  auto files = (*p)->WriteOutputs(dir.path().string());
  ASSERT_TRUE(files.ok()) << files.status().message();
  for (const std::string& file : *files) EXPECT_TRUE(std::filesystem::exists(file)) << file;
}

TEST(DisparityPercentile, NearestRankOverFiniteValues) {
  auto img = Image<float>::Create(5, 2);
  ASSERT_TRUE(img.ok());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float v[10] = {1, 2, 3, 4, 5, 6, 7, 8, nan, std::numeric_limits<float>::infinity()};
  for (int i = 0; i < 10; ++i) (*img)(i % 5, i / 5) = v[i];
  EXPECT_EQ(**DisparityPercentile(img->cview(), 0), 1);     // rank clamped to 1
  EXPECT_EQ(**DisparityPercentile(img->cview(), 50), 4);    // ceil(0.5 * 8) = 4th
  EXPECT_EQ(**DisparityPercentile(img->cview(), 95), 8);
  EXPECT_EQ(**DisparityPercentile(img->cview(), 100), 8);
  EXPECT_FALSE(DisparityPercentile(img->cview(), -1).ok());
  EXPECT_FALSE(DisparityPercentile(img->cview(), 100.5).ok());
  EXPECT_FALSE(DisparityPercentile(img->cview(), std::nan("")).ok());
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 5; ++x) (*img)(x, y) = nan;
  auto none = DisparityPercentile(img->cview(), 50);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
}

}  // namespace
}  // namespace parvis::cli
