// Tests of the cost-volume-filtering stereo kernel (parvis::StereoCvf) against its scalar
// reference (parvis::ref::StereoCvf), plus determinism, known answers, argument checks and stats.
//
// Tolerance of the fast path (float, running sums) against the reference (double, integral
// images), stated once here: at least 99.9 % of the pixels identical, i.e. at most
// max(1, pixels / 1000) differing pixels, so an image under 2000 pixels may differ in at most
// 1 pixel (the synthetic sweep of tiny low-contrast images: see there). Integer disparities (subpixel off) count as identical only when equal;
// sub-pixel disparities when within kSubpixelTolPx, since the parabola vertex is computed from
// float costs on one side and double costs on the other.
#include "parvis/stereo/cvf.h"

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "memory_limit.h"
#include "parvis/io/image_io.h"
#include "test_util.h"

namespace parvis {
namespace {

// PARVIS_TEST_SANITIZED: built with ASan or TSan. The tests on full Middlebury scenes take
// minutes each there and are not compiled in (a crop of Tsukuba runs instead), so no test has to
// skip itself under the sanitizers.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define PARVIS_TEST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define PARVIS_TEST_SANITIZED 1
#endif
#endif
#ifndef PARVIS_TEST_SANITIZED
#define PARVIS_TEST_SANITIZED 0
#endif
constexpr bool kSanitized = PARVIS_TEST_SANITIZED;
// The larger scenes (Venus, Teddy, Cones of ../shared/data) take minutes each under qemu too
// (the emulated SVE kernel and the double reference; a cross build defines
// PARVIS_CLI_EMULATOR): their tests are compiled in only where neither holds.
#if !PARVIS_TEST_SANITIZED && !defined(PARVIS_CLI_EMULATOR)
#define PARVIS_TEST_LARGE_SCENES 1
#else
#define PARVIS_TEST_LARGE_SCENES 0
#endif

constexpr double kMinIdenticalShare = 0.999;
constexpr float kSubpixelTolPx = 0.01f;

// Channel range of the synthetic texture compared with the reference. Full-range noise
// saturates both truncated cost terms nearly everywhere in the band with no match (x < shift),
// so whole families of slices tie exactly in exact arithmetic and float rounding picks among
// them arbitrarily; +-16 levels around mid-grey keeps most costs below the truncation.
constexpr int kTextureLo = 112, kTextureHi = 144;

int64_t AllowedDiffering(int64_t pixels) { return std::max<int64_t>(1, pixels / 1000); }

#if PARVIS_TEST_LARGE_SCENES  // its only users
std::string MiddleburyDir(const std::string& scene) {
  return parvis::testing::SharedDataDir() + "/middlebury2001_2003/" + scene;
}
#endif

// max_disp from the scene's meta.json (a flat object; no JSON library in this test target).
int ReadMaxDisp(const std::string& dir) {
  std::ifstream in(dir + "/meta.json");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string key = "\"max_disp\"";
  const size_t at = text.find(key);
  if (at == std::string::npos) return -1;
  const size_t colon = text.find(':', at + key.size());
  if (colon == std::string::npos) return -1;
  return std::atoi(text.c_str() + colon + 1);
}

std::unique_ptr<Executor> MakeExecutor(int workers) {
  auto ex = Executor::Create({.num_workers = workers});
  EXPECT_TRUE(ex.ok()) << ex.status().ToString();
  return std::move(*ex);
}

Image<Rgb8> RandomTexture(int w, int h, uint32_t seed, int lo = 0, int hi = 255) {
  Image<Rgb8> img = std::move(*Image<Rgb8>::Create(w, h));
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(lo, hi);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img(x, y) = {static_cast<uint8_t>(u(rng)), static_cast<uint8_t>(u(rng)),
                   static_cast<uint8_t>(u(rng))};
  return img;
}

// right(x) = left(x + k): the left pixel x matches the right pixel x - k (disparity k). The k
// right-most columns of `right` see nothing of the left image and get fresh random content.
Image<Rgb8> ShiftedCopy(ImageView<const Rgb8> left, int k, uint32_t seed, int lo = 0,
                        int hi = 255) {
  const int w = left.width(), h = left.height();
  Image<Rgb8> right = RandomTexture(w, h, seed, lo, hi);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x + k < w; ++x) right(x, y) = left(x + k, y);
  return right;
}

Image<Rgb8> Constant(int w, int h, Rgb8 value) {
  Image<Rgb8> img = std::move(*Image<Rgb8>::Create(w, h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img(x, y) = value;
  return img;
}

Image<float> NewDisparity(int w, int h) { return std::move(*Image<float>::Create(w, h)); }

struct Agreement {
  int64_t pixels = 0;
  int64_t differing = 0;
  float max_abs_diff = 0;       // over all pixels (inf if either side is not finite)
  float max_abs_diff_same = 0;  // over the pixels counted identical
  double share() const {
    return pixels == 0 ? 1.0 : static_cast<double>(pixels - differing) / pixels;
  }
};

// Pixels count as identical when |fast - ref| <= tol_px (tol_px = 0: equal) and both are finite.
Agreement Compare(ImageView<const float> fast, ImageView<const float> ref, float tol_px) {
  Agreement a;
  for (int y = 0; y < fast.height(); ++y) {
    for (int x = 0; x < fast.width(); ++x) {
      const float f = fast(x, y), r = ref(x, y);
      ++a.pixels;
      const bool finite = std::isfinite(f) && std::isfinite(r);
      const float diff = finite ? std::abs(f - r) : std::numeric_limits<float>::infinity();
      a.max_abs_diff = std::max(a.max_abs_diff, diff);
      if (diff <= tol_px) {
        a.max_abs_diff_same = std::max(a.max_abs_diff_same, diff);
      } else {
        ++a.differing;
      }
    }
  }
  return a;
}

bool BitIdentical(ImageView<const float> a, ImageView<const float> b) {
  if (a.width() != b.width() || a.height() != b.height()) return false;
  for (int y = 0; y < a.height(); ++y) {
    if (std::memcmp(a.Row(y), b.Row(y), sizeof(float) * a.width()) != 0) return false;
  }
  return true;
}

std::string Describe(const CvfOptions& o) {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "D=%d r=%d color=%s border=%s lr_check=%d subpixel=%d median_radius=%d",
                o.num_disparities, o.radius, o.color_mode == CvfColorMode::kMean ? "mean" : "sum",
                o.border == CvfBorder::kTruncated ? "truncated" : "replicate", o.lr_check,
                o.subpixel, o.median_radius);
  return buf;
}

// Runs the fast path on every Highway target compiled in and supported by this CPU; restores
// the normal dispatch on destruction.
class PerTarget {
 public:
  PerTarget() : targets_(hwy::SupportedAndGeneratedTargets()) {}
  ~PerTarget() { hwy::SetSupportedTargetsForTest(0); }
  PerTarget(const PerTarget&) = delete;
  PerTarget& operator=(const PerTarget&) = delete;
  const std::vector<int64_t>& targets() const { return targets_; }
  static void Select(int64_t target) { hwy::SetSupportedTargetsForTest(target); }

 private:
  std::vector<int64_t> targets_;
};

struct Scene {
  Image<Rgb8> left, right;
  int max_disp = 0;
};

// Loads a Middlebury scene folder (left.png, right.png, meta.json); a missing or unreadable
// file fails the calling test.
Scene LoadScene(const std::string& dir) {
  Scene scene;
  auto left = ReadRgb8(dir + "/left.png");
  auto right = ReadRgb8(dir + "/right.png");
  EXPECT_TRUE(left.ok()) << left.status().ToString();
  EXPECT_TRUE(right.ok()) << right.status().ToString();
  if (left.ok() && right.ok()) {
    scene.left = std::move(*left);
    scene.right = std::move(*right);
  }
  scene.max_disp = ReadMaxDisp(dir);
  return scene;
}

// The bundled Tsukuba (data/middlebury/tsukuba: the shared scene's files, bytes unchanged).
Scene BundledTsukuba() {
  return LoadScene(parvis::testing::BundledDataDir() + "/middlebury/tsukuba");
}

// ---------------------------------------------------------------------------------------------
// 1. Fast path vs the scalar reference.

// Full scenes: the fast path against the reference. Not built under the sanitizers, where one
// scene takes minutes (TsukubaCropSubView is the real-image comparison there).
#if !PARVIS_TEST_SANITIZED
void ExpectSceneMatchesReference(const char* name, Scene s, int max_disp, Executor& ex) {
  SCOPED_TRACE(name);
  ASSERT_FALSE(s.left.empty()) << name;
  ASSERT_EQ(s.max_disp, max_disp) << "meta.json max_disp";
  const CvfOptions opt{.num_disparities = s.max_disp};
  const int w = s.left.width(), h = s.left.height();
  Image<float> fast = NewDisparity(w, h), ref = NewDisparity(w, h);
  CvfStats fast_stats, ref_stats;
  ASSERT_TRUE(StereoCvf(s.left.cview(), s.right.cview(), opt, ex, fast.view(), &fast_stats).ok());
  ASSERT_TRUE(ref::StereoCvf(s.left.cview(), s.right.cview(), opt, ref.view(), &ref_stats).ok());
  const Agreement a = Compare(fast.cview(), ref.cview(), 0.0f);
  std::printf(
      "[ CvfVsReference ] %-7s %dx%d D=%d: identical %.4f %% (%lld of %lld pixels differ); "
      "inconsistent pixels fast %lld, ref %lld\n",
      name, w, h, s.max_disp, 100.0 * a.share(), static_cast<long long>(a.differing),
      static_cast<long long>(a.pixels), static_cast<long long>(fast_stats.inconsistent_pixels),
      static_cast<long long>(ref_stats.inconsistent_pixels));
  EXPECT_GE(a.share(), kMinIdenticalShare);
  EXPECT_LE(std::abs(fast_stats.inconsistent_pixels - ref_stats.inconsistent_pixels),
            AllowedDiffering(a.pixels));
}

TEST(CvfVsReference, BundledTsukuba) {
  auto ex = MakeExecutor(0);
  ExpectSceneMatchesReference("tsukuba", BundledTsukuba(), 16, *ex);
}

// Venus, Teddy, Cones: not under qemu (PARVIS_TEST_LARGE_SCENES; EveryWidthFrom2To49AllTargets
// and the synthetic tests cover every target there).
#if PARVIS_TEST_LARGE_SCENES
TEST(CvfVsReference, MiddleburyScenes) {
  PARVIS_REQUIRE_SHARED_DATA();
  auto ex = MakeExecutor(0);
  for (const auto& [name, max_disp] :
       {std::pair<const char*, int>{"venus", 20}, {"teddy", 60}, {"cones", 60}}) {
    ExpectSceneMatchesReference(name, LoadScene(MiddleburyDir(name)), max_disp, *ex);
  }
}
#endif  // PARVIS_TEST_LARGE_SCENES
#endif  // !PARVIS_TEST_SANITIZED

// The 128x96 top-left sub-view of tsukuba (padded stride, not the image's own size), D = 16:
// the one real-image comparison that also runs under the sanitizers.
TEST(CvfVsReference, TsukubaCropSubView) {
  const Scene s = BundledTsukuba();
  ASSERT_FALSE(s.left.empty());
  auto left = s.left.cview().SubView(0, 0, 128, 96);
  auto right = s.right.cview().SubView(0, 0, 128, 96);
  ASSERT_TRUE(left.ok() && right.ok());
  ASSERT_GT(left->stride_bytes(), 128 * static_cast<ptrdiff_t>(sizeof(Rgb8)));
  auto ex = MakeExecutor(2);
  for (bool subpixel : {false, true}) {
    const CvfOptions opt{.num_disparities = 16, .subpixel = subpixel};
    SCOPED_TRACE(Describe(opt));
    Image<float> fast = NewDisparity(128, 96), ref = NewDisparity(128, 96);
    ASSERT_TRUE(StereoCvf(*left, *right, opt, *ex, fast.view()).ok());
    ASSERT_TRUE(ref::StereoCvf(*left, *right, opt, ref.view()).ok());
    const Agreement a = Compare(fast.cview(), ref.cview(), subpixel ? kSubpixelTolPx : 0.0f);
    std::printf(
        "[ CvfVsReference ] tsukuba 128x96 crop subpixel=%d: identical %.4f %% (%lld of "
        "%lld pixels differ, max |diff| %g px)\n",
        subpixel, 100.0 * a.share(), static_cast<long long>(a.differing),
        static_cast<long long>(a.pixels), a.max_abs_diff);
    EXPECT_GE(a.share(), kMinIdenticalShare);
  }
}

// Seeded random texture and its shifted copy, odd widths, heights 5..13, every option switch,
// on every compiled Highway target; inputs are sub-views at an odd byte offset, outputs a
// sub-view of a larger float image.
TEST(CvfVsReference, SmallSyntheticAllOptionsAllTargets) {
  PerTarget per_target;
  ASSERT_FALSE(per_target.targets().empty());
  std::string names;
  for (int64_t t : per_target.targets()) names += std::string(" ") + hwy::TargetName(t);
  std::printf("[ CvfVsReference ] Highway targets:%s\n", names.c_str());
  auto ex = MakeExecutor(2);
  const int widths[] = {17, 33, 47};
  const int radii[] = {1, 2, 4, 9};
  int64_t cases = 0, total_pixels = 0, total_differing = 0;
  float max_subpixel_dev = 0;
  for (int w : widths) {
    // Under qemu (scripts/test-aarch64.sh) the odd heights only: the emulated SVE targets take
    // minutes for all nine.
    for (int h = 5; h <= 13; h += parvis::testing::kUnderEmulation ? 2 : 1) {
      const uint32_t seed = static_cast<uint32_t>(w * 100 + h);
      const int num_disparities = w / 4 + 1;  // 5, 9, 12
      const int shift = num_disparities / 2;
      // Sources one pixel larger on each side: the views start at (1, 1), an odd byte offset.
      Image<Rgb8> big_left = RandomTexture(w + 2, h + 2, seed, kTextureLo, kTextureHi);
      Image<Rgb8> big_right =
          ShiftedCopy(big_left.cview(), shift, seed + 7, kTextureLo, kTextureHi);
      auto left = big_left.cview().SubView(1, 1, w, h);
      auto right = big_right.cview().SubView(1, 1, w, h);
      ASSERT_TRUE(left.ok() && right.ok());
      for (int mode = 0; mode < 32; ++mode) {
        CvfOptions opt{.num_disparities = num_disparities};
        opt.color_mode = (mode & 1) ? CvfColorMode::kSum : CvfColorMode::kMean;
        opt.border = (mode & 2) ? CvfBorder::kReplicate : CvfBorder::kTruncated;
        opt.lr_check = (mode & 4) != 0;
        opt.subpixel = (mode & 8) != 0;
        opt.median_radius = (mode & 16) ? 3 : 0;
        opt.radius = radii[(h + mode) % 4];
        SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h) + " " + Describe(opt));
        Image<float> ref = NewDisparity(w, h);
        ASSERT_TRUE(ref::StereoCvf(*left, *right, opt, ref.view()).ok());
        for (int64_t target : per_target.targets()) {
          SCOPED_TRACE(hwy::TargetName(target));
          PerTarget::Select(target);
          Image<float> big_out = NewDisparity(w + 5, h + 3);
          auto out = big_out.view().SubView(3, 2, w, h);
          ASSERT_TRUE(out.ok());
          ASSERT_TRUE(StereoCvf(*left, *right, opt, *ex, *out).ok());
          const Agreement a = Compare(*out, ref.cview(), opt.subpixel ? kSubpixelTolPx : 0.0f);
          // Tiny low-contrast images: a near-tie between two slices may fall either way between
          // float and double, so one image may lose a pixel or two; the sweep as a whole must
          // hold 99.9 % (checked below) and no image may lose 1 %. (Targets need not agree bit
          // for bit with each other: MulAdd is fused on AVX2/AVX3 and not on SSE4.)
          EXPECT_LE(a.differing, std::max<int64_t>(2, a.pixels / 100))
              << a.differing << " of " << a.pixels << " pixels differ, max |diff| "
              << a.max_abs_diff;
          ++cases;
          total_pixels += a.pixels;
          total_differing += a.differing;
          max_subpixel_dev = std::max(max_subpixel_dev, a.max_abs_diff_same);
        }
      }
    }
  }
  std::printf(
      "[ CvfVsReference ] %lld synthetic runs: %lld of %lld pixels differ (%.4f %% "
      "identical); largest sub-pixel deviation among identical pixels %g px\n",
      static_cast<long long>(cases), static_cast<long long>(total_differing),
      static_cast<long long>(total_pixels),
      100.0 * (total_pixels - total_differing) / std::max<int64_t>(1, total_pixels),
      max_subpixel_dev);
  EXPECT_LE(total_differing, total_pixels / 1000);
}

