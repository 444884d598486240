#include "run/frame_source.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>

#include "parvis/io/image_io.h"
#include "test_util.h"

namespace parvis::cli {
namespace {

namespace fs = std::filesystem;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

// prefix + i + ".png", built with append: GCC 12 warns falsely (-Wrestrict) on
// literal + std::to_string(...) + literal.
std::string Numbered(const char* prefix, int i) {
  return std::string(prefix).append(std::to_string(i)).append(".png");
}

// A w x h RGB PNG whose pixels encode `tag`, so a test can tell frames apart.
void WriteFrame(const std::string& path, int w, int h, uint8_t tag) {
  auto img = Image<Rgb8>::Create(w, h);
  ASSERT_TRUE(img.ok());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) (*img)(x, y) = {tag, static_cast<uint8_t>(x), 0};
  ASSERT_TRUE(WritePng(path, img->cview()).ok());
}

TEST(DiscoverInput, BadPaths) {
  TempDir dir;
  auto missing = DiscoverInput(dir.File("nope"));
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("nope"), std::string::npos);
  WriteText(dir.File("file.txt"), "x");
  EXPECT_EQ(DiscoverInput(dir.File("file.txt")).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(DiscoverInput("").status().code(), StatusCode::kInvalidArgument);
  auto empty = DiscoverInput(dir.path().string());  // only a .txt file: no frames
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().code(), StatusCode::kInvalidArgument);
}

TEST(DiscoverInput, SceneNeedsBothImagesAndAValidMeta) {
  TempDir dir;
  WriteFrame(dir.File("left.png"), 4, 3, 1);
  auto half = DiscoverInput(dir.path().string());
  ASSERT_FALSE(half.ok());
  EXPECT_NE(half.status().message().find("left.png"), std::string::npos);
  WriteFrame(dir.File("right.png"), 4, 3, 2);
  WriteText(dir.File("meta.json"), "{\"max_disp\": 12}");
  auto scene = DiscoverInput(dir.path().string());
  ASSERT_TRUE(scene.ok()) << scene.status().message();
  EXPECT_EQ(scene->kind, InputKind::kScene);
  EXPECT_EQ(scene->meta_max_disp, 12);
  // meta.json goes through the stereo evaluation's strict schema (ParseStereoSceneMeta).
  WriteText(dir.File("meta.json"), "{\"max_disp\": \"many\"}");
  EXPECT_EQ(DiscoverInput(dir.path().string()).status().code(), StatusCode::kInvalidArgument);
  WriteText(dir.File("meta.json"), "not json");
  EXPECT_EQ(DiscoverInput(dir.path().string()).status().code(), StatusCode::kDataLoss);
}

// Issue 14: the run's own meta.json reader wrapped 4294967312 to 16 (get<int>), ignored
// unknown keys, kept the last of two equal keys and blocked on a FIFO.
TEST(DiscoverInput, MetaIsReadWithTheStereoSchema) {
  TempDir dir;
  WriteFrame(dir.File("left.png"), 4, 3, 1);
  WriteFrame(dir.File("right.png"), 4, 3, 2);
  auto expect = [&](const std::string& json, StatusCode code, const std::string& needle) {
    WriteText(dir.File("meta.json"), json);
    auto in = DiscoverInput(dir.path().string());
    ASSERT_FALSE(in.ok()) << json << " gave max_disp " << in->meta_max_disp.value_or(-1);
    EXPECT_EQ(in.status().code(), code) << in.status().ToString();
    EXPECT_NE(in.status().message().find(needle), std::string::npos) << in.status().message();
    EXPECT_NE(in.status().message().find("meta.json"), std::string::npos);
  };
  expect("{\"max_disp\": 4294967312}", StatusCode::kInvalidArgument, "4294967312");
  expect("{\"max_disp\": 12, \"max_disp\": 16}", StatusCode::kDataLoss, "twice");
  expect("{\"max_disp\": 12, \"maxdisp\": 16}", StatusCode::kInvalidArgument, "maxdisp");
  fs::remove(dir.File("meta.json"));
  ASSERT_EQ(::mkfifo(dir.File("meta.json").c_str(), 0600), 0);
  auto fifo = DiscoverInput(dir.path().string());
  EXPECT_EQ(fifo.status().code(), StatusCode::kInvalidArgument) << fifo.status().ToString();
  fs::remove(dir.File("meta.json"));
  auto none = DiscoverInput(dir.path().string());  // no meta.json: no max_disp, no error
  ASSERT_TRUE(none.ok()) << none.status().ToString();
  EXPECT_FALSE(none->meta_max_disp.has_value());
}

TEST(DiscoverInput, StereoAndMonoSequences) {
  TempDir dir;
  fs::create_directories(dir.path() / "left");
  fs::create_directories(dir.path() / "right");
  for (int i = 0; i < 3; ++i) {
    WriteFrame(dir.File(Numbered("left/f", i)), 4, 3, i);
    if (i < 2) WriteFrame(dir.File(Numbered("right/f", i)), 4, 3, i);
  }
  auto uneven = DiscoverInput(dir.path().string());
  ASSERT_FALSE(uneven.ok());
  EXPECT_NE(uneven.status().message().find("3 frames"), std::string::npos);
  WriteFrame(dir.File("right/f2.png"), 4, 3, 2);
  auto stereo = DiscoverInput(dir.path().string());
  ASSERT_TRUE(stereo.ok());
  EXPECT_EQ(stereo->kind, InputKind::kStereoSequence);
  EXPECT_EQ(stereo->size(), 3u);

  TempDir mono;
  WriteFrame(mono.File("b.png"), 4, 3, 2);
  WriteFrame(mono.File("a.PNG"), 4, 3, 1);
  WriteText(mono.File("notes.txt"), "ignored");
  auto m = DiscoverInput(mono.path().string());
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->kind, InputKind::kMonoSequence);
  ASSERT_EQ(m->size(), 2u);
  EXPECT_TRUE(parvis::testing::EndsWith(m->left[0], "a.PNG"));  // sorted by name
  EXPECT_FALSE(m->stereo());
}

