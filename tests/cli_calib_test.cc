// CLI tests of calibration and rectification: `parvis stereo --calib` (rectify, depth from Q,
// PLY) and `parvis run ... --calib` (the rectification inside the kernel's frame), and the
// refusals (wrong image size, a broken file: exit 2 naming the file and the key).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "parvis/io/image_io.h"
#include "test_util.h"

namespace parvis {
namespace {

namespace fs = std::filesystem;
using parvis::testing::RunParvis;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

// The bundled Tsukuba pair (data/middlebury/tsukuba, the same files as the shared copy).
const std::string kTsukuba = parvis::testing::BundledDataDir() + "/middlebury/tsukuba";
const std::string kFixtures = std::string(PARVIS_SOURCE_DIR) + "/tests/data/calib/";

std::string Matrix(int rows, int cols, const std::string& data) {
  return " !!opencv-matrix\n   rows: " + std::to_string(rows) + "\n   cols: " +
         std::to_string(cols) + "\n   dt: d\n   data: [ " + data + " ]\n";
}

// A 384x288 rig (tsukuba's size): f = 400 px, 0.1 m baseline, mild distortion on camera 2.
std::string TsukubaCalibration(const std::string& size_key = "image_width: 384\nimage_height: 288\n") {
  return "%YAML:1.0\n---\n" + size_key + "K1:" + Matrix(3, 3, "400., 0., 191.5, 0., 400., 143.5, 0., 0., 1.") +
         "D1:" + Matrix(1, 5, "0., 0., 0., 0., 0.") +
         "K2:" + Matrix(3, 3, "400., 0., 191.5, 0., 400., 143.5, 0., 0., 1.") +
         "D2:" + Matrix(1, 5, "-0.01, 0., 0., 0., 0.") +
         "R:" + Matrix(3, 3, "1., 0., 0., 0., 1., 0., 0., 0., 1.") +
         "T:" + Matrix(3, 1, "-0.1, 0., 0.");
}

TEST(CliStereoCalib, RectifiesThenWritesDepthFromQAndPly) {
  TempDir dir;
  WriteText(dir.File("c.yaml"), TsukubaCalibration());
  auto r = RunParvis("stereo " + kTsukuba + "/left.png " + kTsukuba + "/right.png --max-disp 16 "
                     "--method ssd --calib " + dir.File("c.yaml") + " --out-pfm " +
                     dir.File("d.pfm") + " --depth-pfm " + dir.File("z.pfm") + " --out-ply " +
                     dir.File("c.ply") + " --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("\"rectify_ms\""), std::string::npos) << r.out;
  auto d = ReadPfm(dir.File("d.pfm"));
  auto z = ReadPfm(dir.File("z.pfm"));
  ASSERT_TRUE(d.ok() && z.ok());
  // Z = f' * B / d with f' = 400 (the mean fy), B = 0.1 m.
  int checked = 0;
  for (int y = 0; y < d->height(); y += 7) {
    for (int x = 0; x < d->width(); x += 7) {
      const float dv = (*d)(x, y);
      if (!(dv > 0)) continue;
      EXPECT_NEAR((*z)(x, y), 400 * 0.1 / dv, 1e-3) << x << "," << y;
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
  const std::string ply = parvis::testing::ReadWholeFile(dir.File("c.ply"));
  EXPECT_EQ(ply.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  EXPECT_NE(ply.find("property uchar red"), std::string::npos);
}

TEST(CliStereoCalib, WrongImageSizeAndBrokenFilesExitTwoNamingFileAndKey) {
  TempDir dir;
  const std::string pair = "stereo " + kTsukuba + "/left.png " + kTsukuba + "/right.png --max-disp 16 ";
  auto r = RunParvis(pair + "--calib " + kFixtures + "opencv_stereo.yaml");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("opencv_stereo.yaml: key image_width/image_height"), std::string::npos)
      << r.err;
  r = RunParvis(pair + "--calib " + kFixtures + "ros_left.yaml --calib " + kFixtures +
                "ros_right.yaml");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("640x480"), std::string::npos) << r.err;
  std::string text = TsukubaCalibration();
  WriteText(dir.File("nokey.yaml"), text.substr(0, text.find("T:")));
  r = RunParvis(pair + "--calib " + dir.File("nokey.yaml"));
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("nokey.yaml: key T: missing"), std::string::npos) << r.err;
  r = RunParvis(pair + "--calib " + dir.File("c.yaml") + " --focal-px 400 --baseline-m 0.1 "
                "--depth-pfm " + dir.File("z.pfm"));
  EXPECT_EQ(r.rc, 2);
  r = RunParvis(pair + "--out-ply " + dir.File("c.ply"));
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--out-ply needs --calib"), std::string::npos) << r.err;
}

TEST(CliRunCalib, RectifiesInsideTheKernelLikeStereo) {
  TempDir dir;
  WriteText(dir.File("c.yaml"), TsukubaCalibration());
  fs::create_directories(dir.path() / "sys");
  fs::create_directories(dir.path() / "out");
  auto r = RunParvis("run stereo-ssd --input " + kTsukuba + " --calib " + dir.File("c.yaml") +
                     " --frames 1 --target-fps 100 --sysfs-root " + dir.File("sys") + " --out " +
                     dir.File("out"));
  ASSERT_EQ(r.rc, 0) << r.err;
  r = RunParvis("stereo " + kTsukuba + "/left.png " + kTsukuba + "/right.png --max-disp 16 "
                "--method ssd --calib " + dir.File("c.yaml") + " -o " + dir.File("s.png"));
  ASSERT_EQ(r.rc, 0) << r.err;
  // The same rectification and matcher: the same disparity, bit for bit.
  EXPECT_EQ(parvis::testing::ReadWholeFile(dir.File("out/disparity.png")).size() > 0, true);
  auto a = ReadGrey8(dir.File("out/disparity.png"));
  auto b = ReadGrey8(dir.File("s.png"));
  ASSERT_TRUE(a.ok() && b.ok());
  int different = 0;
  for (int y = 0; y < a->height(); ++y)
    for (int x = 0; x < a->width(); ++x) different += (*a)(x, y) != (*b)(x, y);
  EXPECT_EQ(different, 0);
  r = RunParvis("run stereo-ssd --input " + kTsukuba + " --calib " + kFixtures +
                "opencv_stereo.yaml --frames 1 --target-fps 100 --sysfs-root " + dir.File("sys"));
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("opencv_stereo.yaml: key image_width/image_height"), std::string::npos)
      << r.err;
  r = RunParvis("run harris --input " + kTsukuba + " --calib " + dir.File("c.yaml") +
                " --frames 1 --target-fps 100 --sysfs-root " + dir.File("sys"));
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("not a stereo pipeline"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace parvis
