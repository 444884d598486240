#include "parvis/io/image_io.h"

// <cstdio> must precede <jpeglib.h>.
#include <cstdio>
// clang-format off
#include <jpeglib.h>
// clang-format on
#include <gtest/gtest.h>
#include <png.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "memory_limit.h"
#include "parvis/core/file_write.h"
#include "test_util.h"

namespace parvis {
namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// Helpers

class IoTempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("parvis_io_" + std::string(info->test_suite_name()) + "_" +
                                        info->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  std::string WriteBytes(const std::string& name, const std::string& bytes) const {
    const std::string path = Path(name);
    std::ofstream(path, std::ios::binary) << bytes;
    return path;
  }

  std::vector<std::string> DirEntries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename());
    return names;
  }

  fs::path dir_;
};

class ImageIoTest : public IoTempDirTest {};
class PngTest : public IoTempDirTest {};
class PnmTest : public IoTempDirTest {};
class PfmTest : public IoTempDirTest {};
class JpegTest : public IoTempDirTest {};

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// The status has `code`, its message starts with `path` and contains every one of `parts`.
::testing::AssertionResult IsError(const Status& s, StatusCode code, const std::string& path,
                                   std::initializer_list<std::string> parts = {}) {
  if (s.ok()) {
    return ::testing::AssertionFailure() << "expected " << StatusCodeName(code) << ", got OK";
  }
  if (s.code() != code) {
    return ::testing::AssertionFailure()
           << "expected " << StatusCodeName(code) << ", got " << s.ToString();
  }
  if (s.message().rfind(path, 0) != 0) {
    return ::testing::AssertionFailure()
           << "message does not start with " << path << ": " << s.message();
  }
  for (const std::string& p : parts) {
    if (s.message().find(p) == std::string::npos) {
      return ::testing::AssertionFailure() << "message lacks '" << p << "': " << s.message();
    }
  }
  return ::testing::AssertionSuccess() << s.message();
}

// Bitwise, so NaN compares equal to the same NaN and -0 differs from +0.
template <typename T>
::testing::AssertionResult SameImage(ImageView<const T> got, ImageView<const T> want) {
  if (got.width() != want.width() || got.height() != want.height()) {
    return ::testing::AssertionFailure() << "size " << got.width() << "x" << got.height()
                                         << " != " << want.width() << "x" << want.height();
  }
  for (int y = 0; y < want.height(); ++y) {
    for (int x = 0; x < want.width(); ++x) {
      if (std::memcmp(&got(x, y), &want(x, y), sizeof(T)) != 0) {
        return ::testing::AssertionFailure() << "pixels differ at x=" << x << " y=" << y;
      }
    }
  }
  return ::testing::AssertionSuccess();
}

template <typename T, typename F>
Image<T> MakeImage(int w, int h, F f) {
  Image<T> img = Image<T>::Create(w, h).value();
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) img(x, y) = f(x, y);
  }
  return img;
}

// Content that exercises every byte of every sample (both bytes of 16-bit ones).
template <typename T>
Image<T> Pattern(int w, int h);
template <>
Image<uint8_t> Pattern(int w, int h) {
  return MakeImage<uint8_t>(w, h, [](int x, int y) { return uint8_t((x * 7 + y * 13) & 255); });
}
template <>
Image<uint16_t> Pattern(int w, int h) {
  return MakeImage<uint16_t>(w, h, [](int x, int y) { return uint16_t(x * 4099 + y * 257 + 1); });
}
template <>
Image<Rgb8> Pattern(int w, int h) {
  return MakeImage<Rgb8>(w, h, [](int x, int y) {
    return Rgb8{uint8_t(x * 5), uint8_t(y * 11), uint8_t(x * y + 3)};
  });
}
template <>
Image<Rgb16> Pattern(int w, int h) {
  return MakeImage<Rgb16>(w, h, [](int x, int y) {
    return Rgb16{uint16_t(x * 4099), uint16_t(y * 257 + 0xff00), uint16_t(x * y * 31 + 1)};
  });
}
template <>
Image<float> Pattern(int w, int h) {
  return MakeImage<float>(w, h, [](int x, int y) { return x * 0.25f - y * 3.5f + 1e-3f; });
}
template <>
Image<RgbF> Pattern(int w, int h) {
  return MakeImage<RgbF>(w, h, [](int x, int y) {
    return RgbF{x * 1.5f, -y * 0.125f, float(x * y) / 7.0f};
  });
}

// ReadImage returns exactly `want`, stored as Image<T>.
template <typename T>
void ExpectReadImageGives(const std::string& path, ImageView<const T> want, ImageFileFormat fmt) {
  auto any = ReadImage(path);
  ASSERT_TRUE(any.ok()) << any.status().ToString();
  EXPECT_EQ(any->format, fmt);
  EXPECT_EQ(any->width(), want.width());
  EXPECT_EQ(any->height(), want.height());
  EXPECT_EQ(any->channels(), PixelTraits<T>::kChannels);
  const int bits = std::is_same_v<typename PixelTraits<T>::Channel, float>
                       ? 32
                       : int(8 * sizeof(typename PixelTraits<T>::Channel));
  EXPECT_EQ(any->bit_depth(), bits);
  const Image<T>* got = std::get_if<Image<T>>(&any->image);
  ASSERT_NE(got, nullptr) << "ReadImage returned another pixel type";
  EXPECT_TRUE(SameImage(got->cview(), want));
}

std::string U32Be(uint32_t v) { return {char(v >> 24), char(v >> 16), char(v >> 8), char(v)}; }

std::string FloatBytes(float f, bool big_endian) {
  uint32_t bits;
  std::memcpy(&bits, &f, 4);
  std::string le = {char(bits), char(bits >> 8), char(bits >> 16), char(bits >> 24)};
  return big_endian ? std::string(le.rbegin(), le.rend()) : le;
}

// ---------------------------------------------------------------------------------------------
// Test-only PNG encoder: libpng directly, for layouts parvis never writes (palette, 1/2/4-bit,
// alpha, interlace) and for 16-bit samples given in the file's big-endian order.

struct TestPng {
  int width = 0;
  int height = 0;
  int bit_depth = 8;
  int color_type = PNG_COLOR_TYPE_GRAY;
  bool interlace = false;
  std::vector<png_color> palette;
  std::vector<png_byte> trns;               // palette alpha
  std::vector<std::vector<png_byte>> rows;  // as stored in the file (packed, big-endian)
};

void TestPngWrite(png_structp png, png_bytep data, size_t n) {
  static_cast<std::string*>(png_get_io_ptr(png))->append(reinterpret_cast<char*>(data), n);
}
void TestPngFlush(png_structp) {}
[[noreturn]] void TestPngError(png_structp png, png_const_charp) { png_longjmp(png, 1); }
void TestPngWarning(png_structp, png_const_charp) {}

// Only trivially destructible locals between setjmp and the libpng calls.
bool TestPngEncodeRaw(png_structp png, png_infop info, const TestPng* spec, png_bytepp rows,
                      std::string* out) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_write_fn(png, out, TestPngWrite, TestPngFlush);
  png_set_IHDR(png, info, spec->width, spec->height, spec->bit_depth, spec->color_type,
               spec->interlace ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  if (!spec->palette.empty()) {
    png_set_PLTE(png, info, spec->palette.data(), static_cast<int>(spec->palette.size()));
  }
  if (!spec->trns.empty()) {
    png_set_tRNS(png, info, spec->trns.data(), static_cast<int>(spec->trns.size()), nullptr);
  }
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, nullptr);
  return true;
}

std::string EncodeTestPng(TestPng spec) {
  std::vector<png_bytep> rows;
  for (auto& r : spec.rows) rows.push_back(r.data());
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, TestPngError, TestPngWarning);
  png_infop info = png_create_info_struct(png);
  std::string out;
  const bool ok = TestPngEncodeRaw(png, info, &spec, rows.data(), &out);
  png_destroy_write_struct(&png, &info);
  EXPECT_TRUE(ok) << "test PNG encoder failed";
  return out;
}

// Packs one row of samples as PNG stores them: MSB-first below 8 bits, big-endian at 16.
std::vector<png_byte> PackRow(const std::vector<int>& samples, int bit_depth) {
  std::vector<png_byte> out;
  if (bit_depth == 16) {
    for (int v : samples) {
      out.push_back(png_byte(v >> 8));
      out.push_back(png_byte(v & 0xff));
    }
  } else if (bit_depth == 8) {
    for (int v : samples) out.push_back(png_byte(v));
  } else {
    const int per_byte = 8 / bit_depth;
    out.assign((samples.size() + per_byte - 1) / per_byte, 0);
    for (size_t i = 0; i < samples.size(); ++i) {
      const int shift = 8 - bit_depth * (int(i % per_byte) + 1);
      out[i / per_byte] |= png_byte(samples[i] << shift);
    }
  }
  return out;
}

// A width x height image whose samples are f(x, y) for each of `channels` per pixel.
template <typename F>
TestPng MakeTestPng(int width, int height, int bit_depth, int color_type, int channels, F f) {
  TestPng t;
  t.width = width;
  t.height = height;
  t.bit_depth = bit_depth;
  t.color_type = color_type;
  for (int y = 0; y < height; ++y) {
    std::vector<int> samples;
    for (int x = 0; x < width; ++x) {
      for (int c = 0; c < channels; ++c) samples.push_back(f(x, y, c));
    }
    t.rows.push_back(PackRow(samples, bit_depth));
  }
  return t;
}

