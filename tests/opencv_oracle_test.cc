// OpenCV as an independent oracle for parvis image I/O and colour conversion: both decode the
// same files (through the same system libpng/libjpeg, but with their own set-up and
// conversions) and must agree pixel for pixel.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "parvis/core/convert.h"
#include "parvis/io/image_io.h"
#include "test_util.h"

namespace parvis {
namespace {

namespace fs = std::filesystem;

const std::string kMiddlebury = parvis::testing::SharedDataDir() + "/middlebury2001_2003";
const std::string kPeople = parvis::testing::SharedDataDir() + "/people";
const std::string kBundledTsukuba = parvis::testing::BundledDataDir() + "/middlebury/tsukuba";
const char* const kScenes[] = {"tsukuba", "venus", "teddy", "cones"};

// Pixel-exact comparison of a parvis view with an OpenCV matrix; OpenCV keeps colour as BGR.
// Floats are compared bitwise (NaN == same NaN).
template <typename T>
::testing::AssertionResult SameAsMat(ImageView<const T> v, const cv::Mat& m) {
  using C = typename PixelTraits<T>::Channel;
  constexpr int kCh = PixelTraits<T>::kChannels;
  if (m.empty()) return ::testing::AssertionFailure() << "OpenCV matrix is empty";
  if (m.rows != v.height() || m.cols != v.width() || m.channels() != kCh ||
      m.elemSize1() != sizeof(C)) {
    return ::testing::AssertionFailure()
           << "layout differs: parvis " << v.width() << "x" << v.height() << "x" << kCh << " of "
           << sizeof(C) << " bytes, OpenCV " << m.cols << "x" << m.rows << "x" << m.channels()
           << " of " << m.elemSize1() << " bytes";
  }
  int64_t differing = 0;
  int first_x = -1, first_y = -1;
  for (int y = 0; y < v.height(); ++y) {
    const C* cv_row = m.ptr<C>(y);
    for (int x = 0; x < v.width(); ++x) {
      const C* px = reinterpret_cast<const C*>(&v(x, y));
      for (int c = 0; c < kCh; ++c) {
        const C ours = px[kCh == 3 ? 2 - c : c];
        if (std::memcmp(&ours, &cv_row[x * kCh + c], sizeof(C)) != 0) {
          if (differing++ == 0) {
            first_x = x;
            first_y = y;
          }
        }
      }
    }
  }
  if (differing > 0) {
    return ::testing::AssertionFailure()
           << differing << " samples differ, first at x=" << first_x << " y=" << first_y;
  }
  return ::testing::AssertionSuccess();
}

class OracleTempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("parvis_oracle_" + std::string(info->test_suite_name()) +
                                        "_" + info->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

class PngOracleTest : public OracleTempDirTest {};
class PnmOracleTest : public OracleTempDirTest {};
class PfmOracleTest : public OracleTempDirTest {};

// Each file of the Middlebury scene folders `dirs` (left/right colour, the disparity and masks,
// palette or 1/2/4-bit grey as the dataset ships them) read as parvis and OpenCV read it.
void ExpectMiddleburyImagesMatchImread(const std::vector<std::string>& dirs) {
  for (const std::string& dir : dirs) {
    for (const char* name : {"left.png", "right.png"}) {
      const std::string p = dir + "/" + name;
      SCOPED_TRACE(p);
      auto ours = ReadRgb8(p);
      ASSERT_TRUE(ours.ok()) << ours.status().ToString();
      EXPECT_TRUE(SameAsMat(ours->cview(), cv::imread(p, cv::IMREAD_UNCHANGED)));
    }
  }
}

void ExpectMiddleburyMasksMatchImread(const std::vector<std::string>& dirs) {
  for (const std::string& dir : dirs) {
    for (const char* name : {"disp_left.png", "nonocc.png", "all.png", "disc.png"}) {
      const std::string p = dir + "/" + name;
      SCOPED_TRACE(p);
      // Palette files go through OpenCV's RGB -> grey here, which is exact for R = G = B.
      auto grey = ReadGrey8(p);
      ASSERT_TRUE(grey.ok()) << grey.status().ToString();
      EXPECT_TRUE(SameAsMat(grey->cview(), cv::imread(p, cv::IMREAD_GRAYSCALE)));
      // And without any grey conversion on OpenCV's side: palette expanded to BGR.
      auto rgb = ReadRgb8(p);
      ASSERT_TRUE(rgb.ok()) << rgb.status().ToString();
      EXPECT_TRUE(SameAsMat(rgb->cview(), cv::imread(p, cv::IMREAD_COLOR)));
    }
  }
}

std::vector<std::string> SharedScenes() {
  std::vector<std::string> dirs;
  for (const char* scene : kScenes) dirs.push_back(kMiddlebury + "/" + scene);
  return dirs;
}

// The bundled Tsukuba (data/middlebury/tsukuba: the shared files, bytes unchanged) holds both
// kinds of mask file: palette (all, disp_left, nonocc) and plain grey (disc).
TEST(PngOracle, BundledTsukubaMatchesImread) {
  ExpectMiddleburyImagesMatchImread({kBundledTsukuba});
  ExpectMiddleburyMasksMatchImread({kBundledTsukuba});
}

TEST(PngOracle, MiddleburyImagesMatchImread) {
  PARVIS_REQUIRE_SHARED_DATA();
  ExpectMiddleburyImagesMatchImread(SharedScenes());
}

TEST(PngOracle, MiddleburyMasksAndDisparitiesMatchImread) {
  PARVIS_REQUIRE_SHARED_DATA();
  ExpectMiddleburyMasksMatchImread(SharedScenes());
}

// Both sides use the system libjpeg-turbo (libjpeg.so.62) with its defaults (islow IDCT, fancy
// upsampling), so the decodes are expected to be identical, not merely close.
void ExpectJpegsMatchImread(const std::string& dir, int want_files) {
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".jpg") continue;
    const std::string p = e.path().string();
    SCOPED_TRACE(p);
    auto ours = ReadRgb8(p);
    ASSERT_TRUE(ours.ok()) << ours.status().ToString();
    EXPECT_TRUE(SameAsMat(ours->cview(), cv::imread(p, cv::IMREAD_COLOR)));
    ++files;
  }
  EXPECT_EQ(files, want_files) << dir;
}

// The two committed crops of TUD-Campus frames (tests/data/people, JPEG quality 90).
TEST(JpegOracle, FixturePhotosMatchImreadExactly) {
  ExpectJpegsMatchImread(parvis::testing::FixtureDir() + "/people", 2);
}

TEST(JpegOracle, PeoplePhotosMatchImreadExactly) {
  PARVIS_REQUIRE_SHARED_DATA();
  ExpectJpegsMatchImread(kPeople, 10);  // MANIFEST.md: 10 frames
}

void ExpectRgbToGreyMatchesCvtColor(const std::string& p) {
  SCOPED_TRACE(p);
  auto rgb = ReadRgb8(p);
  ASSERT_TRUE(rgb.ok()) << rgb.status().ToString();
  auto grey = Image<uint8_t>::Create(rgb->width(), rgb->height());
  ASSERT_TRUE(grey.ok());
  ASSERT_TRUE(RgbToGrey(rgb->cview(), grey->view()).ok());
  // Wrap parvis's own RGB buffer, so only the conversions differ.
  const cv::Mat rgb_mat(rgb->height(), rgb->width(), CV_8UC3, rgb->Row(0),
                        static_cast<size_t>(rgb->stride_bytes()));
  cv::Mat cv_grey;
  cv::cvtColor(rgb_mat, cv_grey, cv::COLOR_RGB2GRAY);
  EXPECT_TRUE(SameAsMat(grey->cview(), cv_grey))
      << "convert.h promises OpenCV's integers; OpenCV 4.6 uses the 15-bit ones pinned down by "
         "ConvertOracle.CvtColorRgb2GrayFormula";
}

TEST(ConvertOracle, RgbToGreyMatchesCvtColorOnBundledTsukuba) {
  ExpectRgbToGreyMatchesCvtColor(kBundledTsukuba + "/left.png");
}

TEST(ConvertOracle, RgbToGreyMatchesCvtColorOnTeddy) {
  PARVIS_REQUIRE_SHARED_DATA();
  ExpectRgbToGreyMatchesCvtColor(kMiddlebury + "/teddy/left.png");
}

// What COLOR_RGB2GRAY computes on 8-bit input, checked on every one of the 2^24 colours, so a
// mismatch above can be traced to the formula rather than to the data.
TEST(ConvertOracle, CvtColorRgb2GrayFormula) {
  cv::Mat all(256 * 256, 256, CV_8UC3);
  for (int r = 0; r < 256; ++r) {
    for (int g = 0; g < 256; ++g) {
      for (int b = 0; b < 256; ++b) all.at<cv::Vec3b>(r * 256 + g, b) = cv::Vec3b(r, g, b);
    }
  }
  cv::Mat grey;
  cv::cvtColor(all, grey, cv::COLOR_RGB2GRAY);
  int64_t differ_15bit = 0, differ_14bit = 0;
  for (int r = 0; r < 256; ++r) {
    for (int g = 0; g < 256; ++g) {
      const uint8_t* row = grey.ptr<uint8_t>(r * 256 + g);
      for (int b = 0; b < 256; ++b) {
        differ_15bit += row[b] != ((9798 * r + 19235 * g + 3735 * b + 16384) >> 15);
        differ_14bit += row[b] != ((4899 * r + 9617 * g + 1868 * b + 8192) >> 14);
      }
    }
  }
  EXPECT_EQ(differ_15bit, 0) << "COLOR_RGB2GRAY is not (9798 R + 19235 G + 3735 B + 2^14) >> 15";
  // Informational: how far the 14-bit formula of convert.h is from OpenCV.
  RecordProperty("colours_where_14bit_formula_differs", std::to_string(differ_14bit));
}

template <typename T, typename F>
Image<T> MakeImage(int w, int h, F f) {
  Image<T> img = Image<T>::Create(w, h).value();
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) img(x, y) = f(x, y);
  }
  return img;
}

