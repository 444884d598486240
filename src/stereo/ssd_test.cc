// Tests of SSD stereo (parvis::StereoSsd) against its scalar reference (parvis::ref::StereoSsd)
// and of the reference itself against ref::BlockMatch and hand-made answers.
//
// Tolerance, stated once here and in docs/stereo-ssd.md: none. The fast path uses exact integer
// arithmetic, so every disparity (and the NaN pattern without fill, and the inconsistent-pixel
// count) must equal the reference's, on every compiled Highway target, for 1, 2 and 4 workers.
// Images are small (the suite also runs under ASan + UBSan): the reference is O(W H D w^2).
#include "parvis/stereo/ssd.h"

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "parvis/core/convert.h"
#include "parvis/io/image_io.h"
#include "parvis/stereo/block_match_ref.h"
#include "stereo/lr_check.h"

namespace parvis {
namespace {

std::unique_ptr<Executor> MakeExecutor(int workers) {
  auto ex = Executor::Create({.num_workers = workers});
  EXPECT_TRUE(ex.ok()) << ex.status().ToString();
  return std::move(*ex);
}

Image<uint8_t> Random(int w, int h, uint32_t seed, int lo = 0, int hi = 255) {
  Image<uint8_t> img = std::move(*Image<uint8_t>::Create(w, h));
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(lo, hi);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img(x, y) = static_cast<uint8_t>(u(rng));
  return img;
}

// right(x) = left(x + k): left x matches right x - k. The last k columns are fresh noise.
Image<uint8_t> Shifted(ImageView<const uint8_t> left, int k, uint32_t seed) {
  Image<uint8_t> right = Random(left.width(), left.height(), seed);
  for (int y = 0; y < left.height(); ++y)
    for (int x = 0; x + k < left.width(); ++x) right(x, y) = left(x + k, y);
  return right;
}

// A depth step in random texture: left columns x < edge show the background (disparity far),
// the rest a front block (disparity near > far), which hides part of the background in the
// right view: the left-right check and the multiple windows have something to do.
void StepPair(int w, int h, int edge, int far, int near, uint32_t seed, Image<uint8_t>* left,
              Image<uint8_t>* right) {
  const Image<uint8_t> back = Random(w + far, h, seed), front = Random(w + near, h, seed + 1);
  *left = Random(w, h, seed + 2);
  *right = Random(w, h, seed + 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) (*left)(x, y) = x < edge ? back(x, y) : front(x, y);
    // Right x shows the front block where its left position x + near is in the block.
    for (int x = 0; x < w; ++x) {
      (*right)(x, y) = x + near >= edge ? front(x + near, y) : back(x + far, y);
    }
  }
}

Image<float> NewImage(int w, int h) { return std::move(*Image<float>::Create(w, h)); }

// Equal as integers, NaN where the other is NaN.
int64_t CountDifferent(ImageView<const float> a, ImageView<const float> b) {
  int64_t n = 0;
  for (int y = 0; y < a.height(); ++y)
    for (int x = 0; x < a.width(); ++x) {
      const float u = a(x, y), v = b(x, y);
      n += !(u == v || (std::isnan(u) && std::isnan(v)));
    }
  return n;
}

class PerTarget {
 public:
  PerTarget() : targets_(hwy::SupportedAndGeneratedTargets()) {}
  ~PerTarget() { hwy::SetSupportedTargetsForTest(0); }
  PerTarget(const PerTarget&) = delete;
  PerTarget& operator=(const PerTarget&) = delete;
  const std::vector<int64_t>& targets() const { return targets_; }
  static void Select(int64_t target) { hwy::SetSupportedTargetsForTest(target); }

