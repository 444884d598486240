#include "parvis/stereo/evaluation.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "parvis/io/image_io.h"
#include "test_util.h"

namespace parvis {
namespace {

using parvis::testing::TempDir;
using parvis::testing::WriteText;
constexpr float kInf = std::numeric_limits<float>::infinity();

template <typename T>
Image<T> Make(int w, int h, std::initializer_list<T> values) {
  auto img = Image<T>::Create(w, h);
  auto it = values.begin();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) (*img)(x, y) = *it++;
  return std::move(*img);
}

TEST(BadPixelPercent, ExactPercentagesOnHandMadeMaps) {
  // 2x2: errors 0, 1.0 (not bad: > threshold is bad), 1.5 (bad), invalid output (bad).
  Image<float> gt = Make<float>(2, 2, {1, 2, 3, 4});
  Image<float> d = Make<float>(2, 2, {1, 3, 4.5f, kInf});
  auto pct = BadPixelPercent(d.cview(), gt.cview(), {}, {});
  ASSERT_TRUE(pct.ok());
  EXPECT_EQ(pct->counted_pixels, 4);
  EXPECT_EQ(pct->bad_pixels, 2);
  EXPECT_DOUBLE_EQ(pct->bad_percent, 50.0);
  // NaN output is invalid too.
  Image<float> d_nan = Make<float>(2, 2, {1, 2, 3, std::nanf("")});
  EXPECT_DOUBLE_EQ(BadPixelPercent(d_nan.cview(), gt.cview(), {}, {})->bad_percent, 25.0);
  // Threshold 0.5 makes the 1.0 error bad as well.
  EXPECT_DOUBLE_EQ(
      BadPixelPercent(d.cview(), gt.cview(), {}, {.threshold_px = 0.5})->bad_percent, 75.0);
}

TEST(BadPixelPercent, MaskAndUnknownGroundTruthSelectCountedPixels) {
  // 3x2 ground truth with one unknown pixel; mask counts value 255 only.
  Image<float> gt = Make<float>(3, 2, {1, 1, kInf, 1, 1, 1});
  Image<float> d = Make<float>(3, 2, {1, 5, 5, 5, 1, 1});
  Image<uint8_t> mask = Make<uint8_t>(3, 2, {255, 255, 255, 128, 255, 0});
  // Counted: (0,0) ok, (1,0) bad, (2,0) unknown GT -> skipped, (1,1) ok -> 1 of 3.
  auto pct = BadPixelPercent(d.cview(), gt.cview(), mask.cview(), {});
  ASSERT_TRUE(pct.ok());
  EXPECT_EQ(pct->counted_pixels, 3);
  EXPECT_EQ(pct->bad_pixels, 1);
  EXPECT_DOUBLE_EQ(pct->bad_percent, 100.0 / 3.0);
  // Counting the 128 pixels instead: only (0,1), which is bad.
  pct = BadPixelPercent(d.cview(), gt.cview(), mask.cview(), {.counted_value = 128});
  EXPECT_DOUBLE_EQ(pct->bad_percent, 100.0);
  EXPECT_EQ(pct->counted_pixels, 1);
  // Nothing counted: 0 %, not NaN.
  Image<uint8_t> none = Make<uint8_t>(3, 2, {0, 0, 0, 0, 0, 0});
  pct = BadPixelPercent(d.cview(), gt.cview(), none.cview(), {});
  EXPECT_DOUBLE_EQ(pct->bad_percent, 0.0);
  EXPECT_EQ(pct->counted_pixels, 0);
  EXPECT_EQ(pct->bad_pixels, 0);
}

TEST(BadPixelPercent, QuarterPixelGroundTruthAtTheThreshold) {
  // gt 52.75 (teddy stores 211 / 4): estimate 51.75 is exactly 1.0 off (good), 51.5 is bad.
  Image<float> gt = Make<float>(2, 1, {211 / 4.0f, 211 / 4.0f});
  Image<float> d = Make<float>(2, 1, {51.75f, 51.5f});
  EXPECT_DOUBLE_EQ(BadPixelPercent(d.cview(), gt.cview(), {}, {})->bad_percent, 50.0);
}

TEST(BadPixelPercent, BadArguments) {
  Image<float> a = Make<float>(2, 2, {0, 0, 0, 0});
  Image<float> b = Make<float>(2, 1, {0, 0});
  Image<uint8_t> m = Make<uint8_t>(1, 2, {0, 0});
  EXPECT_EQ(BadPixelPercent({}, a.cview(), {}, {}).status().code(),
            StatusCode::kInvalidArgument);
  auto r = BadPixelPercent(a.cview(), b.cview(), {}, {});
  EXPECT_NE(r.status().message().find("2x1"), std::string::npos);
  r = BadPixelPercent(a.cview(), a.cview(), m.cview(), {});
  EXPECT_NE(r.status().message().find("mask size 1x2"), std::string::npos);
  r = BadPixelPercent(a.cview(), a.cview(), {}, {.threshold_px = -1.0});
  EXPECT_NE(r.status().message().find("threshold_px"), std::string::npos);
  EXPECT_FALSE(BadPixelPercent(a.cview(), a.cview(), {}, {.threshold_px = std::nan("")}).ok());
  EXPECT_FALSE(CheckBadPixelOptions({.threshold_px = -1}).ok());
  EXPECT_TRUE(CheckBadPixelOptions({}).ok());
}

// A 4x2 scene: GT values 8 = 2 px at gt_scale 4, 0 = unknown.
class SceneTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto rgb = Image<Rgb8>::Create(4, 2);
    ASSERT_TRUE(WritePng(dir_.File("left.png"), rgb->cview()).ok());
    ASSERT_TRUE(WritePng(dir_.File("right.png"), rgb->cview()).ok());
    Image<uint8_t> gt = Make<uint8_t>(4, 2, {8, 8, 8, 0, 8, 8, 8, 8});
    ASSERT_TRUE(WritePng(dir_.File("disp_left.png"), gt.cview()).ok());
    Image<uint8_t> nonocc = Make<uint8_t>(4, 2, {255, 255, 0, 0, 255, 255, 0, 0});
    ASSERT_TRUE(WritePng(dir_.File("nonocc.png"), nonocc.cview()).ok());
    Image<uint8_t> disc = Make<uint8_t>(4, 2, {255, 128, 128, 0, 128, 128, 128, 255});
    ASSERT_TRUE(WritePng(dir_.File("disc.png"), disc.cview()).ok());
  }
  void Meta(const std::string& json) { WriteText(dir_.File("meta.json"), json); }

  TempDir dir_;
};