TEST_F(PngOracleTest, SixteenBitFilesAgreeBothWays) {
  const Image<uint16_t> g =
      MakeImage<uint16_t>(21, 9, [](int x, int y) { return uint16_t(x * 3001 + y * 259 + 1); });
  const Image<Rgb16> c = MakeImage<Rgb16>(13, 7, [](int x, int y) {
    return Rgb16{uint16_t(x * 4099), uint16_t(0xff00 + y), uint16_t(x * y * 517)};
  });
  ASSERT_TRUE(WritePng(Path("g.png"), g.cview()).ok());
  ASSERT_TRUE(WritePng(Path("c.png"), c.cview()).ok());
  EXPECT_TRUE(SameAsMat(g.cview(), cv::imread(Path("g.png"), cv::IMREAD_UNCHANGED)));
  EXPECT_TRUE(SameAsMat(c.cview(), cv::imread(Path("c.png"), cv::IMREAD_UNCHANGED)));

  cv::Mat m(9, 21, CV_16UC1);
  for (int y = 0; y < m.rows; ++y) {
    for (int x = 0; x < m.cols; ++x) m.at<uint16_t>(y, x) = uint16_t(x * 3001 + y * 259 + 1);
  }
  ASSERT_TRUE(cv::imwrite(Path("cv.png"), m));
  auto back = ReadGrey16(Path("cv.png"));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(SameAsMat(back->cview(), m));
}

