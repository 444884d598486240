// HOG: the fast path against the double-precision reference and against OpenCV's descriptors
// of the two crops in tests/data/hog (those of ../shared/data/models/hog_reference), worker-count
// determinism (on a committed TUD-Campus crop, and on the full frame of ../shared/data), the
// grouping, the model file and argument checks.
//
// Tolerances (also in docs/hog.md): fast vs ref descriptor 1e-4 per value, window score 1e-3;
// either vs OpenCV 4.6 descriptor 1e-3 per value, SVM score 1e-2.
#include "parvis/detect/hog.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "parvis/io/image_io.h"

namespace parvis {
namespace {

constexpr double kFastVsRefDescriptor = 1e-4;
constexpr double kFastVsRefScore = 1e-3;
constexpr double kVsOpenCvDescriptor = 1e-3;
constexpr double kVsOpenCvScore = 1e-2;

const std::string kShared = PARVIS_SHARED_DATA_DIR;

std::unique_ptr<Executor> MakeEx(int n) {
  return std::move(Executor::Create({.num_workers = n}).value());
}

// A file of little-endian float32 values (tests/data/hog/*.f32), as doubles.
std::vector<double> ReadFloat32File(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::vector<double> v;
  unsigned char b[4];
  while (f.read(reinterpret_cast<char*>(b), 4)) {
    const uint32_t bits = b[0] | uint32_t{b[1]} << 8 | uint32_t{b[2]} << 16 | uint32_t{b[3]} << 24;
    float x;
    std::memcpy(&x, &bits, 4);
    v.push_back(x);
  }
  return v;
}

Image<Rgb8> RandomRgb(int w, int h, uint32_t seed) {
  auto img = std::move(Image<Rgb8>::Create(w, h).value());
  std::mt19937 rng(seed);
  // Smooth blobs plus noise so gradients have every orientation and a range of magnitudes.
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double base = 128 + 60 * std::sin(x * 0.21 + y * 0.07) * std::cos(y * 0.13);
      auto ch = [&](int k) {
        const int v = static_cast<int>(base + 25 * k + static_cast<int>(rng() % 41) - 20);
        return static_cast<uint8_t>(std::clamp(v, 0, 255));
      };
      img(x, y) = {ch(0), ch(1), ch(2)};
    }
  }
  return img;
}

TEST(HogModel, EmbeddedEqualsCommittedFileAndSharedCopy) {
  const HogModel& m = DefaultPeopleHogModel();
  ASSERT_EQ(m.weights.size(), size_t(kHogDescriptorSize));
  EXPECT_FLOAT_EQ(m.weights[0], 0.0535938591f);
  EXPECT_FLOAT_EQ(m.bias, -6.66579151f);
  auto f =
      LoadHogModel(std::string(PARVIS_SOURCE_DIR) + "/data/models/hog_people_default_64x128.txt");
  ASSERT_TRUE(f.ok()) << f.status().message();
  EXPECT_EQ(f->weights, m.weights);
  EXPECT_EQ(f->bias, m.bias);
}

TEST(HogModel, ParseErrors) {
  auto bad = ParseHogModel("# header\n1.0\nabc\n", "m");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(bad.status().message().find("line 3: \"abc\" is not a finite number"),
            std::string::npos);
  auto nan = ParseHogModel("nan\n", "m");
  EXPECT_EQ(nan.status().code(), StatusCode::kDataLoss);
  std::string text;
  for (int i = 0; i < 100; ++i) text += "0.5\n";
  auto short_model = ParseHogModel(text, "m");
  ASSERT_FALSE(short_model.ok());
  EXPECT_NE(short_model.status().message().find("3781 numbers"), std::string::npos);
  EXPECT_NE(short_model.status().message().find("got 100"), std::string::npos);
  EXPECT_EQ(LoadHogModel("/nonexistent/model.txt").status().code(), StatusCode::kNotFound);
  for (int i = 100; i < kHogDescriptorSize + 1; ++i) text += "0.25 ";
  auto ok = ParseHogModel(text, "m");
  ASSERT_TRUE(ok.ok()) << ok.status().message();
  EXPECT_EQ(ok->bias, 0.25f);
}