uint32_t Crc32(const std::string& bytes) {
  uint32_t crc = 0xffffffffu;
  for (unsigned char c : bytes) {
    crc ^= c;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  return crc ^ 0xffffffffu;
}

std::string PngChunk(const std::string& type, const std::string& data) {
  return U32Be(uint32_t(data.size())) + type + data + U32Be(Crc32(type + data));
}

const std::string kPngSignature = "\x89PNG\r\n\x1a\n";

// Signature, an IHDR with the given size (8-bit grey) and the start of an IDAT: enough for
// libpng to report the header, nothing that decodes.
std::string PngHeaderOnly(uint32_t width, uint32_t height) {
  const std::string ihdr = U32Be(width) + U32Be(height) + std::string("\x08\x00\x00\x00\x00", 5);
  return kPngSignature + PngChunk("IHDR", ihdr) + U32Be(1000) + "IDAT" + std::string(16, 'x');
}

// ---------------------------------------------------------------------------------------------
// Test-only JPEG encoder (libjpeg into memory).

struct TestJpegError {
  jpeg_error_mgr pub;
  std::jmp_buf jump;
};

[[noreturn]] void TestJpegErrorExit(j_common_ptr c) {
  std::longjmp(reinterpret_cast<TestJpegError*>(c->err)->jump, 1);
}

// Coding choices beyond the defaults (baseline, Huffman, 4:2:0 chroma).
struct TestJpegOptions {
  bool progressive = false;                 // jpeg_simple_progression's 10-scan script
  bool arithmetic = false;                  // arithmetic coding instead of Huffman
  bool full_chroma = false;                 // 4:4:4 instead of 4:2:0
  bool optimize = false;                    // optimal Huffman tables (progressive: always)
  std::vector<jpeg_scan_info> scan_script;  // a custom script (progressive), if not empty
};

bool TestJpegEncodeRaw(jpeg_compress_struct* c, TestJpegError* err, const unsigned char* pixels,
                       int w, int h, int components, J_COLOR_SPACE space, int quality,
                       const TestJpegOptions* opt, unsigned char** out, unsigned long* out_size) {
  if (setjmp(err->jump)) return false;
  jpeg_create_compress(c);
  jpeg_mem_dest(c, out, out_size);
  c->image_width = w;
  c->image_height = h;
  c->input_components = components;
  c->in_color_space = space;
  jpeg_set_defaults(c);
  jpeg_set_quality(c, quality, TRUE);
  if (opt->progressive) jpeg_simple_progression(c);
  if (!opt->scan_script.empty()) {
    c->scan_info = opt->scan_script.data();
    c->num_scans = static_cast<int>(opt->scan_script.size());
  }
  if (opt->arithmetic) c->arith_code = TRUE;
  if (opt->optimize) c->optimize_coding = TRUE;
  if (opt->full_chroma) c->comp_info[0].h_samp_factor = c->comp_info[0].v_samp_factor = 1;
  jpeg_start_compress(c, TRUE);
  while (c->next_scanline < c->image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(pixels + size_t(c->next_scanline) * w * components);
    jpeg_write_scanlines(c, &row, 1);
  }
  jpeg_finish_compress(c);
  return true;
}

std::string EncodeTestJpeg(const std::vector<unsigned char>& pixels, int w, int h, int components,
                           J_COLOR_SPACE space, int quality = 95, const TestJpegOptions& opt = {}) {
  jpeg_compress_struct c{};
  TestJpegError err{};
  c.err = jpeg_std_error(&err.pub);
  err.pub.error_exit = TestJpegErrorExit;
  unsigned char* buf = nullptr;
  unsigned long size = 0;
  const bool ok = TestJpegEncodeRaw(&c, &err, pixels.data(), w, h, components, space, quality, &opt,
                                    &buf, &size);
  std::string out = ok ? std::string(reinterpret_cast<char*>(buf), size) : std::string();
  jpeg_destroy_compress(&c);
  std::free(buf);
  EXPECT_TRUE(ok) << "test JPEG encoder failed";
  return out;
}

// A smooth grey ramp: JPEG reproduces it within a level or two at quality 95.
std::vector<unsigned char> GreyRamp(int w, int h) {
  std::vector<unsigned char> px;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) px.push_back((unsigned char)(40 + 2 * x + y));
  }
  return px;
}

// 16x16 flat blocks of four colours, aligned to the 2x2-subsampled MCUs.
const Rgb8 kBlockColours[4] = {{200, 30, 40}, {20, 180, 60}, {30, 50, 210}, {128, 128, 128}};
std::vector<unsigned char> ColourBlocks(int w, int h) {
  std::vector<unsigned char> px;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const Rgb8 c = kBlockColours[((y / 16) * 2 + x / 16) % 4];
      px.insert(px.end(), {c.r, c.g, c.b});
    }
  }
  return px;
}

std::string SharedData(const std::string& rel) {
  return parvis::testing::SharedDataDir() + "/" + rel;
}

// ---------------------------------------------------------------------------------------------
// ImageIo: files, formats, atomic writes

TEST_F(ImageIoTest, MissingFileIsNotFound) {
  const std::string p = Path("does_not_exist.png");
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kNotFound, p, {"not found"}));
  EXPECT_TRUE(IsError(ReadGrey8(p).status(), StatusCode::kNotFound, p));
  EXPECT_TRUE(IsError(ReadGrey16(p).status(), StatusCode::kNotFound, p));
  EXPECT_TRUE(IsError(ReadRgb8(p).status(), StatusCode::kNotFound, p));
  EXPECT_TRUE(IsError(ReadPfm(p).status(), StatusCode::kNotFound, p));
}

TEST_F(ImageIoTest, MissingDirectoryIsNotFound) {
  const std::string p = Path("no_such_dir/a.pgm");
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kNotFound, p));
}

// A folder given as an image is bad input (exit 2 in the CLI), like any other wrong path.
TEST_F(ImageIoTest, DirectoryIsInvalidArgument) {
  EXPECT_TRUE(IsError(ReadImage(dir_.string()).status(), StatusCode::kInvalidArgument,
                      dir_.string(), {"directory", "regular file"}));
}

// Read by an unprivileged child (root can read a mode-000 file; CI runs as root).
TEST_F(ImageIoTest, UnreadableFileIsIoError) {
  const std::string p = WriteBytes("locked.pgm", "P5\n1 1\n255\n\x07");
  ASSERT_EQ(::chmod(p.c_str(), 0), 0);
  const int code = parvis::testing::RunAsUnprivilegedChild([&] {
    const auto r = IsError(ReadImage(p).status(), StatusCode::kIoError, p);
    if (!r) std::fprintf(stderr, "%s\n", r.message());
    return r ? 0 : 1;
  });
  EXPECT_EQ(code, 0) << "0: IoError naming the file; 1: another result (above); 125: setuid";
}

// Works as root too: reading /proc/self/mem at offset 0 fails with EIO.
TEST_F(ImageIoTest, ReadErrorIsIoError) {
  const std::string p = "/proc/self/mem";
  if (!fs::exists(p)) GTEST_SKIP() << p << " is absent";
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kIoError, p, {"read failed"}));
}

TEST_F(ImageIoTest, EmptyFileIsDataLoss) {
  const std::string p = WriteBytes("empty.png", "");
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p, {"empty"}));
  EXPECT_TRUE(IsError(ReadGrey8(p).status(), StatusCode::kDataLoss, p, {"empty"}));
}

TEST_F(ImageIoTest, TextFileIsUnknownFormat) {
  const std::string p = WriteBytes("notes.png", "hello, this is text\n");
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p,
                      {"unknown image format", "68 65 6c 6c"}));
}

TEST_F(ImageIoTest, AsciiPnmIsUnsupported) {
  const std::string p = WriteBytes("ascii.pgm", "P2\n2 1\n255\n0 255\n");
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p, {"P2"}));
}

TEST_F(ImageIoTest, FormatComesFromContentNotName) {
  const Image<uint8_t> img = Pattern<uint8_t>(5, 4);
  const std::string p = Path("really_a_png.pfm");
  ASSERT_TRUE(WritePng(p, img.cview()).ok());
  ExpectReadImageGives(p, img.cview(), ImageFileFormat::kPng);
  const std::string q = Path("really_a_pfm.png");
  ASSERT_TRUE(WritePfm(q, Pattern<float>(3, 2).cview()).ok());
  ExpectReadImageGives(q, Pattern<float>(3, 2).cview(), ImageFileFormat::kPfm);
}

TEST_F(ImageIoTest, EmptyViewIsInvalidArgumentAndWritesNothing) {
  const std::string p = Path("out.img");
  EXPECT_TRUE(
      IsError(WritePng(p, ImageView<const uint8_t>()), StatusCode::kInvalidArgument, p, {"empty"}));
  EXPECT_TRUE(IsError(WritePng(p, ImageView<const uint16_t>()), StatusCode::kInvalidArgument, p));
  EXPECT_TRUE(IsError(WritePng(p, ImageView<const Rgb8>()), StatusCode::kInvalidArgument, p));
  EXPECT_TRUE(IsError(WritePng(p, ImageView<const Rgb16>()), StatusCode::kInvalidArgument, p));
  EXPECT_TRUE(IsError(WritePnm(p, ImageView<const uint8_t>()), StatusCode::kInvalidArgument, p));
  EXPECT_TRUE(IsError(WritePnm(p, ImageView<const uint16_t>()), StatusCode::kInvalidArgument, p));
  EXPECT_TRUE(IsError(WritePnm(p, ImageView<const Rgb8>()), StatusCode::kInvalidArgument, p));
  EXPECT_TRUE(IsError(WritePnm(p, ImageView<const Rgb16>()), StatusCode::kInvalidArgument, p));
  EXPECT_TRUE(IsError(WritePfm(p, ImageView<const float>()), StatusCode::kInvalidArgument, p));
  EXPECT_TRUE(IsError(WritePfm(p, ImageView<const RgbF>()), StatusCode::kInvalidArgument, p));
  // Zero width over real memory is empty too.
  uint8_t px[4] = {};
  EXPECT_TRUE(IsError(WritePng(p, ImageView<const uint8_t>(px, 0, 2, 2)),
                      StatusCode::kInvalidArgument, p, {"0x2"}));
  EXPECT_TRUE(DirEntries().empty());
}

TEST_F(ImageIoTest, WriteIntoMissingDirectoryFailsAndLeavesNothing) {
  const Image<uint8_t> g = Pattern<uint8_t>(4, 3);
  const std::string p = Path("missing_dir/out.png");
  EXPECT_TRUE(
      IsError(WritePng(p, g.cview()), StatusCode::kIoError, p, {"No such file or directory"}));
  EXPECT_TRUE(IsError(WritePnm(p, g.cview()), StatusCode::kIoError, p));
  EXPECT_TRUE(IsError(WritePfm(p, Pattern<float>(2, 2).cview()), StatusCode::kIoError, p));
  EXPECT_TRUE(IsError(WriteFileAtomic(p, "abc"), StatusCode::kIoError, p));
  EXPECT_FALSE(fs::exists(Path("missing_dir")));
  EXPECT_TRUE(DirEntries().empty());
}

TEST_F(ImageIoTest, SuccessfulWritesLeaveNoTempFiles) {
  ASSERT_TRUE(WritePng(Path("a.png"), Pattern<Rgb8>(9, 7).cview()).ok());
  ASSERT_TRUE(WritePnm(Path("b.pgm"), Pattern<uint16_t>(9, 7).cview()).ok());
  ASSERT_TRUE(WritePfm(Path("c.pfm"), Pattern<RgbF>(9, 7).cview()).ok());
  ASSERT_TRUE(WriteFileAtomic(Path("d.csv"), "x,y\n1,2\n").ok());
  std::set<std::string> names;
  for (const std::string& n : DirEntries()) {
    EXPECT_EQ(n.find(".tmp."), std::string::npos) << n;
    names.insert(n);
  }
  EXPECT_EQ(names, (std::set<std::string>{"a.png", "b.pgm", "c.pfm", "d.csv"}));
}

