// ReadHomography's file handling (issue 14): bounded, regular files only, bad tokens quoted.
// Also CornerRepeatability and the matrix parsing (moved here from features/harris_test.cc).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "parvis/core/executor.h"
#include "parvis/geometry/repeatability.h"
#include "parvis/io/image_io.h"
#include "test_util.h"

namespace parvis {
namespace {

TEST(ReadHomography, NotARegularFileIsInvalidArgumentWithoutBlocking) {
  parvis::testing::TempDir dir;
  EXPECT_EQ(ReadHomography(dir.path().string()).status().code(), StatusCode::kInvalidArgument);
  const std::string fifo = dir.File("H1to2p");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto f = ReadHomography(fifo);  // used to block forever in the ifstream read
  EXPECT_EQ(f.status().code(), StatusCode::kInvalidArgument) << f.status().ToString();
  EXPECT_NE(f.status().message().find("FIFO"), std::string::npos);
  EXPECT_EQ(ReadHomography("/dev/zero").status().code(), StatusCode::kInvalidArgument);
  // 9 numbers never need 64 KiB.
  parvis::testing::WriteText(dir.File("big"), "1 0 0 0 1 0 0 0 1" + std::string(70000, ' '));
  auto big = ReadHomography(dir.File("big"));
  EXPECT_EQ(big.status().code(), StatusCode::kInvalidArgument) << big.status().ToString();
}

TEST(ReadHomography, BadTokensAreQuotedCutAndNamed) {
  parvis::testing::TempDir dir;
  parvis::testing::WriteText(dir.File("nan"), "1 0 0 0 nan 0 0 0 1");
  auto nan = ReadHomography(dir.File("nan"));
  ASSERT_FALSE(nan.ok());
  EXPECT_EQ(nan.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(nan.status().message().find("number 5: \"nan\" is not a finite number"),
            std::string::npos)
      << nan.status().message();
  parvis::testing::WriteText(dir.File("huge"), "1 0 " + std::string(60000, '7') + "x 0 1 0 0 0 1");
  auto huge = ReadHomography(dir.File("huge"));
  ASSERT_FALSE(huge.ok());
  EXPECT_LT(huge.status().message().size(), 300u) << huge.status().message().substr(0, 300);
  EXPECT_NE(huge.status().message().find("(60001 bytes)"), std::string::npos);
}

TEST(Repeatability, IdentityShiftAndVisibility) {
  std::vector<HarrisCorner> a = {{10, 10, 1}, {50, 20, 1}, {95, 5, 1}};
  const Homography id = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  auto r = CornerRepeatability({a, 100, 100}, {a, 100, 100}, id);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->visible, 3);
  EXPECT_EQ(r->repeated, 3);
  EXPECT_EQ(r->repeatability, 1.0);
  // Shift by +10 in x: (95, 5) leaves a 100-wide image; (50, 20) -> (60, 20) is matched by a
  // corner 1.4 px away, (10, 10) -> (20, 10) has none within 1.5 px.
  const Homography shift = {1, 0, 10, 0, 1, 0, 0, 0, 1};
  std::vector<HarrisCorner> b = {{61, 21, 1}, {22, 10, 1}};
  r = CornerRepeatability({a, 100, 100}, {b, 100, 100}, shift);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->visible, 2);
  EXPECT_EQ(r->repeated, 1);
  EXPECT_DOUBLE_EQ(r->repeatability, 0.5);
  EXPECT_FALSE(CornerRepeatability({a, 0, 100}, {b, 100, 100}, id).ok());
  EXPECT_FALSE(CornerRepeatability({a, 100, 100}, {b, 100, 100}, id, {.tolerance_px = 0.0}).ok());
  EXPECT_FALSE(CheckRepeatabilityOptions({.tolerance_px = -1}).ok());
  EXPECT_TRUE(CheckRepeatabilityOptions({}).ok());
  // A wider tolerance finds the (10, 10) -> (20, 10) corner 2 px away.
  r = CornerRepeatability({a, 100, 100}, {b, 100, 100}, shift, {.tolerance_px = 2.5});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->repeated, 2);
}