TEST_F(SceneTest, LoadsAndScoresWithMasks) {
  Meta(R"({"gt_scale": 4, "max_disp": 3, "invalid": 0,
           "masks": {"disc": "disc.png", "nonocc": "nonocc.png"},
           "mask_counted_value": 255, "bad_threshold_px": 1.0})");
  auto scene = LoadStereoScene(dir_.path().string());
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  EXPECT_EQ(scene->num_disparities, 3);
  EXPECT_FLOAT_EQ(scene->gt_px(0, 0), 2.0f);
  EXPECT_TRUE(std::isinf(scene->gt_px(3, 0)));
  ASSERT_EQ(scene->masks.size(), 2u);
  EXPECT_EQ(scene->masks[0].name, "nonocc");  // nonocc, all, disc order whatever the JSON says
  EXPECT_EQ(scene->masks[1].name, "disc");
  // Estimate: 2 everywhere except (1,0) = 4 (bad) and (3,1) = 0 (bad).
  Image<float> d = Make<float>(4, 2, {2, 4, 2, 2, 2, 2, 2, 0});
  auto score = EvaluateDisparity(*scene, d.cview());
  ASSERT_TRUE(score.ok());
  ASSERT_EQ(score->regions.size(), 2u);
  // nonocc counts (0,0) (1,0) (0,1) (1,1): 1 bad of 4.
  EXPECT_EQ(score->regions[0].counted_pixels, 4);
  EXPECT_DOUBLE_EQ(score->regions[0].bad_percent, 25.0);
  // disc counts (0,0) and (3,1): 1 bad of 2.
  EXPECT_EQ(score->regions[1].counted_pixels, 2);
  EXPECT_DOUBLE_EQ(score->regions[1].bad_percent, 50.0);
}

