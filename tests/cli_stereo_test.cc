// End-to-end tests of `parvis stereo`: JSON, every output file, the PNG scaling rule, the depth
// formula, the colour map, and exit code 2 with a message naming the argument or file.
//
// Runs are few and small on purpose (the suite also runs under ASan, ~10x slower): one cvf run
// on Tsukuba (384x288, 16 levels, --repeat 3) is shared by the CliStereoTsukuba tests; the rest
// use tiny synthetic pairs or fail before any disparity is computed.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "parvis/core/image.h"
#include "parvis/io/image_io.h"
#include "test_util.h"

namespace parvis {
namespace {

namespace fs = std::filesystem;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

using StereoCliResult = parvis::testing::CliResult;
using parvis::testing::ReadWholeFile;

// Runs `parvis stereo <args>` and captures exit code, stdout and stderr.
StereoCliResult RunStereoCli(const std::string& args) {
  return parvis::testing::RunParvis("stereo " + args);
}

const std::string kTsukubaDir = std::string(PARVIS_SOURCE_DIR) + "/data/middlebury/tsukuba";
const std::string kTsukubaLeft = kTsukubaDir + "/left.png";
const std::string kTsukubaPair = kTsukubaLeft + " " + kTsukubaDir + "/right.png";

using parvis::testing::Contains;

// The documented jet map (docs/stereo-cli.md), written out independently of tools/parvis.
Rgb8 JetOracle(double t) {
  auto channel = [](double v) {
    return static_cast<uint8_t>(std::lround(std::min(1.0, std::max(0.0, v)) * 255.0));
  };
  const double x = 4.0 * t;
  return {channel(1.5 - std::fabs(x - 3)), channel(1.5 - std::fabs(x - 2)),
          channel(1.5 - std::fabs(x - 1))};
}

// Seeded random RGB texture.
Image<Rgb8> RandomTexture(int width, int height, uint32_t seed) {
  Image<Rgb8> img = std::move(Image<Rgb8>::Create(width, height).value());
  std::mt19937 rng(seed);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      img(x, y) = {static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng()),
                   static_cast<uint8_t>(rng())};
    }
  }
  return img;
}

// Writes left.png and right.png into dir: a random texture and the same shifted by `shift`
// pixels (right(x) = left(x + shift), so the true disparity is `shift` everywhere a match
// exists). Returns "LEFT RIGHT".
std::string WriteShiftedPair(const TempDir& dir, int width, int height, int shift) {
  Image<Rgb8> left = RandomTexture(width, height, 7);
  Image<Rgb8> right = RandomTexture(width, height, 8);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x + shift < width; ++x) right(x, y) = left(x + shift, y);
  }
  EXPECT_TRUE(WritePng(dir.File("left.png"), left.cview()).ok());
  EXPECT_TRUE(WritePng(dir.File("right.png"), right.cview()).ok());
  return dir.File("left.png") + " " + dir.File("right.png");
}

// ---- one full run on Tsukuba, checked by several tests ----

constexpr double kFocalPx = 615.0;
constexpr double kBaselineM = 0.16;

class CliStereoTsukuba : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    result_ = new StereoCliResult(RunStereoCli(
        kTsukubaPair + " --method cvf --max-disp 16 --threads 2 --repeat 3 --json --out-pfm " +
        Pfm() + " -o " + Png() + " --color " + Color() + " --focal-px " + std::to_string(kFocalPx) +
        " --baseline-m " + std::to_string(kBaselineM) + " --depth-pfm " + Depth()));
    auto d = ReadPfm(Pfm());
    if (d.ok()) disparity_ = new Image<float>(std::move(*d));
  }
  static void TearDownTestSuite() {
    delete disparity_;
    delete result_;
    delete dir_;
    disparity_ = nullptr;
    result_ = nullptr;
    dir_ = nullptr;
  }
  void SetUp() override {
    ASSERT_EQ(result_->rc, 0) << result_->err;
    ASSERT_NE(disparity_, nullptr) << "the disparity PFM could not be read";
  }

  static std::string Pfm() { return dir_->File("disp.pfm"); }
  static std::string Png() { return dir_->File("disp.png"); }
  static std::string Color() { return dir_->File("color.png"); }
  static std::string Depth() { return dir_->File("depth.pfm"); }

  static TempDir* dir_;
  static StereoCliResult* result_;
  static Image<float>* disparity_;
};

TempDir* CliStereoTsukuba::dir_ = nullptr;
StereoCliResult* CliStereoTsukuba::result_ = nullptr;
Image<float>* CliStereoTsukuba::disparity_ = nullptr;