TEST_F(ImageIoTest, WriteReplacesExistingFile) {
  const std::string p = WriteBytes("x.png", std::string(5000, 'z'));
  const Image<uint8_t> img = Pattern<uint8_t>(6, 5);
  ASSERT_TRUE(WritePng(p, img.cview()).ok());
  ExpectReadImageGives(p, img.cview(), ImageFileFormat::kPng);
  const Image<uint8_t> img2 = Pattern<uint8_t>(3, 2);
  ASSERT_TRUE(WritePnm(p, img2.cview()).ok());
  ExpectReadImageGives(p, img2.cview(), ImageFileFormat::kPnm);
  EXPECT_EQ(DirEntries().size(), 1u);
}

TEST_F(ImageIoTest, AnyImageDescribesEachLayout) {
  ASSERT_TRUE(WritePng(Path("g16.png"), Pattern<uint16_t>(3, 2).cview()).ok());
  ASSERT_TRUE(WritePnm(Path("c8.ppm"), Pattern<Rgb8>(4, 1).cview()).ok());
  ASSERT_TRUE(WritePfm(Path("cf.pfm"), Pattern<RgbF>(1, 5).cview()).ok());
  auto a = ReadImage(Path("g16.png"));
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->channels(), 1);
  EXPECT_EQ(a->bit_depth(), 16);
  EXPECT_EQ(a->width(), 3);
  EXPECT_EQ(a->height(), 2);
  auto b = ReadImage(Path("c8.ppm"));
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->format, ImageFileFormat::kPnm);
  EXPECT_EQ(b->channels(), 3);
  EXPECT_EQ(b->bit_depth(), 8);
  auto c = ReadImage(Path("cf.pfm"));
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->format, ImageFileFormat::kPfm);
  EXPECT_EQ(c->channels(), 3);
  EXPECT_EQ(c->bit_depth(), 32);
  EXPECT_EQ(c->width(), 1);
  EXPECT_EQ(c->height(), 5);
}

TEST_F(ImageIoTest, ConcurrentCallsOnDifferentPathsAreSafe) {
  std::vector<std::thread> threads;
  std::vector<int> failures(4, 0);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      const Image<Rgb8> img = Pattern<Rgb8>(31 + t, 17);
      for (int i = 0; i < 10; ++i) {
        const std::string p = Path(std::to_string(t) + ".png");
        if (!WritePng(p, img.cview()).ok()) ++failures[t];
        auto back = ReadRgb8(p);
        if (!back.ok() || !SameImage(back->cview(), img.cview())) ++failures[t];
        if (ReadImage(Path(std::to_string(t) + ".missing")).ok()) ++failures[t];
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(failures, std::vector<int>(4, 0));
}

// ---------------------------------------------------------------------------------------------
// PNG

TEST_F(PngTest, RoundTripGrey8) {
  const Image<uint8_t> img = Pattern<uint8_t>(37, 11);
  ASSERT_TRUE(WritePng(Path("a.png"), img.cview()).ok());
  ExpectReadImageGives(Path("a.png"), img.cview(), ImageFileFormat::kPng);
  auto g = ReadGrey8(Path("a.png"));
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_TRUE(SameImage(g->cview(), img.cview()));
}

TEST_F(PngTest, RoundTripGrey16) {
  const Image<uint16_t> img = Pattern<uint16_t>(19, 13);
  ASSERT_TRUE(WritePng(Path("a.png"), img.cview()).ok());
  ExpectReadImageGives(Path("a.png"), img.cview(), ImageFileFormat::kPng);
  auto g = ReadGrey16(Path("a.png"));
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_TRUE(SameImage(g->cview(), img.cview()));
}

TEST_F(PngTest, RoundTripRgb8) {
  const Image<Rgb8> img = Pattern<Rgb8>(23, 9);
  ASSERT_TRUE(WritePng(Path("a.png"), img.cview()).ok());
  ExpectReadImageGives(Path("a.png"), img.cview(), ImageFileFormat::kPng);
  auto c = ReadRgb8(Path("a.png"));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_TRUE(SameImage(c->cview(), img.cview()));
}

TEST_F(PngTest, RoundTripRgb16) {
  const Image<Rgb16> img = Pattern<Rgb16>(17, 6);
  ASSERT_TRUE(WritePng(Path("a.png"), img.cview()).ok());
  ExpectReadImageGives(Path("a.png"), img.cview(), ImageFileFormat::kPng);
}

TEST_F(PngTest, RoundTripSubViewsWithPaddedStride) {
  const Image<uint8_t> g = Pattern<uint8_t>(40, 12);
  auto gv = g.cview().SubView(3, 2, 29, 7);
  ASSERT_TRUE(gv.ok());
  ASSERT_TRUE(WritePng(Path("g.png"), *gv).ok());
  ExpectReadImageGives(Path("g.png"), *gv, ImageFileFormat::kPng);
  const Image<Rgb16> c = Pattern<Rgb16>(33, 10);
  auto cv = c.cview().SubView(1, 3, 5, 6);
  ASSERT_TRUE(cv.ok());
  ASSERT_TRUE(WritePng(Path("c.png"), *cv).ok());
  ExpectReadImageGives(Path("c.png"), *cv, ImageFileFormat::kPng);
  const Image<Rgb8> c8 = Pattern<Rgb8>(70, 4);
  auto c8v = c8.cview().SubView(69, 0, 1, 4);  // a single column: stride >> row bytes
  ASSERT_TRUE(c8v.ok());
  ASSERT_TRUE(WritePng(Path("c8.png"), *c8v).ok());
  ExpectReadImageGives(Path("c8.png"), *c8v, ImageFileFormat::kPng);
}

TEST_F(PngTest, Grey16FileIsBigEndianAndComesBackInHostOrder) {
  TestPng t = MakeTestPng(3, 1, 16, PNG_COLOR_TYPE_GRAY, 1, [](int x, int, int) {
    return std::vector<int>{0x0102, 0xff00, 0x00ff}[x];
  });
  const std::string p = WriteBytes("be.png", EncodeTestPng(t));
  auto g = ReadGrey16(p);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ((*g)(0, 0), 0x0102);
  EXPECT_EQ((*g)(1, 0), 0xff00);
  EXPECT_EQ((*g)(2, 0), 0x00ff);
}

TEST_F(PngTest, PaletteOfGreysDecodesToGrey) {
  TestPng t = MakeTestPng(7, 3, 8, PNG_COLOR_TYPE_PALETTE, 1,
                          [](int x, int y, int) { return (x + y) % 3; });
  t.palette = {{0, 0, 0}, {128, 128, 128}, {255, 255, 255}};
  const std::string p = WriteBytes("pal.png", EncodeTestPng(t));
  const Image<uint8_t> want = MakeImage<uint8_t>(7, 3, [](int x, int y) {
    return uint8_t(std::vector<int>{0, 128, 255}[(x + y) % 3]);
  });
  ExpectReadImageGives(p, want.cview(), ImageFileFormat::kPng);
  auto g = ReadGrey8(p);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_TRUE(SameImage(g->cview(), want.cview()));
  auto c = ReadRgb8(p);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ((*c)(1, 0), (Rgb8{128, 128, 128}));
  EXPECT_EQ((*c)(2, 0), (Rgb8{255, 255, 255}));
}

TEST_F(PngTest, LowBitPalettesLikeMiddleburyMasks) {
  for (int depth : {1, 2, 4}) {
    SCOPED_TRACE("bit depth " + std::to_string(depth));
    const int entries = depth == 1 ? 2 : 3;
    TestPng t = MakeTestPng(11, 5, depth, PNG_COLOR_TYPE_PALETTE, 1,
                            [&](int x, int y, int) { return (x * 3 + y) % entries; });
    t.palette = {{0, 0, 0}, {255, 255, 255}, {128, 128, 128}};
    t.palette.resize(entries);
    const std::string p = WriteBytes("pal" + std::to_string(depth) + ".png", EncodeTestPng(t));
    const int values[3] = {0, 255, 128};
    const Image<uint8_t> want = MakeImage<uint8_t>(
        11, 5, [&](int x, int y) { return uint8_t(values[(x * 3 + y) % entries]); });
    ExpectReadImageGives(p, want.cview(), ImageFileFormat::kPng);
  }
}

TEST_F(PngTest, PaletteDecidesOnUsedEntriesOnly) {
  // Entry 2 is a colour but no pixel uses it: still a grey image.
  TestPng t =
      MakeTestPng(4, 2, 8, PNG_COLOR_TYPE_PALETTE, 1, [](int x, int, int) { return x % 2; });
  t.palette = {{10, 10, 10}, {200, 200, 200}, {255, 0, 0}};
  const std::string p = WriteBytes("pal.png", EncodeTestPng(t));
  auto any = ReadImage(p);
  ASSERT_TRUE(any.ok()) << any.status().ToString();
  EXPECT_EQ(any->channels(), 1);
  auto g = ReadGrey8(p);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ((*g)(0, 0), 10);
  EXPECT_EQ((*g)(1, 1), 200);
}

TEST_F(PngTest, PaletteWithColourIsRgbAndRefusedAsGrey) {
  TestPng t = MakeTestPng(5, 4, 8, PNG_COLOR_TYPE_PALETTE, 1,
                          [](int x, int y, int) { return (x == 3 && y == 2) ? 1 : 0; });
  t.palette = {{128, 128, 128}, {255, 0, 0}};
  const std::string p = WriteBytes("colour_pal.png", EncodeTestPng(t));
  auto any = ReadImage(p);
  ASSERT_TRUE(any.ok()) << any.status().ToString();
  EXPECT_EQ(any->channels(), 3);
  EXPECT_TRUE(IsError(ReadGrey8(p).status(), StatusCode::kInvalidArgument, p,
                      {"expected 1 channel", "x=3 y=2", "ReadRgb8"}));
  auto c = ReadRgb8(p);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ((*c)(3, 2), (Rgb8{255, 0, 0}));
  EXPECT_EQ((*c)(0, 0), (Rgb8{128, 128, 128}));
}

TEST_F(PngTest, PaletteTransparencyIsDropped) {
  TestPng t = MakeTestPng(3, 1, 8, PNG_COLOR_TYPE_PALETTE, 1, [](int x, int, int) { return x; });
  t.palette = {{0, 0, 0}, {128, 128, 128}, {255, 255, 255}};
  t.trns = {0, 128, 255};
  const std::string p = WriteBytes("trns.png", EncodeTestPng(t));
  auto g = ReadGrey8(p);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ((*g)(0, 0), 0);
  EXPECT_EQ((*g)(1, 0), 128);
  EXPECT_EQ((*g)(2, 0), 255);
}

TEST_F(PngTest, LowBitGreyIsScaledTo8Bits) {
  struct Case {
    int depth;
    std::vector<int> stored;
    std::vector<int> want;
  };
  const Case cases[] = {
      {1, {0, 1, 1, 0, 1}, {0, 255, 255, 0, 255}},
      {2, {0, 1, 2, 3, 1}, {0, 85, 170, 255, 85}},
      {4, {0, 1, 8, 15, 7}, {0, 17, 136, 255, 119}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE("bit depth " + std::to_string(c.depth));
    TestPng t = MakeTestPng(5, 2, c.depth, PNG_COLOR_TYPE_GRAY, 1,
                            [&](int x, int, int) { return c.stored[x]; });
    const std::string p =
        WriteBytes(std::string("g") + std::to_string(c.depth) + ".png", EncodeTestPng(t));
    const Image<uint8_t> want =
        MakeImage<uint8_t>(5, 2, [&](int x, int) { return uint8_t(c.want[x]); });
    ExpectReadImageGives(p, want.cview(), ImageFileFormat::kPng);
    auto g16 = ReadGrey16(p);
    ASSERT_TRUE(g16.ok());
    EXPECT_EQ((*g16)(1, 1), c.want[1]);  // widened, not rescaled
  }
}

TEST_F(PngTest, AlphaIsDropped) {
  TestPng ga = MakeTestPng(4, 3, 8, PNG_COLOR_TYPE_GRAY_ALPHA, 2,
                           [](int x, int y, int c) { return c == 0 ? x * 10 + y : 77; });
  const std::string p = WriteBytes("ga.png", EncodeTestPng(ga));
  ExpectReadImageGives(
      p, MakeImage<uint8_t>(4, 3, [](int x, int y) { return uint8_t(x * 10 + y); }).cview(),
      ImageFileFormat::kPng);
  TestPng rgba = MakeTestPng(4, 3, 16, PNG_COLOR_TYPE_RGB_ALPHA, 4,
                             [](int x, int y, int c) { return c == 3 ? 1 : 1000 * c + x + y; });
  const std::string q = WriteBytes("rgba16.png", EncodeTestPng(rgba));
  ExpectReadImageGives(
      q,
      MakeImage<Rgb16>(
          4, 3,
          [](int x, int y) {
            return Rgb16{uint16_t(x + y), uint16_t(1000 + x + y), uint16_t(2000 + x + y)};
          })
          .cview(),
      ImageFileFormat::kPng);
}

TEST_F(PngTest, InterlacedFileDecodes) {
  TestPng t = MakeTestPng(13, 9, 8, PNG_COLOR_TYPE_RGB, 3,
                          [](int x, int y, int c) { return (x * 17 + y * 5 + c * 80) & 255; });
  t.interlace = true;
  const std::string p = WriteBytes("adam7.png", EncodeTestPng(t));
  ExpectReadImageGives(p,
                       MakeImage<Rgb8>(13, 9,
                                       [](int x, int y) {
                                         return Rgb8{uint8_t((x * 17 + y * 5) & 255),
                                                     uint8_t((x * 17 + y * 5 + 80) & 255),
                                                     uint8_t((x * 17 + y * 5 + 160) & 255)};
                                       })
                           .cview(),
                       ImageFileFormat::kPng);
}

TEST_F(PngTest, TypedReadersConvertOrRefuse) {
  ASSERT_TRUE(WritePng(Path("g8.png"), Pattern<uint8_t>(6, 4).cview()).ok());
  ASSERT_TRUE(WritePng(Path("g16.png"), Pattern<uint16_t>(6, 4).cview()).ok());
  ASSERT_TRUE(WritePng(Path("c8.png"), Pattern<Rgb8>(6, 4).cview()).ok());
  ASSERT_TRUE(WritePng(Path("c16.png"), Pattern<Rgb16>(6, 4).cview()).ok());

  auto rgb = ReadRgb8(Path("g8.png"));  // grey replicated
  ASSERT_TRUE(rgb.ok());
  const uint8_t v = Pattern<uint8_t>(6, 4)(5, 3);
  EXPECT_EQ((*rgb)(5, 3), (Rgb8{v, v, v}));
  auto wide = ReadGrey16(Path("g8.png"));  // widened, value unchanged
  ASSERT_TRUE(wide.ok());
  EXPECT_EQ((*wide)(5, 3), v);

  EXPECT_TRUE(IsError(ReadRgb8(Path("g16.png")).status(), StatusCode::kInvalidArgument,
                      Path("g16.png"), {"16-bit"}));
  EXPECT_TRUE(IsError(ReadRgb8(Path("c16.png")).status(), StatusCode::kInvalidArgument,
                      Path("c16.png"), {"16-bit"}));
  EXPECT_TRUE(IsError(ReadGrey8(Path("g16.png")).status(), StatusCode::kInvalidArgument,
                      Path("g16.png"), {"16-bit", "ReadGrey16"}));
  EXPECT_TRUE(IsError(ReadGrey8(Path("c8.png")).status(), StatusCode::kInvalidArgument,
                      Path("c8.png"), {"channel"}));
  EXPECT_TRUE(IsError(ReadGrey16(Path("c16.png")).status(), StatusCode::kInvalidArgument,
                      Path("c16.png"), {"channel"}));
  EXPECT_TRUE(IsError(ReadPfm(Path("g8.png")).status(), StatusCode::kInvalidArgument,
                      Path("g8.png"), {"PFM", "PNG"}));
}

TEST_F(PngTest, Grey8AcceptsRgbFileWithGreyPixels) {
  const Image<Rgb8> c = MakeImage<Rgb8>(5, 3, [](int x, int y) {
    const uint8_t v = uint8_t(x * 40 + y);
    return Rgb8{v, v, v};
  });
  ASSERT_TRUE(WritePng(Path("greyish.png"), c.cview()).ok());
  auto any = ReadImage(Path("greyish.png"));
  ASSERT_TRUE(any.ok());
  EXPECT_EQ(any->channels(), 3);  // an RGB file stays RGB for ReadImage
  auto g = ReadGrey8(Path("greyish.png"));
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ((*g)(4, 2), 4 * 40 + 2);
}

TEST_F(PngTest, CorruptDataIsDataLoss) {
  const std::string p = WriteBytes("garbage.png", kPngSignature + "this is not a chunk stream");
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p, {"PNG", "libpng"}));
}