 private:
  std::vector<int64_t> targets_;
};

std::string Describe(const SsdOptions& o) {
  return "D=" + std::to_string(o.num_disparities) + " w=" + std::to_string(o.window) +
         (o.multi_window ? " mw5" : "") + (o.lr_check ? " lr" : "") +
         (o.lr_check && !o.fill ? " no-fill" : "");
}

// Every variant of the options at one (D, window).
std::vector<SsdOptions> Variants(int D, int window) {
  std::vector<SsdOptions> v;
  for (bool mw5 : {false, true}) {
    v.push_back({.num_disparities = D, .window = window, .multi_window = mw5});
    v.push_back({.num_disparities = D, .window = window, .multi_window = mw5, .lr_check = true});
    v.push_back({.num_disparities = D, .window = window, .multi_window = mw5, .lr_check = true,
                 .fill = false});
  }
  return v;
}

// Fast path on `ex` vs the reference: disparities, right map and stats all identical.
void ExpectMatchesReference(ImageView<const uint8_t> l, ImageView<const uint8_t> r,
                            const SsdOptions& o, Executor& ex, SsdWorkspace& ws,
                            const std::string& what) {
  const int w = l.width(), h = l.height();
  Image<float> want = NewImage(w, h), got = NewImage(w, h);
  Image<float> want_r = NewImage(w, h), got_r = NewImage(w, h);
  SsdStats want_s, got_s;
  const ImageView<float> no_view;
  ASSERT_TRUE(ref::StereoSsd(l, r, o, want.view(), &want_s,
                             o.lr_check ? want_r.view() : no_view)
                  .ok());
  const Status st =
      StereoSsd(l, r, o, ex, got.view(), ws, &got_s, o.lr_check ? got_r.view() : no_view);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(CountDifferent(want.cview(), got.cview()), 0) << what << " " << Describe(o);
  if (o.lr_check) {
    EXPECT_EQ(CountDifferent(want_r.cview(), got_r.cview()), 0) << what << " right map";
  }
  EXPECT_EQ(want_s.inconsistent_pixels, got_s.inconsistent_pixels) << what << " " << Describe(o);
}

TEST(SsdVsReference, EveryTargetOddWidthsPaddedStridesSubViews) {
  PerTarget per_target;
  auto ex = MakeExecutor(2);
  // Big images with a margin: sub-views have a padded stride and do not start on a row.
  Image<uint8_t> big_l, big_r;
  StepPair(80, 30, 37, 2, 6, 11, &big_l, &big_r);
  for (int64_t target : per_target.targets()) {
    PerTarget::Select(target);
    SCOPED_TRACE(hwy::TargetName(target));
    SsdWorkspace ws;  // reused across sizes and options on purpose
    // Image widths 5..66 (odd and even) and D = 1, 4, 16, 17: one lane to a partial fourth
    // vector on every target (1 to 16 u32 lanes), with the left-border band x < D.
    for (int w : {5, 9, 17, 33, 49, 66}) {
      for (int D : {1, 4, 16, 17}) {
        if (D >= w) continue;
        for (int window : {3, 5}) {
          if (window > w) continue;
          auto l = big_l.cview().SubView(1, 2, w, 13);
          auto r = big_r.cview().SubView(1, 2, w, 13);
          ASSERT_TRUE(l.ok() && r.ok());
          for (const SsdOptions& o : Variants(D, window)) {
            ExpectMatchesReference(*l, *r, o, *ex, ws, "w=" + std::to_string(w));
          }
        }
      }
    }
  }
}

// The fast path on every target against the reference, for each of `options` on one pair.
void ExpectEveryTargetMatchesReference(const Image<uint8_t>& l, const Image<uint8_t>& r,
                                       const std::vector<SsdOptions>& options,
                                       const std::string& what) {
  PerTarget per_target;
  auto ex = MakeExecutor(2);
  for (int64_t target : per_target.targets()) {
    PerTarget::Select(target);
    SCOPED_TRACE(hwy::TargetName(target));
    SsdWorkspace ws;
    for (const SsdOptions& o : options) {
      ExpectMatchesReference(l.cview(), r.cview(), o, *ex, ws, what);
    }
  }
}

// D > 64: no packed keys, so the right view is the second, mirrored pass (ssd.cc) instead of
// coming from the left pass's keys, on every target.
TEST(SsdVsReference, EveryTargetManyDisparitiesMirroredRightPass) {
  Image<uint8_t> l, r;
  StepPair(73, 9, 40, 4, 12, 31, &l, &r);
  ExpectEveryTargetMatchesReference(l, r, Variants(70, 3), "73x9");
}

// 5 windows with a ring of sum rows too large for one tile (ssd-inl.h, Mw5TileColumns: at
// D = 140, window 5, 150 columns need two tiles on every target), so the tile edges are
// matched against the reference. (With lr_check the stripe is one tile.)
TEST(SsdVsReference, EveryTargetFiveWindowColumnTiles) {
  Image<uint8_t> l, r;
  StepPair(150, 8, 70, 5, 20, 41, &l, &r);
  ExpectEveryTargetMatchesReference(
      l, r, {SsdOptions{.num_disparities = 140, .window = 5, .multi_window = true}}, "150x8");
}

TEST(SsdVsReference, HandMadeImages) {
  auto ex = MakeExecutor(2);
  SsdWorkspace ws;
  const int w = 40, h = 24;
  Image<uint8_t> constant = std::move(*Image<uint8_t>::Create(w, h));
  Image<uint8_t> step = std::move(*Image<uint8_t>::Create(w, h));
  Image<uint8_t> checker = std::move(*Image<uint8_t>::Create(w, h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      constant(x, y) = 77;
      step(x, y) = x < 19 ? 10 : 240;
      checker(x, y) = ((x / 3 + y / 3) % 2) ? 255 : 0;
    }
  Image<uint8_t> step_shifted = Shifted(step.cview(), 5, 3);
  Image<uint8_t> checker_shifted = Shifted(checker.cview(), 2, 4);
  const struct {
    const char* name;
    const Image<uint8_t>& l;
    const Image<uint8_t>& r;
  } cases[] = {{"constant", constant, constant},
               {"step edge", step, step_shifted},
               {"checkerboard", checker, checker_shifted},
               {"constant vs checkerboard", constant, checker}};
  for (const auto& c : cases) {
    for (int window : {3, 7}) {
      for (const SsdOptions& o : Variants(12, window)) {
        ExpectMatchesReference(c.l.cview(), c.r.cview(), o, *ex, ws, c.name);
      }
    }
  }
}

// The widest window on full-contrast content: every sum is near its maximum, so an
// overflow anywhere (column sums, window sums, the 5-window total) would show.
TEST(SsdVsReference, LargestWindowFullContrastNoOverflow) {
  auto ex = MakeExecutor(2);
  SsdWorkspace ws;
  const int w = 32, h = 31;
  Image<uint8_t> black = std::move(*Image<uint8_t>::Create(w, h));
  Image<uint8_t> white = std::move(*Image<uint8_t>::Create(w, h));
  Image<uint8_t> binary = Random(w, h, 5, 0, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      white(x, y) = 255;
      binary(x, y) = binary(x, y) ? 255 : 0;
    }
  Image<uint8_t> binary_r = Shifted(binary.cview(), 3, 6);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) binary_r(x, y) = binary_r(x, y) > 127 ? 255 : 0;
  for (const SsdOptions& o :
       {SsdOptions{.num_disparities = 4, .window = 31},
        SsdOptions{.num_disparities = 4, .window = 31, .multi_window = true, .lr_check = true}}) {
    ExpectMatchesReference(black.cview(), white.cview(), o, *ex, ws, "black vs white");
    ExpectMatchesReference(binary.cview(), binary_r.cview(), o, *ex, ws, "binary noise");
  }
}

// Bundled Tsukuba (grey), 5 windows with the left-right check: all of the fast path's pieces
// on a real image, against the reference.
TEST(SsdVsReference, TsukubaCrop) {
  const std::string dir = std::string(PARVIS_SOURCE_DIR) + "/data/middlebury/tsukuba/";
  auto l_rgb = ReadRgb8(dir + "left.png");
  auto r_rgb = ReadRgb8(dir + "right.png");
  ASSERT_TRUE(l_rgb.ok() && r_rgb.ok())
      << (l_rgb.ok() ? r_rgb.status() : l_rgb.status()).ToString();
  Image<uint8_t> l = std::move(*Image<uint8_t>::Create(l_rgb->width(), l_rgb->height()));
  Image<uint8_t> r = std::move(*Image<uint8_t>::Create(r_rgb->width(), r_rgb->height()));
  ASSERT_TRUE(RgbToGrey(l_rgb->cview(), l.view()).ok());
  ASSERT_TRUE(RgbToGrey(r_rgb->cview(), r.view()).ok());
  auto lc = l.cview().SubView(100, 100, 160, 96);
  auto rc = r.cview().SubView(100, 100, 160, 96);
  ASSERT_TRUE(lc.ok() && rc.ok());
  auto ex = MakeExecutor(2);
  SsdWorkspace ws;
  for (const SsdOptions& o :
       {SsdOptions{.num_disparities = 16, .window = 9},
        SsdOptions{.num_disparities = 16, .window = 9, .multi_window = true, .lr_check = true},
        SsdOptions{.num_disparities = 16, .window = 9, .lr_check = true, .fill = false}}) {
    ExpectMatchesReference(*lc, *rc, o, *ex, ws, "tsukuba crop");
  }
}

TEST(SsdDeterminism, SameBitsForOneTwoFourWorkersAndActiveWorkerChanges) {
  Image<uint8_t> l, r;
  StepPair(96, 70, 40, 3, 9, 21, &l, &r);
  for (const SsdOptions& o : Variants(20, 7)) {
    Image<float> first = NewImage(96, 70);
    {
      auto ex = MakeExecutor(1);
      ASSERT_TRUE(StereoSsd(l.cview(), r.cview(), o, *ex, first.view()).ok());
    }
    for (int workers : {2, 4}) {
      auto ex = MakeExecutor(workers);
      SsdWorkspace ws;
      for (int active = workers; active >= 1; --active) {
        ASSERT_TRUE(ex->SetActiveWorkers(active).ok());
        Image<float> got = NewImage(96, 70);
        ASSERT_TRUE(StereoSsd(l.cview(), r.cview(), o, *ex, got.view(), ws).ok());
        EXPECT_EQ(CountDifferent(first.cview(), got.cview()), 0)
            << Describe(o) << " workers " << workers << " active " << active;
      }
    }
  }
}

TEST(SsdKnownAnswer, ShiftedTextureGivesTheShiftAwayFromTheLeftBorder) {
  const int w = 64, h = 20, k = 7;
  Image<uint8_t> l = Random(w, h, 31);
  Image<uint8_t> r = Shifted(l.cview(), k, 32);
  auto ex = MakeExecutor(2);
  for (const SsdOptions& o : Variants(16, 5)) {
    Image<float> d = NewImage(w, h);
    SsdStats stats;
    ASSERT_TRUE(StereoSsd(l.cview(), r.cview(), o, *ex, d.view(), &stats).ok());
    // Exact match at d = k wherever the whole window (and its corners) sees matching content.
    const int margin = o.multi_window ? 4 : 2;
    for (int y = 0; y < h; ++y)
      for (int x = k + margin; x < w - k - margin; ++x)
        EXPECT_EQ(d(x, y), static_cast<float>(k)) << Describe(o) << " at " << x << "," << y;
  }
}

TEST(SsdLeftRight, FillGivesTheBackgroundAndNoFillGivesNan) {
  // Front block (disparity 8) right of column 30 over a background at disparity 2: the
  // occluded band left of the edge fails the check and is filled with the background 2.
  Image<uint8_t> l, r;
  StepPair(72, 16, 30, 2, 8, 41, &l, &r);
  auto ex = MakeExecutor(2);
  Image<float> filled = NewImage(72, 16), holes = NewImage(72, 16);
  SsdStats s_fill, s_holes;
  const SsdOptions fill{.num_disparities = 16, .window = 3, .lr_check = true};
  SsdOptions no_fill = fill;
  no_fill.fill = false;
  ASSERT_TRUE(StereoSsd(l.cview(), r.cview(), fill, *ex, filled.view(), &s_fill).ok());
  ASSERT_TRUE(StereoSsd(l.cview(), r.cview(), no_fill, *ex, holes.view(), &s_holes).ok());
  EXPECT_GT(s_fill.inconsistent_pixels, 0);
  EXPECT_EQ(s_fill.inconsistent_pixels, s_holes.inconsistent_pixels);
  int64_t nans = 0, background_fills = 0;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 72; ++x) {
      if (std::isnan(holes(x, y))) {
        ++nans;
        EXPECT_TRUE(std::isfinite(filled(x, y)));
        // Inside the background region the fill must choose the background disparity.
        if (x > 12 && x < 28) background_fills += filled(x, y) == 2.0f;
      } else {
        EXPECT_EQ(holes(x, y), filled(x, y));
      }
    }
  EXPECT_EQ(nans, s_holes.inconsistent_pixels);
  EXPECT_GT(background_fills, 0);
}

