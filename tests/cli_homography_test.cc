// End-to-end tests of `parvis homography` and `parvis eval homography`: the JSON keys, the
// estimate from a CSV of synthetic correspondences (identical for 1, 2 and 4 threads), two
// images and -o, a small sequence folder for eval, `parvis run homography`, no consensus (from
// a CSV, and from unrelated images: H null, -o not written, exit 0), and exit 2 with a clear
// message (and no output file) for every kind of bad input, a directory or FIFO as --matches
// included. Each run takes milliseconds.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>

#include "parvis/core/image.h"
#include "parvis/io/image_io.h"
#include "test_util.h"

namespace parvis {
namespace {

using parvis::testing::RunParvis;
using parvis::testing::TempDir;
using parvis::testing::WriteText;

using parvis::testing::Contains;

using H9 = std::array<double, 9>;

const H9 kH = {0.95, -0.2, 30, 0.18, 1.02, -12, 1e-4, -5e-5, 1};

void Map(const H9& H, double x, double y, double& u, double& v) {
  const double w = H[6] * x + H[7] * y + H[8];
  u = (H[0] * x + H[1] * y + H[2]) / w;
  v = (H[3] * x + H[4] * y + H[5]) / w;
}

double CornerError(const nlohmann::json& h, int w, int hgt) {
  double sum = 0;
  for (auto [x, y] : {std::pair<double, double>{0, 0}, {w - 1.0, 0}, {w - 1.0, hgt - 1.0}, {0, hgt - 1.0}}) {
    H9 e;
    for (int i = 0; i < 9; ++i) e[i] = h[i].get<double>();
    double u1, v1, u2, v2;
    Map(e, x, y, u1, v1);
    Map(kH, x, y, u2, v2);
    sum += std::hypot(u1 - u2, v1 - v2);
  }
  return sum / 4;
}

// n correspondences in 400x300, a third of them outliers, 0.3 px noise.
std::string MatchesCsv(int n, bool random_only = false) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> ux(0, 400), uy(0, 300);
  std::normal_distribution<double> g(0, 0.3);
  std::ostringstream s;
  s.precision(9);
  s << "x1,y1,x2,y2\n";
  for (int i = 0; i < n; ++i) {
    const double x = ux(rng), y = uy(rng);
    double u, v;
    if (random_only || i % 3 == 2) {
      u = ux(rng), v = uy(rng);
    } else {
      Map(kH, x, y, u, v);
      u += g(rng), v += g(rng);
    }
    s << x << "," << y << "," << u << "," << v << "\n";
  }
  return s.str();
}

TEST(CliHomography, MatchesCsvGivesTheJsonKeysAndTheSameHForAnyThreadCount) {
  TempDir dir;
  const std::string csv = dir.File("m.csv");
  WriteText(csv, MatchesCsv(300));
  nlohmann::json first;
  for (int threads : {1, 2, 4}) {
    const auto r = RunParvis("homography --matches " + csv + " --json --seed 3 --repeat 3 --threads " +
                             std::to_string(threads));
    ASSERT_EQ(r.rc, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    for (const char* key : {"H", "inliers", "stages", "hypotheses", "median_ms", "generation_ms",
                            "verification_ms", "found"}) {
      EXPECT_TRUE(j.contains(key)) << key;
    }
    ASSERT_TRUE(j["found"].get<bool>());
    ASSERT_EQ(j["H"].size(), 9u);
    EXPECT_LT(CornerError(j["H"], 400, 300), 0.5);
    EXPECT_GE(j["inliers"].get<int>(), 190);
    EXPECT_LE(j["inliers"].get<int>(), 215);
    EXPECT_EQ(j["hypotheses"].get<int>(), 192 * j["stages"].get<int>());
    EXPECT_GT(j["median_ms"].get<double>(), 0.0);
    if (threads == 1) {
      first = j;
    } else {
      EXPECT_EQ(j["H"], first["H"]) << threads;
      EXPECT_EQ(j["inliers"], first["inliers"]);
    }
  }
  // Another seed: possibly another sample, the same consensus.
  const auto r = RunParvis("homography --matches " + csv +
                           " --json --seed 99 --threshold 2 --confidence 0.99 --refine");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_LT(CornerError(nlohmann::json::parse(r.out)["H"], 400, 300), 0.5);
}

TEST(CliHomography, NoConsensusSaysSo) {
  TempDir dir;
  const std::string csv = dir.File("random.csv");
  WriteText(csv, MatchesCsv(60, true));
  // The default min_inliers (4) accepts any non-degenerate sample's model; ask for 8.
  const auto r =
      RunParvis("homography --matches " + csv + " --json --threshold 0.5 --min-inliers 8");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["found"].get<bool>());
  EXPECT_EQ(j["inliers"], 0);
  EXPECT_TRUE(j["H"].is_null()) << j["H"];
  EXPECT_EQ(j["failure"], "no_consensus");
}

// Degenerate inputs are valid input without an answer: exit 0, found false, H null, a reason.
TEST(CliHomography, DegenerateCsvGivesFoundFalseWithAReason) {
  TempDir dir;
  const std::pair<std::string, std::string> cases[] = {
      {"x1,y1,x2,y2\n1,2,3,4\n5,6,7,8\n9,1,2,3\n", "too_few_correspondences"},
      {"x1,y1,x2,y2\n1,1,3,4\n1,1,5,6\n1,1,7,8\n1,1,9,1\n1,1,2,7\n", "identical_points"},
      {"x1,y1,x2,y2\n0,0,0,0\n1,1,2,1\n2,2,4,2\n3,3,6,3\n4,4,8,4\n5,5,10,5\n",
       "degenerate_samples"},  // collinear
      {"x1,y1,x2,y2\n0,0,0,0\n0,0,0,0\n9,1,3,3\n9,1,3,3\n9,1,3,3\n0,0,0,0\n",
       "degenerate_samples"},  // repeated points
  };
  for (const auto& [text, failure] : cases) {
    const std::string csv = dir.File("d.csv");
    WriteText(csv, text);
    const auto r = RunParvis("homography --matches " + csv + " --json");
    ASSERT_EQ(r.rc, 0) << text << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_FALSE(j["found"].get<bool>()) << text;
    EXPECT_TRUE(j["H"].is_null()) << text;
    EXPECT_EQ(j["failure"], failure) << text;
    EXPECT_FALSE(j["failure_reason"].get<std::string>().empty()) << text;
  }
}

// The CMP homogr layout: pair folders with matches.txt (x1 y1 1 x2 y2 1 flag), tentative matches
// in, validation-point error out, per pair over --seeds seeds.
TEST(CliHomography, EvalHomogrLayoutOverSeeds) {
  TempDir dir;
  std::filesystem::create_directories(dir.File("pa"));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(0, 400), uy(0, 300);
  std::ostringstream t;
  t.precision(9);
  for (int i = 0; i < 60; ++i) {
    const double x = ux(rng), y = uy(rng);
    double u, v;
    Map(kH, x, y, u, v);
    if (i % 3 == 2 && i < 52) u = ux(rng), v = uy(rng);  // outliers among the tentative matches
    t << x << " " << y << " 1 " << u << " " << v << " 1 " << (i < 52 ? 0 : 1) << "\n";
  }
  WriteText(dir.File("pa/matches.txt"), t.str());
  const auto r = RunParvis("eval homography " + dir.path().string() + " --seeds 3 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["pairs"].size(), 1u);
  EXPECT_EQ(j["layout"], "homogr");
  EXPECT_EQ(j["seeds"], 3);
  EXPECT_EQ(j["lost"], 0);
  EXPECT_EQ(j["pairs"][0]["pair"], "pa");
  EXPECT_EQ(j["pairs"][0]["tentative"], 52);
  EXPECT_EQ(j["pairs"][0]["validation"], 8);
  // Noiseless: the validation points are met to float precision.
  EXPECT_LT(j["pairs"][0]["max_error_px"].get<double>(), 0.05);
  const auto text = RunParvis("eval homography " + dir.path().string() + " --seeds 2");
  ASSERT_EQ(text.rc, 0) << text.err;
  EXPECT_TRUE(Contains(text.out, "lost models 0 of 2 runs")) << text.out;
  WriteText(dir.File("pa/matches.txt"), "1 2 1 3 4 1 7\n");
  const auto bad = RunParvis("eval homography " + dir.path().string());
  EXPECT_EQ(bad.rc, 2);
  EXPECT_TRUE(Contains(bad.err, "matches.txt: line 1: flag must be 0")) << bad.err;
}

// Two independent random-blob textures (the seeds of WritePair differ).
void WriteUnrelated(const TempDir& dir, const std::string& a, const std::string& b) {
  const int w = 320, h = 240;
  for (const auto& [name, seed] : {std::pair<std::string, uint32_t>{a, 3}, {b, 103}}) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> ux(0, w), uy(0, h), ua(-1, 1), ur(2, 9);
    std::vector<double> f(static_cast<size_t>(w) * h, 0);
    for (int k = 0; k < w * h / 60; ++k) {
      const double bx = ux(rng), by = uy(rng), amp = ua(rng), rad = ur(rng);
      for (int y = std::max(0, int(by - 3 * rad)); y < std::min(h, int(by + 3 * rad)); ++y)
        for (int x = std::max(0, int(bx - 3 * rad)); x < std::min(w, int(bx + 3 * rad)); ++x)
          f[size_t(y) * w + x] +=
              amp * std::exp(-((x - bx) * (x - bx) + (y - by) * (y - by)) / (2 * rad * rad));
    }
    Image<uint8_t> img = std::move(*Image<uint8_t>::Create(w, h));
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        img(x, y) = uint8_t(std::clamp(128 + 60 * f[size_t(y) * w + x], 0.0, 255.0));
    ASSERT_TRUE(WritePng(dir.File(name), img.cview()).ok());
  }
}

TEST(CliHomography, UnrelatedImagesGiveNoHomographyAndNoWarp) {
  TempDir dir;
  WriteUnrelated(dir, "a.png", "b.png");
  const std::string out = dir.File("warped.png");
  const auto r = RunParvis("homography " + dir.File("a.png") + " " + dir.File("b.png") +
                           " --json --threads 2 -o " + out);
  // Valid input without an answer is not an error.
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["found"].get<bool>()) << r.out;
  EXPECT_TRUE(j["H"].is_null()) << j["H"];
  EXPECT_EQ(j["inliers"], 0);
  EXPECT_GT(j["correspondences"].get<int>(), 50);
  // P-RANSAC had a model (9 inliers when this was written); the verification refused it.
  EXPECT_GE(j["model_inliers"].get<int>(), 8) << r.out;
  EXPECT_TRUE(j["rejected"] == "outline" || j["rejected"] == "inlier_count") << r.out;
  EXPECT_FALSE(j["rejected_reason"].get<std::string>().empty()) << r.out;
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_TRUE(Contains(r.err, "-o " + out + " not written")) << r.err;
  // Text output says why.
  const auto t = RunParvis("homography " + dir.File("a.png") + " " + dir.File("b.png"));
  ASSERT_EQ(t.rc, 0) << t.err;
  EXPECT_TRUE(Contains(t.out, "no homography (" + j["rejected"].get<std::string>() + "): " +
                                  j["rejected_reason"].get<std::string>()))
      << t.out;
}