TEST_F(PngTest, TruncatedAtSeveralLengthsIsDataLoss) {
  ASSERT_TRUE(WritePng(Path("full.png"), Pattern<Rgb8>(64, 48).cview()).ok());
  const std::string full = ReadBytes(Path("full.png"));
  ASSERT_GT(full.size(), 200u);
  for (size_t len : {size_t{1}, size_t{4}, size_t{8}, size_t{16}, size_t{33}, size_t{45},
                     full.size() / 2, full.size() - 13, full.size() - 12, full.size() - 1}) {
    SCOPED_TRACE("length " + std::to_string(len));
    const std::string p = WriteBytes("cut.png", full.substr(0, len));
    EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p, {"truncated PNG"}));
    EXPECT_TRUE(IsError(ReadRgb8(p).status(), StatusCode::kDataLoss, p, {"truncated PNG"}));
  }
}

TEST_F(PngTest, CrcErrorIsDataLoss) {
  ASSERT_TRUE(WritePng(Path("full.png"), Pattern<uint8_t>(16, 16).cview()).ok());
  const std::string full = ReadBytes(Path("full.png"));
  std::string bad_ihdr = full;
  bad_ihdr[16 + 3] ^= 0x01;  // low byte of the width in IHDR
  const std::string p = WriteBytes("ihdr.png", bad_ihdr);
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p, {"CRC"}));
  const size_t idat = full.find("IDAT");
  ASSERT_NE(idat, std::string::npos);
  // A damaged CRC over intact data: only the CRC check can catch it.
  const size_t idat_len = size_t(uint8_t(full[idat - 4])) << 24 |
                          size_t(uint8_t(full[idat - 3])) << 16 |
                          size_t(uint8_t(full[idat - 2])) << 8 | uint8_t(full[idat - 1]);
  std::string bad_crc = full;
  bad_crc[idat + 4 + idat_len] ^= 0x01;
  const std::string q = WriteBytes("idat_crc.png", bad_crc);
  EXPECT_TRUE(IsError(ReadImage(q).status(), StatusCode::kDataLoss, q, {"IDAT", "CRC"}));
  // Damaged data: zlib may notice before the CRC does; either way it is corrupt.
  std::string bad_data = full;
  bad_data[idat + 4 + 3] ^= 0x40;
  const std::string r = WriteBytes("idat_data.png", bad_data);
  EXPECT_TRUE(IsError(ReadImage(r).status(), StatusCode::kDataLoss, r, {"corrupt PNG"}));
}

TEST_F(PngTest, HeaderSizeIsCheckedBeforeDecoding) {
  const std::string huge = WriteBytes("huge.png", PngHeaderOnly(100000, 100000));
  EXPECT_TRUE(IsError(ReadImage(huge).status(), StatusCode::kInvalidArgument, huge,
                      {"100000x100000", "2^28"}));
  // A long, thin image is fine by parvis's rule even though libpng's default limit is 1e6.
  const std::string wide = WriteBytes("wide.png", PngHeaderOnly(2000000, 1));
  const Status wide_status = ReadImage(wide).status();
  EXPECT_TRUE(IsError(wide_status, StatusCode::kDataLoss, wide, {"PNG"}));
  EXPECT_EQ(wide_status.message().find("limit"), std::string::npos) << wide_status.message();
  const std::string zero = WriteBytes("zero.png", PngHeaderOnly(0, 10));
  EXPECT_TRUE(IsError(ReadImage(zero).status(), StatusCode::kDataLoss, zero, {"libpng"}));
}

TEST_F(PngTest, WideImageRoundTrips) {
  const Image<uint8_t> img = Pattern<uint8_t>(1500000, 1);
  const Status s = WritePng(Path("wide.png"), img.cview());
  ASSERT_TRUE(s.ok()) << s.ToString();
  ExpectReadImageGives(Path("wide.png"), img.cview(), ImageFileFormat::kPng);
}

// The masks of Middlebury scene folders hold only 0, 128 and 255, 255 in each, and 128 in some
// disc.png (palette and 1/2/4-bit grey files as the dataset ships them).
void ExpectMiddleburyMasksAreZero128Or255(const std::vector<std::string>& dirs) {
  bool saw_128_in_disc = false;
  for (const std::string& dir : dirs) {
    for (const char* mask : {"nonocc", "all", "disc"}) {
      const std::string p = dir + "/" + mask + ".png";
      SCOPED_TRACE(p);
      auto any = ReadImage(p);
      ASSERT_TRUE(any.ok()) << any.status().ToString();
      EXPECT_EQ(any->channels(), 1);
      auto g = ReadGrey8(p);
      ASSERT_TRUE(g.ok()) << g.status().ToString();
      int counts[256] = {};
      for (int y = 0; y < g->height(); ++y) {
        for (int x = 0; x < g->width(); ++x) ++counts[(*g)(x, y)];
      }
      for (int v = 0; v < 256; ++v) {
        if (v != 0 && v != 128 && v != 255) {
          EXPECT_EQ(counts[v], 0) << "value " << v;
        }
      }
      EXPECT_GT(counts[255], 0);
      if (std::string(mask) == "disc" && counts[128] > 0) saw_128_in_disc = true;
    }
  }
  EXPECT_TRUE(saw_128_in_disc);
}

