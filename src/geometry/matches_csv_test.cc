// The matches CSV reader: the format of include/parvis/geometry/matches_csv.h, and a clear
// DataLoss (file, line, rule, quoted value) or ReadFileBounded error for every kind of bad input,
// a FIFO and a directory included.
#include "parvis/geometry/matches_csv.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <future>
#include <string>

#include "test_util.h"

namespace parvis {
namespace {

using parvis::testing::Contains;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

void ExpectError(const Result<PointCorrespondences>& r, StatusCode code,
                 std::initializer_list<std::string> parts) {
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), code) << r.status().message();
  for (const std::string& p : parts) {
    EXPECT_TRUE(Contains(r.status().message(), p))
        << "want \"" << p << "\" in " << r.status().message();
  }
}

TEST(MatchesCsv, ParsesTheFormat) {
  const auto m = ParseMatchesCsv(
      "\xEF\xBB\xBFx1, y1 ,x2,y2\r\n1,2,3,4\r\n\n  \t\n +5.5 , -6e1,\t0.25,7\n8,9,10,11", "t.csv");
  ASSERT_TRUE(m.ok()) << m.status().message();
  ASSERT_EQ(m->size(), 3u);
  EXPECT_EQ(m->x1[0], 1.0f);
  EXPECT_EQ(m->y2[0], 4.0f);
  EXPECT_EQ(m->x1[1], 5.5f);
  EXPECT_EQ(m->y1[1], -60.0f);
  EXPECT_EQ(m->x2[1], 0.25f);
  EXPECT_EQ(m->y2[2], 11.0f);  // last line without '\n'
  const auto header_only = ParseMatchesCsv("x1,y1,x2,y2\n", "h.csv");
  ASSERT_TRUE(header_only.ok());
  EXPECT_EQ(header_only->size(), 0u);
}

TEST(MatchesCsv, BadTextNamesTheLineTheRuleAndTheValue) {
  const StatusCode kData = StatusCode::kDataLoss;
  ExpectError(ParseMatchesCsv("", "e.csv"), kData, {"e.csv: empty", "header x1,y1,x2,y2"});
  ExpectError(ParseMatchesCsv("a,b,c,d\n1,2,3,4\n", "h.csv"), kData,
              {"h.csv: line 1", "header x1,y1,x2,y2", "\"a,b,c,d\""});
  ExpectError(ParseMatchesCsv("x1,y1,x2,y2\n1,2,3\n", "s.csv"), kData,
              {"s.csv: line 2", "4 comma-separated numbers", "got 3 field(s)"});
  ExpectError(ParseMatchesCsv("x1,y1,x2,y2\n1,2,3,4,5\n", "l.csv"), kData,
              {"line 2", "got 5 field(s)"});
  // Space-separated is not CSV (the old reader took it by accident).
  ExpectError(ParseMatchesCsv("x1,y1,x2,y2\n1 2 3 4\n", "w.csv"), kData, {"got 1 field(s)"});
  ExpectError(ParseMatchesCsv("x1,y1,x2,y2\n1,,3,4\n", "m.csv"), kData, {"line 2", "y1 is empty"});
  ExpectError(ParseMatchesCsv("x1,y1,x2,y2\n1,2,3,4\n1,2,abc,4\n", "a.csv"), kData,
              {"a.csv: line 3", "x2 is not a number", "\"abc\""});
  ExpectError(ParseMatchesCsv("x1,y1,x2,y2\n1,2,3,4x\n", "t.csv"), kData,
              {"y2 is not a number", "\"4x\""});
  ExpectError(ParseMatchesCsv("x1,y1,x2,y2\n++1,2,3,4\n", "p.csv"), kData,
              {"x1 is not a number", "\"++1\""});
  for (const std::string bad : {"nan", "NaN", "-nan", "inf", "-infinity"}) {
    const std::string text = "x1,y1,x2,y2\n1,2,3,4\n1," + bad + ",3,4\n";
    const std::string quoted = '"' + bad + '"';
    ExpectError(ParseMatchesCsv(text, "n.csv"), kData,
                {"n.csv: line 3", "y1 is not a finite number", quoted});
  }
  ExpectError(ParseMatchesCsv("x1,y1,x2,y2\n1e400,2,3,4\n", "r.csv"), kData,
              {"line 2", "x1 = \"1e400\"", "out of the range of double"});
  ExpectError(ParseMatchesCsv("x1,y1,x2,y2\n1,2,3,1e39\n", "f.csv"), kData,
              {"line 2", "y2 = \"1e39\"", "finite single-precision"});
  // A control byte in a value is escaped, never echoed raw.
  const auto ctl = ParseMatchesCsv(std::string("x1,y1,x2,y2\n1,2,3,4\x1b[2J\n"), "c.csv");
  ExpectError(ctl, kData, {"\\x1b"});
  EXPECT_FALSE(Contains(ctl.status().message(), "\x1b"));
}

