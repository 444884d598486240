// Harris corners: every compiled Highway target against ref::HarrisCorners / ref::HarrisResponse
// bit for bit (tolerance: none; the contract's 1e-5-of-the-maximum bound is therefore met with
// 0), over widths 3..49, padded strides and sub-views, seeded random content, hand-made cases
// (constant, step edge, checkerboard, a square), both windows, NMS radii 1..3, sub-pixel on and
// off, max_corners; 1, 2 and 4 workers; every bad argument (repeatability and the H reader:
// src/geometry/repeatability_test.cc).
#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "parvis/io/image_io.h"
#include "parvis/features/harris.h"
#include "test_util.h"

namespace parvis {
namespace {

Image<uint8_t> Random(int w, int h, uint32_t seed, int smooth = 0) {
  Image<uint8_t> img = std::move(*Image<uint8_t>::Create(w, h));
  std::mt19937 rng(seed);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img(x, y) = static_cast<uint8_t>(rng());
  for (int it = 0; it < smooth; ++it) {  // a little blur: corners with structure, fewer ties
    Image<uint8_t> t = img.Clone();
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        int s = 0;
        for (int d = -1; d <= 1; ++d) s += t(std::clamp(x + d, 0, w - 1), y);
        img(x, y) = static_cast<uint8_t>(s / 3);
      }
  }
  return img;
}

Image<uint8_t> Pattern(int w, int h, int kind) {
  Image<uint8_t> img = std::move(*Image<uint8_t>::Create(w, h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t v = 0;
      if (kind == 0) v = 128;                                         // constant
      if (kind == 1) v = x < w / 2 ? 20 : 230;                        // step edge
      if (kind == 2) v = ((x / 4) + (y / 4)) % 2 ? 240 : 10;          // checkerboard
      if (kind == 3) v = (x >= w / 4 && x < 3 * w / 4 && y >= h / 4 && y < 3 * h / 4) ? 200 : 30;
      img(x, y) = v;
    }
  return img;
}

class PerTarget {
 public:
  PerTarget() : targets_(hwy::SupportedAndGeneratedTargets()) {}
  ~PerTarget() { hwy::SetSupportedTargetsForTest(0); }
  const std::vector<int64_t>& targets() const { return targets_; }
  static void Select(int64_t t) { hwy::SetSupportedTargetsForTest(t); }

 private:
  std::vector<int64_t> targets_;
};

std::unique_ptr<Executor> MakeEx(int n) { return std::move(*Executor::Create({.num_workers = n})); }

std::string Describe(const HarrisOptions& o) {
  return "window=" + std::to_string(o.window) + " r=" + std::to_string(o.nms_radius) +
         " k=" + std::to_string(o.k) + " rel=" + std::to_string(o.relative_threshold) +
         " max=" + std::to_string(o.max_corners) + (o.subpixel ? " subpixel" : "");
}

void ExpectSame(const std::vector<HarrisCorner>& want, const std::vector<HarrisCorner>& got,
                const std::string& what) {
  ASSERT_EQ(want.size(), got.size()) << what;
  for (size_t i = 0; i < want.size(); ++i) {
    ASSERT_EQ(want[i].x, got[i].x) << what << " corner " << i;
    ASSERT_EQ(want[i].y, got[i].y) << what << " corner " << i;
    ASSERT_EQ(want[i].response, got[i].response) << what << " corner " << i;
  }
}

// Fast path (1 worker) == reference: corners, stats and the response map.
void CheckAgainstRef(ImageView<const uint8_t> img, const HarrisOptions& o, Executor& ex,
                     const std::string& what) {
  std::vector<HarrisCorner> want, got;
  HarrisStats ws, gs;
  ASSERT_TRUE(ref::HarrisCorners(img, o, want, &ws).ok());
  ASSERT_TRUE(HarrisCorners(img, o, ex, got, &gs).ok());
  ExpectSame(want, got, what + " " + Describe(o));
  EXPECT_EQ(ws.max_response, gs.max_response) << what;
  EXPECT_EQ(ws.threshold, gs.threshold) << what;
  EXPECT_EQ(ws.above_threshold, gs.above_threshold) << what;
  Image<double> rw = std::move(*Image<double>::Create(img.width(), img.height()));
  Image<double> rg = std::move(*Image<double>::Create(img.width(), img.height()));
  ASSERT_TRUE(ref::HarrisResponse(img, o, rw.view()).ok());
  ASSERT_TRUE(HarrisResponse(img, o, ex, rg.view()).ok());
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x)
      ASSERT_EQ(rw(x, y), rg(x, y)) << what << " response at " << x << "," << y;
}

TEST(Harris, EveryTargetMatchesTheReferenceOverWidths) {
  PerTarget pt;
  auto ex = MakeEx(1);
  for (int64_t t : pt.targets()) {
    PerTarget::Select(t);
    for (int w = 5; w <= 49; w += 4) {
      const Image<uint8_t> img = Random(w, 21, 100 + w, 1);
      for (int window : {3, 5}) {
        CheckAgainstRef(img.cview(), {.window = window, .relative_threshold = 0.0}, *ex,
                        std::string(hwy::TargetName(t)) + " w=" + std::to_string(w));
      }
    }
    // The smallest images: window x window.
    for (int window : {3, 5}) {
      const Image<uint8_t> img = Random(window, window, 7);
      CheckAgainstRef(img.cview(), {.window = window, .relative_threshold = 0}, *ex,
                      std::string(hwy::TargetName(t)) + " tiny");
    }
  }
}

TEST(Harris, OptionsAndPatternsMatchTheReference) {
  PerTarget pt;
  auto ex = MakeEx(1);
  for (int64_t t : pt.targets()) {
    PerTarget::Select(t);
    const std::string tn = hwy::TargetName(t);
    std::vector<Image<uint8_t>> imgs;
    for (int kind = 0; kind < 4; ++kind) imgs.push_back(Pattern(37, 29, kind));
    imgs.push_back(Random(70, 45, 3, 2));
    for (size_t i = 0; i < imgs.size(); ++i)
      for (int window : {3, 5})
        for (int r : {1, 2, 3})
          for (bool sub : {false, true}) {
            HarrisOptions o{.window = window, .nms_radius = r, .subpixel = sub};
            CheckAgainstRef(imgs[i].cview(), o, *ex, tn + " image " + std::to_string(i));
          }
    HarrisOptions o{.window = 5, .k = 0.06, .threshold = 1e-7, .relative_threshold = 0.05,
                    .max_corners = 7};
    CheckAgainstRef(imgs.back().cview(), o, *ex, tn + " max_corners");
  }
}

TEST(Harris, PaddedStridesAndSubViews) {
  auto ex = MakeEx(1);
  const Image<uint8_t> big = Random(90, 70, 11, 1);
  for (int x0 : {0, 1, 3}) {
    auto sub = big.cview().SubView(x0, 2, 41, 33);
    ASSERT_TRUE(sub.ok());
    CheckAgainstRef(*sub, {.window = 3}, *ex, "subview x0=" + std::to_string(x0));
    CheckAgainstRef(*sub, {.window = 5, .nms_radius = 2, .subpixel = true}, *ex, "subview");
  }
}

// The 160x120 crop at (300, 250) of Oxford boat img1 (tests/data/oxford/boat_img1_crop.png).
TEST(Harris, BoatCropMatchesTheReference) {
  auto crop = ReadGrey8(parvis::testing::FixtureDir() + "/oxford/boat_img1_crop.png");
  ASSERT_TRUE(crop.ok()) << crop.status().message();
  ASSERT_EQ(crop->width(), 160);
  ASSERT_EQ(crop->height(), 120);
  auto ex = MakeEx(2);
  for (int window : {3, 5}) {
    CheckAgainstRef(crop->cview(), {.window = window, .max_corners = 100, .subpixel = true}, *ex,
                    "boat");
  }
}

// The same crop as a sub-view of the full image (the view's stride is the image's).
TEST(Harris, BoatSubViewMatchesTheReference) {
  PARVIS_REQUIRE_SHARED_DATA();
  auto img = ReadGrey8(parvis::testing::SharedDataDir() + "/oxford/boat/img1.png");
  ASSERT_TRUE(img.ok()) << img.status().message();
  auto crop = img->cview().SubView(300, 250, 160, 120);
  ASSERT_TRUE(crop.ok());
  auto ex = MakeEx(2);
  for (int window : {3, 5}) {
    CheckAgainstRef(*crop, {.window = window, .max_corners = 100, .subpixel = true}, *ex, "boat");
  }
}

TEST(Harris, SameResultForOneTwoAndFourWorkers) {
  const Image<uint8_t> img = Random(133, 150, 5, 1);  // 3 stripes of 64 rows, the last short
  for (int window : {3, 5}) {
    const HarrisOptions o{.window = window, .relative_threshold = 0, .nms_radius = 2,
                          .subpixel = true};
    std::vector<HarrisCorner> c1;
    HarrisWorkspace ws;
    ASSERT_TRUE(HarrisCorners(img.cview(), o, *MakeEx(1), c1, ws).ok());
    EXPECT_GT(c1.size(), 100u);
    for (int n : {2, 4}) {
      std::vector<HarrisCorner> cn;
      ASSERT_TRUE(HarrisCorners(img.cview(), o, *MakeEx(n), cn, ws).ok());  // reused workspace
      ExpectSame(c1, cn, "workers " + std::to_string(n));
    }
  }
}

// Many stripes (5 of 64 rows at 300, the last short) and both sides of the serial cut
// (128x128 runs on the calling thread): the per-stripe pre-filter, the max_corners trim of each
// stripe and the pairwise merge against the reference, for 1, 2 and 4 workers, with one
// workspace and one output vector reused across calls (the merge swaps buffers).
TEST(Harris, StripeMergeAndMaxCornersMatchTheReference) {
  const Image<uint8_t> tall = Random(90, 300, 9, 2), small = Random(128, 128, 4, 1);
  // 6x6 checkerboard: hundreds of exactly equal responses, ordered by y then x alone.
  Image<uint8_t> board = std::move(*Image<uint8_t>::Create(150, 200));
  for (int y = 0; y < 200; ++y)
    for (int x = 0; x < 150; ++x) board(x, y) = ((x / 6 + y / 6) % 2) ? 230 : 10;
  HarrisWorkspace ws;
  std::vector<HarrisCorner> got;
  for (const Image<uint8_t>* img : {&tall, &small, const_cast<const Image<uint8_t>*>(&board)})
    for (int workers : {1, 2, 4}) {
      auto ex = MakeEx(workers);
      for (int max_corners : {0, 1, 37, 400})
        for (double rel : {0.0, 0.01, 0.3}) {
          const HarrisOptions o{.relative_threshold = rel, .max_corners = max_corners,
                                .subpixel = max_corners == 37};
          std::vector<HarrisCorner> want;
          HarrisStats ws_ref, ws_got;
          ASSERT_TRUE(ref::HarrisCorners(img->cview(), o, want, &ws_ref).ok());
          ASSERT_TRUE(HarrisCorners(img->cview(), o, *ex, got, ws, &ws_got).ok());
          const std::string what = std::to_string(img->height()) + " rows, " +
                                   std::to_string(workers) + " workers, " + Describe(o);
          ExpectSame(want, got, what);
          EXPECT_EQ(ws_ref.above_threshold, ws_got.above_threshold) << what;
          EXPECT_EQ(ws_ref.threshold, ws_got.threshold) << what;
        }
    }
}

TEST(Harris, HandMadeCases) {
  auto ex = MakeEx(1);
  std::vector<HarrisCorner> c;
  HarrisStats st;
  // Constant: R = 0 everywhere, no corner.
  ASSERT_TRUE(HarrisCorners(Pattern(40, 30, 0).cview(), {}, *ex, c, &st).ok());
  EXPECT_TRUE(c.empty());
  EXPECT_EQ(st.max_response, 0.0);
  // A straight step edge: det = 0 on the edge, R <= 0, no corner.
  ASSERT_TRUE(HarrisCorners(Pattern(40, 30, 1).cview(), {}, *ex, c, &st).ok());
  EXPECT_TRUE(c.empty());
  EXPECT_LE(st.max_response, 0.0);
  // A bright square on dark: exactly four corners, one near each corner of the square
  // (x in {10, 29}, y in {7, 22} for the 40x30 image; the strongest pixel is just inside or
  // outside, within 1 px), all of the same strength by symmetry up to rounding.
  ASSERT_TRUE(HarrisCorners(Pattern(40, 30, 3).cview(), {.window = 3}, *ex, c, &st).ok());
  ASSERT_EQ(c.size(), 4u);
  for (const HarrisCorner& k : c) {
    const double cx = k.x < 20 ? 10 : 29.5, cy = k.y < 15 ? 7 : 22.5;
    EXPECT_LE(std::abs(k.x - cx), 1.5) << k.x << "," << k.y;
    EXPECT_LE(std::abs(k.y - cy), 1.5) << k.x << "," << k.y;
    EXPECT_NEAR(k.response, c[0].response, 1e-9 * c[0].response);
  }
  EXPECT_EQ(st.above_threshold, 4);
  // Sorted by response, max_corners cuts the tail.
  ASSERT_TRUE(HarrisCorners(Random(64, 64, 9, 1).cview(), {.max_corners = 10}, *ex, c, &st).ok());
  ASSERT_EQ(c.size(), 10u);
  for (size_t i = 1; i < c.size(); ++i) EXPECT_GE(c[i - 1].response, c[i].response);
  EXPECT_EQ(c[0].response, st.max_response);
  EXPECT_GT(st.above_threshold, 10);
}

TEST(Harris, RejectsBadArguments) {
  auto ex = MakeEx(1);
  const Image<uint8_t> img = Random(20, 20, 1);
  std::vector<HarrisCorner> c;
  struct Case {
    HarrisOptions o;
    const char* needle;
  };
  const Case cases[] = {
      {{.window = 4}, "window must be 3 or 5, got 4"},
      {{.window = 7}, "window must be 3 or 5, got 7"},
      {{.k = -0.1}, "k must be in [0, 0.25), got -0.1"},
      {{.k = 0.25}, "k must be in [0, 0.25), got 0.25"},
      {{.k = NAN}, "k must be in [0, 0.25)"},
      {{.threshold = -1}, "threshold must be finite and >= 0, got -1"},
      {{.threshold = INFINITY}, "threshold must be finite"},
      {{.relative_threshold = 1.5}, "relative_threshold must be in [0, 1], got 1.5"},
      {{.nms_radius = 0}, "nms_radius must be in [1, 32], got 0"},
      {{.nms_radius = 33}, "nms_radius must be in [1, 32], got 33"},
      {{.max_corners = -1}, "max_corners must be >= 0 (0 = all), got -1"},
  };
  for (const Case& cs : cases) {
    const Status a = HarrisCorners(img.cview(), cs.o, *ex, c);
    const Status b = ref::HarrisCorners(img.cview(), cs.o, c);
    Image<double> resp = std::move(*Image<double>::Create(20, 20));
    for (const Status& st : {a, b}) {
      EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << cs.needle;
      EXPECT_NE(st.message().find(cs.needle), std::string::npos) << st.message();
    }
    EXPECT_NE(HarrisResponse(img.cview(), cs.o, *ex, resp.view()).message().find(cs.needle),
              std::string::npos);
    EXPECT_FALSE(ref::HarrisResponse(img.cview(), cs.o, resp.view()).ok());
  }
  // Images: empty, 1x1, smaller than the window.
  const Image<uint8_t> one = Random(1, 1, 1), small = Random(4, 9, 1);
  for (const Status& st :
       {HarrisCorners(ImageView<const uint8_t>(), {}, *ex, c),
        HarrisCorners(one.cview(), {}, *ex, c), ref::HarrisCorners(one.cview(), {}, c),
        HarrisCorners(small.cview(), {.window = 5}, *ex, c)}) {
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(st.message().find("image must be at least window x window"), std::string::npos)
        << st.message();
  }
  // Response map of the wrong size.
  Image<double> wrong = std::move(*Image<double>::Create(19, 20));
  for (const Status& st : {HarrisResponse(img.cview(), {}, *ex, wrong.view()),
                           ref::HarrisResponse(img.cview(), {}, wrong.view())}) {
    EXPECT_NE(st.message().find("response size 19x20 must equal image size 20x20"),
              std::string::npos)
        << st.message();
  }
}

}  // namespace
}  // namespace parvis