TEST_F(SceneTest, WithoutMasksScoresValidGroundTruth) {
  Meta(R"({"gt_scale": 4, "max_disp": 3})");
  auto scene = LoadStereoScene(dir_.path().string() + "/");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  EXPECT_EQ(scene->name, dir_.path().filename().string());
  Image<float> d = Make<float>(4, 2, {2, 4, 2, 2, 2, 2, 2, 0});
  auto score = EvaluateDisparity(*scene, d.cview());
  ASSERT_TRUE(score.ok());
  ASSERT_EQ(score->regions.size(), 1u);
  EXPECT_EQ(score->regions[0].name, "valid");
  EXPECT_EQ(score->regions[0].counted_pixels, 7);
  EXPECT_DOUBLE_EQ(score->regions[0].bad_percent, 200.0 / 7.0);
  Image<float> wrong = Make<float>(2, 1, {0, 0});
  EXPECT_EQ(EvaluateDisparity(*scene, wrong.cview()).status().code(),
            StatusCode::kInvalidArgument);
}

TEST_F(SceneTest, PfmGroundTruthWithInfAsUnknown) {
  std::filesystem::remove(dir_.File("disp_left.png"));
  Image<float> gt = Make<float>(4, 2, {2, 2, 2, kInf, 2, 2, 2, 2});
  ASSERT_TRUE(WritePfm(dir_.File("disp_left.pfm"), gt.cview()).ok());
  Meta(R"({"max_disp": 3})");
  auto scene = LoadStereoScene(dir_.path().string());
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  EXPECT_FLOAT_EQ(scene->gt_px(0, 0), 2.0f);
  EXPECT_TRUE(std::isinf(scene->gt_px(3, 0)));
}

TEST_F(SceneTest, BadMetaAndFilesAreNamed) {
  const std::string meta = dir_.File("meta.json");
  auto expect = [&](const std::string& json, StatusCode code, const std::string& needle) {
    Meta(json);
    auto scene = LoadStereoScene(dir_.path().string());
    ASSERT_FALSE(scene.ok()) << json;
    EXPECT_EQ(scene.status().code(), code) << scene.status().ToString();
    EXPECT_NE(scene.status().message().find(needle), std::string::npos)
        << scene.status().message();
  };
  expect("{not json", StatusCode::kDataLoss, meta);
  expect("[1, 2]", StatusCode::kDataLoss, meta);
  expect(R"({"gt_scale": 4})", StatusCode::kInvalidArgument, "max_disp");
  expect(R"({"max_disp": 0})", StatusCode::kInvalidArgument, "got 0");
  expect(R"({"max_disp": 2.5})", StatusCode::kInvalidArgument, "integer");
  expect(R"({"max_disp": 4})", StatusCode::kInvalidArgument, "< image width 4");
  expect(R"({"max_disp": 3, "gt_scale": 0})", StatusCode::kInvalidArgument, "gt_scale");
  expect(R"({"max_disp": 3, "mask_counted_value": 300})", StatusCode::kInvalidArgument,
         "mask_counted_value");
  expect(R"({"max_disp": 3, "masks": ["a.png"]})", StatusCode::kInvalidArgument, "masks");
  expect(R"({"max_disp": 3, "masks": {"all": "missing.png"}})", StatusCode::kNotFound,
         "missing.png");
  // Wrong-size mask.
  auto small = Image<uint8_t>::Create(3, 2);
  ASSERT_TRUE(WritePng(dir_.File("small.png"), small->cview()).ok());
  expect(R"({"max_disp": 3, "masks": {"all": "small.png"}})", StatusCode::kInvalidArgument,
         "small.png: size 3x2");
  // Missing ground truth and missing right image.
  std::filesystem::remove(dir_.File("disp_left.png"));
  expect(R"({"max_disp": 3})", StatusCode::kNotFound, "ground truth");
  std::filesystem::remove(dir_.File("right.png"));
  expect(R"({"max_disp": 3})", StatusCode::kNotFound, "right.png");
}