// Every width from 2 (the smallest with D >= 1) to 3 * 16 + 1 (three AVX-512 vectors and a
// tail), so each tail length of every target is met, with the default post-processing.
TEST(CvfVsReference, EveryWidthFrom2To49AllTargets) {
  PerTarget per_target;
  auto ex = MakeExecutor(2);
  int64_t total_pixels = 0, total_differing = 0;
  for (int w = 2; w <= 49; ++w) {
    const int h = 3 + w % 4;
    Image<Rgb8> left = RandomTexture(w, h, 300 + w, kTextureLo, kTextureHi);
    Image<Rgb8> right = ShiftedCopy(left.cview(), w / 8, 400 + w, kTextureLo, kTextureHi);
    const CvfOptions opt{.num_disparities = std::min(w - 1, 6), .radius = 2, .median_radius = 2};
    SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h) + " " + Describe(opt));
    Image<float> ref = NewDisparity(w, h);
    ASSERT_TRUE(ref::StereoCvf(left.cview(), right.cview(), opt, ref.view()).ok());
    for (int64_t target : per_target.targets()) {
      SCOPED_TRACE(hwy::TargetName(target));
      PerTarget::Select(target);
      Image<float> fast = NewDisparity(w, h);
      ASSERT_TRUE(StereoCvf(left.cview(), right.cview(), opt, *ex, fast.view()).ok());
      const Agreement a = Compare(fast.cview(), ref.cview(), 0.0f);
      EXPECT_LE(a.differing, AllowedDiffering(a.pixels)) << a.differing << " of " << a.pixels;
      total_pixels += a.pixels;
      total_differing += a.differing;
    }
  }
  std::printf("[ CvfVsReference ] widths 2..49: %lld of %lld pixels differ\n",
              static_cast<long long>(total_differing), static_cast<long long>(total_pixels));
}