TEST_F(CliStereoTsukuba, JsonKeysAndValues) {
  const auto j = nlohmann::ordered_json::parse(result_->out);
  std::vector<std::string> keys;
  for (const auto& [key, value] : j.items()) keys.push_back(key);
  const std::vector<std::string> expected = {"width",
                                             "height",
                                             "max_disp",
                                             "method",
                                             "threads",
                                             "simd_target",
                                             "kernel_targets",
                                             "repeat",
                                             "median_ms",
                                             "fps",
                                             "mpds",
                                             "outputs",
                                             "peak_workspace_bytes",
                                             "workspace_bytes_per_pixel",
                                             "png_disp_scale",
                                             "png_bit_depth"};
  EXPECT_EQ(keys, expected);
  EXPECT_EQ(j["kernel_targets"], nlohmann::ordered_json({{"cvf", j["simd_target"]}}));
  EXPECT_EQ(j["width"], 384);
  EXPECT_EQ(j["height"], 288);
  EXPECT_EQ(j["max_disp"], 16);
  EXPECT_EQ(j["method"], "cvf");
  EXPECT_EQ(j["threads"], 2);
  EXPECT_EQ(j["repeat"], 3);
  ASSERT_TRUE(j["simd_target"].is_string());
  EXPECT_FALSE(j["simd_target"].get<std::string>().empty());
  const double ms = j["median_ms"].get<double>();
  EXPECT_GT(ms, 0.0);
  EXPECT_TRUE(std::isfinite(ms));
  EXPECT_NEAR(j["fps"].get<double>(), 1000.0 / ms, 1e-9 * (1000.0 / ms));
  const double mpds = 384.0 * 288.0 * 16.0 / (ms / 1000.0) / 1e6;
  EXPECT_NEAR(j["mpds"].get<double>(), mpds, 1e-9 * mpds);
  EXPECT_EQ(j["outputs"], nlohmann::ordered_json({Pfm(), Png(), Color(), Depth()}));
  // CvfStats::peak_workspace_bytes: at least the colour planes of both views (32 bytes a pixel).
  const double peak = j["peak_workspace_bytes"].get<double>();
  EXPECT_GE(peak, 32.0 * 384 * 288);
  EXPECT_NEAR(j["workspace_bytes_per_pixel"].get<double>(), peak / (384.0 * 288), 1e-9 * peak);
  EXPECT_EQ(j["png_disp_scale"], 17.0);  // floor(255 / 15)
  EXPECT_EQ(j["png_bit_depth"], 8);
}

TEST_F(CliStereoTsukuba, DisparityPfmHasTheImageSizeAndRange) {
  const Image<float>& d = *disparity_;
  ASSERT_EQ(d.width(), 384);
  ASSERT_EQ(d.height(), 288);
  for (int y = 0; y < d.height(); ++y) {
    for (int x = 0; x < d.width(); ++x) {
      ASSERT_TRUE(std::isfinite(d(x, y))) << x << "," << y;  // cvf fills every pixel
      ASSERT_GE(d(x, y), 0.0f);
      ASSERT_LE(d(x, y), 15.0f);
    }
  }
}

TEST_F(CliStereoTsukuba, PngIsEightBitRoundOfDisparityTimesDefaultScale) {
  auto any = ReadImage(Png());
  ASSERT_TRUE(any.ok()) << any.status().message();
  EXPECT_EQ(any->format, ImageFileFormat::kPng);
  EXPECT_EQ(any->channels(), 1);
  EXPECT_EQ(any->bit_depth(), 8);
  auto png = ReadGrey8(Png());
  ASSERT_TRUE(png.ok()) << png.status().message();
  ASSERT_EQ(png->width(), 384);
  ASSERT_EQ(png->height(), 288);
  int max_value = 0;
  for (int y = 0; y < 288; ++y) {
    for (int x = 0; x < 384; ++x) {
      const long want = std::lround((*disparity_)(x, y) * 17.0);
      ASSERT_EQ((*png)(x, y), want) << x << "," << y;
      max_value = std::max<int>(max_value, (*png)(x, y));
    }
  }
  EXPECT_GT(max_value, 100);  // the scale spreads the range, it does not store raw d
}

