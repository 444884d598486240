// End-to-end tests of the SSD methods of the CLI (`parvis stereo --method ssd|ssd-mw5|ssd-lr`,
// `--window`, `--fill/--no-fill`, and `parvis eval stereo --method ...`): the JSON keys, the
// output against the known disparity of a shifted texture, NaN holes without fill, exit 2 with
// the argument named for bad windows and disparity counts, and the accuracy order on the
// bundled Tsukuba scene. Images are small; the runs take milliseconds.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "parvis/core/image.h"
#include "parvis/io/image_io.h"
#include "test_util.h"

namespace parvis {
namespace {

using parvis::testing::CliResult;
using parvis::testing::RunParvis;
using parvis::testing::TempDir;

using parvis::testing::Contains;

// left.png, right.png in dir: random texture, right(x) = left(x + shift). Returns "LEFT RIGHT".
std::string WritePair(const TempDir& dir, int w, int h, int shift) {
  Image<Rgb8> left = std::move(*Image<Rgb8>::Create(w, h));
  Image<Rgb8> right = std::move(*Image<Rgb8>::Create(w, h));
  std::mt19937 rng(17);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const auto v = static_cast<uint8_t>(rng());
      left(x, y) = {v, v, v};
      const auto u = static_cast<uint8_t>(rng());
      right(x, y) = {u, u, u};
    }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x + shift < w; ++x) right(x, y) = left(x + shift, y);
  EXPECT_TRUE(WritePng(dir.File("left.png"), left.cview()).ok());
  EXPECT_TRUE(WritePng(dir.File("right.png"), right.cview()).ok());
  return dir.File("left.png") + " " + dir.File("right.png");
}

const std::string kTsukuba = std::string(PARVIS_SOURCE_DIR) + "/data/middlebury";

TEST(CliSsd, EveryMethodFindsTheShiftAndPrintsTheCvfJsonKeys) {
  TempDir dir;
  const std::string pair = WritePair(dir, 64, 40, 5);
  for (const std::string method : {"ssd", "ssd-mw5", "ssd-lr"}) {
    SCOPED_TRACE(method);
    const std::string pfm = dir.File(method + ".pfm");
    const CliResult r = RunParvis("stereo " + pair + " --method " + method +
                                  " --max-disp 12 --window 5 --threads 2 --json --out-pfm " + pfm);
    ASSERT_EQ(r.rc, 0) << r.err;
    const auto j = nlohmann::ordered_json::parse(r.out);
    std::vector<std::string> keys;
    for (const auto& [key, value] : j.items()) keys.push_back(key);
    const std::vector<std::string> expected = {
        "width",  "height",    "max_disp", "method", "threads", "simd_target", "kernel_targets",
        "repeat", "median_ms", "fps",      "mpds",   "outputs"};
    EXPECT_EQ(keys, expected);
    // Every kernel is compiled for every target, so the SSD kernel runs the best one.
    EXPECT_EQ(j["kernel_targets"], nlohmann::ordered_json({{"ssd", j["simd_target"]}}));
    EXPECT_EQ(j["method"], method);
    EXPECT_EQ(j["max_disp"], 12);
    auto d = ReadPfm(pfm);
    ASSERT_TRUE(d.ok()) << d.status().ToString();
    // Away from the borders every window matches exactly at d = 5.
    int64_t wrong = 0;
    for (int y = 0; y < 40; ++y)
      for (int x = 12; x < 64 - 12; ++x) wrong += (*d)(x, y) != 5.0f;
    EXPECT_EQ(wrong, 0);
  }
}