TEST_F(PnmOracleTest, FilesAgreeBothWays) {
  const Image<uint8_t> g8 =
      MakeImage<uint8_t>(17, 5, [](int x, int y) { return uint8_t(x * 15 + y); });
  const Image<uint16_t> g16 =
      MakeImage<uint16_t>(17, 5, [](int x, int y) { return uint16_t(x * 3851 + y); });
  const Image<Rgb8> c8 = MakeImage<Rgb8>(9, 4, [](int x, int y) {
    return Rgb8{uint8_t(x * 20), uint8_t(y * 60), uint8_t(x + y)};
  });
  ASSERT_TRUE(WritePnm(Path("g8.pgm"), g8.cview()).ok());
  ASSERT_TRUE(WritePnm(Path("g16.pgm"), g16.cview()).ok());
  ASSERT_TRUE(WritePnm(Path("c8.ppm"), c8.cview()).ok());
  EXPECT_TRUE(SameAsMat(g8.cview(), cv::imread(Path("g8.pgm"), cv::IMREAD_UNCHANGED)));
  EXPECT_TRUE(SameAsMat(g16.cview(), cv::imread(Path("g16.pgm"), cv::IMREAD_UNCHANGED)));
  EXPECT_TRUE(SameAsMat(c8.cview(), cv::imread(Path("c8.ppm"), cv::IMREAD_UNCHANGED)));

  cv::Mat m(6, 11, CV_8UC3);
  for (int y = 0; y < m.rows; ++y) {
    for (int x = 0; x < m.cols; ++x) m.at<cv::Vec3b>(y, x) = cv::Vec3b(x * 9, y * 40, 200);
  }
  ASSERT_TRUE(cv::imwrite(Path("cv.ppm"), m));
  auto back = ReadRgb8(Path("cv.ppm"));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(SameAsMat(back->cview(), m));
}

TEST_F(PfmOracleTest, FilesAgreeBothWays) {
  if (!cv::haveImageWriter("probe.pfm")) {
    GTEST_SKIP() << "this OpenCV has no PFM codec";
  }
  const float inf = std::numeric_limits<float>::infinity();
  const Image<float> g = MakeImage<float>(
      7, 5, [&](int x, int y) { return (x == 2 && y == 3) ? inf : x * 0.5f - y * 1.25f; });
  const Image<RgbF> c = MakeImage<RgbF>(4, 6, [](int x, int y) {
    return RgbF{x * 1.0f, y * -2.0f, 0.125f * x * y};
  });
  ASSERT_TRUE(WritePfm(Path("g.pfm"), g.cview()).ok());
  ASSERT_TRUE(WritePfm(Path("c.pfm"), c.cview()).ok());
  EXPECT_TRUE(SameAsMat(g.cview(), cv::imread(Path("g.pfm"), cv::IMREAD_UNCHANGED)));
  EXPECT_TRUE(SameAsMat(c.cview(), cv::imread(Path("c.pfm"), cv::IMREAD_UNCHANGED)));

  cv::Mat m(5, 8, CV_32FC1);
  for (int y = 0; y < m.rows; ++y) {
    for (int x = 0; x < m.cols; ++x) m.at<float>(y, x) = x * 10.0f + y;
  }
  m.at<float>(4, 7) = inf;
  ASSERT_TRUE(cv::imwrite(Path("cv.pfm"), m));
  auto back = ReadPfm(Path("cv.pfm"));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(SameAsMat(back->cview(), m));
}

}  // namespace
}  // namespace parvis