void ExpectMiddleburyImagesDecode(const std::vector<std::string>& dirs) {
  for (const std::string& dir : dirs) {
    SCOPED_TRACE(dir);
    auto left = ReadRgb8(dir + "/left.png");
    auto right = ReadRgb8(dir + "/right.png");
    auto disp = ReadGrey8(dir + "/disp_left.png");
    ASSERT_TRUE(left.ok()) << left.status().ToString();
    ASSERT_TRUE(right.ok()) << right.status().ToString();
    ASSERT_TRUE(disp.ok()) << disp.status().ToString();
    EXPECT_EQ(left->width(), right->width());
    EXPECT_EQ(left->width(), disp->width());
    EXPECT_EQ(left->height(), disp->height());
  }
}

std::vector<std::string> SharedMiddleburyScenes() {
  std::vector<std::string> dirs;
  for (const char* scene : {"tsukuba", "venus", "teddy", "cones"}) {
    dirs.push_back(SharedData("middlebury2001_2003/") + scene);
  }
  return dirs;
}

// data/middlebury/tsukuba: the shared scene's files, bytes unchanged, always present.
const std::string kBundledTsukuba = parvis::testing::BundledDataDir() + "/middlebury/tsukuba";

TEST_F(PngTest, BundledTsukubaMasksAreZero128Or255) {
  ExpectMiddleburyMasksAreZero128Or255({kBundledTsukuba});
}

TEST_F(PngTest, BundledTsukubaDecodes) {
  ExpectMiddleburyImagesDecode({kBundledTsukuba});
  auto left = ReadRgb8(kBundledTsukuba + "/left.png");
  ASSERT_TRUE(left.ok()) << left.status().ToString();
  EXPECT_EQ(left->width(), 384);  // data/README.md
  EXPECT_EQ(left->height(), 288);
}

TEST_F(PngTest, MiddleburyMasksAreZero128Or255) {
  PARVIS_REQUIRE_SHARED_DATA();
  ExpectMiddleburyMasksAreZero128Or255(SharedMiddleburyScenes());
}

TEST_F(PngTest, MiddleburyImagesDecode) {
  PARVIS_REQUIRE_SHARED_DATA();
  ExpectMiddleburyImagesDecode(SharedMiddleburyScenes());
}

// ---------------------------------------------------------------------------------------------
// PNM

TEST_F(PnmTest, RoundTripGrey8) {
  const Image<uint8_t> img = Pattern<uint8_t>(29, 7);
  ASSERT_TRUE(WritePnm(Path("a.pgm"), img.cview()).ok());
  ExpectReadImageGives(Path("a.pgm"), img.cview(), ImageFileFormat::kPnm);
  auto g = ReadGrey8(Path("a.pgm"));
  ASSERT_TRUE(g.ok());
  EXPECT_TRUE(SameImage(g->cview(), img.cview()));
}

TEST_F(PnmTest, RoundTripGrey16) {
  const Image<uint16_t> img = Pattern<uint16_t>(13, 8);
  ASSERT_TRUE(WritePnm(Path("a.pgm"), img.cview()).ok());
  ExpectReadImageGives(Path("a.pgm"), img.cview(), ImageFileFormat::kPnm);
  auto g = ReadGrey16(Path("a.pgm"));
  ASSERT_TRUE(g.ok());
  EXPECT_TRUE(SameImage(g->cview(), img.cview()));
}

TEST_F(PnmTest, RoundTripRgb8) {
  const Image<Rgb8> img = Pattern<Rgb8>(11, 14);
  ASSERT_TRUE(WritePnm(Path("a.ppm"), img.cview()).ok());
  ExpectReadImageGives(Path("a.ppm"), img.cview(), ImageFileFormat::kPnm);
  auto c = ReadRgb8(Path("a.ppm"));
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(SameImage(c->cview(), img.cview()));
}

TEST_F(PnmTest, RoundTripRgb16) {
  const Image<Rgb16> img = Pattern<Rgb16>(10, 3);
  ASSERT_TRUE(WritePnm(Path("a.ppm"), img.cview()).ok());
  ExpectReadImageGives(Path("a.ppm"), img.cview(), ImageFileFormat::kPnm);
}

TEST_F(PnmTest, RoundTripSubViewsWithPaddedStride) {
  const Image<uint16_t> g = Pattern<uint16_t>(50, 9);
  auto gv = g.cview().SubView(7, 1, 31, 8);
  ASSERT_TRUE(gv.ok());
  ASSERT_TRUE(WritePnm(Path("g.pgm"), *gv).ok());
  ExpectReadImageGives(Path("g.pgm"), *gv, ImageFileFormat::kPnm);
  const Image<Rgb8> c = Pattern<Rgb8>(21, 21);
  auto cv = c.cview().SubView(20, 5, 1, 16);
  ASSERT_TRUE(cv.ok());
  ASSERT_TRUE(WritePnm(Path("c.ppm"), *cv).ok());
  ExpectReadImageGives(Path("c.ppm"), *cv, ImageFileFormat::kPnm);
}

TEST_F(PnmTest, WritesBinaryHeaderAndBigEndianSamples) {
  const Image<uint16_t> g =
      MakeImage<uint16_t>(2, 1, [](int x, int) { return uint16_t(x == 0 ? 0x0102 : 0xa0b0); });
  ASSERT_TRUE(WritePnm(Path("g.pgm"), g.cview()).ok());
  EXPECT_EQ(ReadBytes(Path("g.pgm")), std::string("P5\n2 1\n65535\n\x01\x02\xa0\xb0"));
  const Image<Rgb8> c = MakeImage<Rgb8>(1, 2, [](int, int y) { return Rgb8{uint8_t(y), 2, 3}; });
  ASSERT_TRUE(WritePnm(Path("c.ppm"), c.cview()).ok());
  EXPECT_EQ(ReadBytes(Path("c.ppm")), std::string("P6\n1 2\n255\n\x00\x02\x03\x01\x02\x03", 17));
}

TEST_F(PnmTest, HeaderCommentsAndWhitespace) {
  const std::string p = WriteBytes("c.pgm",
                                   "P5 # made by hand\n# another comment\n 3\t#w\n\r\n2 # h\n"
                                   "255\nABCDEF");
  auto g = ReadGrey8(p);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ((*g)(0, 0), 'A');
  EXPECT_EQ((*g)(2, 1), 'F');
  // The single whitespace after maxval may be a space, and the first sample may look like one.
  const std::string q = WriteBytes("d.pgm", std::string("P5\n1 1\n255 \n"));
  auto h = ReadGrey8(q);
  ASSERT_TRUE(h.ok()) << h.status().ToString();
  EXPECT_EQ((*h)(0, 0), '\n');
}

TEST_F(PnmTest, SamplesAreReturnedAsStored) {
  const std::string p = WriteBytes("m15.pgm", std::string("P5\n3 1\n15\n\x00\x07\x0f", 13));
  auto g = ReadGrey8(p);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ((*g)(1, 0), 7);
  EXPECT_EQ((*g)(2, 0), 15);
  const std::string q = WriteBytes("m1000.pgm", std::string("P5\n2 1\n1000\n\x03\xe8\x00\x01", 16));
  auto any = ReadImage(q);
  ASSERT_TRUE(any.ok()) << any.status().ToString();
  EXPECT_EQ(any->bit_depth(), 16);
  auto w = ReadGrey16(q);
  ASSERT_TRUE(w.ok());
  EXPECT_EQ((*w)(0, 0), 1000);
  EXPECT_EQ((*w)(1, 0), 1);
  const std::string r = WriteBytes("m1.pgm", std::string("P5\n2 1\n1\n\x00\x01", 12));
  auto b = ReadGrey8(r);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ((*b)(1, 0), 1);
}

TEST_F(PnmTest, ZeroWidthOrHeightIsRefused) {
  const std::string p = WriteBytes("w0.pgm", "P5\n0 4\n255\n");
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kInvalidArgument, p, {">= 1", "0x4"}));
  const std::string q = WriteBytes("h0.ppm", "P6\n4 0\n255\n");
  EXPECT_TRUE(IsError(ReadImage(q).status(), StatusCode::kInvalidArgument, q, {"4x0"}));
}

TEST_F(PnmTest, HugeHeaderIsRefusedWithoutAllocating) {
  // 10^10 pixels: reading it would need 30 GB; the refusal must come from the header alone.
  const std::string p = WriteBytes("huge.ppm", "P6\n100000 100000\n255\n" + std::string(64, 'x'));
  EXPECT_TRUE(
      IsError(ReadImage(p).status(), StatusCode::kInvalidArgument, p, {"100000x100000", "2^28"}));
  const std::string q = WriteBytes("huger.pgm", "P5\n99999999999999999999999 1\n255\n");
  EXPECT_TRUE(IsError(ReadImage(q).status(), StatusCode::kInvalidArgument, q, {"2^28"}));
  const std::string r = WriteBytes("thin.pgm", "P5\n1 268435457\n255\n");
  EXPECT_TRUE(IsError(ReadImage(r).status(), StatusCode::kInvalidArgument, r, {"2^28"}));
}

TEST_F(PnmTest, TruncatedIsDataLoss) {
  const std::string p = WriteBytes("t.ppm", "P6\n4 3\n255\n" + std::string(30, 'x'));
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p,
                      {"truncated: expected 36 bytes of pixel data after the header, found 30"}));
  const std::string q = WriteBytes("t16.pgm", "P5\n4 3\n65535\n" + std::string(23, 'x'));
  EXPECT_TRUE(IsError(ReadImage(q).status(), StatusCode::kDataLoss, q, {"expected 24 bytes"}));
  for (const char* header : {"P5", "P5\n", "P5\n4", "P5\n4 ", "P5\n4 3", "P5\n4 3\n255",
                             "P5\n4 3\n# comment without end"}) {
    SCOPED_TRACE(header);
    const std::string r = WriteBytes("h.pgm", header);
    EXPECT_TRUE(IsError(ReadImage(r).status(), StatusCode::kDataLoss, r, {"truncated"}));
  }
}

