// Tests of the bounded input helpers: ReadFileBounded (file_read.h), QuoteForMessage
// (message_text.h) and CheckJsonLimits (json_limits.h).
#include "parvis/core/file_read.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <future>
#include <string>

#include "parvis/core/json_limits.h"
#include "parvis/core/message_text.h"
#include "test_util.h"

namespace parvis {
namespace {

using parvis::testing::Contains;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

// The status has `code`, and its message contains every one of `parts`.
::testing::AssertionResult IsError(const Status& s, StatusCode code,
                                   std::initializer_list<std::string> parts) {
  if (s.ok()) return ::testing::AssertionFailure() << "expected an error, got OK";
  if (s.code() != code) return ::testing::AssertionFailure() << "got " << s.ToString();
  for (const std::string& p : parts) {
    if (!Contains(s.message(), p)) {
      return ::testing::AssertionFailure() << "message lacks '" << p << "': " << s.message();
    }
  }
  return ::testing::AssertionSuccess();
}

// ---------------------------------------------------------------------------------------------
// ReadFileBounded

TEST(ReadFileBoundedTest, ReadsARegularFileWhole) {
  TempDir dir;
  const std::string p = dir.File("a.bin");
  const std::string bytes = std::string("line 1\n\0binary\xff", 15) + std::string(70000, 'z');
  WriteText(p, bytes);
  auto got = ReadFileBounded(p, bytes.size(), "test file");
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  EXPECT_EQ(*got, bytes);  // exactly at the cap is allowed
  WriteText(dir.File("empty"), "");
  auto empty = ReadFileBounded(dir.File("empty"), 10, "test file");
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(*empty, "");
}

TEST(ReadFileBoundedTest, TooLargeFileIsRefusedWithSizeAndCap) {
  TempDir dir;
  const std::string p = dir.File("big.txt");
  WriteText(p, std::string(1001, 'x'));
  EXPECT_TRUE(IsError(ReadFileBounded(p, 1000, "test file").status(), StatusCode::kInvalidArgument,
                      {p, "1001 bytes", "1000-byte limit"}));
}

TEST(ReadFileBoundedTest, MissingFileIsNotFound) {
  TempDir dir;
  const std::string p = dir.File("nope");
  EXPECT_TRUE(IsError(ReadFileBounded(p, 100, "test file").status(), StatusCode::kNotFound,
                      {p, "not found"}));
  // A component of the path that is a file, not a directory.
  WriteText(dir.File("f"), "x");
  EXPECT_TRUE(IsError(ReadFileBounded(dir.File("f") + "/sub", 100, "test file").status(),
                      StatusCode::kNotFound, {"not found"}));
}

TEST(ReadFileBoundedTest, DirectoryIsRefused) {
  TempDir dir;
  EXPECT_TRUE(IsError(ReadFileBounded(dir.path().string(), 100, "test file").status(),
                      StatusCode::kInvalidArgument, {"a directory", "must be a regular file"}));
}

TEST(ReadFileBoundedTest, FifoIsRefusedWithoutBlocking) {
  TempDir dir;
  const std::string p = dir.File("fifo");
  ASSERT_EQ(::mkfifo(p.c_str(), 0600), 0);
  // No writer ever opens the FIFO: a blocking open or read would never return.
  auto result =
      std::async(std::launch::async, [&] { return ReadFileBounded(p, 100, "test file").status(); });
  ASSERT_EQ(result.wait_for(std::chrono::seconds(10)), std::future_status::ready)
      << "ReadFileBounded blocked on a FIFO";
  EXPECT_TRUE(IsError(result.get(), StatusCode::kInvalidArgument, {p, "a FIFO"}));
}

TEST(ReadFileBoundedTest, CharacterDeviceIsRefused) {
  if (::access("/dev/zero", R_OK) != 0) GTEST_SKIP() << "/dev/zero is absent";
  EXPECT_TRUE(IsError(ReadFileBounded("/dev/zero", 100, "test file").status(),
                      StatusCode::kInvalidArgument, {"/dev/zero", "a character device"}));
}

TEST(ReadFileBoundedTest, EmptyPathIsInvalidArgument) {
  EXPECT_TRUE(IsError(ReadFileBounded("", 100, "platform file").status(),
                      StatusCode::kInvalidArgument, {"platform file path is empty"}));
}

// Read by an unprivileged child (root reads any file; CI runs as root).
TEST(ReadFileBoundedTest, UnreadableFileIsIoError) {
  TempDir dir;
  const std::string p = dir.File("secret");
  WriteText(p, "x");
  ASSERT_EQ(::chmod(p.c_str(), 0), 0);
  const int code = parvis::testing::RunAsUnprivilegedChild([&] {
    const auto r =
        IsError(ReadFileBounded(p, 100, "test file").status(), StatusCode::kIoError, {p});
    if (!r) std::fprintf(stderr, "%s\n", r.message());
    return r ? 0 : 1;
  });
  EXPECT_EQ(code, 0) << "0: IoError naming the file; 1: another result (above); 125: setuid";
}

// ---------------------------------------------------------------------------------------------
// QuoteForMessage

TEST(QuoteForMessageTest, QuotesAndEscapes) {
  EXPECT_EQ(QuoteForMessage("abc"), "\"abc\"");
  EXPECT_EQ(QuoteForMessage(""), "\"\"");
  EXPECT_EQ(QuoteForMessage("a\"b\\c"), "\"a\\\"b\\\\c\"");
  EXPECT_EQ(QuoteForMessage("l1\nl2\r\tx"), "\"l1\\nl2\\r\\tx\"");
  EXPECT_EQ(QuoteForMessage(std::string("\0\x01\x1f\x7f", 4)), "\"\\x00\\x01\\x1f\\x7f\"");
  // Bytes >= 0x80 (UTF-8) pass unchanged.
  EXPECT_EQ(QuoteForMessage("caf\xc3\xa9"), "\"caf\xc3\xa9\"");
}

TEST(QuoteForMessageTest, OutputIsOnePrintableLine) {
  std::string all;
  for (int c = 0; c < 256; ++c) all += static_cast<char>(c);
  const std::string q = QuoteForMessage(all, 1000);
  for (unsigned char c : q) {
    EXPECT_TRUE(c >= 0x20 && c != 0x7f) << "byte " << int(c) << " in " << q;
  }
}

TEST(QuoteForMessageTest, LongTextIsCutWithItsByteCount) {
  const std::string text(5 << 20, 'v');  // a 5 MB value
  const std::string q = QuoteForMessage(text);
  EXPECT_EQ(q, std::string("\"") + std::string(64, 'v') + "...\" (5242880 bytes)");
  EXPECT_EQ(QuoteForMessage("abcdef", 3), "\"abc...\" (6 bytes)");
  EXPECT_EQ(QuoteForMessage("abc", 3), "\"abc\"");  // exactly max_bytes: not cut
}

TEST(ListForMessageTest, ShowsWhatFitsAndCountsTheRest) {
  EXPECT_EQ(ListForMessage({}), "");
  EXPECT_EQ(ListForMessage({"aa", "bb", "cc"}, 9), " aa bb cc");  // exactly max_bytes: all shown
  EXPECT_EQ(ListForMessage({"aa", "bb", "cc"}, 8), " aa bb and 1 more");
  EXPECT_EQ(ListForMessage({std::string(300, 'x'), "b"}, 100), " and 2 more");  // order is kept
  // 100 000 entries of a hostile folder: one short line.
  const std::vector<std::string> many(100000, "intel-rapl:7 (core)");
  const std::string m = ListForMessage(many);
  EXPECT_LE(m.size(), 160u + 32u);
  EXPECT_NE(m.find(" and 99992 more"), std::string::npos) << m;
}

// ---------------------------------------------------------------------------------------------
// CheckJsonLimits

std::string Nested(int depth) { return std::string(depth, '[') + std::string(depth, ']'); }

TEST(CheckJsonLimitsTest, DepthLimit) {
  EXPECT_TRUE(CheckJsonLimits(Nested(32), {}, "f.json").ok());
  EXPECT_TRUE(IsError(CheckJsonLimits(Nested(33), {}, "f.json"), StatusCode::kDataLoss,
                      {"f.json", "deeper than 32", "at byte 32"}));
  EXPECT_TRUE(IsError(CheckJsonLimits(Nested(100000), {}, "f.json"), StatusCode::kDataLoss,
                      {"deeper than 32"}));
  // Objects count as well, and siblings do not add up.
  std::string obj;
  for (int i = 0; i < 33; ++i) obj += "{\"k\":";
  obj += std::string("1") + std::string(33, '}');
  EXPECT_FALSE(CheckJsonLimits(obj, {}, "o.json").ok());
  std::string siblings = "[";
  for (int i = 0; i < 100; ++i) siblings += Nested(30) + ",";
  siblings += "0]";
  EXPECT_TRUE(CheckJsonLimits(siblings, {}, "s.json").ok());
  // Stray closers do not buy depth.
  EXPECT_FALSE(CheckJsonLimits(std::string(10, ']') + Nested(33), {}, "x.json").ok());
}

TEST(CheckJsonLimitsTest, StringLengthLimit) {
  const std::string ok = std::string("{\"a\": \"") + std::string(4096, 's') + "\"}";
  EXPECT_TRUE(CheckJsonLimits(ok, {}, "f.json").ok());
  const std::string just_over = std::string("[\"") + std::string(4097, 's') + "\"]";
  EXPECT_TRUE(IsError(CheckJsonLimits(just_over, {}, "f.json"), StatusCode::kDataLoss,
                      {"f.json", "string starting at byte 2", "longer than 4096"}));
  const std::string long_key = std::string("{\"") + std::string(5000, 'k') + "\": 1}";
  EXPECT_FALSE(CheckJsonLimits(long_key, {}, "f.json").ok());
  JsonLimits small;
  small.max_string_bytes = 3;
  EXPECT_TRUE(CheckJsonLimits("[\"abc\"]", small, "f").ok());
  EXPECT_FALSE(CheckJsonLimits("[\"abcd\"]", small, "f").ok());
}

TEST(CheckJsonLimitsTest, EscapesAndBracketsInsideStrings) {
  // An escaped quote does not end the string; brackets inside strings are not nesting.
  const std::string brackets = std::string("[\"") + std::string(100, '[') + std::string("\\\"") +
                               std::string(100, '{') + "\", \"\\\\\", \"]]]]\"]";
  EXPECT_TRUE(CheckJsonLimits(brackets, {}, "f.json").ok());
  // If \" ended the string, the 40 brackets after it would count as nesting.
  const std::string escaped = std::string("[\"a\\\"") + std::string(40, '[') + "\"]";
  EXPECT_TRUE(CheckJsonLimits(escaped, {}, "f.json").ok());
  // "\\" is a complete escape: the quote after it ends the string, so these brackets count.
  const std::string ends = std::string("[\"a\\\\\"") + Nested(33) + "]";
  EXPECT_FALSE(CheckJsonLimits(ends, {}, "f.json").ok());
  // The escape counts toward the string length.
  JsonLimits small;
  small.max_string_bytes = 4;
  EXPECT_TRUE(CheckJsonLimits("[\"a\\\"b\"]", small, "f").ok());    // a \ " b = 4 bytes
  EXPECT_FALSE(CheckJsonLimits("[\"a\\\"bc\"]", small, "f").ok());  // 5 bytes
}

}  // namespace
}  // namespace parvis