TEST(StereoSceneMeta, ParsesEveryKey) {
  auto m = ParseStereoSceneMeta(
      R"({"gt_scale": 4, "max_disp": 60, "invalid": 3,
          "masks": {"nonocc": "nonocc.png", "all": "all.png", "disc": "disc.png"},
          "mask_counted_value": 128, "bad_threshold_px": 0.5})",
      "m.json");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->gt_scale, 4);
  EXPECT_EQ(m->max_disp, 60);
  EXPECT_EQ(m->invalid, 3);
  EXPECT_EQ(m->mask_counted_value, 128);
  EXPECT_EQ(m->bad_threshold_px, 0.5);
  ASSERT_EQ(m->masks.size(), 3u);
  EXPECT_EQ(m->masks[0].name, "all");  // by name
  EXPECT_EQ(m->masks[0].file, "all.png");
  // Defaults.
  auto d = ParseStereoSceneMeta(R"({"max_disp": 1})", "m.json");
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->gt_scale, 1);
  EXPECT_EQ(d->invalid, 0);
  EXPECT_EQ(d->mask_counted_value, 255);
  EXPECT_EQ(d->bad_threshold_px, 1.0);
  EXPECT_TRUE(d->masks.empty());
}

// Issue 14: meta.json was not validated (a misspelt key was ignored, 4294967312 became 16,
// a repeated key kept its last value, 1e400 or deep nesting could end in an exception).
TEST(StereoSceneMeta, StrictSchema) {
  struct Case {
    std::string json;
    StatusCode code;
    std::vector<std::string> needles;
  } cases[] = {
      {R"({"gt_sclae": 4, "max_disp": 60})",
       StatusCode::kInvalidArgument,
       {"m.json", "unknown key \"gt_sclae\"", "gt_scale"}},
      {R"({"max_disp": 4294967312})",
       StatusCode::kInvalidArgument,
       {"\"max_disp\"", "[1, 1024]", "4294967312"}},
      {R"({"max_disp": 18446744073709551615})",
       StatusCode::kInvalidArgument,
       {"18446744073709551615"}},
      {R"({"max_disp": -9223372036854775808})",
       StatusCode::kInvalidArgument,
       {"-9223372036854775808"}},
      {R"({"max_disp": 1e300})", StatusCode::kInvalidArgument, {"an integer"}},
      {R"({"max_disp": 60, "mask_counted_value": 4294967551})",
       StatusCode::kInvalidArgument,
       {"\"mask_counted_value\"", "[0, 255]", "4294967551"}},
      {R"({"max_disp": 60, "max_disp": 16})", StatusCode::kDataLoss, {"\"max_disp\"", "twice"}},
      {R"({"max_disp": 60, "masks": {"all": "a.png", "all": "b.png"}})",
       StatusCode::kDataLoss,
       {"\"all\"", "twice"}},
      {R"({"max_disp": 60, "gt_scale": 1e400})", StatusCode::kDataLoss, {"not valid JSON"}},
      {R"({"max_disp": "60"})", StatusCode::kInvalidArgument, {"\"max_disp\"", "string"}},
      {R"({"max_disp": 60, "gt_scale": "4"})", StatusCode::kInvalidArgument, {"\"gt_scale\""}},
      {R"({"max_disp": 60, "gt_scale": null})", StatusCode::kInvalidArgument, {"null"}},
      {R"({"max_disp": 60, "invalid": 1e10})", StatusCode::kInvalidArgument, {"\"invalid\""}},
      {R"({"max_disp": 60, "bad_threshold_px": -1})",
       StatusCode::kInvalidArgument,
       {"\"bad_threshold_px\""}},
      {R"({"max_disp": 60, "masks": {"all": "../all.png"}})",
       StatusCode::kInvalidArgument,
       {"masks.all", "file name in the scene folder"}},
      {R"({"max_disp": 60, "masks": {"all": "/dev/zero"}})",
       StatusCode::kInvalidArgument,
       {"masks.all"}},
      {R"({"max_disp": 60, "masks": {"all": ".hidden"}})",
       StatusCode::kInvalidArgument,
       {"masks.all"}},
      {R"({"max_disp": 60, "masks": {"a\nb": "all.png"}})",
       StatusCode::kInvalidArgument,
       {"mask name \"a\\nb\""}},
      {R"({"max_disp": 60, "masks": {"all": 3}})", StatusCode::kInvalidArgument, {"masks.all"}},
      {"{\"max_disp\": 60, \"masks\": " + std::string(100000, '[') + std::string(100000, ']') + "}",
       StatusCode::kDataLoss,
       {"m.json"}},
      {"{\"max_disp\": \"" + std::string(5 << 20, 'x') + "\"}", StatusCode::kDataLoss, {"m.json"}},
      {"", StatusCode::kDataLoss, {"m.json"}},
      {"{} {}", StatusCode::kDataLoss, {"m.json"}},
  };
  for (const Case& c : cases) {
    auto m = ParseStereoSceneMeta(c.json, "m.json");
    const std::string shown = c.json.substr(0, 80);
    ASSERT_FALSE(m.ok()) << shown;
    EXPECT_EQ(m.status().code(), c.code) << shown << " -> " << m.status().ToString();
    EXPECT_LT(m.status().message().size(), 400u) << shown;
    for (const std::string& n : c.needles) {
      EXPECT_NE(m.status().message().find(n), std::string::npos)
          << shown << ": '" << n << "' not in " << m.status().message();
    }
  }
  // A 4000-byte string value is echoed cut, not whole.
  auto big = ParseStereoSceneMeta("{\"max_disp\": \"" + std::string(4000, 'v') + "\"}", "m.json");
  ASSERT_FALSE(big.ok());
  EXPECT_NE(big.status().message().find("(4002 bytes)"), std::string::npos)
      << big.status().message();
  EXPECT_LT(big.status().message().size(), 300u);
}