TEST_F(PnmTest, MaxvalOutOfRangeIsDataLoss) {
  const std::string p = WriteBytes("m0.pgm", "P5\n1 1\n0\nx");
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p, {"maxval", "got 0"}));
  const std::string q = WriteBytes("m70000.pgm", "P5\n1 1\n70000\nxx");
  EXPECT_TRUE(IsError(ReadImage(q).status(), StatusCode::kDataLoss, q, {"maxval", "got 70000"}));
}

TEST_F(PnmTest, MalformedHeaderIsDataLoss) {
  for (const char* bytes : {"P5\nabc 2\n255\nxx", "P5\n2 -1\n255\nxx", "P52 1\n255\nxx",
                            "P5\n2 1\n255x\nxx", "P5\n+2 1\n255\nxx"}) {
    SCOPED_TRACE(bytes);
    const std::string p = WriteBytes("bad.pgm", bytes);
    const Status s = ReadImage(p).status();
    EXPECT_TRUE(IsError(s, StatusCode::kDataLoss, p)) << s.ToString();
  }
}

TEST_F(PnmTest, TypedReadersConvertOrRefuse) {
  const std::string colour = WriteBytes("c.ppm", "P6\n2 1\n255\n\x01\x02\x03\x04\x04\x04");
  EXPECT_TRUE(IsError(ReadGrey8(colour).status(), StatusCode::kInvalidArgument, colour,
                      {"channel", "x=0 y=0"}));
  const std::string grey = WriteBytes("g.ppm", "P6\n2 1\n255\n\x09\x09\x09\x04\x04\x04");
  auto g = ReadGrey8(grey);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ((*g)(0, 0), 9);
  EXPECT_EQ((*g)(1, 0), 4);
  ASSERT_TRUE(WritePnm(Path("c16.ppm"), Pattern<Rgb16>(3, 3).cview()).ok());
  EXPECT_TRUE(IsError(ReadRgb8(Path("c16.ppm")).status(), StatusCode::kInvalidArgument,
                      Path("c16.ppm"), {"16-bit"}));
}

// ---------------------------------------------------------------------------------------------
// PFM

Image<float> SpecialFloats() {
  float nan_payload;
  const uint32_t bits = 0x7fc01234u;  // a quiet NaN with a payload, which must survive
  std::memcpy(&nan_payload, &bits, 4);
  const float values[] = {std::numeric_limits<float>::infinity(),
                          -std::numeric_limits<float>::infinity(),
                          std::numeric_limits<float>::quiet_NaN(),
                          nan_payload,
                          -0.0f,
                          1e-40f,  // subnormal
                          std::numeric_limits<float>::max(),
                          -1.5f,
                          0.0f};
  return MakeImage<float>(3, 3, [&](int x, int y) { return values[y * 3 + x]; });
}

TEST_F(PfmTest, RoundTripGreyKeepsInfAndNan) {
  const Image<float> img = SpecialFloats();
  ASSERT_TRUE(WritePfm(Path("a.pfm"), img.cview()).ok());
  ExpectReadImageGives(Path("a.pfm"), img.cview(), ImageFileFormat::kPfm);
  auto f = ReadPfm(Path("a.pfm"));
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_TRUE(SameImage(f->cview(), img.cview()));
  EXPECT_TRUE(std::isinf((*f)(0, 0)) && (*f)(0, 0) > 0);
  EXPECT_TRUE(std::isnan((*f)(2, 0)));
}

TEST_F(PfmTest, RoundTripRgbKeepsInfAndNan) {
  Image<RgbF> img = Pattern<RgbF>(6, 5);
  img(1, 1) = RgbF{std::numeric_limits<float>::infinity(), 1.0f, 2.0f};
  img(4, 3) = RgbF{0.5f, std::numeric_limits<float>::quiet_NaN(), -0.0f};
  ASSERT_TRUE(WritePfm(Path("a.pfm"), img.cview()).ok());
  ExpectReadImageGives(Path("a.pfm"), img.cview(), ImageFileFormat::kPfm);
}

TEST_F(PfmTest, RoundTripSubViewsWithPaddedStride) {
  const Image<float> g = Pattern<float>(40, 10);
  auto gv = g.cview().SubView(5, 2, 17, 7);
  ASSERT_TRUE(gv.ok());
  ASSERT_TRUE(WritePfm(Path("g.pfm"), *gv).ok());
  ExpectReadImageGives(Path("g.pfm"), *gv, ImageFileFormat::kPfm);
  const Image<RgbF> c = Pattern<RgbF>(9, 9);
  auto cv = c.cview().SubView(8, 0, 1, 9);
  ASSERT_TRUE(cv.ok());
  ASSERT_TRUE(WritePfm(Path("c.pfm"), *cv).ok());
  ExpectReadImageGives(Path("c.pfm"), *cv, ImageFileFormat::kPfm);
}

TEST_F(PfmTest, WritesLittleEndianBottomToTop) {
  const Image<float> img =
      MakeImage<float>(2, 2, [](int x, int y) { return float(1 + x + 2 * y); });
  ASSERT_TRUE(WritePfm(Path("a.pfm"), img.cview()).ok());
  const std::string want = "Pf\n2 2\n-1\n" + FloatBytes(3, false) + FloatBytes(4, false) +
                           FloatBytes(1, false) + FloatBytes(2, false);
  EXPECT_EQ(ReadBytes(Path("a.pfm")), want);
}

TEST_F(PfmTest, ReadsBigEndianFixture) {
  // Positive scale = big-endian; the first row in the file is the bottom row.
  const float inf = std::numeric_limits<float>::infinity();
  const std::string bytes = "Pf\n2 2\n1.0\n" + FloatBytes(10.5f, true) + FloatBytes(inf, true) +
                            FloatBytes(-2.25f, true) + FloatBytes(7.0f, true);
  const std::string p = WriteBytes("be.pfm", bytes);
  auto f = ReadPfm(p);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ((*f)(0, 0), -2.25f);
  EXPECT_EQ((*f)(1, 0), 7.0f);
  EXPECT_EQ((*f)(0, 1), 10.5f);
  EXPECT_EQ((*f)(1, 1), inf);
}

TEST_F(PfmTest, ReadsLittleEndianRgbFixture) {
  std::string bytes = "PF\n1 2\n-1.000000\n";
  for (float v : {4.0f, 5.0f, 6.0f, 1.0f, 2.0f, 3.0f}) bytes += FloatBytes(v, false);
  const std::string p = WriteBytes("le.pfm", bytes);
  auto any = ReadImage(p);
  ASSERT_TRUE(any.ok()) << any.status().ToString();
  const auto* img = std::get_if<Image<RgbF>>(&any->image);
  ASSERT_NE(img, nullptr);
  EXPECT_EQ((*img)(0, 0), (RgbF{1, 2, 3}));
  EXPECT_EQ((*img)(0, 1), (RgbF{4, 5, 6}));
}

TEST_F(PfmTest, ScaleMagnitudeDoesNotRescale) {
  const std::string p = WriteBytes("s.pfm", "Pf\n1 1\n-0.003922\n" + FloatBytes(200.0f, false));
  auto f = ReadPfm(p);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ((*f)(0, 0), 200.0f);
  const std::string q = WriteBytes("t.pfm", "Pf 1 1 +2.5e1\n" + FloatBytes(-3.0f, true));
  auto g = ReadPfm(q);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ((*g)(0, 0), -3.0f);
}

TEST_F(PfmTest, TruncatedIsDataLoss) {
  const std::string p = WriteBytes("a.pfm", "Pf\n20 15\n-1\n" + std::string(600, '\0'));
  const Status s = ReadPfm(p).status();
  EXPECT_EQ(s.code(), StatusCode::kDataLoss);
  EXPECT_EQ(s.message(),
            p + ": truncated: expected 1200 bytes of float data after the header, found 600");
  for (const char* header : {"Pf", "Pf\n20", "Pf\n20 15", "Pf\n20 15\n", "Pf\n20 15\n-1"}) {
    SCOPED_TRACE(header);
    const std::string q = WriteBytes("h.pfm", header);
    EXPECT_TRUE(IsError(ReadImage(q).status(), StatusCode::kDataLoss, q, {"truncated"}));
  }
}

TEST_F(PfmTest, BadScaleIsDataLoss) {
  for (const char* scale : {"0", "0.0", "-0", "abc", "nan", "inf", "-", "1.0x", "1e999"}) {
    SCOPED_TRACE(scale);
    std::string bytes = "Pf\n1 1\n";
    bytes += scale;
    bytes += '\n';
    bytes += FloatBytes(1, false);
    std::string quoted = "'";
    quoted += scale;
    quoted += "'";
    const std::string p = WriteBytes("bad.pfm", bytes);
    EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p, {"scale", quoted}));
  }
}

TEST_F(PfmTest, SizeIsCheckedBeforeAllocating) {
  const std::string p = WriteBytes("huge.pfm", "Pf\n100000 100000\n-1\n" + std::string(8, '\0'));
  EXPECT_TRUE(IsError(ReadPfm(p).status(), StatusCode::kInvalidArgument, p, {"2^28"}));
  const std::string q = WriteBytes("zero.pfm", "PF\n0 3\n-1\n");
  EXPECT_TRUE(IsError(ReadImage(q).status(), StatusCode::kInvalidArgument, q, {">= 1"}));
}

TEST_F(PfmTest, ReadPfmRefusesOtherLayouts) {
  ASSERT_TRUE(WritePfm(Path("rgb.pfm"), Pattern<RgbF>(2, 2).cview()).ok());
  EXPECT_TRUE(IsError(ReadPfm(Path("rgb.pfm")).status(), StatusCode::kInvalidArgument,
                      Path("rgb.pfm"), {"1 channel", "PF"}));
  ASSERT_TRUE(WritePfm(Path("g.pfm"), Pattern<float>(2, 2).cview()).ok());
  EXPECT_TRUE(IsError(ReadGrey8(Path("g.pfm")).status(), StatusCode::kInvalidArgument,
                      Path("g.pfm"), {"float", "ReadPfm"}));
  EXPECT_TRUE(IsError(ReadRgb8(Path("rgb.pfm")).status(), StatusCode::kInvalidArgument,
                      Path("rgb.pfm"), {"float"}));
  EXPECT_TRUE(IsError(ReadGrey16(Path("g.pfm")).status(), StatusCode::kInvalidArgument,
                      Path("g.pfm"), {"float"}));
}

// ---------------------------------------------------------------------------------------------
// JPEG

