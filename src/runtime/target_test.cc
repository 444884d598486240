#include "parvis/runtime/target.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <limits>
#include <string>

#include "test_util.h"

namespace parvis::rtm {
namespace {

TEST(TargetSchedule, ParsesCommentsBlankLinesAndCommas) {
  auto s = ParseTargetSchedule("# time fps\n0 10\n\n5.5, 20  # faster\n  12 7.5\n", "t.txt");
  ASSERT_TRUE(s.ok()) << s.status().message();
  ASSERT_EQ(s->size(), 3u);
  EXPECT_EQ((*s)[1].time_s, 5.5);
  EXPECT_EQ((*s)[1].target_fps, 20);
  EXPECT_EQ(TargetAt(*s, -1), 10);  // before the start: the first target
  EXPECT_EQ(TargetAt(*s, 0), 10);
  EXPECT_EQ(TargetAt(*s, 5.49), 10);
  EXPECT_EQ(TargetAt(*s, 5.5), 20);
  EXPECT_EQ(TargetAt(*s, 100), 7.5);
}

TEST(TargetSchedule, RefusesBrokenLinesNamingThem) {
  struct Case {
    const char* text;
    const char* expect;
  } cases[] = {
      {"", "no \"TIME_S FPS\" line"},
      {"# only a comment\n", "no \"TIME_S FPS\" line"},
      {"1 10\n", "t.txt:1: the first time must be 0"},
      {"0 10\n0 12\n", "t.txt:2: times must increase"},
      {"0 10\n5 12\n3 1\n", "t.txt:3: times must increase"},
      {"0 0\n", "t.txt:1: the target must be in [0.001, 1e+06] fps, got \"0\""},
      {"0 -3\n", "t.txt:1: the target must be in"},
      {"0 nan\n", "t.txt:1: the target \"nan\" is not a finite number"},
      {"0 inf\n", "t.txt:1: the target \"inf\" is not a finite number"},
      {"nan 10\n", "t.txt:1: the time \"nan\" is not a finite number"},
      {"0 1e400\n", "t.txt:1: the target \"1e400\" is not a finite number"},
      // Issue 14: 1e-300 fps used to overflow the deadline arithmetic downstream.
      {"0 1e-300\n", "t.txt:1: the target must be in [0.001, 1e+06] fps, got \"1e-300\""},
      {"0 10\n5 0.0009\n", "t.txt:2: the target must be in"},
      {"0 1e7\n", "t.txt:1: the target must be in"},
      {"0 10\n-1 5\n", "t.txt:2: the time must be in [0, 1e+07] s"},
      {"0 10\n1e8 5\n", "t.txt:2: the time must be in [0, 1e+07] s"},
      {"0\n", "t.txt:1: expected \"TIME_S FPS\""},
      {"0 10 3\n", "t.txt:1: expected \"TIME_S FPS\""},
      {"0 ten\n", "t.txt:1: expected two numbers"},
      {"0 10x\n", "t.txt:1: expected two numbers"},
  };
  for (const Case& c : cases) {
    auto s = ParseTargetSchedule(c.text, "t.txt");
    ASSERT_FALSE(s.ok()) << c.text;
    EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.status().message().find(c.expect), std::string::npos)
        << c.text << " -> " << s.status().message();
  }
}

TEST(TargetSchedule, RangeEndsAreAcceptedAndHugeValuesEchoedCut) {
  auto s = ParseTargetSchedule("0 0.001\n1 1e6\n10000000 1\n", "t.txt");
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_EQ((*s)[0].target_fps, kMinTargetFps);
  EXPECT_EQ((*s)[1].target_fps, kMaxTargetFps);
  EXPECT_EQ((*s)[2].time_s, kMaxScheduleTimeS);
  // A 5 MB bad value is quoted and cut, not echoed whole.
  auto big = ParseTargetSchedule("0 " + std::string(5 << 20, '7') + "x\n", "t.txt");
  ASSERT_FALSE(big.ok());
  EXPECT_LT(big.status().message().size(), 300u);
  EXPECT_NE(big.status().message().find("bytes)"), std::string::npos) << big.status().message();
  auto line = ParseTargetSchedule("0 10 " + std::string(5 << 20, 'z') + "\n", "t.txt");
  ASSERT_FALSE(line.ok());
  EXPECT_LT(line.status().message().size(), 300u);
  // A control byte in a value is escaped: the message stays one line.
  auto ctl = ParseTargetSchedule("0 1\x1b[2J\n", "t.txt");
  ASSERT_FALSE(ctl.ok());
  EXPECT_EQ(ctl.status().message().find('\x1b'), std::string::npos);
}

TEST(TargetSchedule, TooManyPointsAreRefused) {
  std::string text;
  for (size_t i = 0; i <= kMaxSchedulePoints; ++i) text += std::to_string(i) + " 10\n";
  auto s = ParseTargetSchedule(text, "t.txt");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("more than 100000 points"), std::string::npos)
      << s.status().message();
}

