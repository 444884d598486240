// End-to-end tests of `parvis detect` and `parvis eval detect`: JSON keys, the people of a
// committed crop of a TUD-Campus frame (tests/data/people), the overlay, --box window, eval on a
// two-image folder, and exit 2 with a clear message (and no output file) for an image smaller than
// the window, a malformed model, a model of the wrong length and bad flags.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "parvis/core/image.h"
#include "parvis/io/image_io.h"
#include "test_util.h"

namespace parvis {
namespace {

using parvis::testing::RunParvis;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

// Crops of TUD-Campus frames 8 and 36 with their annotation rows (tests/data/README.md).
const std::string kPeople = parvis::testing::FixtureDir() + "/people";

using parvis::testing::Contains;

TEST(CliDetect, FrameGivesPeopleWithTheJsonKeysAndOverlay) {
  const std::string frame = kPeople + "/tud_campus_000008_crop.jpg";
  TempDir dir;
  const auto r =
      RunParvis("detect " + frame + " --json --threads 2 -o " + dir.File("boxes.png"));
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"detections", "median_ms", "levels", "windows", "threads"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_GT(j["median_ms"].get<double>(), 0.0);  // a 240x352 pyramid is never free
  ASSERT_GE(j["detections"].size(), 1u);
  double last = INFINITY;
  for (const auto& d : j["detections"]) {
    for (const char* key : {"x", "y", "w", "h", "score"}) ASSERT_TRUE(d.contains(key)) << key;
    EXPECT_LE(d["score"].get<double>(), last);
    last = d["score"];
    EXPECT_GE(d["score"].get<double>(), 0.0);  // hit threshold 0
    EXPECT_NEAR(d["h"].get<double>() / d["w"].get<double>(), 2.0, 1e-9);
  }
  auto overlay = ReadRgb8(dir.File("boxes.png"));
  ASSERT_TRUE(overlay.ok());
  EXPECT_EQ(overlay->width(), 240);
  EXPECT_EQ(overlay->height(), 352);
  // --box window: the same detections, boxes 1 / 0.8 larger.
  const auto w = RunParvis("detect " + frame + " --json --box window --threads 1");
  ASSERT_EQ(w.rc, 0) << w.err;
  const auto jw = nlohmann::json::parse(w.out);
  ASSERT_EQ(jw["detections"].size(), j["detections"].size());
  EXPECT_NEAR(jw["detections"][0]["w"].get<double>() * 0.8, j["detections"][0]["w"].get<double>(),
              1e-9);
  EXPECT_EQ(jw["detections"][0]["score"], j["detections"][0]["score"]);  // 1 vs 2 threads
}

TEST(CliDetect, EvalOnTwoImages) {
  TempDir dir;
  for (const char* f : {"tud_campus_000008_crop.jpg", "tud_campus_000036_crop.jpg"}) {
    std::filesystem::copy_file(kPeople + "/" + f, dir.File(f));
  }
  // The annotation rows of those two crops.
  std::ifstream in(kPeople + "/annotations.csv");
  std::string text = "file,x,y,w,h\n", line;
  int rows = 0;
  while (std::getline(in, line)) {
    if (Contains(line, "_crop.jpg,")) text += line + "\n", ++rows;
  }
  ASSERT_EQ(rows, 4) << "tests/data/people/annotations.csv";
  WriteText(dir.File("annotations.csv"), text);
  const auto r = RunParvis("eval detect " + dir.path().string() + " --json --threads 2");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["images"], 2);
  EXPECT_EQ(j["gt_boxes"], rows);
  EXPECT_GT(j["true_positives"].get<int>(), 0);
  // With a true positive every rate is in (0, 1], and the timing is positive.
  for (const char* key : {"precision", "recall", "average_precision"}) {
    ASSERT_TRUE(j.contains(key)) << key;
    EXPECT_GT(j[key].get<double>(), 0.0) << key;
    EXPECT_LE(j[key].get<double>(), 1.0) << key;
  }
  EXPECT_GT(j["median_ms"].get<double>(), 0.0);
  EXPECT_LE(j["average_precision"].get<double>(), j["recall"].get<double>() + 1e-12);
  // An annotated file that is not there.
  WriteText(dir.File("annotations.csv"), text + "missing.jpg,1,2,3,4\n");
  const auto bad = RunParvis("eval detect " + dir.path().string());
  EXPECT_EQ(bad.rc, 2);
  EXPECT_TRUE(Contains(bad.err, "missing.jpg")) << bad.err;
}

TEST(CliDetect, BadInputsExitTwoWithoutOutput) {
  TempDir dir;
  Image<uint8_t> small = std::move(*Image<uint8_t>::Create(60, 100));
  ASSERT_TRUE(WritePng(dir.File("small.png"), small.cview()).ok());
  Image<uint8_t> ok = std::move(*Image<uint8_t>::Create(64, 128));
  ASSERT_TRUE(WritePng(dir.File("ok.png"), ok.cview()).ok());
  WriteText(dir.File("malformed.txt"), "# a model\n0.1\n0.2\nzebra\n");
  std::string short_model;
  for (int i = 0; i < 1000; ++i) short_model += "0.01\n";
  WriteText(dir.File("short.txt"), short_model);
  const std::string out = dir.File("out.png");
  struct Case {
    std::string args, message;
  } cases[] = {
      {"detect " + dir.File("small.png") + " -o " + out, "image 60x100"},
      {"detect " + dir.File("ok.png") + " --model " + dir.File("malformed.txt") + " -o " + out,
       "\"zebra\" is not a finite number"},
      {"detect " + dir.File("ok.png") + " --model " + dir.File("short.txt") + " -o " + out,
       "3781 numbers (3780 weights of a 64x128 window, then the bias), got 1000"},
      {"detect " + dir.File("ok.png") + " --model " + dir.File("none.txt"), "cannot open"},
      {"detect " + dir.File("ok.png") + " --scale-step 1", "--scale-step must be in (1, 4]"},
      {"detect " + dir.File("ok.png") + " --upscale 0.5", "--upscale must be in [1, 8]"},
      {"detect " + dir.File("ok.png") + " --box face", "--box must be person or window"},
      {"detect " + dir.File("ok.png") + " --schedule x", "--schedule must be bfdh or scale"},
      {"detect " + dir.File("ok.png") + " --repeat 0", "--repeat must be in [1, 1000000]"},
      {"detect " + dir.File("ok.png") + " --threads -1", "--threads must be >= 0"},
      {"detect " + dir.File("malformed.txt"), "malformed.txt"},
      {"eval detect " + dir.File("nodir"), "not a directory"},
      {"eval detect " + dir.path().string(), "annotations"},
  };
  for (const Case& c : cases) {
    const auto r = RunParvis(c.args);
    EXPECT_EQ(r.rc, 2) << c.args << "\n" << r.err;
    EXPECT_TRUE(Contains(r.err, c.message)) << c.args << "\n" << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << c.args;
  }
  // The small image is fine once upscaled past the window.
  const auto up = RunParvis("detect " + dir.File("small.png") + " --upscale 1.3 --json");
  EXPECT_EQ(up.rc, 0) << up.err;
}

}  // namespace
}  // namespace parvis