// ---------------------------------------------------------------------------------------------
// 2. Determinism.

struct Frame {
  Image<Rgb8> left, right;
  CvfOptions opt;
};

// The bundled tsukuba with the default options (its 128x96 crop under sanitizers and qemu), and
// a synthetic frame with sub-pixel output.
std::vector<Frame> DeterminismFrames() {
  std::vector<Frame> frames;
  Scene s = BundledTsukuba();
  if (!s.left.empty()) {
    // The full scene costs minutes per run under sanitizers and under qemu: a crop there.
    if (kSanitized || parvis::testing::kUnderEmulation) {
      Frame f{std::move(*Image<Rgb8>::Create(128, 96)),
              std::move(*Image<Rgb8>::Create(128, 96)),
              {.num_disparities = 16}};
      EXPECT_TRUE(CopyImage(*s.left.cview().SubView(0, 0, 128, 96), f.left.view()).ok());
      EXPECT_TRUE(CopyImage(*s.right.cview().SubView(0, 0, 128, 96), f.right.view()).ok());
      frames.push_back(std::move(f));
    } else {
      frames.push_back({std::move(s.left), std::move(s.right), {.num_disparities = 16}});
    }
  }
  Image<Rgb8> left = RandomTexture(97, 61, 5);
  Image<Rgb8> right = ShiftedCopy(left.cview(), 7, 6);
  frames.push_back({std::move(left),
                    std::move(right),
                    {.num_disparities = 24, .radius = 5, .median_radius = 4, .subpixel = true}});
  return frames;
}

