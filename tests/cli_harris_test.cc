// End-to-end tests of `parvis harris` and `parvis eval harris`: the JSON keys and order, the
// corners of a synthetic square, the overlay, repeatability of a shifted texture under its
// translation homography, and exit 2 with a clear message for empty, 1x1 and non-image files,
// bad windows, radii and other flags. Images are small; each run takes milliseconds.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "parvis/core/image.h"
#include "parvis/io/image_io.h"
#include "test_util.h"

namespace parvis {
namespace {

using parvis::testing::RunParvis;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

using parvis::testing::Contains;

// A 60x40 dark image with a bright 30x20 square at (15, 10).
std::string WriteSquare(const TempDir& dir) {
  Image<uint8_t> img = std::move(*Image<uint8_t>::Create(60, 40));
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 60; ++x) img(x, y) = (x >= 15 && x < 45 && y >= 10 && y < 30) ? 220 : 20;
  const std::string path = dir.File("square.png");
  EXPECT_TRUE(WritePng(path, img.cview()).ok());
  return path;
}

TEST(CliHarris, SquareGivesFourCornersSortedWithTheJsonKeys) {
  TempDir dir;
  const std::string path = WriteSquare(dir);
  const auto r = RunParvis("harris " + path + " --json --repeat 3 --threads 2 -o " +
                           dir.File("overlay.png"));
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"corners", "median_ms", "width", "height", "window", "threshold"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["width"], 60);
  EXPECT_EQ(j["height"], 40);
  EXPECT_GT(j["median_ms"].get<double>(), 0.0);
  ASSERT_EQ(j["corners"].size(), 4u) << r.out;
  double last = INFINITY;
  for (const auto& c : j["corners"]) {
    const double x = c["x"], y = c["y"], resp = c["response"];
    EXPECT_LE(resp, last);
    last = resp;
    EXPECT_LE(std::min(std::abs(x - 14.5), std::abs(x - 44.5)), 1.5) << x;
    EXPECT_LE(std::min(std::abs(y - 9.5), std::abs(y - 29.5)), 1.5) << y;
  }
  auto overlay = ReadRgb8(dir.File("overlay.png"));
  ASSERT_TRUE(overlay.ok());
  EXPECT_EQ(overlay->width(), 60);
  // --max-corners and the plain summary.
  const auto two = RunParvis("harris " + path + " --window 5 --max-corners 2 --json");
  ASSERT_EQ(two.rc, 0) << two.err;
  EXPECT_EQ(nlohmann::json::parse(two.out)["corners"].size(), 2u);
  const auto text = RunParvis("harris " + path);
  ASSERT_EQ(text.rc, 0);
  EXPECT_TRUE(Contains(text.out, "4 corners")) << text.out;
}

TEST(CliHarris, BadInputsExitTwoWithAMessage) {
  TempDir dir;
  const std::string good = WriteSquare(dir);
  WriteText(dir.File("empty.png"), "");
  WriteText(dir.File("text.png"), "this is not an image\n");
  Image<uint8_t> one = std::move(*Image<uint8_t>::Create(1, 1));
  ASSERT_TRUE(WritePng(dir.File("one.png"), one.cview()).ok());
  struct Case {
    std::string args, needle;
  };
  const Case cases[] = {
      {"harris " + dir.File("empty.png"), "empty.png"},
      {"harris " + dir.File("text.png"), "text.png"},
      {"harris " + dir.File("missing.png"), "missing.png"},
      {"harris " + dir.File("one.png"), "image must be at least window x window (3x3), got 1x1"},
      {"harris " + good + " --window 4", "--window must be 3 or 5, got 4"},
      {"harris " + good + " --window 7", "--window must be 3 or 5, got 7"},
      {"harris " + good + " --nms-radius 0", "--nms-radius must be in [1, 32], got 0"},
      {"harris " + good + " --nms-radius 40", "--nms-radius must be in [1, 32], got 40"},
      {"harris " + good + " --k 0.3", "--k must be in [0, 0.25)"},
      {"harris " + good + " --threshold -1", "--threshold must be finite and >= 0"},
      {"harris " + good + " --rel-threshold 2", "--rel-threshold must be in [0, 1]"},
      {"harris " + good + " --max-corners -5", "--max-corners must be >= 0, got -5"},
      {"harris " + good + " --repeat 0", "--repeat must be in [1, 1000000], got 0"},
      {"harris " + good + " --window x", "--window"},
      {"eval harris " + dir.File("nodir"), "not a directory"},
      {"eval harris " + dir.path().string(), "no img1.png"},
      {"eval harris " + dir.path().string() + " --window 4", "--window must be 3 or 5, got 4"},
  };
  for (const Case& c : cases) {
    const auto r = RunParvis(c.args);
    EXPECT_EQ(r.rc, 2) << c.args << "\n" << r.err;
    EXPECT_TRUE(Contains(r.err, c.needle)) << c.args << "\n" << r.err;
  }
}

TEST(CliHarris, EvalRepeatabilityOfAShiftedTexture) {
  TempDir dir;
  const int w = 120, h = 90, dx = 7, dy = 4;
  // Smooth random texture (box-blurred noise), img2(x, y) = img1(x - dx, y - dy).
  std::mt19937 rng(5);
  std::vector<int> noise((w + 20) * (h + 20));
  for (int& v : noise) v = static_cast<int>(rng() % 256);
  auto tex = [&](int x, int y) {
    int s = 0;
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) s += noise[(y + j + 8) * (w + 20) + x + i + 8];
    return static_cast<uint8_t>(s / 9);
  };
  Image<uint8_t> a = std::move(*Image<uint8_t>::Create(w, h));
  Image<uint8_t> b = std::move(*Image<uint8_t>::Create(w, h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) a(x, y) = tex(x, y), b(x, y) = tex(x - dx, y - dy);
  ASSERT_TRUE(WritePng(dir.File("img1.png"), a.cview()).ok());
  ASSERT_TRUE(WritePng(dir.File("img2.png"), b.cview()).ok());
  WriteText(dir.File("H1to2p"), "1 0 " + std::to_string(dx) + "\n0 1 " + std::to_string(dy) +
                                    "\n0 0 1\n");
  const auto r = RunParvis("eval harris " + dir.path().string() + " --max-corners 100 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["pairs"].size(), 1u);
  EXPECT_EQ(j["pairs"][0]["pair"], "1->2");
  // Away from the borders the shifted image has the same corners: nearly all repeat.
  EXPECT_GT(j["pairs"][0]["repeatability"].get<double>(), 0.85) << r.out;
  EXPECT_EQ(j["mean"], j["pairs"][0]["repeatability"]);
  EXPECT_TRUE(j["kernel_targets"]["harris"].is_string());
  // A wrong homography (shift the other way) repeats far fewer.
  WriteText(dir.File("H1to2p"), "1 0 -7\n0 1 -4\n0 0 1\n");
  const auto bad = RunParvis("eval harris " + dir.path().string() + " --max-corners 100 --json");
  ASSERT_EQ(bad.rc, 0) << bad.err;
  EXPECT_LT(nlohmann::json::parse(bad.out)["mean"].get<double>(), 0.3);
  // A broken H file: exit 2 naming it.
  WriteText(dir.File("H1to2p"), "1 0 0\n");
  const auto broken = RunParvis("eval harris " + dir.path().string());
  EXPECT_EQ(broken.rc, 2);
  EXPECT_TRUE(Contains(broken.err, "H1to2p")) << broken.err;
}

}  // namespace
}  // namespace parvis