// The two crops and OpenCV 4.6's descriptors of them (HOGDescriptor().compute, padding 0;
// tests/data/make_fixtures.cc checks they equal the shared text files).
TEST(HogDescriptor, MatchesOpenCvOnReferenceCrops) {
  const HogModel& model = DefaultPeopleHogModel();
  struct Case {
    const char* name;
    double score;
  } cases[] = {{"pos", 2.554457}, {"neg", -4.899996}};
  for (const Case& c : cases) {
    const std::string dir = parvis::testing::FixtureDir() + "/hog/";
    auto img = ReadGrey8(dir + c.name + "_crop_64x128.png");
    ASSERT_TRUE(img.ok()) << img.status().message();
    const std::vector<double> cv = ReadFloat32File(dir + c.name + "_descriptor_opencv.f32");
    ASSERT_EQ(cv.size(), size_t(kHogDescriptorSize));
    std::vector<float> fast;
    std::vector<double> ref;
    ASSERT_TRUE(HogDescriptor(img->cview(), 0, 0, fast).ok());
    ASSERT_TRUE(ref::HogDescriptor(img->cview(), 0, 0, ref).ok());
    double max_fast = 0, max_ref = 0, max_fr = 0;
    for (int i = 0; i < kHogDescriptorSize; ++i) {
      max_fast = std::max(max_fast, std::abs(fast[i] - cv[i]));
      max_ref = std::max(max_ref, std::abs(ref[i] - cv[i]));
      max_fr = std::max(max_fr, std::abs(fast[i] - ref[i]));
    }
    std::printf("%s crop: max |fast - OpenCV| %.3g, |ref - OpenCV| %.3g, |fast - ref| %.3g\n",
                c.name, max_fast, max_ref, max_fr);
    EXPECT_LE(max_fast, kVsOpenCvDescriptor) << c.name;
    EXPECT_LE(max_ref, kVsOpenCvDescriptor) << c.name;
    EXPECT_LE(max_fr, kFastVsRefDescriptor) << c.name;
    const double ref_score = ref::HogScore(model, ref).value();
    std::vector<double> fast_d(fast.begin(), fast.end());
    const double fast_score = ref::HogScore(model, fast_d).value();
    std::printf("%s crop: score ref %.6f fast %.6f OpenCV %.6f\n", c.name, ref_score, fast_score,
                c.score);
    EXPECT_NEAR(ref_score, c.score, kVsOpenCvScore) << c.name;
    EXPECT_NEAR(fast_score, c.score, kVsOpenCvScore) << c.name;
    // The single-window score map of the crop is the same score.
    auto ex = MakeEx(1);
    auto scores = std::move(Image<float>::Create(1, 1).value());
    ASSERT_TRUE(HogWindowScores(img->cview(), model, *ex, scores.view()).ok());
    EXPECT_NEAR(scores(0, 0), c.score, kVsOpenCvScore) << c.name;
  }
}

TEST(HogDescriptor, FastMatchesReferenceOnRgbAtOddOffsetsOnEveryTarget) {
  const Image<Rgb8> img = RandomRgb(83, 141, 7);
  for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    for (auto [x, y] : {std::pair{0, 0}, std::pair{19, 13}, std::pair{5, 7}}) {
      std::vector<float> fast;
      std::vector<double> ref;
      ASSERT_TRUE(HogDescriptor(img.cview(), x, y, fast).ok());
      ASSERT_TRUE(ref::HogDescriptor(img.cview(), x, y, ref).ok());
      double worst = 0;
      for (int i = 0; i < kHogDescriptorSize; ++i)
        worst = std::max(worst, std::abs(fast[i] - ref[i]));
      EXPECT_LE(worst, kFastVsRefDescriptor) << hwy::TargetName(target) << " " << x << "," << y;
    }
  }
  hwy::SetSupportedTargetsForTest(0);
}

