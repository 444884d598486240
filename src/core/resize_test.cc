#include "parvis/core/resize.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>

namespace parvis {
namespace {

template <class P>
Image<P> Random(int w, int h, uint32_t seed) {
  Image<P> img = std::move(Image<P>::Create(w, h).value());
  std::mt19937 rng(seed);
  for (int y = 0; y < h; ++y) {
    uint8_t* row = reinterpret_cast<uint8_t*>(img.view().Row(y));
    for (int i = 0; i < w * PixelTraits<P>::kChannels; ++i) row[i] = rng() & 0xff;
  }
  return img;
}

// The contract written out directly, in double for the coordinates and integers for the sums:
// no tables, no cache.
template <class P>
uint8_t Expected(ImageView<const P> src, int dst_w, int dst_h, int x, int y, int c) {
  auto axis = [](int s, int d, int i, int& i0, int& i1, int& w1) {
    double f = (i + 0.5) * s / d - 0.5;
    if (f < 0) f = 0;
    i0 = static_cast<int>(std::floor(f));
    double a = f - i0;
    if (i0 >= s - 1) i0 = s - 1, a = 0;
    i1 = std::min(i0 + 1, s - 1);
    w1 = static_cast<int>(std::lround(a * 2048));
  };
  int x0, x1, wx, y0, y1, wy;
  axis(src.width(), dst_w, x, x0, x1, wx);
  axis(src.height(), dst_h, y, y0, y1, wy);
  constexpr int C = PixelTraits<P>::kChannels;
  auto at = [&](int xx, int yy) {
    return int64_t{reinterpret_cast<const uint8_t*>(src.Row(yy))[xx * C + c]};
  };
  const int64_t top = at(x0, y0) * (2048 - wx) + at(x1, y0) * wx;
  const int64_t bot = at(x0, y1) * (2048 - wx) + at(x1, y1) * wx;
  return static_cast<uint8_t>((top * (2048 - wy) + bot * wy + (1 << 21)) >> 22);
}

template <class P>
void ExpectContract(int sw, int sh, int dw, int dh, uint32_t seed) {
  const Image<P> src = Random<P>(sw, sh, seed);
  Image<P> dst = std::move(Image<P>::Create(dw, dh).value());
  ASSERT_TRUE(ResizeBilinear(src.cview(), dst.view()).ok());
  constexpr int C = PixelTraits<P>::kChannels;
  for (int y = 0; y < dh; ++y) {
    const uint8_t* row = reinterpret_cast<const uint8_t*>(dst.cview().Row(y));
    for (int x = 0; x < dw; ++x)
      for (int c = 0; c < C; ++c)
        ASSERT_EQ(row[x * C + c], Expected(src.cview(), dw, dh, x, y, c))
            << sw << "x" << sh << " -> " << dw << "x" << dh << " at " << x << "," << y;
  }
}

TEST(ResizeBilinear, MatchesTheWrittenOutContract) {
  const int sizes[][4] = {{37, 23, 37, 23}, {64, 48, 61, 46}, {64, 48, 20, 15}, {30, 20, 77, 41},
                          {1, 1, 5, 3},     {9, 1, 4, 1},     {5, 7, 1, 1},     {100, 80, 95, 76}};
  uint32_t seed = 1;
  for (const auto& s : sizes) {
    ExpectContract<uint8_t>(s[0], s[1], s[2], s[3], seed++);
    ExpectContract<Rgb8>(s[0], s[1], s[2], s[3], seed++);
  }
}

TEST(ResizeBilinear, IdentityAndConstant) {
  const Image<Rgb8> img = Random<Rgb8>(37, 23, 3);
  Image<Rgb8> same = std::move(Image<Rgb8>::Create(37, 23).value());
  ASSERT_TRUE(ResizeBilinear(img.cview(), same.view()).ok());
  for (int y = 0; y < 23; ++y)
    for (int x = 0; x < 37; ++x) ASSERT_EQ(same(x, y), img(x, y));
  Image<Rgb8> flat = std::move(Image<Rgb8>::Create(20, 20).value());
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 20; ++x) flat(x, y) = {10, 200, 255};
  Image<Rgb8> down = std::move(Image<Rgb8>::Create(7, 13).value());
  ASSERT_TRUE(ResizeBilinear(flat.cview(), down.view()).ok());
  for (int y = 0; y < 13; ++y)
    for (int x = 0; x < 7; ++x) ASSERT_EQ(down(x, y), (Rgb8{10, 200, 255}));
}

TEST(ResizeBilinear, GreyIsEachRgbChannel) {
  const Image<Rgb8> rgb = Random<Rgb8>(50, 31, 9);
  Image<uint8_t> g = std::move(Image<uint8_t>::Create(50, 31).value());
  Image<Rgb8> rgb_out = std::move(Image<Rgb8>::Create(33, 20).value());
  Image<uint8_t> g_out = std::move(Image<uint8_t>::Create(33, 20).value());
  ASSERT_TRUE(ResizeBilinear(rgb.cview(), rgb_out.view()).ok());
  for (int c = 0; c < 3; ++c) {
    for (int y = 0; y < 31; ++y)
      for (int x = 0; x < 50; ++x) g(x, y) = reinterpret_cast<const uint8_t*>(&rgb(x, y))[c];
    ASSERT_TRUE(ResizeBilinear(g.cview(), g_out.view()).ok());
    for (int y = 0; y < 20; ++y)
      for (int x = 0; x < 33; ++x)
        ASSERT_EQ(g_out(x, y), reinterpret_cast<const uint8_t*>(&rgb_out(x, y))[c]);
  }
}

TEST(ResizeBilinear, SameForAnyWorkerCountAndTheRowInterface) {
  const Image<uint8_t> src = Random<uint8_t>(211, 157, 5);
  Image<uint8_t> one = std::move(Image<uint8_t>::Create(131, 97).value());
  ASSERT_TRUE(ResizeBilinear(src.cview(), one.view()).ok());
  for (int workers : {1, 2, 4}) {
    auto ex = Executor::Create({.num_workers = workers});
    ASSERT_TRUE(ex.ok());
    Image<uint8_t> out = std::move(Image<uint8_t>::Create(131, 97).value());
    ASSERT_TRUE(ResizeBilinear(src.cview(), out.view(), **ex).ok());
    for (int y = 0; y < 97; ++y)
      for (int x = 0; x < 131; ++x) ASSERT_EQ(out(x, y), one(x, y)) << workers << " workers";
  }
  // Rows in any order through the row interface, one cache: the cache never changes a value.
  ResizeTables t;
  ASSERT_TRUE(MakeResizeTables(211, 157, 131, 97, t).ok());
  ResizeRowCache cache;
  cache.Prepare(131);
  for (int k = 0; k < 97; ++k) {
    const int y = (k * 37) % 97;
    const ResizeRowInputs in = ResizeRow(src.cview(), t, y, cache);
    for (int x = 0; x < 131; ++x) ASSERT_EQ(ResizeCombine(in, x), one(x, y)) << "row " << y;
  }
}

TEST(ResizeBilinear, BadSizesAreErrorsNamingThem) {
  const Image<uint8_t> src = Random<uint8_t>(8, 8, 1);
  const Status st = ResizeBilinear(src.cview(), ImageView<uint8_t>());
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("dst 0x0"), std::string::npos) << st.message();
  ResizeTables t;
  const Status tables = MakeResizeTables(8, 8, 0, 5, t);
  EXPECT_EQ(tables.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(tables.message().find("destination"), std::string::npos) << tables.message();
}

}  // namespace
}  // namespace parvis