TEST_F(JpegTest, DecodesGrey) {
  const std::string bytes = EncodeTestJpeg(GreyRamp(40, 24), 40, 24, 1, JCS_GRAYSCALE);
  const std::string p = WriteBytes("g.jpg", bytes);
  auto any = ReadImage(p);
  ASSERT_TRUE(any.ok()) << any.status().ToString();
  EXPECT_EQ(any->format, ImageFileFormat::kJpeg);
  EXPECT_EQ(any->channels(), 1);
  EXPECT_EQ(any->bit_depth(), 8);
  auto g = ReadGrey8(p);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  const std::vector<unsigned char> want = GreyRamp(40, 24);
  int max_err = 0;
  for (int y = 0; y < 24; ++y) {
    for (int x = 0; x < 40; ++x)
      max_err = std::max(max_err, std::abs((*g)(x, y) - want[y * 40 + x]));
  }
  EXPECT_LE(max_err, 2);
  auto c = ReadRgb8(p);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ((*c)(5, 5).r, (*g)(5, 5));
  EXPECT_EQ((*c)(5, 5).b, (*g)(5, 5));
}

TEST_F(JpegTest, DecodesColour) {
  const std::string p =
      WriteBytes("c.jpg", EncodeTestJpeg(ColourBlocks(32, 32), 32, 32, 3, JCS_RGB));
  auto c = ReadRgb8(p);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ASSERT_EQ(c->width(), 32);
  ASSERT_EQ(c->height(), 32);
  for (int b = 0; b < 4; ++b) {
    const Rgb8 got = (*c)(8 + 16 * (b % 2), 8 + 16 * (b / 2));
    const Rgb8 want = kBlockColours[b];
    EXPECT_NEAR(got.r, want.r, 4) << "block " << b;
    EXPECT_NEAR(got.g, want.g, 4) << "block " << b;
    EXPECT_NEAR(got.b, want.b, 4) << "block " << b;
  }
  auto any = ReadImage(p);
  ASSERT_TRUE(any.ok());
  EXPECT_EQ(any->channels(), 3);
  EXPECT_TRUE(IsError(ReadGrey8(p).status(), StatusCode::kInvalidArgument, p, {"channel"}));
}

TEST_F(JpegTest, TruncatedAtSeveralLengthsIsDataLoss) {
  const std::string full = EncodeTestJpeg(ColourBlocks(64, 48), 64, 48, 3, JCS_RGB);
  ASSERT_GT(full.size(), 400u);
  for (size_t len : {size_t{1}, size_t{2}, size_t{3}, size_t{20}, size_t{200}, full.size() / 2,
                     full.size() - 40, full.size() - 2}) {
    SCOPED_TRACE("length " + std::to_string(len));
    const std::string p = WriteBytes("cut.jpg", full.substr(0, len));
    EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p, {"truncated JPEG"}));
    EXPECT_TRUE(IsError(ReadRgb8(p).status(), StatusCode::kDataLoss, p, {"truncated JPEG"}));
  }
}

TEST_F(JpegTest, CorruptIsDataLoss) {
  const std::string p = WriteBytes("bad.jpg", "\xff\xd8\xff\xe0 this is not a JPEG at all......");
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p, {"JPEG", "libjpeg"}));
  // A valid header followed by a scan of garbage with a bogus marker in it.
  std::string full = EncodeTestJpeg(ColourBlocks(64, 48), 64, 48, 3, JCS_RGB);
  const size_t sos = full.find("\xff\xda");
  ASSERT_NE(sos, std::string::npos);
  for (size_t i = sos + 20; i < full.size() - 2; ++i) full[i] = char(i * 37);
  full[sos + 40] = '\xff';
  full[sos + 41] = '\xd3';  // an out-of-sequence restart marker
  const std::string q = WriteBytes("scan.jpg", full);
  EXPECT_TRUE(IsError(ReadImage(q).status(), StatusCode::kDataLoss, q, {"JPEG"}));
}

TEST_F(JpegTest, CmykIsRefused) {
  std::vector<unsigned char> px(16 * 16 * 4, 100);
  const std::string p = WriteBytes("cmyk.jpg", EncodeTestJpeg(px, 16, 16, 4, JCS_CMYK));
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p, {"CMYK"}));
}

// The committed crop of TUD-Campus frame 36 (tests/data/people, 240x380, JPEG quality 90).
TEST_F(JpegTest, FixturePhotoDecodes) {
  auto c = ReadRgb8(parvis::testing::FixtureDir() + "/people/tud_campus_000036_crop.jpg");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->width(), 240);
  EXPECT_EQ(c->height(), 380);
}

TEST_F(JpegTest, RealPhotoDecodes) {
  PARVIS_REQUIRE_SHARED_DATA();
  auto c = ReadRgb8(SharedData("people/tud_campus_000001.jpg"));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->width(), 640);
  EXPECT_EQ(c->height(), 480);
}

// ---------------------------------------------------------------------------------------------
// Declared sizes are checked against the data present before the pixels are allocated.
//
// Each *UnderMemoryLimit test decodes in a child whose address space may grow by only
// kDecodeHeadroomBytes: the fix refuses the file from its header, while allocating the declared
// image (0.75-1.6 GB) fails there, with a different message, and libjpeg-turbo would abort
// (an uncaught allocation failure) or the test would read the wrong error.

constexpr uint64_t kDecodeHeadroomBytes = uint64_t{128} << 20;

class DecodeBoundTest : public IoTempDirTest {
 protected:
  void SetUp() override {
    IoTempDirTest::SetUp();
    GTEST_FLAG_SET(death_test_style, "threadsafe");
  }
};

// 69 bytes: an IHDR declaring 16384 x 16384 16-bit RGB (2^28 pixels, the most parvis allows:
// 1.6 GB of pixels) and one 12-byte IDAT.
std::string TinyPngDeclaringHugeImage() {
  const std::string ihdr = U32Be(16384) + U32Be(16384) + std::string("\x10\x02\x00\x00\x00", 5);
  return kPngSignature + PngChunk("IHDR", ihdr) + PngChunk("IDAT", std::string(12, 'x')) +
         PngChunk("IEND", "");
}

TEST_F(DecodeBoundTest, TinyPngDeclaringHugeImageIsRefusedFromItsHeader) {
  const std::string bytes = TinyPngDeclaringHugeImage();
  ASSERT_EQ(bytes.size(), 69u);
  const std::string p = WriteBytes("tiny.png", bytes);
  // 16384 rows of 1 filter byte + 16384 * 6 sample bytes = 1610629120 bytes to inflate, which
  // needs ceil(1610629120 / 1032) = 1560688 bytes of IDAT data.
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p,
                      {"truncated PNG", "16384x16384", "1610629120 bytes", "1560688 bytes of IDAT",
                       "1032:1", "the file has 12"}));
}

#if PARVIS_MEMORY_LIMIT_TESTS  // see memory_limit.h
TEST_F(DecodeBoundTest, TinyPngDeclaringHugeImageUnderMemoryLimit) {
  if (!parvis::testing::MemoryLimitUsable()) {
    GTEST_SKIP() << parvis::testing::MemoryLimitUnusableReason();
  }
  const std::string p = WriteBytes("tiny.png", TinyPngDeclaringHugeImage());
  EXPECT_EXIT(parvis::testing::ExitWithStatusUnderMemoryLimit(
                  kDecodeHeadroomBytes, [&] { return ReadImage(p).status(); }),
              ::testing::ExitedWithCode(0), "status: DataLoss: .*1032:1");
}
#endif  // PARVIS_MEMORY_LIMIT_TESTS

// libpng buffered what an ancillary chunk declared before reading it (fuzz_png found 46..161-byte
// files taking 64 MB - 1.6 GB; fuzz/regressions/png/ fails fuzz_png's allocation bound without
// the fix). Text, ICC, sPLT and Exif chunks are now skipped unread: a file holding each of them,
// one with a bad CRC and one with a bogus zTXt stream, decodes to the same pixels as without.
TEST_F(DecodeBoundTest, PngAncillaryChunksAreSkippedUnread) {
  TestPng t = MakeTestPng(3, 2, 8, PNG_COLOR_TYPE_GRAY, 1,
                          [](int x, int y, int) { return 40 * x + 7 * y; });
  const std::string plain = EncodeTestPng(t);
  const size_t after_ihdr = 8 + 25;
  ASSERT_EQ(plain.substr(12, 4), "IHDR");
  std::string bad_crc = PngChunk("tEXt", std::string("Title\0x", 7));
  bad_crc[bad_crc.size() - 1] ^= 0x55;
  const std::string chunks =
      PngChunk("tEXt", std::string("Comment\0hello", 13)) +
      PngChunk("zTXt", std::string("Comment\0\0not deflate", 21)) +
      PngChunk("iTXt", std::string("Comment\0\0\0en\0\0text", 18)) +
      PngChunk("iCCP", std::string("icc\0\0\x78\x9c\x03\x00", 9)) +
      PngChunk("sPLT", std::string("p\0\x08", 3)) + PngChunk("eXIf", "MM\0*") + bad_crc;
  const std::string with = plain.substr(0, after_ihdr) + chunks + plain.substr(after_ihdr);
  auto a = ReadGrey8(WriteBytes("plain.png", plain));
  auto b = ReadGrey8(WriteBytes("chunks.png", with));
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  ASSERT_EQ(b->width(), 3);
  ASSERT_EQ(b->height(), 2);
  for (int y = 0; y < 2; ++y) {
    for (int x = 0; x < 3; ++x) EXPECT_EQ((*b)(x, y), (*a)(x, y)) << x << "," << y;
  }
  // A chunk whose declared length runs past the end is a truncated file, not a huge buffer.
  const std::string cut = plain.substr(0, after_ihdr) + U32Be(0x40404040) + "iTXt" + "abc";
  const std::string p = WriteBytes("cut.png", cut);
  EXPECT_EQ(ReadImage(p).status().code(), StatusCode::kDataLoss);
}

TEST_F(DecodeBoundTest, PngIdatCutByTheEndOfFileCountsOnlyItsBytes) {
  // The IDAT chunk claims 10^6 bytes but the file ends 16 bytes into it.
  const std::string p = WriteBytes("cut.png", PngHeaderOnly(20000, 10000));
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p,
                      {"truncated PNG", "20000x10000", "the file has 16"}));
}

TEST_F(DecodeBoundTest, InterlacedPngRawSizeCountsEveryPass) {
  // 5x5 8-bit grey with an empty IDAT. Non-interlaced: 5 rows of 1 + 5 bytes = 30. Adam7, per
  // pass (width x height -> bytes): 1x1 -> 2, 1x1 -> 2, 2x1 -> 3, 1x2 -> 4, 3x1 -> 4, 2x3 -> 9,
  // 5x2 -> 12: 36.
  for (const int interlace : {0, 1}) {
    const std::string ihdr =
        U32Be(5) + U32Be(5) + std::string("\x08\x00\x00\x00", 4) + char(interlace);
    const std::string p = WriteBytes("i.png", kPngSignature + PngChunk("IHDR", ihdr) +
                                                  PngChunk("IDAT", "") + PngChunk("IEND", ""));
    EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p,
                        {interlace ? "(36 bytes of filtered rows)" : "(30 bytes of filtered rows)",
                         "the file has 0"}));
  }
  // And a real interlaced file of that size decodes.
  TestPng t =
      MakeTestPng(5, 5, 8, PNG_COLOR_TYPE_GRAY, 1, [](int x, int y, int) { return 10 * x + y; });
  t.interlace = true;
  const std::string p = WriteBytes("real.png", EncodeTestPng(t));
  auto img = ReadGrey8(p);
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  EXPECT_EQ((*img)(4, 3), 43);
}