Image<float> RunFast(const Frame& f, Executor& ex, CvfWorkspace* ws = nullptr,
                     CvfStats* stats = nullptr) {
  Image<float> out = NewDisparity(f.left.width(), f.left.height());
  const Status st =
      ws ? StereoCvf(f.left.cview(), f.right.cview(), f.opt, ex, out.view(), *ws, stats)
         : StereoCvf(f.left.cview(), f.right.cview(), f.opt, ex, out.view(), stats);
  EXPECT_TRUE(st.ok()) << st.ToString();
  return out;
}

TEST(CvfDeterminism, SameResultForOneTwoAndFourWorkers) {
  const std::vector<Frame> frames = DeterminismFrames();
  auto ex1 = MakeExecutor(1);
  for (const Frame& f : frames) {
    SCOPED_TRACE(std::to_string(f.left.width()) + "x" + std::to_string(f.left.height()) + " " +
                 Describe(f.opt));
    CvfStats stats1;
    const Image<float> serial = RunFast(f, *ex1, nullptr, &stats1);
    for (int n : {2, 4}) {
      auto ex = MakeExecutor(n);
      CvfStats stats;
      const Image<float> out = RunFast(f, *ex, nullptr, &stats);
      EXPECT_TRUE(BitIdentical(out.cview(), serial.cview())) << n << " workers";
      EXPECT_EQ(stats.inconsistent_pixels, stats1.inconsistent_pixels) << n << " workers";
    }
  }
}

TEST(CvfDeterminism, SetActiveWorkersBetweenFrames) {
  const std::vector<Frame> frames = DeterminismFrames();
  auto ex1 = MakeExecutor(1);
  std::vector<Image<float>> serial;
  for (const Frame& f : frames) serial.push_back(RunFast(f, *ex1));
  auto ex = MakeExecutor(4);
  CvfWorkspace ws;  // one workspace for the whole frame loop, as a caller would keep it
  // Starts at 1 so that the workspace has to grow its per-worker state in later frames.
  for (int active : {1, 3, 4, 2, 1, 4}) {
    ASSERT_TRUE(ex->SetActiveWorkers(active).ok());
    for (size_t i = 0; i < frames.size(); ++i) {
      const Image<float> out = RunFast(frames[i], *ex, &ws);
      EXPECT_TRUE(BitIdentical(out.cview(), serial[i].cview()))
          << "frame " << i << " with " << active << " active workers";
    }
  }
}

TEST(CvfDeterminism, ReusedWorkspaceMatchesFreshOne) {
  std::vector<Frame> frames;
  auto add = [&](int w, int h, int shift, uint32_t seed, CvfOptions opt) {
    Image<Rgb8> left = RandomTexture(w, h, seed);
    Image<Rgb8> right = ShiftedCopy(left.cview(), shift, seed + 1);
    frames.push_back({std::move(left), std::move(right), opt});
  };
  // Sizes grow, shrink and come back; radius, D, sub-pixel (the volume), lr_check and the
  // median radius change from frame to frame.
  add(47, 13, 5, 1, {.num_disparities = 12, .subpixel = true});
  add(80, 40, 9, 2, {.num_disparities = 30, .radius = 4, .median_radius = 5});
  add(17, 5, 2, 3, {.num_disparities = 5, .radius = 2, .lr_check = false});
  add(80, 40, 9, 4, {.num_disparities = 16, .radius = 9, .subpixel = true});
  add(47, 13, 5, 5,
      {.num_disparities = 12,
       .color_mode = CvfColorMode::kSum,
       .border = CvfBorder::kReplicate,
       .median_radius = 0});
  add(120, 9, 3, 6, {.num_disparities = 40, .radius = 1, .median_radius = 2, .subpixel = true});
  add(80, 40, 9, 2, {.num_disparities = 30, .radius = 4, .median_radius = 5});
  auto ex = MakeExecutor(2);
  CvfWorkspace reused;
  for (int pass = 0; pass < 2; ++pass) {
    for (size_t i = 0; i < frames.size(); ++i) {
      SCOPED_TRACE("pass " + std::to_string(pass) + " frame " + std::to_string(i) + " " +
                   Describe(frames[i].opt));
      CvfStats fresh_stats, reused_stats;
      const Image<float> fresh = RunFast(frames[i], *ex, nullptr, &fresh_stats);
      const Image<float> out = RunFast(frames[i], *ex, &reused, &reused_stats);
      EXPECT_TRUE(BitIdentical(out.cview(), fresh.cview()));
      EXPECT_EQ(reused_stats.inconsistent_pixels, fresh_stats.inconsistent_pixels);
    }
    ASSERT_TRUE(ex->SetActiveWorkers(1).ok());  // second pass: fewer workers than allocated
  }
}

// ---------------------------------------------------------------------------------------------
// 3. Known answers.

TEST(CvfKnownAnswer, ShiftedTextureGivesTheShiftInTheInterior) {
  auto ex = MakeExecutor(2);
  const int w = 72, h = 40;
  for (int k : {0, 3, 11}) {
    Image<Rgb8> left = RandomTexture(w, h, 100 + k);
    Image<Rgb8> right = ShiftedCopy(left.cview(), k, 200 + k);
    for (int variant = 0; variant < 4; ++variant) {
      CvfOptions opt{.num_disparities = 16, .radius = 4};
      opt.lr_check = (variant & 1) != 0;
      opt.border = (variant & 2) ? CvfBorder::kReplicate : CvfBorder::kTruncated;
      opt.color_mode = (variant & 2) ? CvfColorMode::kSum : CvfColorMode::kMean;
      SCOPED_TRACE("k=" + std::to_string(k) + " " + Describe(opt));
      Image<float> fast = NewDisparity(w, h), ref = NewDisparity(w, h);
      ASSERT_TRUE(StereoCvf(left.cview(), right.cview(), opt, *ex, fast.view()).ok());
      ASSERT_TRUE(ref::StereoCvf(left.cview(), right.cview(), opt, ref.view()).ok());
      const int r = opt.radius;
      int wrong_fast = 0, wrong_ref = 0;
      for (int y = r; y < h - r; ++y) {
        for (int x = k + r; x < w - r; ++x) {
          wrong_fast += fast(x, y) != static_cast<float>(k);
          wrong_ref += ref(x, y) != static_cast<float>(k);
        }
      }
      EXPECT_EQ(wrong_fast, 0) << "fast path";
      EXPECT_EQ(wrong_ref, 0) << "reference";
    }
  }
}

