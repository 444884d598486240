// Tests of WriteFileAtomic (file_write.h). The image writers built on it are tested with their
// codecs in src/io/image_io_test.cc.
#include "parvis/core/file_write.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "test_util.h"

namespace parvis {
namespace {

namespace fs = std::filesystem;
using parvis::testing::Contains;
using parvis::testing::TempDir;

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::vector<std::string> Entries(const TempDir& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir.path())) names.push_back(e.path().filename());
  return names;
}

TEST(WriteFileAtomicTest, IsBinarySafe) {
  TempDir dir;
  std::string bytes;
  for (int i = 0; i < 3 * 256; ++i) bytes.push_back(char(i));
  ASSERT_TRUE(WriteFileAtomic(dir.File("bin"), bytes).ok());
  EXPECT_EQ(ReadBytes(dir.File("bin")), bytes);
  ASSERT_TRUE(WriteFileAtomic(dir.File("bin"), "").ok());
  EXPECT_EQ(fs::file_size(dir.File("bin")), 0u);
  EXPECT_EQ(Entries(dir), std::vector<std::string>{"bin"});
}

TEST(WriteFileAtomicTest, WriteOverDirectoryFailsAndRemovesTempFile) {
  TempDir dir;
  const std::string p = dir.File("a_dir");
  fs::create_directory(p);
  const Status st = WriteFileAtomic(p, "abc");
  EXPECT_EQ(st.code(), StatusCode::kIoError) << st.ToString();
  EXPECT_EQ(st.message().rfind(p, 0), 0u) << st.message();
  EXPECT_TRUE(Contains(st.message(), "rename")) << st.message();
  EXPECT_TRUE(fs::is_directory(p));
  EXPECT_EQ(Entries(dir), std::vector<std::string>{"a_dir"});
}

TEST(WriteFileAtomicTest, MissingDirectoryFailsAndLeavesNothing) {
  TempDir dir;
  const std::string p = dir.File("missing_dir/out.csv");
  const Status st = WriteFileAtomic(p, "x,y\n");
  EXPECT_EQ(st.code(), StatusCode::kIoError) << st.ToString();
  EXPECT_TRUE(Contains(st.message(), "No such file or directory")) << st.message();
  EXPECT_TRUE(Entries(dir).empty());
}

TEST(WriteFileAtomicTest, EmptyPathIsRefused) {
  const Status st = WriteFileAtomic("", "abc");
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(st.message(), "WriteFileAtomic: path is empty");
}

}  // namespace
}  // namespace parvis