TEST(HogDescriptor, ConstantImageIsZeroAndStepEdgeIsNot) {
  auto img = std::move(Image<uint8_t>::Create(64, 128).value());
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 64; ++x) img(x, y) = 77;
  std::vector<float> d;
  ASSERT_TRUE(HogDescriptor(img.cview(), 0, 0, d).ok());
  for (float v : d) ASSERT_EQ(v, 0.0f);
  // A vertical step edge: horizontal gradient (orientation 0), bins 8 and 0 share it equally.
  for (int y = 0; y < 128; ++y)
    for (int x = 32; x < 64; ++x) img(x, y) = 200;
  std::vector<double> ref;
  ASSERT_TRUE(HogDescriptor(img.cview(), 0, 0, d).ok());
  ASSERT_TRUE(ref::HogDescriptor(img.cview(), 0, 0, ref).ok());
  // Block bx = 3 (pixels 24..39) holds the edge in both cell columns.
  const int b = (3 * kHogBlocksY + 7) * kHogBlockValues;
  EXPECT_GT(d[b + 0], 0.1f);
  EXPECT_NEAR(d[b + 0], d[b + 8], 1e-6);
  for (int k = 1; k < 8; ++k) EXPECT_EQ(d[b + k], 0.0f);
  for (int i = 0; i < kHogDescriptorSize; ++i) ASSERT_NEAR(d[i], ref[i], kFastVsRefDescriptor);
}

TEST(HogWindowScores, FastMatchesReferenceAndIsWorkerIndependentOnEveryTarget) {
  const Image<Rgb8> img = RandomRgb(97, 170, 11);  // 5 x 6 windows, ragged edges
  const HogModel& model = DefaultPeopleHogModel();
  auto ref_scores = std::move(Image<double>::Create(5, 6).value());
  ASSERT_TRUE(ref::HogWindowScores(img.cview(), model, ref_scores.view()).ok());
  for (int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    std::vector<float> first;
    for (int workers : {1, 2, 4}) {
      auto ex = MakeEx(workers);
      auto s = std::move(Image<float>::Create(5, 6).value());
      ASSERT_TRUE(HogWindowScores(img.cview(), model, *ex, s.view()).ok());
      std::vector<float> flat;
      for (int j = 0; j < 6; ++j)
        for (int i = 0; i < 5; ++i) {
          flat.push_back(s(i, j));
          EXPECT_NEAR(s(i, j), ref_scores(i, j), kFastVsRefScore)
              << hwy::TargetName(target) << " " << i << "," << j;
        }
      if (first.empty()) first = flat;
      EXPECT_EQ(flat, first) << hwy::TargetName(target) << " " << workers << " workers";
    }
  }
  hwy::SetSupportedTargetsForTest(0);
}