// The shared left-right check and fill (stereo/lr_check.h, also used by StereoCvf) against
// its rule stated pixel by pixel, on every target: widths 1 .. 3 x 16 + 1 and a wide row, runs
// of inconsistent pixels at both ends, none and all inconsistent, many disparities.
TEST(SsdLeftRight, CheckRowMatchesThePlainRuleOnEveryTarget) {
  PerTarget per_target;
  std::mt19937 rng(77);
  for (int64_t target : per_target.targets()) {
    PerTarget::Select(target);
    SCOPED_TRACE(hwy::TargetName(target));
    std::vector<int> widths;
    for (int w = 1; w <= 49; ++w) widths.push_back(w);
    widths.push_back(1283);
    for (int w : widths) {
      for (int kind = 0; kind < 5; ++kind) {
        // kind 0: random disparities 0..3 against a random right row (mixed runs); 1: right =
        // left's matches everywhere possible (few inconsistent); 2: nothing consistent;
        // 3: disparities up to w - 1; 4: long inconsistent runs.
        std::uniform_int_distribution<int> small(0, 3), any(0, w - 1), coin(0, 9);
        std::vector<int32_t> dl(w), dr(w), filled(w, -7), want(w);
        std::vector<uint8_t> ok(w, 9), want_ok(w);
        for (int x = 0; x < w; ++x) {
          dl[x] = kind == 3 ? any(rng) : small(rng);
          dr[x] = small(rng);
        }
        if (kind == 1) {
          for (int x = 0; x < w; ++x)
            if (x - dl[x] >= 0 && coin(rng) > 0) dr[x - dl[x]] = dl[x];
        } else if (kind == 2) {
          for (int x = 0; x < w; ++x) dr[x] = 1000;
        } else if (kind == 4) {
          for (int x = 0; x < w; ++x) dr[x] = (x / 23) % 2 ? dr[x] : 1000;
        }
        int64_t want_bad = 0;
        for (int x = 0; x < w; ++x) {
          want_ok[x] = x - dl[x] >= 0 && dr[x - dl[x]] == dl[x];
          want_bad += !want_ok[x];
        }
        for (int x = 0; x < w; ++x) {
          if (want_ok[x]) {
            want[x] = dl[x];
            continue;
          }
          int left = -1, right = -1;
          for (int k = x - 1; k >= 0 && left < 0; --k)
            if (want_ok[k]) left = dl[k];
          for (int k = x + 1; k < w && right < 0; ++k)
            if (want_ok[k]) right = dl[k];
          want[x] = left < 0 ? std::max(right, 0) : right < 0 ? left : std::min(left, right);
        }
        const int64_t bad =
            stereo_internal::LeftRightCheckRow(dl.data(), dr.data(), w, ok.data(), filled.data());
        ASSERT_EQ(bad, want_bad) << "w " << w << " kind " << kind;
        for (int x = 0; x < w; ++x) {
          ASSERT_EQ(ok[x], want_ok[x]) << "w " << w << " kind " << kind << " x " << x;
          ASSERT_EQ(filled[x], want[x]) << "w " << w << " kind " << kind << " x " << x;
        }
      }
    }
  }
}