TEST(Repeatability, ReadsOxfordFilesAndRejectsBadOnes) {
  parvis::testing::TempDir dir;
  parvis::testing::WriteText(dir.File("h"), "  1 0 2\n0 1 3\n0 0 1\n");
  auto h = ReadHomography(dir.File("h"));
  ASSERT_TRUE(h.ok());
  EXPECT_EQ((*h)[2], 2.0);
  EXPECT_EQ((*h)[5], 3.0);
  EXPECT_EQ(ReadHomography(dir.File("none")).status().code(), StatusCode::kNotFound);
  parvis::testing::WriteText(dir.File("short"), "1 0 0 0 1 0 0 0");
  EXPECT_NE(ReadHomography(dir.File("short")).status().message().find("got 8"),
            std::string::npos);
  parvis::testing::WriteText(dir.File("text"), "1 0 0 0 x 0 0 0 1");
  EXPECT_NE(ReadHomography(dir.File("text")).status().message().find("\"x\""),
            std::string::npos);
  parvis::testing::WriteText(dir.File("long"), "1 0 0 0 1 0 0 0 1 5");
  EXPECT_EQ(ReadHomography(dir.File("long")).status().code(), StatusCode::kDataLoss);
}

// An Oxford file as the dataset ships it (3 rows of %e numbers; boat img1 -> img2).
TEST(Repeatability, ReadsTheSharedOxfordFile) {
  PARVIS_REQUIRE_SHARED_DATA();
  auto boat = ReadHomography(parvis::testing::SharedDataDir() + "/oxford/boat/H1to2p");
  ASSERT_TRUE(boat.ok()) << boat.status().ToString();
  EXPECT_NEAR((*boat)[0], 0.85828552, 1e-9);
  EXPECT_NEAR((*boat)[5], 130.47838, 1e-5);
}

// The committed boat crops (tests/data/oxford: img1 and img2, zoom and rotation, and the crops'
// homography T2 * H * T1^-1): under that H the Harris corners of img1 repeat in img2 far more
// often than under the same H moved 3 px, which a wrong crop H or crop would not give.
TEST(Repeatability, BoatCropPairRepeatsUnderItsHomography) {
  const std::string dir = parvis::testing::FixtureDir() + "/oxford/";
  auto h = ReadHomography(dir + "boat_H1to2p_crop");
  ASSERT_TRUE(h.ok()) << h.status().ToString();
  auto img1 = ReadGrey8(dir + "boat_img1_crop.png");
  auto img2 = ReadGrey8(dir + "boat_img2_crop.png");
  ASSERT_TRUE(img1.ok()) << img1.status().ToString();
  ASSERT_TRUE(img2.ok()) << img2.status().ToString();
  auto ex = Executor::Create({.num_workers = 1});
  ASSERT_TRUE(ex.ok());
  const HarrisOptions o{.max_corners = 200, .subpixel = true};
  std::vector<HarrisCorner> c1, c2;
  ASSERT_TRUE(HarrisCorners(img1->cview(), o, **ex, c1).ok());
  ASSERT_TRUE(HarrisCorners(img2->cview(), o, **ex, c2).ok());
  const CornerImage a{c1, img1->width(), img1->height()};
  const CornerImage b{c2, img2->width(), img2->height()};
  auto right = CornerRepeatability(a, b, *h);
  ASSERT_TRUE(right.ok()) << right.status().ToString();
  Homography moved = *h;  // T(3, 0) * H: every projection 3 px to the right
  for (int i = 0; i < 3; ++i) moved[i] += 3 * moved[6 + i];
  auto wrong = CornerRepeatability(a, b, moved);
  ASSERT_TRUE(wrong.ok()) << wrong.status().ToString();
  std::printf(
      "[ Repeatability ] boat crops: %d of %d visible corners repeat under H, %d of %d "
      "under H moved 3 px\n",
      right->repeated, right->visible, wrong->repeated, wrong->visible);
  EXPECT_GT(right->repeated, 0);
  EXPECT_GT(right->repeatability, 2 * wrong->repeatability);
}

}  // namespace
}  // namespace parvis