// A grey image and the same image replicated to RGB give the same scores (the strongest channel
// of equal channels is the first) and the same detections; the grey overloads check too.
TEST(HogGrey, EqualsReplicatedRgb) {
  const Image<Rgb8> rgb0 = RandomRgb(90, 150, 5);
  auto grey = std::move(Image<uint8_t>::Create(90, 150).value());
  auto rgb = std::move(Image<Rgb8>::Create(90, 150).value());
  for (int y = 0; y < 150; ++y)
    for (int x = 0; x < 90; ++x)
      grey(x, y) = rgb0(x, y).g, rgb(x, y) = {rgb0(x, y).g, rgb0(x, y).g, rgb0(x, y).g};
  const HogModel& model = DefaultPeopleHogModel();
  auto ex = MakeEx(2);
  auto sg = std::move(Image<float>::Create(4, 3).value());
  auto sc = std::move(Image<float>::Create(4, 3).value());
  ASSERT_TRUE(HogWindowScores(grey.cview(), model, *ex, sg.view()).ok());
  ASSERT_TRUE(HogWindowScores(rgb.cview(), model, *ex, sc.view()).ok());
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 4; ++i) EXPECT_EQ(sg(i, j), sc(i, j));
  HogWorkspace ws;
  std::vector<HogDetection> dg, dc;
  const HogDetectOptions o{.hit_threshold = -3.0, .group_threshold = 0};  // every window
  ASSERT_TRUE(HogDetect(grey.cview(), model, o, *ex, dg, ws).ok());
  ASSERT_TRUE(HogDetect(rgb.cview(), model, o, *ex, dc, ws).ok());
  ASSERT_EQ(dg.size(), dc.size());
  for (size_t i = 0; i < dg.size(); ++i) EXPECT_EQ(dg[i].score, dc[i].score);
  // The workspace grows for a larger image and gives what a fresh one gives.
  const Image<Rgb8> big = RandomRgb(203, 301, 9);
  HogWorkspace fresh;
  std::vector<HogDetection> reused_det, fresh_det;
  ASSERT_TRUE(HogDetect(big.cview(), model, o, *ex, reused_det, ws).ok());
  ASSERT_TRUE(HogDetect(big.cview(), model, o, *ex, fresh_det, fresh).ok());
  ASSERT_EQ(reused_det.size(), fresh_det.size());
  for (size_t i = 0; i < fresh_det.size(); ++i) EXPECT_EQ(reused_det[i].score, fresh_det[i].score);
  std::vector<float> d;
  EXPECT_FALSE(HogDescriptor(grey.cview(), 0, 23, d).ok());
  EXPECT_FALSE(HogWindowScores(grey.cview(), model, *ex, ImageView<float>()).ok());
  EXPECT_FALSE(HogDetect(grey.cview(), model, {.upscale = 9}, *ex, dg, ws).ok());
}

TEST(HogWindowScores, BadArguments) {
  const HogModel& model = DefaultPeopleHogModel();
  auto ex = MakeEx(1);
  const Image<Rgb8> img = RandomRgb(80, 130, 1);
  auto s = std::move(Image<float>::Create(2, 1).value());  // 80x130 has 3x1 windows
  Status st = HogWindowScores(img.cview(), model, *ex, s.view());
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("scores must be 3x1"), std::string::npos) << st.message();
  const Image<Rgb8> small = RandomRgb(63, 130, 1);
  st = HogWindowScores(small.cview(), model, *ex, s.view());
  EXPECT_NE(st.message().find("at least the 64x128 window, got 63x130"), std::string::npos);
  HogModel wrong = model;
  wrong.weights.pop_back();
  st = HogWindowScores(img.cview(), wrong, *ex, s.view());
  EXPECT_NE(st.message().find("3780 weights"), std::string::npos) << st.message();
  std::vector<float> d;
  st = HogDescriptor(img.cview(), 17, 0, d);
  EXPECT_NE(st.message().find("must lie inside the 80x130 image"), std::string::npos);
  std::vector<double> dd;
  EXPECT_FALSE(ref::HogDescriptor(img.cview(), 0, 3, dd).ok());
  EXPECT_FALSE(ref::HogScore(model, dd).ok());
  auto rs = std::move(Image<double>::Create(2, 2).value());
  EXPECT_FALSE(ref::HogWindowScores(img.cview(), model, rs.view()).ok());
}