TEST(RefSsd, PlainEqualsRefBlockMatchSsdForEveryWindow) {
  Image<uint8_t> l = Random(36, 33, 51);
  Image<uint8_t> r = Shifted(l.cview(), 4, 52);
  for (int window = 3; window <= 31; window += 4) {
    Image<float> a = NewImage(36, 33), b = NewImage(36, 33);
    ASSERT_TRUE(ref::StereoSsd(l.cview(), r.cview(), {.num_disparities = 9, .window = window},
                               a.view())
                    .ok());
    ASSERT_TRUE(ref::BlockMatch(l.cview(), r.cview(),
                                {.num_disparities = 9, .window = window,
                                 .cost = ref::BlockCost::kSsd},
                                b.view())
                    .ok());
    EXPECT_EQ(CountDifferent(a.cview(), b.cview()), 0) << "window " << window;
  }
}

TEST(RefSsd, MultiWindowHandComputed) {
  // One row pattern repeated on every row (so vertical windows only scale every cost by 3),
  // window 3, D = 3. Left: background B at x < 10, textured front F from x = 10. Right: the
  // front at disparity 0 (R = F for x >= 10), the background at disparity 2 (R(x) = B(x + 2)
  // for x < 8), and two occluded columns R(8) = 0, R(9) = 50. At the first front pixel x = 10
  // (per row, divided by 3):
  //  plain: S(10, 0) = (B9 - R9)^2 = 150^2 = 22500, S(10, 2) = (F10 - R8)^2 + (F11 - R9)^2 =
  //         100^2 + 10^2 = 10100, S(10, 1) >= (B9 - R8)^2 = 40000 -> d = 2 (wrong).
  //  5 windows (corners centred at x - 1 = 9 and x + 1 = 11): S(11, 0) = 0 twice, so
  //         C(0) = 22500; S(9, 2) = (F10 - R8)^2 = 10000 and S(11, 2) >= 10100, so
  //         C(2) = 10100 + 2 * 10000 = 30100; C(1) >= 40000 -> d = 0 (right).
  const int w = 16, h = 5;
  int row[w];
  int back[12];
  for (int u = 0; u < 12; ++u) back[u] = (u * 37 + 11) % 256;
  back[9] = 200;
  const int front[w] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 100, 60, 170, 20, 140, 90};
  Image<uint8_t> l = std::move(*Image<uint8_t>::Create(w, h));
  Image<uint8_t> r = std::move(*Image<uint8_t>::Create(w, h));
  for (int u = 0; u < w; ++u) row[u] = u < 10 ? back[u] : front[u];
  for (int y = 0; y < h; ++y) {
    for (int u = 0; u < w; ++u) {
      l(u, y) = static_cast<uint8_t>(row[u]);
      r(u, y) = static_cast<uint8_t>(u < 8 ? back[u + 2] : u == 8 ? 0 : u == 9 ? 50 : front[u]);
    }
  }
  auto ex = MakeExecutor(1);
  for (bool mw5 : {false, true}) {
    const SsdOptions o{.num_disparities = 3, .window = 3, .multi_window = mw5};
    Image<float> a = NewImage(w, h), b = NewImage(w, h);
    ASSERT_TRUE(ref::StereoSsd(l.cview(), r.cview(), o, a.view()).ok());
    ASSERT_TRUE(StereoSsd(l.cview(), r.cview(), o, *ex, b.view()).ok());
    EXPECT_EQ(CountDifferent(a.cview(), b.cview()), 0);
    for (int y = 0; y < h; ++y) EXPECT_EQ(a(10, y), mw5 ? 0.0f : 2.0f) << "row " << y;
  }
}

