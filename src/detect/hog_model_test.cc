// LoadHogModel / ParseHogModel input handling (issue 14): bounded reads, regular files only,
// bad tokens quoted and cut, no unbounded growth on a file of numbers.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <string>

#include "parvis/detect/hog.h"
#include "test_util.h"

namespace parvis {
namespace {

TEST(HogModelFile, NotARegularFileIsInvalidArgumentWithoutBlocking) {
  parvis::testing::TempDir dir;
  auto d = LoadHogModel(dir.path().string());
  EXPECT_EQ(d.status().code(), StatusCode::kInvalidArgument) << d.status().ToString();
  EXPECT_NE(d.status().message().find("HOG model"), std::string::npos);
  const std::string fifo = dir.File("model.txt");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(LoadHogModel(fifo).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(LoadHogModel("/dev/zero").status().code(), StatusCode::kInvalidArgument);
  auto missing = LoadHogModel(dir.File("none.txt"));
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("none.txt"), std::string::npos);
}

TEST(HogModelFile, BadTokensAreQuotedAndCut) {
  auto inf = ParseHogModel("0.5\ninf\n", "m");
  ASSERT_FALSE(inf.ok());
  EXPECT_NE(inf.status().message().find("m: line 2: \"inf\" is not a finite number"),
            std::string::npos)
      << inf.status().message();
  // Finite as a double but not as a float (the weights are floats): refused, not made inf.
  auto big = ParseHogModel("1e39\n", "m");
  ASSERT_FALSE(big.ok());
  EXPECT_NE(big.status().message().find("\"1e39\" is not a finite number"), std::string::npos);
  auto huge = ParseHogModel(std::string(5 << 20, '1') + "z\n", "m");
  ASSERT_FALSE(huge.ok());
  EXPECT_LT(huge.status().message().size(), 300u);
  EXPECT_NE(huge.status().message().find("bytes)"), std::string::npos);
  auto ctl = ParseHogModel("0.5\x1b[2J\n", "m");
  ASSERT_FALSE(ctl.ok());
  EXPECT_EQ(ctl.status().message().find('\x1b'), std::string::npos);
}

TEST(HogModelFile, StopsAtTheFirstSurplusNumber) {
  std::string text;
  for (int i = 0; i < kHogDescriptorSize + 2; ++i) text += "0.5\n";
  auto m = ParseHogModel(text, "m");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(m.status().message().find("line 3782 holds one more"), std::string::npos)
      << m.status().message();
}

}  // namespace
}  // namespace parvis
