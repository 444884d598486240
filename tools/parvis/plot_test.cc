// GnuplotString: the one quoting rule for text that reaches a gnuplot script.
#include "plot.h"

#include <gtest/gtest.h>

#include <string>

namespace parvis::cli {
namespace {

TEST(GnuplotString, IsOneSingleQuotedLineWhateverTheText) {
  EXPECT_EQ(GnuplotString("plain name"), "'plain name'");
  EXPECT_EQ(GnuplotString("it's"), "'it''s'");
  // The issue-14 attack: a newline would end the string and start a command.
  const std::string attack = "inj\nsystem \"touch PWNED\"\n#";
  const std::string q = GnuplotString(attack);
  EXPECT_EQ(q, "'inj\\nsystem \"touch PWNED\"\\n#'");
  EXPECT_EQ(q.find('\n'), std::string::npos);
  EXPECT_EQ(GnuplotString(std::string("a\rb\tc\x1b\x7f", 7)), "'a\\rb\\tc\\x1b\\x7f'");
  EXPECT_EQ(GnuplotString("x'\n!rm -rf /"), "'x''\\n!rm -rf /'");
  // Every quote inside is doubled, so the literal ends only at its last byte.
  const std::string quotes = GnuplotString("'''");
  EXPECT_EQ(quotes, "''''''''");
}

TEST(GnuplotString, CutsLongText) {
  const std::string q = GnuplotString(std::string(5 << 20, 'a'));
  EXPECT_EQ(q.size(), 300u + 5u);  // quotes, 300 bytes, "..."
  EXPECT_EQ(q.substr(q.size() - 4), "...'");
}

}  // namespace
}  // namespace parvis::cli