TEST_F(CliStereoTsukuba, ColorPngFollowsTheJetMapOfDisparityOverNMinusOne) {
  auto any = ReadImage(Color());
  ASSERT_TRUE(any.ok()) << any.status().message();
  EXPECT_EQ(any->channels(), 3);
  EXPECT_EQ(any->bit_depth(), 8);
  auto rgb = ReadRgb8(Color());
  ASSERT_TRUE(rgb.ok()) << rgb.status().message();
  ASSERT_EQ(rgb->width(), 384);
  ASSERT_EQ(rgb->height(), 288);
  for (int y = 0; y < 288; ++y) {
    for (int x = 0; x < 384; ++x) {
      const Rgb8 want = JetOracle((*disparity_)(x, y) / 15.0);
      const Rgb8 got = (*rgb)(x, y);
      // One level of slack for float vs double rounding of values exactly at .5.
      ASSERT_LE(std::abs(got.r - want.r), 1) << x << "," << y;
      ASSERT_LE(std::abs(got.g - want.g), 1) << x << "," << y;
      ASSERT_LE(std::abs(got.b - want.b), 1) << x << "," << y;
    }
  }
}

TEST_F(CliStereoTsukuba, DepthIsFocalTimesBaselineOverDisparity) {
  auto z = ReadPfm(Depth());
  ASSERT_TRUE(z.ok()) << z.status().message();
  ASSERT_EQ(z->width(), 384);
  ASSERT_EQ(z->height(), 288);
  const double fb = kFocalPx * kBaselineM;
  int positive = 0, zero = 0;
  for (int y = 0; y < 288; ++y) {
    for (int x = 0; x < 384; ++x) {
      const float d = (*disparity_)(x, y), depth = (*z)(x, y);
      if (d > 0.0f) {
        ++positive;
        ASSERT_NEAR(double{depth} * d, fb, 1e-6 * fb) << x << "," << y;
      } else {
        ++zero;
        ASSERT_TRUE(std::isinf(depth) && depth > 0) << x << "," << y << ": " << depth;
      }
    }
  }
  EXPECT_GT(positive, 384 * 288 / 2);
  // A few spelled-out pixels, for the reader.
  for (const auto& [x, y] : {std::pair{10, 10}, std::pair{200, 150}, std::pair{383, 287}}) {
    const float d = (*disparity_)(x, y);
    if (d > 0) {
      EXPECT_FLOAT_EQ((*z)(x, y), static_cast<float>(fb / d)) << x << "," << y;
    }
  }
}

// ---- tiny synthetic pairs ----

// Counts pixels with disparity exactly `value`; checks the colour of those pixels.
int CountAndCheckColour(const Image<float>& d, const Image<Rgb8>& rgb, float value, Rgb8 colour) {
  int n = 0;
  for (int y = 0; y < d.height(); ++y) {
    for (int x = 0; x < d.width(); ++x) {
      if (d(x, y) != value) continue;
      ++n;
      EXPECT_EQ(rgb(x, y), colour) << x << "," << y;
    }
  }
  return n;
}

TEST(CliStereo, ColourMapEndpointsAreDarkBlueForZeroAndDarkRedForNMinusOne) {
  TempDir dir;
  // Identical images: disparity 0 -> far -> dark blue (0, 0, 128).
  const std::string same = WriteShiftedPair(dir, 64, 48, 0);
  StereoCliResult r = RunStereoCli(same + " --method cvf --max-disp 8 --json --out-pfm " +
                                   dir.File("d0.pfm") + " --color " + dir.File("c0.png"));
  ASSERT_EQ(r.rc, 0) << r.err;
  auto d0 = ReadPfm(dir.File("d0.pfm"));
  auto c0 = ReadRgb8(dir.File("c0.png"));
  ASSERT_TRUE(d0.ok() && c0.ok());
  EXPECT_GT(CountAndCheckColour(*d0, *c0, 0.0f, {0, 0, 128}), 64 * 48 * 9 / 10);

  // Shift 7 with N = 8: disparity N-1 -> near -> dark red (128, 0, 0). Without --json: the
  // one-line summary.
  TempDir dir7;
  const std::string shifted = WriteShiftedPair(dir7, 64, 48, 7);
  r = RunStereoCli(shifted + " --method cvf --max-disp 8 --out-pfm " + dir7.File("d7.pfm") +
                   " --color " + dir7.File("c7.png"));
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "cvf 64x48, 8 disparities")) << r.out;
  EXPECT_TRUE(Contains(r.out, "median of 1")) << r.out;
  EXPECT_TRUE(Contains(r.out, "wrote " + dir7.File("d7.pfm") + " " + dir7.File("c7.png"))) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  auto d7 = ReadPfm(dir7.File("d7.pfm"));
  auto c7 = ReadRgb8(dir7.File("c7.png"));
  ASSERT_TRUE(d7.ok() && c7.ok());
  EXPECT_GT(CountAndCheckColour(*d7, *c7, 7.0f, {128, 0, 0}), 64 * 48 * 9 / 10);
}