// ---- bad arguments: every public function ----

struct BadCase {
  const char* what;
  SsdOptions options;
  int w, h;
  const char* message_part;
};

TEST(SsdArguments, OptionsOutOfRangeFailWithTheArgumentNamed) {
  const BadCase cases[] = {
      {"D = 0", {.num_disparities = 0}, 40, 30, "num_disparities"},
      {"D = width", {.num_disparities = 40, .window = 3}, 40, 30, "num_disparities"},
      {"D > 1024", {.num_disparities = 1025, .window = 3}, 2000, 30, "num_disparities"},
      {"window even", {.num_disparities = 8, .window = 8}, 40, 30, "window must be odd"},
      {"window 1", {.num_disparities = 8, .window = 1}, 40, 30, "window must be odd"},
      {"window negative", {.num_disparities = 8, .window = -3}, 40, 30, "window must be odd"},
      {"window 33", {.num_disparities = 8, .window = 33}, 80, 80, "window must be odd"},
      {"window wider than image", {.num_disparities = 8, .window = 31}, 30, 40, "window"},
      {"window taller than image", {.num_disparities = 8, .window = 9}, 40, 8, "window"},
  };
  auto ex = MakeExecutor(1);
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.what);
    const Status st = CheckSsdOptions(c.options, c.w, c.h);
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(st.message().find(c.message_part), std::string::npos) << st.message();
    EXPECT_NE(st.message().find("StereoSsd"), std::string::npos) << st.message();
    Image<uint8_t> l = std::move(*Image<uint8_t>::Create(c.w, c.h));
    Image<float> d = NewImage(c.w, c.h);
    const Status fast = StereoSsd(l.cview(), l.cview(), c.options, *ex, d.view());
    EXPECT_EQ(fast.code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(fast.message(), st.message());
    const Status slow = ref::StereoSsd(l.cview(), l.cview(), c.options, d.view());
    EXPECT_EQ(slow.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(slow.message().find("ref::StereoSsd: "), std::string::npos) << slow.message();
    EXPECT_NE(slow.message().find(c.message_part), std::string::npos) << slow.message();
  }
  EXPECT_EQ(CheckSsdOptions({}, 0, 10).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(CheckSsdOptions({.num_disparities = 8, .window = 31}, 31, 31).ok());
  EXPECT_TRUE(CheckSsdOptions({.num_disparities = 1024, .window = 3}, 1025, 3).ok());
}

TEST(SsdArguments, ImagesAndOutputsFailWithTheArgumentNamed) {
  auto ex = MakeExecutor(1);
  Image<uint8_t> a = std::move(*Image<uint8_t>::Create(40, 30));
  Image<uint8_t> b = std::move(*Image<uint8_t>::Create(41, 30));
  Image<float> d = NewImage(40, 30), d_small = NewImage(40, 29);
  const SsdOptions o{.num_disparities = 8, .window = 5};
  SsdOptions lr = o;
  lr.lr_check = true;
  SsdWorkspace ws;
  const struct {
    const char* what;
    Status fast, slow;
    const char* part;
  } cases[] = {
      {"empty left", StereoSsd(ImageView<const uint8_t>(), a.cview(), o, *ex, d.view()),
       ref::StereoSsd(ImageView<const uint8_t>(), a.cview(), o, d.view()), "left image is empty"},
      {"size mismatch", StereoSsd(a.cview(), b.cview(), o, *ex, d.view()),
       ref::StereoSsd(a.cview(), b.cview(), o, d.view()), "right image size 41x30"},
      {"disparity size", StereoSsd(a.cview(), a.cview(), o, *ex, d_small.view()),
       ref::StereoSsd(a.cview(), a.cview(), o, d_small.view()), "disparity size 40x29"},
      {"right map without lr_check",
       StereoSsd(a.cview(), a.cview(), o, *ex, d.view(), ws, nullptr, d.view()),
       ref::StereoSsd(a.cview(), a.cview(), o, d.view(), nullptr, d.view()),
       "right_disparity is only computed with lr_check"},
      {"right map size",
       StereoSsd(a.cview(), a.cview(), lr, *ex, d.view(), ws, nullptr, d_small.view()),
       ref::StereoSsd(a.cview(), a.cview(), lr, d.view(), nullptr, d_small.view()),
       "right_disparity size 40x29"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    EXPECT_EQ(c.fast.code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(c.slow.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(c.fast.message().find(c.part), std::string::npos) << c.fast.message();
    EXPECT_NE(c.slow.message().find(c.part), std::string::npos) << c.slow.message();
  }
}

TEST(SsdWorkspace, ReuseAcrossSizesAndOptionsMatchesFreshWorkspaces) {
  auto ex = MakeExecutor(2);
  SsdWorkspace shared;
  struct Frame {
    int w, h;
    SsdOptions o;
  } frames[] = {{64, 40, {.num_disparities = 16, .window = 9}},
                {30, 20, {.num_disparities = 4, .window = 3, .multi_window = true}},
                {70, 50, {.num_disparities = 33, .window = 5, .lr_check = true}},
                {64, 40, {.num_disparities = 16, .window = 9, .multi_window = true}}};
  uint32_t seed = 60;
  for (const Frame& f : frames) {
    Image<uint8_t> l = Random(f.w, f.h, seed++);
    Image<uint8_t> r = Shifted(l.cview(), 3, seed++);
    Image<float> a = NewImage(f.w, f.h), b = NewImage(f.w, f.h);
    ASSERT_TRUE(StereoSsd(l.cview(), r.cview(), f.o, *ex, a.view(), shared).ok());
    ASSERT_TRUE(StereoSsd(l.cview(), r.cview(), f.o, *ex, b.view()).ok());
    EXPECT_EQ(CountDifferent(a.cview(), b.cview()), 0) << Describe(f.o);
  }
}

}  // namespace
}  // namespace parvis
