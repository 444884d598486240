// Registration front end: a textured synthetic image and its warp by a known homography
// (rotation, scale, shift, perspective) are registered to < 1 px mean corner error; features,
// matches and the estimate are identical for 1, 2 and 4 workers; bad arguments are rejected;
// unrelated images give found = false (P-RANSAC's chance "consensus" of duplicated corners is
// refused by the verification), and each verification rule rejects what it should.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "parvis/geometry/registration.h"

namespace parvis {
namespace {

std::unique_ptr<Executor> MakeEx(int n) { return std::move(*Executor::Create({.num_workers = n})); }

// Smooth random texture: a sum of random Gaussian blobs, 8-bit.
Image<uint8_t> Texture(int w, int h, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0, w), uy(0, h), ua(-1, 1), ur(2, 9);
  std::vector<std::array<double, 4>> blobs(w * h / 60);
  for (auto& b : blobs) b = {ux(rng), uy(rng), ua(rng), ur(rng)};
  std::vector<double> f(static_cast<size_t>(w) * h, 0.0);
  for (const auto& b : blobs) {
    const int r = static_cast<int>(3 * b[3]);
    for (int y = std::max(0, static_cast<int>(b[1]) - r); y < std::min(h, static_cast<int>(b[1]) + r); ++y)
      for (int x = std::max(0, static_cast<int>(b[0]) - r); x < std::min(w, static_cast<int>(b[0]) + r); ++x) {
        const double d2 = (x - b[0]) * (x - b[0]) + (y - b[1]) * (y - b[1]);
        f[static_cast<size_t>(y) * w + x] += b[2] * std::exp(-d2 / (2 * b[3] * b[3]));
      }
  }
  Image<uint8_t> img = std::move(*Image<uint8_t>::Create(w, h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img(x, y) = static_cast<uint8_t>(std::clamp(128 + 60 * f[static_cast<size_t>(y) * w + x], 0.0, 255.0));
  return img;
}

// out(x) = in(H^-1 x), bilinear, 0 outside.
Image<uint8_t> Warp(const Image<uint8_t>& in, const Homography& Hinv) {
  Image<uint8_t> out = std::move(*Image<uint8_t>::Create(in.width(), in.height()));
  for (int y = 0; y < in.height(); ++y)
    for (int x = 0; x < in.width(); ++x) {
      const double w = Hinv[6] * x + Hinv[7] * y + Hinv[8];
      const double u = (Hinv[0] * x + Hinv[1] * y + Hinv[2]) / w;
      const double v = (Hinv[3] * x + Hinv[4] * y + Hinv[5]) / w;
      const int iu = static_cast<int>(std::floor(u)), iv = static_cast<int>(std::floor(v));
      if (iu < 0 || iv < 0 || iu + 1 >= in.width() || iv + 1 >= in.height()) {
        out(x, y) = 0;
        continue;
      }
      const double a = u - iu, b = v - iv;
      const double val = (1 - b) * ((1 - a) * in(iu, iv) + a * in(iu + 1, iv)) +
                         b * ((1 - a) * in(iu, iv + 1) + a * in(iu + 1, iv + 1));
      out(x, y) = static_cast<uint8_t>(std::lround(val));
    }
  return out;
}

Homography Inverse(const Homography& h) {
  const double a = h[0], b = h[1], c = h[2], d = h[3], e = h[4], f = h[5], g = h[6], k = h[7],
               i = h[8];
  const double A = e * i - f * k, B = -(d * i - f * g), C = d * k - e * g;
  const double det = a * A + b * B + c * C;
  return {A / det, -(b * i - c * k) / det, (b * f - c * e) / det,
          B / det, (a * i - c * g) / det,  -(a * f - c * d) / det,
          C / det, -(a * k - b * g) / det, (a * e - b * d) / det};
}

TEST(Registration, RecoversAKnownHomographyIdenticallyForAnyWorkerCount) {
  RegistrationWorkspace rws;
  const Image<uint8_t> img1 = Texture(320, 240, 11);
  const double c = std::cos(0.25) * 0.9, s = std::sin(0.25) * 0.9;
  const Homography H = {c, -s, 50, s, c, -10, 1e-4, 5e-5, 1};
  const Image<uint8_t> img2 = Warp(img1, Inverse(H));
  RegistrationResult want;
  for (int workers : {1, 2, 4}) {
    auto ex = MakeEx(workers);
    RegistrationResult r;
    ASSERT_TRUE(RegisterImages(img1.cview(), img2.cview(), {}, *ex, r, rws).ok());
    ASSERT_TRUE(r.estimate.found) << r.matches << " matches";
    EXPECT_GT(r.matches, 50);
    EXPECT_LT(*MeanCornerErrorPx(r.estimate.H, H, 320, 240), 1.0);
    if (workers == 1) {
      want = r;
      continue;
    }
    EXPECT_EQ(r.features1, want.features1);
    EXPECT_EQ(r.matches, want.matches);
    EXPECT_EQ(r.estimate.H, want.estimate.H) << workers;
    EXPECT_EQ(r.estimate.inlier_mask, want.estimate.inlier_mask) << workers;
  }
}

TEST(Registration, MatchingAFeatureSetWithItselfIsTheIdentity) {
  FeatureWorkspace fws;
  MatchWorkspace mws;
  const Image<uint8_t> img = Texture(160, 120, 3);
  auto ex = MakeEx(2);
  Features f;
  ASSERT_TRUE(DetectFeatures(img.cview(), {.max_features = 300}, *ex, f, fws).ok());
  ASSERT_GT(f.keypoints.size(), 20u);
  EXPECT_LE(f.keypoints.size(), 300u);
  std::vector<FeatureMatch> m;
  ASSERT_TRUE(MatchFeatures(f, f, {.ratio = 1.0, .mutual = false}, *ex, m, mws).ok());
  ASSERT_EQ(m.size(), f.keypoints.size());
  int same = 0;
  for (const FeatureMatch& fm : m) {
    EXPECT_EQ(fm.distance, 0);
    same += fm.index1 == fm.index2;  // duplicates (equal descriptors) go to the lowest index
  }
  EXPECT_GT(same, static_cast<int>(m.size()) * 9 / 10);
}

TEST(Registration, MutualMatchesAreTheMutualSubsetOfTheRatioMatches) {
  FeatureWorkspace fws;
  MatchWorkspace mws;
  const Image<uint8_t> a = Texture(160, 120, 4), b = Texture(160, 120, 5);
  auto ex = MakeEx(2);
  Features fa, fb;
  ASSERT_TRUE(DetectFeatures(a.cview(), {.max_features = 200}, *ex, fa, fws).ok());
  ASSERT_TRUE(DetectFeatures(b.cview(), {.max_features = 200}, *ex, fb, fws).ok());
  std::vector<FeatureMatch> plain, mutual, back;
  ASSERT_TRUE(MatchFeatures(fa, fb, {.ratio = 1.0}, *ex, plain, mws).ok());
  ASSERT_TRUE(MatchFeatures(fa, fb, {.ratio = 1.0, .mutual = true}, *ex, mutual, mws).ok());
  ASSERT_TRUE(MatchFeatures(fb, fa, {.ratio = 1.0}, *ex, back, mws).ok());
  ASSERT_EQ(plain.size(), fa.keypoints.size());
  size_t want = 0;
  for (const FeatureMatch& m : plain) want += back[m.index2].index2 == m.index1;
  EXPECT_EQ(mutual.size(), want);
  EXPECT_LT(mutual.size(), plain.size());
}

TEST(Registration, ReusedWorkspacesGiveTheResultsOfFreshOnes) {
  // Two image sizes, the larger first (the buffers are then sub-viewed) and again after the
  // smaller (no state from the smaller pair may leak).
  auto ex = MakeEx(2);
  RegistrationWorkspace reused;
  FeatureWorkspace reused_features;
  for (int size : {320, 160, 320}) {
    const Image<uint8_t> img1 = Texture(size, size * 3 / 4, 11 + size);
    const double c = std::cos(0.2), s = std::sin(0.2);
    const Homography H = {c, -s, 20, s, c, -5, 0, 0, 1};
    const Image<uint8_t> img2 = Warp(img1, Inverse(H));
    RegistrationResult got, want;
    RegistrationWorkspace fresh;
    ASSERT_TRUE(RegisterImages(img1.cview(), img2.cview(), {}, *ex, got, reused).ok());
    ASSERT_TRUE(RegisterImages(img1.cview(), img2.cview(), {}, *ex, want, fresh).ok());
    EXPECT_EQ(got.features1, want.features1) << size;
    EXPECT_EQ(got.features2, want.features2) << size;
    EXPECT_EQ(got.matches, want.matches) << size;
    EXPECT_EQ(got.estimate.found, want.estimate.found) << size;
    EXPECT_EQ(got.estimate.H, want.estimate.H) << size;
    EXPECT_EQ(got.estimate.inlier_mask, want.estimate.inlier_mask) << size;
    EXPECT_EQ(got.rejected_reason, want.rejected_reason) << size;
    EXPECT_GT(got.matches, 10) << size;

    Features a, b;
    FeatureWorkspace fresh_features;
    FeatureStats stats;
    ASSERT_TRUE(DetectFeatures(img1.cview(), {}, *ex, a, reused_features, &stats).ok());
    ASSERT_TRUE(DetectFeatures(img1.cview(), {}, *ex, b, fresh_features).ok());
    ASSERT_EQ(a.keypoints.size(), b.keypoints.size()) << size;
    for (size_t i = 0; i < a.keypoints.size(); ++i) {
      EXPECT_EQ(a.keypoints[i].x, b.keypoints[i].x);
      EXPECT_EQ(a.keypoints[i].y, b.keypoints[i].y);
      EXPECT_EQ(a.keypoints[i].level, b.keypoints[i].level);
    }
    EXPECT_EQ(a.descriptors, b.descriptors) << size;
    EXPECT_EQ(stats.keypoints, static_cast<int>(a.keypoints.size()));
    EXPECT_GE(stats.corners, stats.keypoints);
    EXPECT_GE(stats.levels, 1);
  }
}

TEST(Registration, HarrisOptionsComeFromFeatureOptions) {
  const Image<uint8_t> img = Texture(200, 150, 8);
  auto ex = MakeEx(2);
  FeatureWorkspace ws;
  // The defaults are the detector's documented values (HCD_5x5, NMS 2, 1e-3, subpixel).
  const FeatureOptions defaults;
  EXPECT_EQ(defaults.harris.window, 5);
  EXPECT_EQ(defaults.harris.k, 0.04);
  EXPECT_EQ(defaults.harris.relative_threshold, 1e-3);
  EXPECT_EQ(defaults.harris.nms_radius, 2);
  EXPECT_EQ(defaults.harris.max_corners, 0);
  EXPECT_TRUE(defaults.harris.subpixel);
  Features def, coarse;
  FeatureStats def_stats, coarse_stats;
  ASSERT_TRUE(DetectFeatures(img.cview(), {}, *ex, def, ws, &def_stats).ok());
  FeatureOptions o;
  o.harris.nms_radius = 8;  // far fewer local maxima
  ASSERT_TRUE(DetectFeatures(img.cview(), o, *ex, coarse, ws, &coarse_stats).ok());
  EXPECT_LT(coarse_stats.corners, def_stats.corners);
  FeatureOptions bad;
  bad.harris.window = 4;
  const Status st = DetectFeatures(img.cview(), bad, *ex, coarse, ws);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("harris"), std::string::npos) << st.message();
  EXPECT_FALSE(CheckFeatureOptions(bad).ok());
  EXPECT_FALSE(CheckRegistrationOptions({.features = bad}).ok());
  EXPECT_TRUE(CheckRegistrationOptions({}).ok());
  EXPECT_FALSE(CheckMatchOptions({.ratio = 0}).ok());
  EXPECT_TRUE(CheckMatchOptions({}).ok());
}

TEST(Registration, MatchStatsCountTheRejections) {
  FeatureWorkspace fws;
  MatchWorkspace mws;
  const Image<uint8_t> a = Texture(160, 120, 4), b = Texture(160, 120, 5);
  auto ex = MakeEx(2);
  Features fa, fb;
  ASSERT_TRUE(DetectFeatures(a.cview(), {.max_features = 200}, *ex, fa, fws).ok());
  ASSERT_TRUE(DetectFeatures(b.cview(), {.max_features = 200}, *ex, fb, fws).ok());
  std::vector<FeatureMatch> m;
  MatchStats st;
  ASSERT_TRUE(MatchFeatures(fa, fb, {.ratio = 0.8, .mutual = true}, *ex, m, mws, &st).ok());
  EXPECT_EQ(st.queries, static_cast<int>(fa.keypoints.size()));
  EXPECT_EQ(st.queries, static_cast<int>(m.size()) + st.ratio_rejected + st.mutual_rejected);
  EXPECT_GT(st.ratio_rejected, 0);
}

TEST(Registration, BadArguments) {
  FeatureWorkspace fws;
  MatchWorkspace mws;
  RegistrationWorkspace rws;
  auto ex = MakeEx(1);
  const Image<uint8_t> img = Texture(64, 64, 1);
  const Image<uint8_t> tiny = Texture(32, 40, 1);
  Features f;
  auto bad = [](const Status& st, const std::string& part) {
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << part;
    EXPECT_NE(st.message().find(part), std::string::npos) << st.message();
  };
  bad(DetectFeatures(tiny.cview(), {}, *ex, f, fws), "at least 33x33");
  bad(DetectFeatures(ImageView<const uint8_t>(), {}, *ex, f, fws), "at least 33x33");
  bad(DetectFeatures(img.cview(), {.max_features = 0}, *ex, f, fws), "max_features");
  bad(DetectFeatures(img.cview(), {.levels = 0}, *ex, f, fws), "levels");
  bad(DetectFeatures(img.cview(), {.levels = 17}, *ex, f, fws), "levels");
  bad(DetectFeatures(img.cview(), {.scale_factor = 1.0}, *ex, f, fws), "scale_factor");
  bad(DetectFeatures(img.cview(), {.scale_factor = 2.5}, *ex, f, fws), "scale_factor");
  std::vector<FeatureMatch> m;
  bad(MatchFeatures(f, f, {.ratio = 0}, *ex, m, mws), "ratio");
  bad(MatchFeatures(f, f, {.ratio = 1.5}, *ex, m, mws), "ratio");
  Features broken;
  broken.keypoints.resize(2);
  bad(MatchFeatures(broken, f, {}, *ex, m, mws), "descriptors");
  RegistrationResult r;
  bad(RegisterImages(img.cview(), tiny.cview(), {}, *ex, r, rws), "image2");
  bad(RegisterImages(img.cview(), img.cview(), {.ransac = {.threshold_px = -1}}, *ex, r, rws),
      "threshold_px");
  bad(RegisterImages(img.cview(), img.cview(), {.matching = {.ratio = 2}}, *ex, r, rws), "ratio");
  // A flat image: no features, no consensus, not an error.
  Image<uint8_t> flat = std::move(*Image<uint8_t>::Create(64, 64));
  ASSERT_TRUE(RegisterImages(flat.cview(), flat.cview(), {}, *ex, r, rws).ok());
  EXPECT_FALSE(r.estimate.found);
  for (double v : r.estimate.H) EXPECT_EQ(v, 0.0);
  EXPECT_EQ(r.rejection, RegistrationRejection::kTooFewMatches);
  EXPECT_NE(r.rejected_reason.find("0 matches"), std::string::npos) << r.rejected_reason;
}

TEST(Registration, UnrelatedTexturesAreNotRegistered) {
  RegistrationWorkspace rws;
  auto ex = MakeEx(2);
  int refused_models = 0;
  for (uint32_t seed = 1; seed <= 8; ++seed) {
    const Image<uint8_t> a = Texture(320, 240, seed), b = Texture(320, 240, 100 + seed);
    RegistrationResult r;
    ASSERT_TRUE(RegisterImages(a.cview(), b.cview(), {}, *ex, r, rws).ok());
    EXPECT_GT(r.matches, 50) << seed;  // plenty of (false) matches to find a chance model in
    EXPECT_FALSE(r.estimate.found)
        << seed << ": " << r.model_inliers << " inliers of " << r.matches;
    for (double v : r.estimate.H) EXPECT_EQ(v, 0.0);
    EXPECT_EQ(r.estimate.inliers, 0);
    EXPECT_TRUE(r.estimate.inlier_mask.empty());
    EXPECT_NE(r.rejection, RegistrationRejection::kNone);
    EXPECT_FALSE(r.rejected_reason.empty());
    if (r.model_inliers > 0) {
      // P-RANSAC alone accepted a model: the verification is what said no.
      ++refused_models;
      EXPECT_GE(r.model_inliers, RansacOptions{}.min_inliers);
      EXPECT_TRUE(r.rejection == RegistrationRejection::kOutline ||
                  r.rejection == RegistrationRejection::kInlierCount)
          << r.rejected_reason;
      EXPECT_LE(r.overlap_matches, r.matches);
      // Without the verification the same model comes back (the behaviour this test guards
      // against): found, with the same inlier count.
      RegistrationResult off;
      const RegistrationOptions no_check{
          .verification = {.alpha = 0, .beta = 0, .check_geometry = false}};
      ASSERT_TRUE(RegisterImages(a.cview(), b.cview(), no_check, *ex, off, rws).ok());
      EXPECT_TRUE(off.estimate.found);
      EXPECT_EQ(off.estimate.inliers, r.model_inliers);
    } else {
      EXPECT_EQ(r.rejection, RegistrationRejection::kNoConsensus) << r.rejected_reason;
    }
  }
  // With these seeds most pairs had a chance model (5 of 8 when this was written).
  EXPECT_GE(refused_models, 3);
}

// An estimate as EstimateHomography would return it, for VerifyRegistration.
HomographyEstimate Found(const Homography& H, const PointCorrespondences& m) {
  HomographyEstimate e;
  e.found = true;
  e.H = H;
  e.inliers = static_cast<int>(m.size());
  e.inlier_mask.assign(m.size(), 1);
  return e;
}

PointCorrespondences MapGrid(const Homography& H, int w, int h) {
  PointCorrespondences m;
  for (int y = 10; y < h; y += 40)
    for (int x = 10; x < w; x += 40) {
      const double s = H[6] * x + H[7] * y + H[8];
      m.Add(x, y, static_cast<float>((H[0] * x + H[1] * y + H[2]) / s),
            static_cast<float>((H[3] * x + H[4] * y + H[5]) / s));
    }
  return m;
}

TEST(Registration, VerificationRules) {
  RegistrationWorkspace rws;
  const int w = 320, h = 240;
  const VerificationOptions geometry_only{.alpha = 0, .beta = 0};
  RegistrationRejection why = RegistrationRejection::kNone;
  std::string reason;
  auto verify = [&](const PointCorrespondences& m, const HomographyEstimate& e,
                    const VerificationOptions& o) {
    EXPECT_TRUE(VerifyRegistration(m, e, w, h, w, h, 3.0, o, why, reason).ok());
    return why;
  };
  // A plausible view change: accepted, no reason.
  const Homography good = {0.9, -0.1, 20, 0.12, 0.95, -5, 2e-4, -1e-4, 1};
  const PointCorrespondences mg = MapGrid(good, w, h);
  EXPECT_EQ(verify(mg, Found(good, mg), {}), RegistrationRejection::kNone) << reason;
  EXPECT_TRUE(reason.empty());
  // (a) The count: inliers > 8 + 0.3 * matches; exactly at the bound is refused.
  HomographyEstimate few = Found(good, mg);
  const double bound = 8 + 0.3 * static_cast<double>(mg.size());
  few.inliers = static_cast<int>(std::floor(bound)) + 1;
  EXPECT_EQ(verify(mg, few, {}), RegistrationRejection::kNone) << reason;
  few.inliers = static_cast<int>(std::floor(bound));  // at or below the bound
  EXPECT_EQ(verify(mg, few, {}), RegistrationRejection::kInlierCount);
  EXPECT_NE(reason.find(std::to_string(few.inliers) + " inliers of " + std::to_string(mg.size()) +
                        " matches"),
            std::string::npos)
      << reason;
  // (b) The outline: the line at infinity crosses image 1 (w < 0 at the far corner).
  const Homography horizon = {1, 0, 0, 0, 1, 0, -1.0 / 200, 0, 1};
  EXPECT_EQ(verify(mg, Found(horizon, mg), geometry_only), RegistrationRejection::kOutline);
  EXPECT_NE(reason.find("line at infinity"), std::string::npos) << reason;
  // ... the same with H scaled by -1 (a homography is defined up to scale).
  Homography negated = horizon;
  for (double& v : negated) v = -v;
  EXPECT_EQ(verify(mg, Found(negated, mg), geometry_only), RegistrationRejection::kOutline);
  // ... a mirror image is no view of the plane's front.
  const Homography mirror = {-1, 0, w - 1.0, 0, 1, 0, 0, 0, 1};
  EXPECT_EQ(verify(mg, Found(mirror, mg), geometry_only), RegistrationRejection::kOutline);
  EXPECT_NE(reason.find("mirrored"), std::string::npos) << reason;
  // ... a negated H with w > 0 everywhere is the same matrix and is accepted.
  Homography minus_good = good;
  for (double& v : minus_good) v = -v;
  EXPECT_EQ(verify(mg, Found(minus_good, mg), geometry_only), RegistrationRejection::kNone)
      << reason;
  // (c) Inliers on a line (in image 1, then in image 2 only).
  PointCorrespondences line;
  for (int i = 0; i < 30; ++i) line.Add(10 + 9 * i, 50 + 3 * i + (i % 2), 5 + i * 3, 7 * i);
  EXPECT_EQ(verify(line, Found(good, line), geometry_only), RegistrationRejection::kInliersOnALine);
  EXPECT_NE(reason.find("image 1"), std::string::npos) << reason;
  PointCorrespondences line2;
  for (int i = 0; i < 30; ++i) line2.Add(10 + 9 * (i % 6), 20 + 30 * (i / 6), 5 + i * 3, 40);
  EXPECT_EQ(verify(line2, Found(good, line2), geometry_only),
            RegistrationRejection::kInliersOnALine);
  EXPECT_NE(reason.find("image 2"), std::string::npos) << reason;
  // Only the inliers count: a line of inliers among spread outliers is still a line.
  PointCorrespondences mixed = line;
  for (size_t i = 0; i < mg.size(); ++i) mixed.Add(mg.x1[i], mg.y1[i], mg.x2[i], mg.y2[i]);
  HomographyEstimate on_line = Found(good, mixed);
  std::fill(on_line.inlier_mask.begin() + line.size(), on_line.inlier_mask.end(), 0);
  on_line.inliers = static_cast<int>(line.size());
  EXPECT_EQ(verify(mixed, on_line, geometry_only), RegistrationRejection::kInliersOnALine);
  // check_geometry = false turns (b) and (c) off.
  EXPECT_EQ(verify(line, Found(horizon, line), {.check_geometry = false}),
            RegistrationRejection::kNone);
  // Bad arguments.
  auto bad = [&](const Status& st, const std::string& part) {
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << part;
    EXPECT_NE(st.message().find(part), std::string::npos) << st.message();
  };
  const HomographyEstimate e = Found(good, mg);
  bad(VerifyRegistration(mg, e, w, h, w, h, 3, {.alpha = -1}, why, reason), "alpha");
  bad(VerifyRegistration(mg, e, w, h, w, h, 3, {.alpha = INFINITY}, why, reason), "alpha");
  bad(VerifyRegistration(mg, e, w, h, w, h, 3, {.beta = 1.5}, why, reason), "beta");
  bad(VerifyRegistration(mg, e, w, h, w, h, 3, {.beta = NAN}, why, reason), "beta");
  bad(VerifyRegistration(mg, e, 1, h, w, h, 3, {}, why, reason), "image 1 must be at least 2x2");
  bad(VerifyRegistration(mg, e, w, h, w, 0, 3, {}, why, reason), "image 2 must be at least 2x2");
  bad(VerifyRegistration(mg, e, w, h, w, h, 0, {}, why, reason), "threshold_px");
  bad(VerifyRegistration(mg, HomographyEstimate{}, w, h, w, h, 3, {}, why, reason), "found");
  RegistrationResult r;
  const Image<uint8_t> img = Texture(64, 64, 1);
  auto ex = MakeEx(1);
  bad(RegisterImages(img.cview(), img.cview(), {.verification = {.beta = 2}}, *ex, r, rws),
      "verification.beta");
}

}  // namespace
}  // namespace parvis
