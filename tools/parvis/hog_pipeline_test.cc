// The `hog` pipeline of `parvis run`: size checks, frames of the wrong size, nothing to write
// before a frame, and the two output files after one.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "parvis/core/image_io.h"
#include "pipeline.h"
#include "test_util.h"

namespace parvis::cli {
namespace {

TEST(HogPipeline, ChecksSizesAndWritesPeople) {
  auto info = FindPipeline("hog");
  ASSERT_TRUE(info.ok());
  EXPECT_EQ((*info)->input, PipelineInput::kMono);
  auto p = (*info)->make({});
  ASSERT_TRUE(p.ok());
  Status st = (*p)->Prepare(60, 100);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("64x128"), std::string::npos) << st.message();
  const std::string frame_path =
      std::string(PARVIS_SHARED_DATA_DIR) + "/people/tud_campus_000008.jpg";
  auto img = ReadRgb8(frame_path);
  if (!img.ok()) GTEST_SKIP() << img.status().message();
  ASSERT_TRUE((*p)->Prepare(img->width(), img->height()).ok());
  EXPECT_FALSE((*p)->WriteOutputs("/tmp").ok());  // nothing processed yet
  auto ex = Executor::Create({.num_workers = 2});
  ASSERT_TRUE(ex.ok());
  Frame wrong;
  wrong.name = "wrong";
  wrong.left = std::move(*Image<Rgb8>::Create(64, 128));
  EXPECT_FALSE((*p)->Process(wrong, **ex).ok());
  Frame f;
  f.name = frame_path;
  f.left = std::move(*img);
  ASSERT_TRUE((*p)->Process(f, **ex).ok());
  parvis::testing::TempDir dir;
  auto files = (*p)->WriteOutputs(dir.path().string());
  ASSERT_TRUE(files.ok()) << files.status().message();
  ASSERT_EQ(files->size(), 2u);
  std::ifstream csv((*files)[1]);
  std::string header, first;
  std::getline(csv, header);
  EXPECT_EQ(header, "x,y,w,h,score");
  EXPECT_TRUE(static_cast<bool>(std::getline(csv, first)));  // at least one person
  EXPECT_TRUE(ReadRgb8((*files)[0]).ok());
}

}  // namespace
}  // namespace parvis::cli