TEST(CvfKnownAnswer, ConstantImagesGiveFiniteDisparities) {
  auto ex = MakeExecutor(2);
  const int w = 40, h = 23;
  for (uint8_t v : {uint8_t{0}, uint8_t{128}, uint8_t{255}}) {
    const Image<Rgb8> img = Constant(w, h, {v, v, v});
    for (int variant = 0; variant < 8; ++variant) {
      CvfOptions opt{.num_disparities = 12};
      opt.border = (variant & 1) ? CvfBorder::kReplicate : CvfBorder::kTruncated;
      opt.lr_check = (variant & 2) != 0;
      opt.subpixel = (variant & 4) != 0;
      SCOPED_TRACE("value " + std::to_string(v) + " " + Describe(opt));
      Image<float> fast = NewDisparity(w, h), ref = NewDisparity(w, h);
      ASSERT_TRUE(StereoCvf(img.cview(), img.cview(), opt, *ex, fast.view()).ok());
      ASSERT_TRUE(ref::StereoCvf(img.cview(), img.cview(), opt, ref.view()).ok());
      int bad = 0;
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          for (float d : {fast(x, y), ref(x, y)}) {
            bad += !(std::isfinite(d) && d >= 0.0f && d <= opt.num_disparities - 1);
          }
        }
      }
      EXPECT_EQ(bad, 0) << "non-finite or out-of-range disparities";
    }
  }
}

TEST(CvfKnownAnswer, OnePixelHighAndTwoPixelWideImages) {
  auto ex = MakeExecutor(2);
  struct Size {
    int w, h;
  };
  for (Size s : {Size{8, 1}, Size{2, 1}, Size{2, 7}, Size{2, 64}, Size{100, 1}}) {
    const Image<Rgb8> left = RandomTexture(s.w, s.h, 7);
    const Image<Rgb8> right = ShiftedCopy(left.cview(), 1, 8);
    for (bool lr_check : {false, true}) {
      const CvfOptions opt{.num_disparities = 1, .lr_check = lr_check, .subpixel = true};
      SCOPED_TRACE(std::to_string(s.w) + "x" + std::to_string(s.h) + " " + Describe(opt));
      Image<float> fast = NewDisparity(s.w, s.h), ref = NewDisparity(s.w, s.h);
      CvfStats stats;
      ASSERT_TRUE(StereoCvf(left.cview(), right.cview(), opt, *ex, fast.view(), &stats).ok());
      ASSERT_TRUE(ref::StereoCvf(left.cview(), right.cview(), opt, ref.view()).ok());
      EXPECT_EQ(stats.inconsistent_pixels, 0);  // with D = 1 both views agree everywhere
      for (int y = 0; y < s.h; ++y) {
        for (int x = 0; x < s.w; ++x) {
          EXPECT_EQ(fast(x, y), 0.0f) << x << "," << y;
          EXPECT_EQ(ref(x, y), 0.0f) << x << "," << y;
        }
      }
    }
  }
  // One row with more disparities: the vertical window is clipped to the single row.
  const Image<Rgb8> left = RandomTexture(100, 1, 9);
  const Image<Rgb8> right = ShiftedCopy(left.cview(), 4, 10);
  const CvfOptions opt{.num_disparities = 8, .radius = 3, .median_radius = 2};
  Image<float> fast = NewDisparity(100, 1), ref = NewDisparity(100, 1);
  ASSERT_TRUE(StereoCvf(left.cview(), right.cview(), opt, *ex, fast.view()).ok());
  ASSERT_TRUE(ref::StereoCvf(left.cview(), right.cview(), opt, ref.view()).ok());
  EXPECT_LE(Compare(fast.cview(), ref.cview(), 0.0f).differing, 1);
  for (int x = 4 + 3; x < 100 - 3; ++x) EXPECT_EQ(fast(x, 0), 4.0f) << x;
}

// With kReplicate, a left pixel x matched at any d > x + 2r sees only the replicated column 0
// in the whole support of its filtered cost (cost window r, then the a/b window r), so all
// those slices have the same filtered cost and, ties going to the smaller d, the WTA can never
// exceed x + 2r + 1. This needs no reference: it holds whenever the same pixel pair always gets
// the same cost, whichever code path computes it.
int64_t CountAboveReplicateTieBound(ImageView<const float> disp, int radius, int num_disparities) {
  int64_t above = 0;
  for (int y = 0; y < disp.height(); ++y) {
    for (int x = 0; x < disp.width(); ++x) {
      const int bound = x + 2 * radius + 1;
      if (bound < num_disparities && disp(x, y) > static_cast<float>(bound)) ++above;
    }
  }
  return above;
}

struct TieInput {
  std::string name;
  Image<Rgb8> left, right;
  CvfOptions opt;
};

// Each input on every compiled target: none above the bound, and agreement with the reference.
void ExpectReplicateTieBound(const std::vector<TieInput>& inputs);

TEST(CvfKnownAnswer, ReplicateBorderTiesGoToTheSmallerDisparity) {
  std::vector<TieInput> inputs;
  for (int r : {1, 2, 4}) {
    Image<Rgb8> left = RandomTexture(64, 24, 40 + r, kTextureLo, kTextureHi);
    Image<Rgb8> right = ShiftedCopy(left.cview(), 6, 50 + r, kTextureLo, kTextureHi);
    inputs.push_back(
        {"synthetic 64x24",
         std::move(left),
         std::move(right),
         {.num_disparities = 24, .border = CvfBorder::kReplicate, .radius = r, .lr_check = false}});
  }
  ExpectReplicateTieBound(inputs);
}