TEST_F(DecodeBoundTest, MaximallyCompressedPngStillDecodes) {
  // All-zero rows compress close to deflate's 1032:1 limit: the rule must accept them.
  const int w = 4096, h = 4096;
  const Image<uint8_t> zeros = MakeImage<uint8_t>(w, h, [](int, int) { return uint8_t{0}; });
  ASSERT_TRUE(WritePng(Path("zeros.png"), zeros.cview()).ok());
  const uint64_t file_bytes = fs::file_size(Path("zeros.png"));
  EXPECT_GT(uint64_t{h} * (w + 1) / file_bytes, 500u) << "the test image is not compressed enough";
  auto img = ReadGrey8(Path("zeros.png"));
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  EXPECT_TRUE(SameImage(img->cview(), zeros.cview()));
}

// Writes the JPEG's SOF height and width (any SOFn) in place.
void PatchJpegSize(std::string* jpeg, uint16_t width, uint16_t height) {
  for (size_t i = 2; i + 9 < jpeg->size(); ++i) {
    const auto m = static_cast<unsigned char>((*jpeg)[i + 1]);
    if ((*jpeg)[i] == '\xff' && m >= 0xc0 && m <= 0xcf && m != 0xc4 && m != 0xc8 && m != 0xcc) {
      (*jpeg)[i + 5] = char(height >> 8), (*jpeg)[i + 6] = char(height & 0xff);
      (*jpeg)[i + 7] = char(width >> 8), (*jpeg)[i + 8] = char(width & 0xff);
      return;
    }
  }
  ADD_FAILURE() << "no SOF marker";
}

// Noise-like colour content, so the progressive file is tens of kilobytes.
std::vector<unsigned char> ColourTexture(int w, int h) {
  std::vector<unsigned char> px;
  uint32_t x = 12345;
  for (int i = 0; i < w * h * 3; ++i) {
    x = x * 1664525u + 1013904223u;
    px.push_back(static_cast<unsigned char>(x >> 24));
  }
  return px;
}

// A real progressive file of 256x256 whose SOF is patched to 16000x16000 (2^28 - 12M pixels,
// 768 MB as RGB; 6M blocks at 4:2:0), then cut to 20000 bytes.
std::string TruncatedProgressiveJpegDeclaringHugeImage() {
  TestJpegOptions opt;
  opt.progressive = true;
  std::string j = EncodeTestJpeg(ColourTexture(256, 256), 256, 256, 3, JCS_RGB, 90, opt);
  EXPECT_GT(j.size(), 20000u);
  PatchJpegSize(&j, 16000, 16000);
  return j.substr(0, 20000);
}

TEST_F(DecodeBoundTest, TruncatedProgressiveJpegDeclaringHugeImageIsRefused) {
  const std::string p = WriteBytes("big.jpg", TruncatedProgressiveJpegDeclaringHugeImage());
  // 2000 x 2000 luma blocks + 2 x 1000 x 1000 chroma blocks = 6000000 blocks -> 750000 bytes.
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p,
                      {"truncated JPEG", "16000x16000", "6000000 8x8 blocks", "750000 bytes",
                       "the file has 20000"}));
}

#if PARVIS_MEMORY_LIMIT_TESTS  // see memory_limit.h
TEST_F(DecodeBoundTest, TruncatedProgressiveJpegUnderMemoryLimit) {
  if (!parvis::testing::MemoryLimitUsable()) {
    GTEST_SKIP() << parvis::testing::MemoryLimitUnusableReason();
  }
  const std::string p = WriteBytes("big.jpg", TruncatedProgressiveJpegDeclaringHugeImage());
  EXPECT_EXIT(parvis::testing::ExitWithStatusUnderMemoryLimit(
                  kDecodeHeadroomBytes, [&] { return ReadImage(p).status(); }),
              ::testing::ExitedWithCode(0), "status: DataLoss: .*6000000 8x8 blocks");
}
#endif  // PARVIS_MEMORY_LIMIT_TESTS

TEST_F(DecodeBoundTest, ProgressiveAndBaselineJpegsDecode) {
  // 4:4:4 progressive at 2400x1800: 3 x 67500 blocks of coefficients = 25.9 MB; and a
  // maximally compressible flat image in both codings, with optimal Huffman tables (1-bit
  // codes): about 2 bits per block in both (baseline: DC + end of block; progressive: DC first
  // scan + 1 raw bit of DC refinement, the AC scans being end-of-band runs), within a factor
  // of 2 of the rule's 1-bit floor, and accepted.
  const int w = 2400, h = 1800;
  const std::vector<unsigned char> px = ColourTexture(w, h);
  for (const bool progressive : {false, true}) {
    SCOPED_TRACE(progressive ? "progressive" : "baseline");
    TestJpegOptions opt;
    opt.progressive = progressive;
    opt.full_chroma = true;
    const std::string p = WriteBytes("t.jpg", EncodeTestJpeg(px, w, h, 3, JCS_RGB, 95, opt));
    auto img = ReadRgb8(p);
    ASSERT_TRUE(img.ok()) << img.status().ToString();
    EXPECT_EQ(img->width(), w);
    EXPECT_EQ(img->height(), h);
    const std::vector<unsigned char> flat(size_t{w} * h, 128);
    opt.optimize = true;
    const std::string flat_jpeg = EncodeTestJpeg(flat, w, h, 1, JCS_GRAYSCALE, 50, opt);
    const size_t blocks = size_t{w} * h / 64;
    EXPECT_LT(flat_jpeg.size(), 3 * blocks / 8)
        << "bits per block: " << 8.0 * flat_jpeg.size() / blocks;
    const std::string q = WriteBytes("flat.jpg", flat_jpeg);
    auto g = ReadGrey8(q);
    ASSERT_TRUE(g.ok()) << g.status().ToString();
    EXPECT_EQ((*g)(w / 2, h / 2), 128);
  }
}

// The whole-image coefficient buffer of a progressive file larger than the 64 MiB allowance
// for everything else: the memory limit must leave room for it.
TEST_F(DecodeBoundTest, LargeProgressiveJpegFitsLibjpegMemoryLimit) {
  const int w = 4000, h = 3000;  // 3 x 187500 blocks x 128 bytes = 72 MB of coefficients
  TestJpegOptions opt;
  opt.progressive = true;
  opt.full_chroma = true;
  const std::string p =
      WriteBytes("big.jpg", EncodeTestJpeg(ColourTexture(w, h), w, h, 3, JCS_RGB, 75, opt));
  auto img = ReadRgb8(p);
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  EXPECT_EQ(img->width(), w);
}

// Grey, DC first, then every AC coefficient alone with successive approximation from bit
// `top_bit` down: 1 + 63 * (top_bit + 1) scans.
std::vector<jpeg_scan_info> ManyScans(int top_bit) {
  std::vector<jpeg_scan_info> s;
  s.push_back({1, {0}, 0, 0, 0, 0});
  for (int k = 1; k <= 63; ++k) {
    s.push_back({1, {0}, k, k, 0, top_bit});
    for (int b = top_bit; b > 0; --b) s.push_back({1, {0}, k, k, b, b - 1});
  }
  return s;
}

TEST_F(DecodeBoundTest, JpegScanCountIsLimited) {
  const std::vector<unsigned char> px = GreyRamp(32, 32);
  TestJpegOptions few;
  few.scan_script = ManyScans(5);  // 379 scans: accepted
  ASSERT_EQ(few.scan_script.size(), 379u);
  const std::string p =
      WriteBytes("few.jpg", EncodeTestJpeg(px, 32, 32, 1, JCS_GRAYSCALE, 95, few));
  auto ok = ReadGrey8(p);
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_NEAR((*ok)(10, 7), 40 + 2 * 10 + 7, 3);
  TestJpegOptions many;
  many.scan_script = ManyScans(8);  // 568 scans: refused
  const std::string q =
      WriteBytes("many.jpg", EncodeTestJpeg(px, 32, 32, 1, JCS_GRAYSCALE, 95, many));
  EXPECT_TRUE(IsError(ReadImage(q).status(), StatusCode::kDataLoss, q, {"more than 500 scans"}));
}

TEST_F(DecodeBoundTest, ArithmeticCodedJpegIsRefused) {
  TestJpegOptions opt;
  opt.arithmetic = true;
  const std::string p =
      WriteBytes("a.jpg", EncodeTestJpeg(GreyRamp(32, 32), 32, 32, 1, JCS_GRAYSCALE, 95, opt));
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p, {"arithmetic-coded"}));
}

TEST_F(DecodeBoundTest, PnmAndPfmCheckTheDataLengthBeforeAllocating) {
  // 2^28 pixels of 16-bit samples: 2^29 bytes expected (no overflow in w * h * 2), 8 present.
  const std::string p =
      WriteBytes("thin.pgm", std::string("P5\n268435456 1\n65535\n") + std::string(8, 'x'));
  EXPECT_TRUE(IsError(ReadImage(p).status(), StatusCode::kDataLoss, p,
                      {"expected 536870912 bytes", "found 8"}));
  const std::string q =
      WriteBytes("big.ppm", std::string("P6\n16384 16384\n65535\n") + std::string(8, 'x'));
  EXPECT_TRUE(IsError(ReadImage(q).status(), StatusCode::kDataLoss, q,
                      {"expected 1610612736 bytes", "found 8"}));
  const std::string r =
      WriteBytes("big.pfm", std::string("PF\n16384 16384\n-1\n") + std::string(8, 'x'));
  EXPECT_TRUE(IsError(ReadImage(r).status(), StatusCode::kDataLoss, r,
                      {"expected 3221225472 bytes", "found 8"}));
  // And under the cap (see memory_limit.h for where it cannot be applied).
#if PARVIS_MEMORY_LIMIT_TESTS
  if (!parvis::testing::MemoryLimitUsable()) {
    GTEST_SKIP() << parvis::testing::MemoryLimitUnusableReason();
  }
  EXPECT_EXIT(parvis::testing::ExitWithStatusUnderMemoryLimit(
                  kDecodeHeadroomBytes, [&] { return ReadImage(r).status(); }),
              ::testing::ExitedWithCode(0), "status: DataLoss: .*3221225472");
#endif
}

}  // namespace
}  // namespace parvis
