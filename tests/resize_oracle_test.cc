// OpenCV as the oracle of the core resize: cv::resize with INTER_LINEAR_EXACT on grey and
// colour images, up- and downscaling.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>

#include "parvis/core/resize.h"

namespace parvis {
namespace {

template <class P>
void ExpectNearOpenCv(int sw, int sh, int dw, int dh, int max_allowed, uint32_t seed) {
  constexpr int C = PixelTraits<P>::kChannels;
  Image<P> src = std::move(Image<P>::Create(sw, sh).value());
  std::mt19937 rng(seed);
  cv::Mat m(sh, sw, CV_8UC(C));
  for (int y = 0; y < sh; ++y) {
    uint8_t* row = reinterpret_cast<uint8_t*>(src.view().Row(y));
    for (int i = 0; i < sw * C; ++i) row[i] = rng() & 0xff;
    std::memcpy(m.ptr<uint8_t>(y), row, static_cast<size_t>(sw) * C);
  }
  Image<P> dst = std::move(Image<P>::Create(dw, dh).value());
  ASSERT_TRUE(ResizeBilinear(src.cview(), dst.view()).ok());
  cv::Mat expected;
  cv::resize(m, expected, cv::Size(dw, dh), 0, 0, cv::INTER_LINEAR_EXACT);
  int max_diff = 0;
  int64_t differing = 0;
  for (int y = 0; y < dh; ++y) {
    const uint8_t* ours = reinterpret_cast<const uint8_t*>(dst.cview().Row(y));
    const uint8_t* theirs = expected.ptr<uint8_t>(y);
    for (int i = 0; i < dw * C; ++i) {
      max_diff = std::max(max_diff, std::abs(ours[i] - theirs[i]));
      differing += ours[i] != theirs[i];
    }
  }
  const std::string what = std::to_string(sw) + "x" + std::to_string(sh) + " -> " +
                           std::to_string(dw) + "x" + std::to_string(dh) + ", " +
                           std::to_string(C) + " channels";
  EXPECT_LE(max_diff, max_allowed) << what << ", " << differing << " samples differ";
}

// OpenCV's exact scheme keeps the horizontal pass in 16-bit fixed point with 8 fraction bits;
// ours keeps it in 32 bits with 11, so a sample may differ by the last rounding: one level.
TEST(ResizeOracle, WithinOneLevelOfInterLinearExact) {
  // HOG's pyramid steps (1.05 per level), registration's (1.2), halving, a tiny target.
  const int sizes[][4] = {
      {640, 480, 610, 457}, {640, 480, 533, 400}, {450, 375, 225, 188}, {97, 61, 13, 9}};
  uint32_t seed = 1;
  for (const auto& s : sizes) {
    ExpectNearOpenCv<uint8_t>(s[0], s[1], s[2], s[3], 1, seed++);
    ExpectNearOpenCv<Rgb8>(s[0], s[1], s[2], s[3], 1, seed++);
  }
}

// Where every weight is 0, 1/4, 1/2 or 3/4 (scale 1, upscaling by 2) both are exact.
TEST(ResizeOracle, IdenticalAtScaleOneAndTwiceTheSize) {
  ExpectNearOpenCv<uint8_t>(64, 128, 64, 128, 0, 1);
  ExpectNearOpenCv<Rgb8>(64, 128, 64, 128, 0, 2);
  ExpectNearOpenCv<uint8_t>(320, 240, 640, 480, 0, 3);
  ExpectNearOpenCv<Rgb8>(320, 240, 640, 480, 0, 4);
}

}  // namespace
}  // namespace parvis