// The same on Teddy, on every target. Not built under the sanitizers or qemu
// (PARVIS_TEST_LARGE_SCENES): minutes there (the synthetic inputs above run on every target).
#if PARVIS_TEST_LARGE_SCENES
TEST(CvfKnownAnswer, ReplicateBorderTiesGoToTheSmallerDisparityOnTeddy) {
  PARVIS_REQUIRE_SHARED_DATA();
  Scene teddy = LoadScene(MiddleburyDir("teddy"));
  ASSERT_FALSE(teddy.left.empty());
  std::vector<TieInput> inputs;
  inputs.push_back({"teddy",
                    std::move(teddy.left),
                    std::move(teddy.right),
                    {.num_disparities = 60, .border = CvfBorder::kReplicate, .lr_check = false}});
  ExpectReplicateTieBound(inputs);
}
#endif  // PARVIS_TEST_LARGE_SCENES

void ExpectReplicateTieBound(const std::vector<TieInput>& inputs) {
  PerTarget per_target;
  auto ex = MakeExecutor(2);
  for (const TieInput& in : inputs) {
    SCOPED_TRACE(in.name + " " + Describe(in.opt));
    const int w = in.left.width(), h = in.left.height();
    Image<float> ref = NewDisparity(w, h);
    ASSERT_TRUE(ref::StereoCvf(in.left.cview(), in.right.cview(), in.opt, ref.view()).ok());
    EXPECT_EQ(CountAboveReplicateTieBound(ref.cview(), in.opt.radius, in.opt.num_disparities), 0)
        << "reference";
    for (int64_t target : per_target.targets()) {
      PerTarget::Select(target);
      Image<float> fast = NewDisparity(w, h);
      ASSERT_TRUE(StereoCvf(in.left.cview(), in.right.cview(), in.opt, *ex, fast.view()).ok());
      const int64_t above =
          CountAboveReplicateTieBound(fast.cview(), in.opt.radius, in.opt.num_disparities);
      const Agreement a = Compare(fast.cview(), ref.cview(), 0.0f);
      std::printf(
          "[ CvfKnownAnswer ] %s r=%d %s: %lld pixels above x + 2r + 1; vs reference %.4f %% "
          "identical (%lld of %lld differ)\n",
          in.name.c_str(), in.opt.radius, hwy::TargetName(target), static_cast<long long>(above),
          100.0 * a.share(), static_cast<long long>(a.differing), static_cast<long long>(a.pixels));
      EXPECT_EQ(above, 0) << hwy::TargetName(target);
      EXPECT_LE(a.differing, AllowedDiffering(a.pixels)) << hwy::TargetName(target);
    }
  }
}

// The kernel writes exactly the [0, width) x [0, height) pixels of its output view.
TEST(CvfKnownAnswer, WritesOnlyInsideTheOutputView) {
  auto ex = MakeExecutor(2);
  const int w = 33, h = 9;
  const Image<Rgb8> left = RandomTexture(w, h, 11);
  const Image<Rgb8> right = ShiftedCopy(left.cview(), 3, 12);
  constexpr float kSentinel = -7.0f;
  for (bool lr_check : {false, true}) {
    Image<float> big = NewDisparity(w + 4, h + 4);
    for (int y = 0; y < h + 4; ++y)
      for (int x = 0; x < w + 4; ++x) big(x, y) = kSentinel;
    auto out = big.view().SubView(2, 2, w, h);
    ASSERT_TRUE(out.ok());
    const CvfOptions opt{.num_disparities = 8, .lr_check = lr_check, .subpixel = true};
    ASSERT_TRUE(StereoCvf(left.cview(), right.cview(), opt, *ex, *out).ok());
    int outside_changed = 0, inside_unwritten = 0;
    for (int y = 0; y < h + 4; ++y) {
      for (int x = 0; x < w + 4; ++x) {
        const bool inside = x >= 2 && x < w + 2 && y >= 2 && y < h + 2;
        if (inside)
          inside_unwritten += big(x, y) == kSentinel;
        else
          outside_changed += big(x, y) != kSentinel;
      }
    }
    EXPECT_EQ(outside_changed, 0) << "lr_check=" << lr_check;
    EXPECT_EQ(inside_unwritten, 0) << "lr_check=" << lr_check;
  }
}

// ---------------------------------------------------------------------------------------------
// 4. Bad arguments: InvalidArgument, with the argument's name and the offending value.

void ExpectInvalid(const Status& s, const std::vector<std::string>& needles,
                   const std::string& what) {
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << what << ": " << s.ToString();
  for (const std::string& n : needles) {
    EXPECT_NE(s.message().find(n), std::string::npos)
        << what << ": message \"" << s.message() << "\" lacks \"" << n << "\"";
  }
}

TEST(CvfBadArguments, ImageSizes) {
  auto ex = MakeExecutor(1);
  const Image<Rgb8> left = RandomTexture(20, 10, 1);
  const Image<Rgb8> right = RandomTexture(20, 10, 2);
  const Image<Rgb8> narrow = RandomTexture(19, 10, 3);
  const Image<Rgb8> short_img = RandomTexture(20, 9, 4);
  Image<float> disp = NewDisparity(20, 10);
  Image<float> disp_short = NewDisparity(20, 9);
  const CvfOptions opt{.num_disparities = 4};
  const ImageView<const Rgb8> empty;

  ExpectInvalid(StereoCvf(empty, right.cview(), opt, *ex, disp.view()), {"left", "empty"},
                "fast, empty left");
  ExpectInvalid(ref::StereoCvf(empty, right.cview(), opt, disp.view()), {"left", "empty"},
                "ref, empty left");
  ExpectInvalid(CheckCvfOptions(opt, 0, 10), {"size", "0x10"}, "check, width 0");
  ExpectInvalid(CheckCvfOptions(opt, 20, 0), {"size", "20x0"}, "check, height 0");

  ExpectInvalid(StereoCvf(left.cview(), narrow.cview(), opt, *ex, disp.view()), {"right", "19x10"},
                "fast, narrow right");
  ExpectInvalid(StereoCvf(left.cview(), short_img.cview(), opt, *ex, disp.view()),
                {"right", "20x9"}, "fast, short right");
  ExpectInvalid(ref::StereoCvf(left.cview(), narrow.cview(), opt, disp.view()), {"right", "19x10"},
                "ref, narrow right");
  ExpectInvalid(ref::StereoCvf(left.cview(), short_img.cview(), opt, disp.view()),
                {"right", "20x9"}, "ref, short right");

  ExpectInvalid(StereoCvf(left.cview(), right.cview(), opt, *ex, disp_short.view()),
                {"disparity", "20x9"}, "fast, short disparity");
  ExpectInvalid(ref::StereoCvf(left.cview(), right.cview(), opt, disp_short.view()),
                {"disparity", "20x9"}, "ref, short disparity");
  CvfWorkspace ws;
  ExpectInvalid(StereoCvf(left.cview(), right.cview(), opt, *ex, disp_short.view(), ws),
                {"disparity", "20x9"}, "fast with workspace, short disparity");
}