TEST(CliSsd, NoFillLeavesNanWhereFillGivesValues) {
  TempDir dir;
  const std::string pair = WritePair(dir, 64, 24, 6);
  const CliResult filled = RunParvis("stereo " + pair + " --method ssd-lr --max-disp 12 --out-pfm " +
                                     dir.File("fill.pfm"));
  const CliResult holes = RunParvis("stereo " + pair +
                                    " --method ssd-lr --max-disp 12 --no-fill --out-pfm " +
                                    dir.File("holes.pfm"));
  ASSERT_EQ(filled.rc, 0) << filled.err;
  ASSERT_EQ(holes.rc, 0) << holes.err;
  auto f = ReadPfm(dir.File("fill.pfm"));
  auto h = ReadPfm(dir.File("holes.pfm"));
  ASSERT_TRUE(f.ok() && h.ok());
  int64_t nans = 0;
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 64; ++x) {
      EXPECT_TRUE(std::isfinite((*f)(x, y)));
      if (std::isnan((*h)(x, y))) {
        ++nans;
      } else {
        EXPECT_EQ((*h)(x, y), (*f)(x, y));
      }
    }
  // The left border band (x < 6) sees nothing of the right image: it fails the check.
  EXPECT_GT(nans, 0);
}

TEST(CliSsd, BadWindowsAndDisparityCountsExitTwoNamingTheArgument) {
  TempDir dir;
  const std::string pair = WritePair(dir, 40, 20, 2);
  const struct {
    std::string args, message;
  } cases[] = {
      {"--method ssd --max-disp 8 --window 8", "--window must be odd and in [3, 31], got 8"},
      {"--method ssd --max-disp 8 --window 1", "--window must be odd and in [3, 31], got 1"},
      {"--method ssd --max-disp 8 --window 0", "--window must be odd and in [3, 31], got 0"},
      {"--method ssd-mw5 --max-disp 8 --window 33", "--window must be odd and in [3, 31], got 33"},
      {"--method ssd-lr --max-disp 8 --window 21",
       "--window must not exceed the image size 40x20, got 21"},
      {"--method ssd --max-disp 0", "--max-disp must satisfy"},
      {"--method ssd --max-disp 40", "--max-disp must satisfy 1 <= N < image width (40)"},
      {"--method ssd --max-disp 1025", "--max-disp must satisfy"},
      {"--method cvf --max-disp 8 --window 5", "--window: method \"cvf\" has no matching window"},
      {"--method ssd --max-disp 8 --no-fill", "--fill/--no-fill: method \"ssd\" has no fill"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.args);
    const CliResult r = RunParvis("stereo " + pair + " " + c.args);
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_TRUE(Contains(r.err, c.message)) << r.err;
  }
  // The largest window that fits the image height is accepted.
  EXPECT_EQ(RunParvis("stereo " + pair + " --method ssd-mw5 --max-disp 8 --window 19").rc, 0);
}

TEST(CliSsd, EvalStereoRunsEveryVariantAndTheRobustOnesBeatPlainSsdOnTsukuba) {
  double average[3] = {};
  const char* methods[3] = {"ssd", "ssd-mw5", "ssd-lr"};
  for (int i = 0; i < 3; ++i) {
    const CliResult r =
        RunParvis("eval stereo " + kTsukuba + " --method " + methods[i] + " --json");
    ASSERT_EQ(r.rc, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["method"], methods[i]);
    average[i] = j["average"].get<double>();
    EXPECT_GT(average[i], 0.0);
    EXPECT_LT(average[i], 50.0);
  }
  EXPECT_LT(average[1], average[0]) << "ssd-mw5 vs ssd";
  EXPECT_LT(average[2], average[0]) << "ssd-lr vs ssd";
  // --window and --no-fill reach the kernel; bad values exit 2.
  EXPECT_EQ(RunParvis("eval stereo " + kTsukuba + " --method ssd-lr --window 7 --no-fill").rc, 0);
  const CliResult even = RunParvis("eval stereo " + kTsukuba + " --method ssd --window 6");
  EXPECT_EQ(even.rc, 2);
  EXPECT_TRUE(Contains(even.err, "--window must be odd")) << even.err;
  EXPECT_EQ(RunParvis("eval stereo " + kTsukuba + " --method cvf --window 5").rc, 2);
  EXPECT_EQ(RunParvis("eval stereo " + kTsukuba + " --method ssd-mw5 --fill").rc, 2);
}

}  // namespace
}  // namespace parvis