TEST(TargetSchedule, NotARegularFileIsInvalidArgument) {
  parvis::testing::TempDir dir;
  auto d = ReadTargetSchedule(dir.path().string());
  EXPECT_EQ(d.status().code(), StatusCode::kInvalidArgument) << d.status().ToString();
  EXPECT_NE(d.status().message().find("--target-schedule"), std::string::npos);
  const std::string fifo = dir.File("fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto f = ReadTargetSchedule(fifo);  // used to block forever
  EXPECT_EQ(f.status().code(), StatusCode::kInvalidArgument) << f.status().ToString();
  auto z = ReadTargetSchedule("/dev/zero");  // used to read until memory ran out
  EXPECT_EQ(z.status().code(), StatusCode::kInvalidArgument) << z.status().ToString();
  parvis::testing::WriteText(dir.File("t.txt"), "0 5\n2 1e-300\n");
  auto bad = ReadTargetSchedule(dir.File("t.txt"));
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find(dir.File("t.txt") + ":2:"), std::string::npos)
      << bad.status().message();
}

TEST(TargetSchedule, MissingFileIsNotFound) {
  auto s = ReadTargetSchedule("/nonexistent/parvis/targets.txt");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kNotFound);
  EXPECT_NE(s.status().message().find("/nonexistent/parvis/targets.txt"), std::string::npos);
}

TEST(DepthTarget, ProportionalToDisparityWithinBounds) {
  const DepthTargetRule r{.max_fps = 20, .min_fps = 5, .ref_disp_px = 40, .percentile = 95};
  ASSERT_TRUE(CheckDepthTargetRule(r).ok());
  EXPECT_EQ(DepthTarget(r, std::nullopt), 20);  // no measurement yet: the safe, fast end
  EXPECT_DOUBLE_EQ(DepthTarget(r, 20.0), 10);   // half the reference disparity: half the rate
  EXPECT_DOUBLE_EQ(DepthTarget(r, 40.0), 20);
  EXPECT_DOUBLE_EQ(DepthTarget(r, 80.0), 20);   // nearer than the reference: capped
  EXPECT_DOUBLE_EQ(DepthTarget(r, 1.0), 5);     // far: the floor
  EXPECT_DOUBLE_EQ(DepthTarget(r, -3.0), 5);
  EXPECT_DOUBLE_EQ(DepthTarget(r, std::numeric_limits<double>::quiet_NaN()), 5);
}

TEST(DepthTarget, BadRulesNameTheOption) {
  const DepthTargetRule good{.max_fps = 20, .min_fps = 5, .ref_disp_px = 40, .percentile = 95};
  auto expect_bad = [](DepthTargetRule r, const char* option) {
    Status st = CheckDepthTargetRule(r);
    ASSERT_FALSE(st.ok()) << option;
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(st.message().find(option), std::string::npos) << st.message();
  };
  DepthTargetRule r = good;
  r.max_fps = 0;
  expect_bad(r, "--target-fps");
  r = good;
  r.max_fps = std::numeric_limits<double>::infinity();
  expect_bad(r, "--target-fps");
  r = good;
  r.min_fps = 0;
  expect_bad(r, "--depth-min-fps");
  r = good;
  r.min_fps = 30;
  expect_bad(r, "--depth-min-fps");
  r = good;
  r.ref_disp_px = -1;
  expect_bad(r, "--depth-ref-disp");
  r = good;
  r.percentile = 101;
  expect_bad(r, "--depth-percentile");
  r = good;
  r.percentile = std::numeric_limits<double>::quiet_NaN();
  expect_bad(r, "--depth-percentile");
}

}  // namespace
}  // namespace parvis::rtm