TEST(HogGroup, ClustersNeedMoreThanThresholdHits) {
  std::vector<HogDetection> hits = {
      {100, 100, 64, 128, 0.5},
      {104, 100, 64, 128, 1.5},
      {100, 104, 64, 128, 0.7},  // cluster
      {300, 50, 64, 128, 3.0},   // alone
  };
  std::vector<HogDetection> g;
  ASSERT_TRUE(GroupHogHits(hits, {.group_threshold = 2, .group_eps = 0.2}, g).ok());
  ASSERT_EQ(g.size(), 1u);
  EXPECT_NEAR(g[0].x, 304.0 / 3, 1e-12);
  EXPECT_NEAR(g[0].y, 304.0 / 3, 1e-12);
  EXPECT_EQ(g[0].score, 1.5);
  ASSERT_TRUE(GroupHogHits(hits, {.group_threshold = 0}, g).ok());  // 0: every hit, sorted by score
  ASSERT_EQ(g.size(), 4u);
  EXPECT_EQ(g[0].score, 3.0);
  EXPECT_FALSE(GroupHogHits(hits, {.group_threshold = -1}, g).ok());
  EXPECT_FALSE(GroupHogHits(hits, {.group_eps = 1.5}, g).ok());
  EXPECT_NE(CheckHogGroupOptions({.group_eps = 1.5}).message().find("group_eps"),
            std::string::npos);
  EXPECT_TRUE(CheckHogGroupOptions({}).ok());
  // The defaults are HogDetect's: grouping by hand gives what HogDetect's options would.
  const HogDetectOptions detect_defaults;
  EXPECT_EQ(HogGroupOptions{}.group_threshold, detect_defaults.group_threshold);
  EXPECT_EQ(HogGroupOptions{}.group_eps, detect_defaults.group_eps);
  hits.push_back({NAN, 0, 1, 1, 0});
  EXPECT_FALSE(GroupHogHits(hits, {.group_threshold = 2, .group_eps = 0.2}, g).ok());
}

TEST(HogDetect, BadArguments) {
  const HogModel& model = DefaultPeopleHogModel();
  auto ex = MakeEx(1);
  HogWorkspace ws;
  std::vector<HogDetection> det;
  const Image<Rgb8> small = RandomRgb(60, 120, 2);
  Status st = HogDetect(small.cview(), model, {}, *ex, det, ws);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("image 60x120"), std::string::npos) << st.message();
  EXPECT_TRUE(HogDetect(small.cview(), model, {.upscale = 1.1}, *ex, det, ws).ok());
  const Image<Rgb8> img = RandomRgb(64, 128, 2);
  struct Bad {
    HogDetectOptions o;
    const char* text;
  } bad[] = {
      {{.scale_step = 1.0}, "scale_step must be in (1, 4], got 1"},
      {{.upscale = 0.5}, "upscale must be in [1, 8], got 0.5"},
      {{.hit_threshold = INFINITY}, "hit_threshold must be finite"},
      {{.max_levels = 0}, "max_levels must be in [1, 256], got 0"},
      {{.group_threshold = -1}, "group_threshold must be >= 0, got -1"},
      {{.group_eps = 2}, "group_eps must be in [0, 1], got 2"},
      {{.schedule = static_cast<HogSchedule>(7)}, "schedule must be"},
  };
  for (const Bad& b : bad) {
    st = HogDetect(img.cview(), model, b.o, *ex, det, ws);
    ASSERT_FALSE(st.ok()) << b.text;
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(st.message().find(b.text), std::string::npos) << st.message();
  }
  HogModel wrong = model;
  wrong.weights.resize(100);
  st = HogDetect(img.cview(), wrong, {}, *ex, det, ws);
  EXPECT_NE(st.message().find("3780 weights (64x128 window), got 100"), std::string::npos);
  EXPECT_FALSE(HogDetect(ImageView<const Rgb8>(), model, {}, *ex, det, ws).ok());
}