TEST(CliHomography, MatchesCsvThatIsNoFileOrHasBadValues) {
  TempDir dir;
  // A directory.
  std::filesystem::create_directories(dir.File("d.csv"));
  auto r = RunParvis("homography --matches " + dir.File("d.csv"));
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "is a directory")) << r.err;
  EXPECT_FALSE(Contains(r.err, "no such file")) << r.err;
  // A FIFO with no writer: refused at once (it used to block forever).
  const std::string fifo = dir.File("f.csv");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  r = RunParvis("homography --matches " + fifo);
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "is a FIFO")) << r.err;
  // NaN: named as such, with the line and the value.
  WriteText(dir.File("nan.csv"), "x1,y1,x2,y2\n1,2,3,4\n5,nan,7,8\n");
  r = RunParvis("homography --matches " + dir.File("nan.csv"));
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "line 3: y1 is not a finite number: \"nan\"")) << r.err;
  // A 5 MB bad value is cut short in the message.
  WriteText(dir.File("big.csv"), "x1,y1,x2,y2\n1,2,3," + std::string(5 << 20, '9') + "x\n");
  r = RunParvis("homography --matches " + dir.File("big.csv"));
  EXPECT_EQ(r.rc, 2);
  EXPECT_TRUE(Contains(r.err, "line 2: y2 is not a number")) << r.err.substr(0, 300);
  EXPECT_LT(r.err.size(), 400u) << r.err.substr(0, 400);
}