TEST(CvfBadArguments, Options) {
  auto ex = MakeExecutor(1);
  const int w = 20, h = 10;
  const Image<Rgb8> left = RandomTexture(w, h, 1);
  const Image<Rgb8> right = RandomTexture(w, h, 2);
  // A 2000x1 pair for num_disparities = 1025, which breaks only the 1024 limit there.
  const Image<Rgb8> wide_left = RandomTexture(2000, 1, 3);
  const Image<Rgb8> wide_right = RandomTexture(2000, 1, 4);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();

  struct Case {
    std::string name;
    CvfOptions opt;
    std::string value;  // as the message must print it
    bool wide = false;
  };
  auto with = [](auto set) {
    CvfOptions o{.num_disparities = 4};
    set(o);
    return o;
  };
  const std::vector<Case> cases = {
      {"num_disparities", with([](CvfOptions& o) { o.num_disparities = 0; }), "0"},
      {"num_disparities", with([](CvfOptions& o) { o.num_disparities = -1; }), "-1"},
      {"num_disparities", with([](CvfOptions& o) { o.num_disparities = 20; }), "20"},  // = width
      {"num_disparities", with([](CvfOptions& o) { o.num_disparities = 21; }), "21"},
      {"num_disparities", with([](CvfOptions& o) { o.num_disparities = 1025; }), "1025", true},
      {"alpha", with([](CvfOptions& o) { o.alpha = -0.1f; }), std::to_string(-0.1f)},
      {"alpha", with([](CvfOptions& o) { o.alpha = 1.5f; }), std::to_string(1.5f)},
      {"alpha", with([&](CvfOptions& o) { o.alpha = nan; }), "nan"},
      {"alpha", with([&](CvfOptions& o) { o.alpha = inf; }), "inf"},
      {"tc", with([](CvfOptions& o) { o.tc = -0.01f; }), std::to_string(-0.01f)},
      {"tg", with([](CvfOptions& o) { o.tg = -0.01f; }), std::to_string(-0.01f)},
      {"radius", with([](CvfOptions& o) { o.radius = 0; }), "0"},
      {"radius", with([](CvfOptions& o) { o.radius = 65; }), "65"},
      {"eps", with([](CvfOptions& o) { o.eps = 0.0f; }), std::to_string(0.0f)},
      {"eps", with([](CvfOptions& o) { o.eps = 2.0f; }), std::to_string(2.0f)},
      {"median_radius", with([](CvfOptions& o) { o.median_radius = -1; }), "-1"},
      {"sigma_s", with([](CvfOptions& o) { o.sigma_s = 0.0f; }), std::to_string(0.0f)},
      {"sigma_c", with([](CvfOptions& o) { o.sigma_c = 0.0f; }), std::to_string(0.0f)},
  };
  for (const Case& c : cases) {
    const int cw = c.wide ? 2000 : w, ch = c.wide ? 1 : h;
    const ImageView<const Rgb8> l = c.wide ? wide_left.cview() : left.cview();
    const ImageView<const Rgb8> r = c.wide ? wide_right.cview() : right.cview();
    Image<float> disp = NewDisparity(cw, ch);
    const std::string what = c.name + " = " + c.value;
    ExpectInvalid(CheckCvfOptions(c.opt, cw, ch), {c.name, c.value}, "check, " + what);
    ExpectInvalid(StereoCvf(l, r, c.opt, *ex, disp.view()), {c.name, c.value}, "fast, " + what);
    CvfWorkspace ws;
    ExpectInvalid(StereoCvf(l, r, c.opt, *ex, disp.view(), ws), {c.name, c.value},
                  "fast with workspace, " + what);
    ExpectInvalid(ref::StereoCvf(l, r, c.opt, disp.view()), {c.name, c.value}, "ref, " + what);
  }
  // The edges of the valid ranges are accepted.
  EXPECT_TRUE(CheckCvfOptions({.num_disparities = 1}, 2, 1).ok());
  EXPECT_TRUE(CheckCvfOptions({.num_disparities = 19}, 20, 10).ok());
  EXPECT_TRUE(CheckCvfOptions({.num_disparities = 1024}, 2000, 1).ok());
  EXPECT_TRUE(CheckCvfOptions({.num_disparities = 4,
                               .alpha = 0.0f,
                               .tc = 0.0f,
                               .tg = 0.0f,
                               .radius = 1,
                               .eps = 1.0f,
                               .median_radius = 0},
                              20, 10)
                  .ok());
  EXPECT_TRUE(CheckCvfOptions(
                  {.num_disparities = 4, .alpha = 1.0f, .radius = 64, .median_radius = 64}, 20, 10)
                  .ok());
}

// ---------------------------------------------------------------------------------------------
// 5. Stats.

TEST(CvfStats, InconsistentPixelsOnTsukubaCrop) {
  const Scene s = BundledTsukuba();
  ASSERT_FALSE(s.left.empty());
  auto left = s.left.cview().SubView(0, 0, 128, 96);
  auto right = s.right.cview().SubView(0, 0, 128, 96);
  ASSERT_TRUE(left.ok() && right.ok());
  auto ex = MakeExecutor(2);
  Image<float> disp = NewDisparity(128, 96);

  CvfStats fast{.inconsistent_pixels = -1}, ref{.inconsistent_pixels = -1};
  const CvfOptions opt{.num_disparities = 16};
  ASSERT_TRUE(StereoCvf(*left, *right, opt, *ex, disp.view(), &fast).ok());
  ASSERT_TRUE(ref::StereoCvf(*left, *right, opt, disp.view(), &ref).ok());
  std::printf("[ CvfStats ] tsukuba 128x96 crop: inconsistent pixels fast %lld, ref %lld\n",
              static_cast<long long>(fast.inconsistent_pixels),
              static_cast<long long>(ref.inconsistent_pixels));
  EXPECT_GT(fast.inconsistent_pixels, 0);
  EXPECT_GT(ref.inconsistent_pixels, 0);
  EXPECT_LT(fast.inconsistent_pixels, 128 * 96);
  // Within the 0.1 % tolerance (of 12288 pixels: 12); the figures above say whether equal.
  EXPECT_LE(std::abs(fast.inconsistent_pixels - ref.inconsistent_pixels),
            AllowedDiffering(128 * 96));

  // lr_check off: nothing is checked, so nothing is inconsistent (and a stale value is reset).
  CvfStats fast_off{.inconsistent_pixels = -1}, ref_off{.inconsistent_pixels = -1};
  const CvfOptions off{.num_disparities = 16, .lr_check = false};
  ASSERT_TRUE(StereoCvf(*left, *right, off, *ex, disp.view(), &fast_off).ok());
  ASSERT_TRUE(ref::StereoCvf(*left, *right, off, disp.view(), &ref_off).ok());
  EXPECT_EQ(fast_off.inconsistent_pixels, 0);
  EXPECT_EQ(ref_off.inconsistent_pixels, 0);

  // A stats pointer is optional.
  EXPECT_TRUE(StereoCvf(*left, *right, opt, *ex, disp.view(), nullptr).ok());
}

