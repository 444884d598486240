// ReadHomography's file handling (issue 14): bounded, regular files only, bad tokens quoted.
// The matrix parsing itself is covered by harris_test.cc (Repeatability.*).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <string>

#include "parvis/features/repeatability.h"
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

}  // namespace
}  // namespace parvis