// A 240x180 random-blob texture and its warp by kH.
void WritePair(const TempDir& dir, const std::string& a, const std::string& b) {
  const int w = 240, h = 180;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(0, w), uy(0, h), ua(-1, 1), ur(2, 7);
  std::vector<double> f(static_cast<size_t>(w) * h, 0);
  for (int k = 0; k < w * h / 60; ++k) {
    const double bx = ux(rng), by = uy(rng), amp = ua(rng), rad = ur(rng);
    for (int y = std::max(0, int(by - 3 * rad)); y < std::min(h, int(by + 3 * rad)); ++y)
      for (int x = std::max(0, int(bx - 3 * rad)); x < std::min(w, int(bx + 3 * rad)); ++x)
        f[size_t(y) * w + x] += amp * std::exp(-((x - bx) * (x - bx) + (y - by) * (y - by)) / (2 * rad * rad));
  }
  Image<uint8_t> i1 = std::move(*Image<uint8_t>::Create(w, h)), i2 = std::move(*Image<uint8_t>::Create(w, h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) i1(x, y) = uint8_t(std::clamp(128 + 60 * f[size_t(y) * w + x], 0.0, 255.0));
  // Inverse of kH by the adjugate.
  const H9& m = kH;
  const H9 inv = {m[4] * m[8] - m[5] * m[7], m[2] * m[7] - m[1] * m[8], m[1] * m[5] - m[2] * m[4],
                  m[5] * m[6] - m[3] * m[8], m[0] * m[8] - m[2] * m[6], m[2] * m[3] - m[0] * m[5],
                  m[3] * m[7] - m[4] * m[6], m[1] * m[6] - m[0] * m[7], m[0] * m[4] - m[1] * m[3]};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double u, v;
      Map(inv, x, y, u, v);
      const int iu = int(std::floor(u)), iv = int(std::floor(v));
      if (iu < 0 || iv < 0 || iu + 1 >= w || iv + 1 >= h) {
        i2(x, y) = 0;
        continue;
      }
      const double a1 = u - iu, b1 = v - iv;
      i2(x, y) = uint8_t(std::lround((1 - b1) * ((1 - a1) * i1(iu, iv) + a1 * i1(iu + 1, iv)) +
                                     b1 * ((1 - a1) * i1(iu, iv + 1) + a1 * i1(iu + 1, iv + 1))));
    }
  ASSERT_TRUE(WritePng(dir.File(a), i1.cview()).ok());
  ASSERT_TRUE(WritePng(dir.File(b), i2.cview()).ok());
}