TEST(CliStereo, PngIsSixteenBitWhenScaleTimesNMinusOneExceeds255) {
  TempDir dir;
  const std::string pair = WriteShiftedPair(dir, 64, 48, 7);
  // 40 * 7 = 280 > 255 -> 16-bit, value round(d * 40).
  StereoCliResult r = RunStereoCli(pair + " --max-disp 8 --disp-scale 40 --json --out-pfm " +
                                   dir.File("d.pfm") + " -o " + dir.File("d.png"));
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["png_disp_scale"], 40.0);
  EXPECT_EQ(j["png_bit_depth"], 16);
  auto any = ReadImage(dir.File("d.png"));
  ASSERT_TRUE(any.ok()) << any.status().message();
  EXPECT_EQ(any->bit_depth(), 16);
  auto d = ReadPfm(dir.File("d.pfm"));
  auto png = ReadGrey16(dir.File("d.png"));
  ASSERT_TRUE(d.ok() && png.ok());
  int at_280 = 0;
  for (int y = 0; y < 48; ++y) {
    for (int x = 0; x < 64; ++x) {
      ASSERT_EQ((*png)(x, y), std::lround((*d)(x, y) * 40.0)) << x << "," << y;
      at_280 += (*png)(x, y) == 280;
    }
  }
  EXPECT_GT(at_280, 64 * 48 * 9 / 10);
}

TEST(CliStereo, DefaultPngScaleSwitchesToSixteenBitAbove256Levels) {
  TempDir dir;
  const std::string pair = WriteShiftedPair(dir, 260, 4, 3);
  // N = 256: S = floor(255 / 255) = 1, 1 * 255 <= 255 -> 8-bit.
  // N = 257: S = max(1, floor(255 / 256)) = 1, 1 * 256 > 255 -> 16-bit.
  for (const auto& [n, bits] : {std::pair{256, 8}, std::pair{257, 16}}) {
    const std::string png = dir.File(std::to_string(n) + "-levels.png");
    StereoCliResult r =
        RunStereoCli(pair + " --max-disp " + std::to_string(n) + " --json -o " + png);
    ASSERT_EQ(r.rc, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["png_disp_scale"], 1.0) << n;
    EXPECT_EQ(j["png_bit_depth"], bits) << n;
    auto any = ReadImage(png);
    ASSERT_TRUE(any.ok()) << any.status().message();
    EXPECT_EQ(any->bit_depth(), bits) << n;
    EXPECT_EQ(any->width(), 260);
    EXPECT_EQ(any->height(), 4);
  }
}

// ---- bad input: exit 2, message naming the argument or file; nothing computed ----

// Expects exit 2 and every one of `words` in the message.
void ExpectBadInput(const std::string& args, const std::vector<std::string>& words) {
  SCOPED_TRACE("parvis stereo " + args);
  const StereoCliResult r = RunStereoCli(args);
  EXPECT_EQ(r.rc, 2) << r.err;
  for (const std::string& w : words) {
    EXPECT_TRUE(Contains(r.err, w)) << "want \"" << w << "\" in: " << r.err;
  }
}

TEST(CliStereoErrors, MaxDispOutOfRange) {
  for (const char* n : {"0", "-3", "384", "2000"}) {
    ExpectBadInput(kTsukubaPair + " --max-disp " + std::string(n),
                   {"--max-disp", "1 <= N < image width", "N <= 1024", std::string("got ") + n});
  }
  ExpectBadInput(kTsukubaPair + " --max-disp 384", {"image width (384)"});
  ExpectBadInput(kTsukubaPair, {"--max-disp"});  // required
  ExpectBadInput(kTsukubaPair + " --max-disp x", {"--max-disp"});
}

TEST(CliStereoErrors, BadNumbers) {
  ExpectBadInput(kTsukubaPair + " --max-disp 16 --threads -1", {"--threads", "got -1"});
  ExpectBadInput(kTsukubaPair + " --max-disp 16 --repeat 0", {"--repeat", "[1, 1000000]", "got 0"});
  ExpectBadInput(kTsukubaPair + " --max-disp 16 --repeat -2", {"--repeat", "got -2"});
  ExpectBadInput(kTsukubaPair + " --max-disp 16 -o x.png --disp-scale 0",
                 {"--disp-scale", "> 0", "got 0"});
  ExpectBadInput(kTsukubaPair + " --max-disp 16 -o x.png --disp-scale -1.5",
                 {"--disp-scale", "got -1.5"});
  ExpectBadInput(kTsukubaPair + " --max-disp 16 --disp-scale 4", {"--disp-scale", "-o"});
  ExpectBadInput(kTsukubaPair + " --max-disp 16 --method nope", {"--method", "nope", "cvf"});
  ExpectBadInput(kTsukubaPair + " --max-disp 16 --method ref-ssd --subpixel",
                 {"--subpixel", "ref-ssd"});
}