TEST_F(SceneTest, MetaThatIsNotARegularFileIsInvalidArgument) {
  std::filesystem::create_directory(dir_.File("meta.json"));
  auto scene = LoadStereoScene(dir_.path().string());
  EXPECT_EQ(scene.status().code(), StatusCode::kInvalidArgument) << scene.status().ToString();
  std::filesystem::remove(dir_.File("meta.json"));
  ASSERT_EQ(::mkfifo(dir_.File("meta.json").c_str(), 0600), 0);
  scene = LoadStereoScene(dir_.path().string());  // used to block forever
  EXPECT_EQ(scene.status().code(), StatusCode::kInvalidArgument) << scene.status().ToString();
  EXPECT_NE(scene.status().message().find("FIFO"), std::string::npos);
}

TEST_F(SceneTest, MisspeltKeyNoLongerScoresEverythingBad) {
  // gt_scale misspelt: before, the key was ignored, ground truth read at scale 1 (8 px instead
  // of 2) and every pixel came out bad with success.
  Meta(R"({"gt_sclae": 4, "max_disp": 3})");
  auto scene = LoadStereoScene(dir_.path().string());
  ASSERT_FALSE(scene.ok());
  EXPECT_EQ(scene.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(scene.status().message().find("gt_sclae"), std::string::npos);
}

TEST(StereoScenes, ListsSceneFoldersSorted) {
  TempDir root;
  for (const char* name : {"b", "a", "not_a_scene"}) {
    std::filesystem::create_directories(root.path() / name);
  }
  WriteText(root.File("a/meta.json"), "{}");
  WriteText(root.File("b/meta.json"), "{}");
  auto scenes = ListStereoScenes(root.path().string());
  ASSERT_TRUE(scenes.ok());
  ASSERT_EQ(scenes->size(), 2u);
  EXPECT_EQ(std::filesystem::path((*scenes)[0]).filename(), "a");
  EXPECT_EQ(std::filesystem::path((*scenes)[1]).filename(), "b");
  // A scene folder itself is a dataset of one.
  auto one = ListStereoScenes(root.File("a"));
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one->size(), 1u);
  EXPECT_EQ(ListStereoScenes(root.File("nope")).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(ListStereoScenes(root.File("not_a_scene")).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(ListStereoScenes(root.File("a/meta.json")).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(LoadStereoScene(root.File("nope")).status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace parvis