TEST(CvfStats, PeakWorkspaceBytes) {
  const Image<Rgb8> left = RandomTexture(96, 64, 11);
  const Image<Rgb8> right = RandomTexture(96, 64, 12);
  auto ex = MakeExecutor(2);
  Image<float> disp = NewDisparity(96, 64);
  CvfWorkspace ws;
  const CvfOptions opt{.num_disparities = 16};
  CvfStats first{.peak_workspace_bytes = -1}, again{.peak_workspace_bytes = -1};
  ASSERT_TRUE(StereoCvf(left.cview(), right.cview(), opt, *ex, disp.view(), ws, &first).ok());
  ASSERT_TRUE(StereoCvf(left.cview(), right.cview(), opt, *ex, disp.view(), ws, &again).ok());
  // At least the colour planes of both views (4 floats a pixel each); a reused workspace reports
  // what it holds, the same as the frame that sized it.
  EXPECT_GE(first.peak_workspace_bytes, int64_t{2 * 4 * 4} * 96 * 64);
  EXPECT_EQ(again.peak_workspace_bytes, first.peak_workspace_bytes);
  // Sub-pixel refinement keeps the filtered volume (D floats a pixel) besides.
  CvfStats sub;
  CvfOptions with_volume = opt;
  with_volume.subpixel = true;
  ASSERT_TRUE(StereoCvf(left.cview(), right.cview(), with_volume, *ex, disp.view(), ws, &sub).ok());
  EXPECT_GE(sub.peak_workspace_bytes - first.peak_workspace_bytes, int64_t{16 * 4} * 96 * 64);
  // The reference has no workspace.
  CvfStats ref_stats{.peak_workspace_bytes = -1};
  ASSERT_TRUE(ref::StereoCvf(left.cview(), right.cview(), opt, disp.view(), &ref_stats).ok());
  EXPECT_EQ(ref_stats.peak_workspace_bytes, 0);
}

// ---------------------------------------------------------------------------------------------
// Allocation failures: under an address-space cap (a death-test child, see memory_limit.h) the
// workspace cannot be allocated; StereoCvf must return an error, not write through a null
// hwy::AllocateAligned result (SIGSEGV) nor let std::bad_alloc escape (SIGABRT).

#if PARVIS_MEMORY_LIMIT_TESTS  // see memory_limit.h
TEST(CvfOutOfMemory, EveryAllocationFailureIsAnError) {
  if (!parvis::testing::MemoryLimitUsable()) {
    GTEST_SKIP() << parvis::testing::MemoryLimitUnusableReason();
  }
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  // About 55 bytes of workspace per pixel here (colour planes, disparity maps, one group of 16
  // slices): 0.1 GB, so each cap below fails at a different allocation (vectors and hwy
  // buffers).
  const int w = 1600, h = 1200;
  const Image<Rgb8> left = RandomTexture(w, h, 1);
  const Image<Rgb8> right = ShiftedCopy(left.cview(), 5, 2);
  Image<float> disp = std::move(*Image<float>::Create(w, h));
  auto ex = MakeExecutor(1);
  for (const int cap_mib : {8, 16, 24, 36, 64, 88}) {
    SCOPED_TRACE("cap " + std::to_string(cap_mib) + " MiB");
    EXPECT_EXIT(parvis::testing::ExitWithStatusUnderMemoryLimit(
                    uint64_t(cap_mib) << 20,
                    [&] {
                      return StereoCvf(left.cview(), right.cview(), {.num_disparities = 16}, *ex,
                                       disp.view());
                    }),
                ::testing::ExitedWithCode(0), "status: Internal: StereoCvf.*out of memory");
  }
}
#endif  // PARVIS_MEMORY_LIMIT_TESTS

#if PARVIS_MEMORY_LIMIT_TESTS  // see memory_limit.h
TEST(CvfOutOfMemory, WorkspaceWorksAgainAfterAFailure) {
  if (!parvis::testing::MemoryLimitUsable()) {
    GTEST_SKIP() << parvis::testing::MemoryLimitUnusableReason();
  }
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const int w = 320, h = 240;
  const Image<Rgb8> left = RandomTexture(w, h, 3);
  const Image<Rgb8> right = ShiftedCopy(left.cview(), 7, 4);
  const CvfOptions o{.num_disparities = 24, .subpixel = true};
  auto ex = MakeExecutor(1);
  Image<float> want = std::move(*Image<float>::Create(w, h));
  ASSERT_TRUE(StereoCvf(left.cview(), right.cview(), o, *ex, want.view()).ok());
  // One workspace: a frame that fails part-way (each cap stops it at a different buffer), then,
  // with the cap lifted, the same frame must give the fresh workspace's answer exactly.
  for (const int cap_mib : {2, 4, 8, 12}) {
    SCOPED_TRACE("cap " + std::to_string(cap_mib) + " MiB");
    // Exit codes: 0 as expected; 2 the cap was too high; 3 setrlimit failed; 4 the second
    // call failed; 5 it gave a different answer.
    EXPECT_EXIT(
        parvis::testing::ExitWithCodeUnderMemoryLimit(
            uint64_t(cap_mib) << 20,
            [&] {
              CvfWorkspace ws;
              Image<float> got = std::move(*Image<float>::Create(w, h));
              const Status first = StereoCvf(left.cview(), right.cview(), o, *ex, got.view(), ws);
              std::fprintf(stderr, "first: %s\n", first.ToString().c_str());
              if (first.ok()) return 2;
              if (!parvis::testing::RaiseMemoryLimit()) return 3;
              const Status again = StereoCvf(left.cview(), right.cview(), o, *ex, got.view(), ws);
              std::fprintf(stderr, "again: %s\n", again.ToString().c_str());
              if (!again.ok()) return 4;
              return BitIdentical(got.cview(), want.cview()) ? 0 : 5;
            }),
        ::testing::ExitedWithCode(0), "first: Internal: StereoCvf.*out of memory");
  }
}
#endif  // PARVIS_MEMORY_LIMIT_TESTS

}  // namespace
}  // namespace parvis