// The same detections (bit for bit) for each worker count and both schedules, and the people in
// the image found: levels = the k >= 0 with scale_step^k <= min(w / 64, h / 128).
void ExpectWorkerCountAndScheduleIndependent(ImageView<const Rgb8> image,
                                             const std::vector<int>& worker_counts) {
  const double bound = std::min(image.width() / 64.0, image.height() / 128.0);
  int want_levels = 0;
  while (std::pow(1.05, want_levels) <= bound) ++want_levels;
  const HogModel& model = DefaultPeopleHogModel();
  std::vector<HogDetection> first;
  HogStats first_stats;
  for (HogSchedule sched : {HogSchedule::kScaleByScale, HogSchedule::kBfdh}) {
    for (int workers : worker_counts) {
      auto ex = MakeEx(workers);
      HogWorkspace ws;
      std::vector<HogDetection> det;
      HogStats stats;
      ASSERT_TRUE(HogDetect(image, model, {.schedule = sched}, *ex, det, ws, &stats).ok());
      if (first.empty()) {
        first = det, first_stats = stats;
        ASSERT_GE(det.size(), 1u);
        EXPECT_EQ(stats.levels, want_levels);
        continue;
      }
      ASSERT_EQ(det.size(), first.size()) << workers;
      for (size_t i = 0; i < det.size(); ++i) {
        EXPECT_EQ(det[i].x, first[i].x);
        EXPECT_EQ(det[i].y, first[i].y);
        EXPECT_EQ(det[i].w, first[i].w);
        EXPECT_EQ(det[i].score, first[i].score);
      }
      EXPECT_EQ(stats.hits, first_stats.hits);
      EXPECT_EQ(stats.windows, first_stats.windows);
    }
  }
  // A reused workspace gives the same result; the window box is the person box undone.
  auto ex = MakeEx(2);
  HogWorkspace ws;
  std::vector<HogDetection> a, b;
  ASSERT_TRUE(HogDetect(image, model, {.person_box = false}, *ex, a, ws).ok());
  ASSERT_TRUE(HogDetect(image, model, {.person_box = false}, *ex, b, ws).ok());
  ASSERT_EQ(a.size(), first.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].score, b[i].score);
    EXPECT_NEAR(first[i].x, a[i].x + 0.1 * a[i].w, 1e-9);
    EXPECT_NEAR(first[i].h, 0.8 * a[i].h, 1e-9);
  }
}

// A committed crop of TUD-Campus frame 8 (tests/data/people, 240x352, one person whole).
// 3 workers do not divide the work evenly; under qemu (about 6 s a detection) 1 and 3 only.
TEST(HogDetect, WorkerCountAndScheduleIndependentOnFixture) {
  auto file = ReadRgb8(parvis::testing::FixtureDir() + "/people/tud_campus_000008_crop.jpg");
  ASSERT_TRUE(file.ok()) << file.status().message();
  ExpectWorkerCountAndScheduleIndependent(file->cview(), parvis::testing::kUnderEmulation
                                                             ? std::vector<int>{1, 3}
                                                             : std::vector<int>{1, 2, 3, 4});
}

// The full 640x480 frame (28 levels: 1.05^27 = 3.73 <= 480 / 128 = 3.75 < 1.05^28).
TEST(HogDetect, WorkerCountAndScheduleIndependent) {
  PARVIS_REQUIRE_SHARED_DATA();
  auto file = ReadRgb8(kShared + "/people/tud_campus_000008.jpg");
  ASSERT_TRUE(file.ok()) << file.status().message();
  // Under qemu (scripts/test-aarch64.sh) one detection on the 640x480 image takes about 20 s
  // with the emulated SVE target: there the 384x480 sub-view x in [200, 584) that holds both
  // people (same 28 levels: the height bounds them) and 1 and 3 workers.
  auto view = parvis::testing::kUnderEmulation ? file->cview().SubView(200, 0, 384, 480)
                                               : Result<ImageView<const Rgb8>>(file->cview());
  ASSERT_TRUE(view.ok()) << view.status().ToString();
  ExpectWorkerCountAndScheduleIndependent(
      *view, parvis::testing::kUnderEmulation ? std::vector<int>{1, 3} : std::vector<int>{1, 2, 4});
}

}  // namespace
}  // namespace parvis