TEST(FrameReader, DeliversInOrderThenEnds) {
  TempDir dir;
  for (int i = 0; i < 4; ++i) WriteFrame(dir.File(Numbered("f", i)), 4, 3, i);
  auto in = DiscoverInput(dir.path().string());
  ASSERT_TRUE(in.ok());
  FrameReader reader(*in, {.loop = true, .max_frames = 6, .queue_frames = 2});
  for (int i = 0; i < 6; ++i) {
    auto f = reader.Next();
    ASSERT_TRUE(f.ok());
    ASSERT_TRUE(*f);
    EXPECT_EQ((*f)->index, i);
    EXPECT_EQ((*f)->left(0, 0).r, i % 4);  // the loop starts again at the first file
    EXPECT_FALSE((*f)->stereo());
  }
  auto end = reader.Next();
  ASSERT_TRUE(end.ok());
  EXPECT_FALSE(*end);
}

TEST(FrameReader, SceneRepeatsWithLoopAndOnceWithout) {
  TempDir dir;
  WriteFrame(dir.File("left.png"), 5, 3, 7);
  WriteFrame(dir.File("right.png"), 5, 3, 8);
  auto in = DiscoverInput(dir.path().string());
  ASSERT_TRUE(in.ok());
  {
    FrameReader once(*in, {});
    ASSERT_TRUE(*once.Next());
    EXPECT_FALSE(*once.Next());
  }
  FrameReader loop(*in, {.loop = true, .max_frames = 3});
  for (int i = 0; i < 3; ++i) {
    auto f = loop.Next();
    ASSERT_TRUE(f.ok() && *f);
    EXPECT_EQ((*f)->right(0, 0).r, 8);
  }
  EXPECT_FALSE(*loop.Next());
}

TEST(FrameReader, CorruptFrameEndsTheStreamAfterTheFramesBeforeIt) {
  TempDir dir;
  WriteFrame(dir.File("f0.png"), 4, 3, 0);
  WriteFrame(dir.File("f1.png"), 4, 3, 1);
  WriteText(dir.File("f2.png"), "\x89PNG\r\n\x1a\n truncated");
  WriteFrame(dir.File("f3.png"), 4, 3, 3);
  auto in = DiscoverInput(dir.path().string());
  ASSERT_TRUE(in.ok());
  FrameReader reader(*in, {});
  ASSERT_TRUE(*reader.Next());
  ASSERT_TRUE(*reader.Next());
  auto bad = reader.Next();
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("f2.png"), std::string::npos) << bad.status().message();
  auto after = reader.Next();
  ASSERT_TRUE(after.ok());
  EXPECT_FALSE(*after);
}

TEST(FrameReader, MismatchedPairAndChangingSizeAreRefused) {
  TempDir dir;
  fs::create_directories(dir.path() / "left");
  fs::create_directories(dir.path() / "right");
  WriteFrame(dir.File("left/0.png"), 4, 3, 0);
  WriteFrame(dir.File("right/0.png"), 4, 3, 0);
  WriteFrame(dir.File("left/1.png"), 6, 3, 0);
  WriteFrame(dir.File("right/1.png"), 6, 3, 0);
  WriteFrame(dir.File("left/2.png"), 4, 3, 0);
  WriteFrame(dir.File("right/2.png"), 5, 3, 0);
  auto in = DiscoverInput(dir.path().string());
  ASSERT_TRUE(in.ok());
  FrameReader reader(*in, {});
  ASSERT_TRUE(*reader.Next());
  auto resized = reader.Next();
  ASSERT_FALSE(resized.ok());
  EXPECT_NE(resized.status().message().find("the stream started with 4x3"), std::string::npos);

  in->left.erase(in->left.begin(), in->left.begin() + 2);
  in->right.erase(in->right.begin(), in->right.begin() + 2);
  FrameReader pair(*in, {});
  auto mismatch = pair.Next();
  ASSERT_FALSE(mismatch.ok());
  EXPECT_EQ(mismatch.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(mismatch.status().message().find("5x3"), std::string::npos);
}

TEST(FrameReader, StopEndsAnEndlessLoop) {
  TempDir dir;
  WriteFrame(dir.File("left.png"), 4, 3, 1);
  WriteFrame(dir.File("right.png"), 4, 3, 1);
  auto in = DiscoverInput(dir.path().string());
  ASSERT_TRUE(in.ok());
  FrameReader reader(*in, {.loop = true});
  ASSERT_TRUE(*reader.Next());
  reader.Stop();
  // Frames already queued may still come; the stream then ends instead of running forever.
  int more = 0;
  while (true) {
    auto f = reader.Next();
    ASSERT_TRUE(f.ok());
    if (!*f) break;
    ASSERT_LT(++more, 10);
  }
}

}  // namespace
}  // namespace parvis::cli
