// Tests of the calibration-file readers (parvis/io/calibration_file.h) on the OpenCV-written
// fixtures of tests/data/calib/ (make_fixtures.cc) and on hand-broken texts: every refusal
// names the file and the key.
#include "parvis/io/calibration_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "parvis/core/file_read.h"
#include "parvis/core/file_write.h"

namespace parvis {
namespace {

std::string Fixture(const std::string& name) {
  return std::string(PARVIS_SOURCE_DIR) + "/tests/data/calib/" + name;
}

std::string Text(const std::string& name) {
  auto t = ReadFileBounded(Fixture(name), kMaxCalibrationFileBytes, "fixture");
  EXPECT_TRUE(t.ok()) << t.status().ToString();
  return t.ok() ? *t : std::string();
}

// `text` with the first occurrence of `from` replaced by `to`.
std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

void ExpectRefused(const Result<StereoCalibration>& r, StatusCode code,
                   const std::string& must_contain) {
  ASSERT_FALSE(r.ok()) << must_contain;
  EXPECT_EQ(r.status().code(), code) << r.status().ToString();
  EXPECT_NE(r.status().message().find(must_contain), std::string::npos) << r.status().message();
  EXPECT_EQ(r.status().message().rfind("in.yaml", 0), 0u) << r.status().message();
}

TEST(OpenCvCalibration, YamlAndXmlGiveTheSameNumbers) {
  auto y = ReadStereoCalibration({Fixture("opencv_stereo.yaml")});
  auto x = ReadStereoCalibration({Fixture("opencv_stereo.xml")});
  ASSERT_TRUE(y.ok()) << y.status().ToString();
  ASSERT_TRUE(x.ok()) << x.status().ToString();
  EXPECT_EQ(y->image_width, 640);
  EXPECT_EQ(y->image_height, 480);
  EXPECT_EQ(y->K1[0], 500);
  EXPECT_EQ(y->K2[5], 245);
  EXPECT_DOUBLE_EQ(y->D1[0], -0.2);
  EXPECT_DOUBLE_EQ(y->T[0], -0.12);
  EXPECT_TRUE(y->has_rectification && y->has_q);
  EXPECT_TRUE(x->has_rectification && x->has_q);
  EXPECT_EQ(y->P2, x->P2);
  EXPECT_EQ(y->Q, x->Q);
  EXPECT_EQ(y->R, x->R);
}

TEST(OpenCvCalibration, IntrinsicsOnlyWithImageSizeSequence) {
  auto c = ReadStereoCalibration({Fixture("opencv_intrinsics_only.yaml")});
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->image_width, 640);
  EXPECT_EQ(c->image_height, 480);
  EXPECT_FALSE(c->has_rectification);
  EXPECT_FALSE(c->has_q);
}

TEST(RosCameraInfo, PairRecoversRotationAndBaseline) {
  auto ros = ReadStereoCalibration({Fixture("ros_left.yaml"), Fixture("ros_right.yaml")});
  auto cv = ReadStereoCalibration({Fixture("opencv_stereo.yaml")});
  ASSERT_TRUE(ros.ok()) << ros.status().ToString();
  ASSERT_TRUE(cv.ok());
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(ros->R[i], cv->R[i], 1e-9) << i;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(ros->T[i], cv->T[i], 1e-9) << i;
  for (int i = 0; i < 16; ++i) EXPECT_NEAR(ros->Q[i], cv->Q[i], 1e-9 * (1 + std::abs(cv->Q[i])));
}

TEST(OpenCvCalibration, BadInputNamesFileAndKey) {
  const std::string yaml = Text("opencv_stereo.yaml");
  const std::string src = "in.yaml";
  // Missing key.
  ExpectRefused(ParseOpenCvCalibration(Replace(yaml, "\nT:", "\nT_unused:"), src),
                StatusCode::kInvalidArgument, "key T: missing");
  // Wrong size: K1 as 2x3 with its 6 numbers.
  ExpectRefused(ParseOpenCvCalibration(
                    Replace(Replace(yaml, "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., "
                                          "323., 0., 505., 238., 0., 0., 1. ]",
                                    "rows: 2\n   cols: 3\n   dt: d\n   data: [ 500., 0., 323., "
                                    "0., 505., 238. ]"),
                            "", ""),
                    src),
                StatusCode::kInvalidArgument, "key K1: must be 3x3, got 2x3");
  // Data count that disagrees with rows x cols.
  ExpectRefused(ParseOpenCvCalibration(Replace(yaml, "0., 0., 1. ]", "0., 0. ]"), src),
                StatusCode::kInvalidArgument, "key K1: data has 8 numbers");
  // NaN, as OpenCV writes it.
  ExpectRefused(ParseOpenCvCalibration(Replace(yaml, "[ 500.,", "[ .Nan,"), src),
                StatusCode::kInvalidArgument, "key K1: data[0] must be finite");
  // dt not d/f.
  ExpectRefused(ParseOpenCvCalibration(Replace(yaml, "dt: d", "dt: u"), src),
                StatusCode::kInvalidArgument, "key K1: dt must be \"d\" or \"f\"");
  // Truncated file: at every 97th byte, refused (a parse error or a missing key), never a crash.
  for (size_t n = 0; n < yaml.size(); n += 97) {
    auto r = ParseOpenCvCalibration(yaml.substr(0, n), src);
    ASSERT_FALSE(r.ok()) << n;
    EXPECT_TRUE(r.status().code() == StatusCode::kDataLoss ||
                r.status().code() == StatusCode::kInvalidArgument)
        << r.status().ToString();
    EXPECT_EQ(r.status().message().rfind("in.yaml: ", 0), 0u) << r.status().message();
  }
  // Only some of R1 R2 P1 P2.
  ExpectRefused(ParseOpenCvCalibration(Replace(yaml, "\nP2:", "\nP2x:"), src),
                StatusCode::kInvalidArgument, "key P2: missing");
  // Key given twice.
  ExpectRefused(ParseOpenCvCalibration(yaml + "T: 1\n", src), StatusCode::kInvalidArgument,
                "given twice");
  // Rational distortion terms.
  ExpectRefused(ParseOpenCvCalibration(
                    Replace(yaml, "rows: 1\n   cols: 5\n   dt: d\n   data: [ -2.0000000000000001e-01,",
                            "rows: 1\n   cols: 8\n   dt: d\n   data: [ 1, 1, 1, -2.0000000000000001e-01,"),
                    src),
                StatusCode::kInvalidArgument, "only plumb-bob");
  // Not a mapping, not XML.
  ExpectRefused(ParseOpenCvCalibration("- 1\n- 2\n", src), StatusCode::kDataLoss, "mapping");
  ExpectRefused(ParseOpenCvCalibration("<opencv_storage><K1>", src), StatusCode::kDataLoss,
                "not XML");
  // Image size out of range.
  ExpectRefused(ParseOpenCvCalibration(Replace(yaml, "image_width: 640", "image_width: 0"), src),
                StatusCode::kInvalidArgument, "key image_width");
}

TEST(OpenCvCalibration, XmlBadInput) {
  const std::string xml = Text("opencv_stereo.xml");
  auto r = ParseOpenCvCalibration(Replace(xml, "<dt>d</dt>", "<dt>i</dt>"), "in.yaml");
  ExpectRefused(r, StatusCode::kInvalidArgument, "key K1: dt");
  r = ParseOpenCvCalibration(Replace(xml, "<rows>3</rows>", "<rows>99999999999</rows>"), "in.yaml");
  ExpectRefused(r, StatusCode::kInvalidArgument, "key K1: rows");
  r = ParseOpenCvCalibration(Replace(xml, "500. 0. 323.", "500. nan 323."), "in.yaml");
  ExpectRefused(r, StatusCode::kInvalidArgument, "key K1: data[1] must be finite");
}

TEST(RosCameraInfo, BadInputNamesFileAndKey) {
  const std::string left = Text("ros_left.yaml");
  auto r = ParseRosCameraInfo(Replace(left, "plumb_bob", "equidistant"), "l.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("l.yaml: key distortion_model"), std::string::npos);
  r = ParseRosCameraInfo(Replace(left, "image_height: 480\n", ""), "l.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("key image_height: missing"), std::string::npos);
  r = ParseRosCameraInfo(Replace(left, "rows: 3\n  cols: 4", "rows: 4\n  cols: 3"), "l.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("key projection_matrix: must be 3x4"), std::string::npos);
  // Image sizes of the two cameras differ.
  auto a = ParseRosCameraInfo(left, "l.yaml");
  auto b = ParseRosCameraInfo(Replace(Text("ros_right.yaml"), "image_width: 640", "image_width: 320"),
                              "r.yaml");
  ASSERT_TRUE(a.ok() && b.ok());
  auto pair = StereoCalibrationFromRos(*a, *b, "l.yaml", "r.yaml");
  ASSERT_FALSE(pair.ok());
  EXPECT_NE(pair.status().message().find("image_width/image_height"), std::string::npos);
}

TEST(ReadStereoCalibration, FileErrors) {
  EXPECT_EQ(ReadStereoCalibration({}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ReadStereoCalibration({"/nonexistent/c.yaml"}).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(ReadStereoCalibration({"/tmp"}).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace parvis