TEST(MatchesCsv, AHugeBadValueIsNotEchoedWhole) {
  const std::string huge(5 << 20, '7');
  for (const std::string& text : {"x1,y1,x2,y2\n1,2,3," + huge + "z\n",   // not a number
                                  "x1,y1,x2,y2\n1,2,3,4," + huge + "\n",  // 5 fields
                                  "x1," + huge + "\n"}) {                 // header
    const auto r = ParseMatchesCsv(text, "big.csv");
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
    EXPECT_LT(r.status().message().size(), 400u) << r.status().message().substr(0, 400);
    EXPECT_TRUE(Contains(r.status().message(), "bytes)")) << r.status().message().substr(0, 400);
  }
}

TEST(MatchesCsv, TheNumberOfRowsIsBounded) {
  std::string text = "x1,y1,x2,y2\n";
  text.reserve(text.size() + (kMaxMatchesCsvRows + 1) * 8);
  for (size_t i = 0; i < kMaxMatchesCsvRows; ++i) text += "0,1,2,3\n";
  const auto at_cap = ParseMatchesCsv(text, "cap.csv");
  ASSERT_TRUE(at_cap.ok()) << at_cap.status().message();
  EXPECT_EQ(at_cap->size(), kMaxMatchesCsvRows);
  text += "\n0,1,2,3\n";  // one more row (after a blank line, which does not count)
  ExpectError(ParseMatchesCsv(text, "over.csv"), StatusCode::kDataLoss,
              {"over.csv: line " + std::to_string(kMaxMatchesCsvRows + 3),
               "more than " + std::to_string(kMaxMatchesCsvRows) + " correspondences"});
}

TEST(MatchesCsv, ReadMatchesCsvIsBoundedAndRefusesWhatIsNotARegularFile) {
  TempDir dir;
  WriteText(dir.File("ok.csv"), "x1,y1,x2,y2\n1,2,3,4\n");
  const auto ok = ReadMatchesCsv(dir.File("ok.csv"));
  ASSERT_TRUE(ok.ok()) << ok.status().message();
  EXPECT_EQ(ok->size(), 1u);
  // The path prefixes parse errors too.
  WriteText(dir.File("nan.csv"), "x1,y1,x2,y2\nnan,2,3,4\n");
  ExpectError(ReadMatchesCsv(dir.File("nan.csv")), StatusCode::kDataLoss,
              {dir.File("nan.csv") + ": line 2", "not a finite number"});
  ExpectError(ReadMatchesCsv(dir.File("missing.csv")), StatusCode::kNotFound, {"not found"});
  ExpectError(ReadMatchesCsv(dir.path().string()), StatusCode::kInvalidArgument,
              {"is a directory", "matches CSV"});
  const std::string fifo = dir.File("fifo.csv");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // Run it aside so a regression (a blocking open) fails the test instead of hanging it.
  auto pending = std::async(std::launch::async, [&] { return ReadMatchesCsv(fifo); });
  if (pending.wait_for(std::chrono::seconds(10)) != std::future_status::ready) {
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);  // a writer releases the reader
    if (fd >= 0) ::close(fd);
    FAIL() << "ReadMatchesCsv blocked on a FIFO";
  }
  ExpectError(pending.get(), StatusCode::kInvalidArgument, {"is a FIFO", "matches CSV"});
}

TEST(HomogrMatches, ParsesTentativeAndValidationRows) {
  auto r = ParseHomogrMatches("1.5 2 1 3 4 1 0\r\n\n  5\t6 1 7 8 1 1\n9 10 1 11 12 1 0", "m.txt");
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_EQ(r->tentative.size(), 2u);
  ASSERT_EQ(r->validation.size(), 1u);
  EXPECT_EQ(r->tentative.x1[0], 1.5f);
  EXPECT_EQ(r->tentative.y2[1], 12.0f);
  EXPECT_EQ(r->validation.x2[0], 7.0f);
  EXPECT_TRUE(ParseHomogrMatches("", "m.txt").ok());  // empty: no points (the caller decides)
}

TEST(HomogrMatches, BadRowsNameTheLineTheRuleAndTheValue) {
  const std::pair<std::string, std::string> cases[] = {
      {"1 2 1 3 4 1\n", "m.txt: line 1: must hold 7 fields"},
      {"1 2 1 3 4 1 0 9\n", "line 1: must hold 7 fields x1 y1 1 x2 y2 1 flag, got more"},
      {"1 2 1 3 4 1 0\n1 2 2 3 4 1 0\n", "line 2: the homogeneous fields 3 and 6 must be 1"},
      {"1 2 1 3 4 1 2\n", "line 1: flag must be 0 (tentative) or 1 (validation), got 2"},
      {"1 nan 1 3 4 1 0\n", "line 1: y1 is not a finite number: \"nan\""},
      {"1 2 1 3e39 4 1 0\n", "line 1: x2 = \"3e39\""},
      {"1 2 1 x 4 1 0\n", "line 1: x2 is not a number"},
  };
  for (const auto& [text, part] : cases) {
    auto r = ParseHomogrMatches(text, "m.txt");
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss) << text;
    EXPECT_TRUE(Contains(r.status().message(), part)) << r.status().message();
  }
  TempDir dir;
  EXPECT_EQ(ReadHomogrMatches(dir.File("none.txt")).status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace parvis