TEST(CliHomography, TwoImagesAndTheWarpedOutput) {
  TempDir dir;
  WritePair(dir, "a.png", "b.png");
  const auto r = RunParvis("homography " + dir.File("a.png") + " " + dir.File("b.png") +
                           " --json --threads 2 -o " + dir.File("warped.png"));
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j["found"].get<bool>()) << r.out;
  EXPECT_LT(CornerError(j["H"], 240, 180), 1.0);
  EXPECT_GT(j["features1"].get<int>(), 50);
  auto warped = ReadRgb8(dir.File("warped.png"));
  ASSERT_TRUE(warped.ok());
  EXPECT_EQ(warped->width(), 240);
  EXPECT_EQ(warped->height(), 180);
  // Text output too.
  const auto t = RunParvis("homography " + dir.File("a.png") + " " + dir.File("b.png"));
  ASSERT_EQ(t.rc, 0) << t.err;
  EXPECT_TRUE(Contains(t.out, "stages")) << t.out;
}

TEST(CliHomography, EvalOnASequenceFolder) {
  TempDir dir;
  WritePair(dir, "img1.png", "img2.png");
  std::ostringstream h;
  h.precision(17);
  for (int i = 0; i < 9; ++i) h << kH[i] << (i % 3 == 2 ? "\n" : " ");
  WriteText(dir.File("H1to2p"), h.str());
  const auto r = RunParvis("eval homography " + dir.path().string() + " --json --threads 2");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["pairs"].size(), 1u);
  EXPECT_EQ(j["pairs"][0]["pair"], "1-2");
  EXPECT_LT(j["pairs"][0]["mean_corner_error_px"].get<double>(), 1.0);
  EXPECT_GT(j["pairs"][0]["ms"].get<double>(), 0.0);
  EXPECT_EQ(j["mean_corner_error_px"], j["pairs"][0]["mean_corner_error_px"]);
  const auto bad = RunParvis("eval homography " + dir.File("nope") + " --json");
  EXPECT_EQ(bad.rc, 2);
  EXPECT_TRUE(Contains(bad.err, "not a directory")) << bad.err;
  std::filesystem::remove(dir.File("H1to2p"));
  const auto none = RunParvis("eval homography " + dir.path().string());
  EXPECT_EQ(none.rc, 2);
  EXPECT_TRUE(Contains(none.err, "H1toNp")) << none.err;
}