TEST(CliStereo, SubpixelGivesFractionalDisparitiesNearTheIntegerOnes) {
  TempDir dir;
  const std::string whole = dir.File("whole.pfm"), sub = dir.File("sub.pfm");
  ASSERT_EQ(RunStereoCli(kTsukubaPair + " --max-disp 16 --out-pfm " + whole).rc, 0);
  StereoCliResult r = RunStereoCli(kTsukubaPair + " --max-disp 16 --subpixel --out-pfm " + sub);
  ASSERT_EQ(r.rc, 0) << r.err;
  auto a = ReadPfm(whole);
  auto b = ReadPfm(sub);
  ASSERT_TRUE(a.ok() && b.ok());
  int64_t fractional = 0, far = 0;
  for (int y = 0; y < a->height(); ++y) {
    for (int x = 0; x < a->width(); ++x) {
      const float d = (*b)(x, y);
      fractional += d != std::floor(d);
      far += std::fabs(d - (*a)(x, y)) > 0.5f;  // the parabola vertex stays within half a level
    }
  }
  EXPECT_GT(fractional, a->width() * a->height() / 2);
  EXPECT_EQ(far, 0);
}

TEST(CliStereoErrors, DepthNeedsAllThreeOptionsWithPositiveValues) {
  TempDir dir;
  const std::string z = " --depth-pfm " + dir.File("z.pfm");
  const std::string pair = kTsukubaPair + " --max-disp 16";
  ExpectBadInput(pair + " --focal-px 500", {"missing: --baseline-m --depth-pfm"});
  ExpectBadInput(pair + " --focal-px 500 --baseline-m 0.1", {"missing: --depth-pfm"});
  ExpectBadInput(pair + " --baseline-m 0.1" + z, {"missing: --focal-px"});
  ExpectBadInput(pair + z, {"missing: --focal-px --baseline-m"});
  ExpectBadInput(pair + " --focal-px 500 --baseline-m 0" + z, {"--baseline-m", "> 0", "got 0"});
  ExpectBadInput(pair + " --focal-px -1 --baseline-m 0.1" + z, {"--focal-px", "got -1"});
  EXPECT_FALSE(fs::exists(dir.File("z.pfm")));
}

TEST(CliStereoErrors, BadFilesAreNamed) {
  TempDir dir;
  // Different sizes: a 100x50 right image.
  auto small = Image<Rgb8>::Create(100, 50);
  ASSERT_TRUE(small.ok());
  ASSERT_TRUE(WritePng(dir.File("small.png"), small->cview()).ok());
  ExpectBadInput(kTsukubaLeft + " " + dir.File("small.png") + " --max-disp 16",
                 {kTsukubaLeft, "384x288", dir.File("small.png"), "100x50", "same size"});
  // Missing file.
  ExpectBadInput(kTsukubaLeft + " " + dir.File("nope.png") + " --max-disp 16",
                 {dir.File("nope.png")});
  // Corrupt PNG: right signature, garbage after it.
  WriteText(dir.File("corrupt.png"), std::string("\x89PNG\r\n\x1a\n", 8) + "garbage garbage");
  ExpectBadInput(dir.File("corrupt.png") + " " + kTsukubaLeft + " --max-disp 16",
                 {dir.File("corrupt.png")});
}

TEST(CliStereoErrors, OutputIntoMissingDirectoryWritesNothing) {
  TempDir dir;
  const std::string missing = dir.File("no-such-dir") + "/disp.png";
  const StereoCliResult r = RunStereoCli(kTsukubaPair + " --max-disp 16 --out-pfm " +
                                         dir.File("d.pfm") + " -o " + missing);
  EXPECT_NE(r.rc, 0);
  EXPECT_TRUE(Contains(r.err, missing)) << r.err;
  EXPECT_TRUE(Contains(r.err, "-o")) << r.err;
  // Checked before any work: not even the valid --out-pfm is written, and no temporary files.
  EXPECT_FALSE(fs::exists(dir.File("no-such-dir")));
  EXPECT_TRUE(fs::is_empty(dir.path()))
      << "left behind: " << fs::directory_iterator(dir.path())->path();
  // The same path for two outputs is refused too.
  ExpectBadInput(kTsukubaPair + " --max-disp 16 --out-pfm " + dir.File("a") + " --depth-pfm " +
                     dir.File("a") + " --focal-px 1 --baseline-m 1",
                 {"--depth-pfm", dir.File("a"), "two outputs"});
}

}  // namespace
}  // namespace parvis