TEST(CliHomography, RunPipelineRegistersFrameToFrame) {
  TempDir dir;
  std::filesystem::create_directories(dir.File("frames"));
  std::filesystem::create_directories(dir.File("out"));
  WritePair(dir, "frames/f1.png", "frames/f2.png");
  const auto r = RunParvis("run homography --input " + dir.File("frames") +
                           " --target-fps 100 --policy performance --threads 2 --out " +
                           dir.File("out"));
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(parvis::testing::ReadWholeFile(dir.File("out/homography.json")));
  EXPECT_EQ(j["index"], 1);
  ASSERT_TRUE(j["found"].get<bool>()) << j.dump();
  EXPECT_LT(CornerError(j["H"], 240, 180), 1.0);
  EXPECT_GE(j["stages"].get<int>(), 1);
}

TEST(CliHomography, BadInputExitsTwoWithAClearMessageAndWritesNothing) {
  TempDir dir;
  WritePair(dir, "a.png", "b.png");
  const std::string good = dir.File("good.csv");
  WriteText(good, MatchesCsv(40));
  auto write = [&](const std::string& name, const std::string& text) {
    WriteText(dir.File(name), text);
    return dir.File(name);
  };
  const std::string out = dir.File("w.png");
  const std::string a = dir.File("a.png"), b = dir.File("b.png");
  const std::pair<std::string, std::string> cases[] = {
      {"homography --matches " + dir.File("missing.csv"), "missing.csv: not found"},
      {"homography --matches " + write("hdr.csv", "a,b,c,d\n1,2,3,4\n"), "header x1,y1,x2,y2"},
      {"homography --matches " + write("empty.csv", ""), "empty"},
      {"homography --matches " + write("short.csv", "x1,y1,x2,y2\n1,2,3\n"), "line 2"},
      {"homography --matches " + write("nan.csv", "x1,y1,x2,y2\n1,2,3,4\nnan,1,2,3\n"),
       "line 3: x1 is not a finite number"},
      {"homography --matches " +
           write("inf.csv", "x1,y1,x2,y2\n1,2,3,4\n1e39,1,2,3\n5,6,7,8\n9,1,2,2\n"),
       "finite"},
      {"homography --matches " + good + " --min-inliers 3", "--min-inliers"},
      {"homography --matches " + good + " --threshold 0", "--threshold"},
      {"homography --matches " + good + " --threshold -3", "--threshold"},
      {"homography --matches " + good + " --confidence 1", "--confidence"},
      {"homography --matches " + good + " --repeat 0", "--repeat"},
      {"homography --matches " + good + " --threads -1", "--threads"},
      {"homography --matches " + good + " --seed -1", "--seed: must be an integer in [0, 2^64)"},
      {"homography " + a + " --matches " + good, "not both"},
      {"homography " + a, "two images"},
      {"homography", "two images"},
      {"homography --matches " + good + " -o " + out, "-o needs the images"},
      {"homography " + a + " " + dir.File("nope.png") + " -o " + out, "nope.png"},
      {"homography " + a + " " + good + " -o " + out, "good.csv"},
  };
  for (const auto& [args, part] : cases) {
    const auto r = RunParvis(args);
    EXPECT_EQ(r.rc, 2) << args << "\n" << r.err;
    EXPECT_TRUE(Contains(r.err, part)) << args << "\n" << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << args;
  }
}

}  // namespace
}  // namespace parvis
