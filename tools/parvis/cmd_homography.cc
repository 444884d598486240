// parvis homography IMG1 IMG2 | --matches CSV [--threshold PX] [--confidence C] [--seed S]
//                   [--refine] [--threads T] [--repeat R] [--json] [-o warped.png]
// parvis eval homography SEQ_DIR [--threshold PX] [--confidence C] [--seed S] [--threads T]
//                   [--json]
// Contract: docs/homography.md.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <vector>

#include "commands.h"
#include "parvis/core/convert.h"
#include "parvis/io/image_io.h"
#include "parvis/core/simd.h"
#include "parvis/geometry/homography.h"
#include "parvis/geometry/matches_csv.h"
#include "parvis/geometry/registration.h"
#include "parvis/geometry/repeatability.h"

namespace parvis::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct RansacArgs {
  double threshold_px = 3.0;
  double confidence = 0.995;
  uint64_t seed = 0;
  bool refine = false;
  int threads = 0;
};

struct HomographyArgs {
  std::vector<std::string> images;
  std::string matches;
  RansacArgs r;
  int repeat = 1;
  bool json = false;
  std::string warped;
};

struct EvalArgs {
  std::string dir;
  RansacArgs r;
  bool json = false;
};

void AddRansacOptions(CLI::App* cmd, RansacArgs& r) {
  cmd->add_option("--threshold", r.threshold_px,
                  "Inlier threshold on the transfer error, pixels, in (0, 10000]")
      ->default_val(3.0);
  cmd->add_option("--confidence", r.confidence,
                  "RANSAC confidence in (0, 1): stages stop once an all-inlier sample has been "
                  "drawn with this probability")
      ->default_val(0.995);
  cmd->add_option("--seed", r.seed, "Seed of the hypothesis streams (same seed, same result for "
                                    "any --threads)")
      ->default_val(0)
      ->check(UnsignedInteger());
  cmd->add_flag("--refine", r.refine,
                "Levenberg-Marquardt refinement of the transfer error after the least-squares "
                "refit");
  cmd->add_option("--threads", r.threads, "Worker threads (0 = all CPUs)")->default_val(0);
}

// The flags, named as the user typed them.
Result<RansacOptions> MakeOptions(const RansacArgs& a) {
  if (!(a.threshold_px > 0 && a.threshold_px <= 1e4)) {
    return InvalidArgumentError("--threshold must be in (0, 10000] pixels, got " +
                                std::to_string(a.threshold_px));
  }
  if (!(a.confidence > 0 && a.confidence < 1)) {
    return InvalidArgumentError("--confidence must be in (0, 1), got " +
                                std::to_string(a.confidence));
  }
  RansacOptions o;
  o.threshold_px = a.threshold_px;
  o.confidence = a.confidence;
  o.seed = a.seed;
  o.refine = a.refine;
  return o;
}

// Image 1 warped into image 2's frame (size of image 2): out(p) = img1(H^-1 p), bilinear, black
// outside image 1.
Result<Image<Rgb8>> WarpToImage2(const Image<Rgb8>& img1, const Homography& H, int w2, int h2) {
  const double a = H[0], b = H[1], c = H[2], d = H[3], e = H[4], f = H[5], g = H[6], k = H[7],
               i = H[8];
  const double A = e * i - f * k, B = -(d * i - f * g), C = d * k - e * g;
  const double det = a * A + b * B + c * C;
  if (!(std::abs(det) > 0) || !std::isfinite(det)) return InternalError("-o: H is singular");
  const Homography inv = {A / det, -(b * i - c * k) / det, (b * f - c * e) / det,
                          B / det, (a * i - c * g) / det,  -(a * f - c * d) / det,
                          C / det, -(a * k - b * g) / det, (a * e - b * d) / det};
  auto out = Image<Rgb8>::Create(w2, h2);
  if (!out.ok()) return out.status();
  for (int y = 0; y < h2; ++y)
    for (int x = 0; x < w2; ++x) {
      const double w = inv[6] * x + inv[7] * y + inv[8];
      const double u = (inv[0] * x + inv[1] * y + inv[2]) / w;
      const double v = (inv[3] * x + inv[4] * y + inv[5]) / w;
      if (!(w > 0) || !(u >= 0 && v >= 0 && u <= img1.width() - 1 && v <= img1.height() - 1)) {
        (*out)(x, y) = {0, 0, 0};
        continue;
      }
      const int iu = std::min(static_cast<int>(u), std::max(img1.width() - 2, 0));
      const int iv = std::min(static_cast<int>(v), std::max(img1.height() - 2, 0));
      const int iu1 = std::min(iu + 1, img1.width() - 1), iv1 = std::min(iv + 1, img1.height() - 1);
      const double fu = u - iu, fv = v - iv;
      auto mix = [&](auto channel) {
        const double top = (1 - fu) * channel(img1(iu, iv)) + fu * channel(img1(iu1, iv));
        const double bot = (1 - fu) * channel(img1(iu, iv1)) + fu * channel(img1(iu1, iv1));
        return static_cast<uint8_t>(std::lround((1 - fv) * top + fv * bot));
      };
      (*out)(x, y) = {mix([](const Rgb8& p) { return p.r; }), mix([](const Rgb8& p) { return p.g; }),
                      mix([](const Rgb8& p) { return p.b; })};
    }
  return out;
}

// null without a homography: the all-zero H of the library's contract is no matrix to use.
Json HJson(const HomographyEstimate& e) {
  if (!e.found) return nullptr;
  Json h = Json::array();
  for (double v : e.H) h.push_back(v);
  return h;
}

int RunHomography(const HomographyArgs& a) {
  auto opt = MakeOptions(a.r);
  if (!opt.ok()) return Fail(opt.status());
  if (Status st = CheckRepeat(a.repeat); !st.ok()) return Fail(st);
  const bool from_csv = !a.matches.empty();
  if (from_csv && !a.images.empty()) {
    return Fail(InvalidArgumentError("give either IMG1 IMG2 or --matches CSV, not both"));
  }
  if (!from_csv && a.images.size() != 2) {
    return Fail(InvalidArgumentError("expected two images IMG1 IMG2 (or --matches CSV), got " +
                                     std::to_string(a.images.size()) + " image(s)"));
  }
  if (from_csv && !a.warped.empty()) {
    return Fail(InvalidArgumentError("-o needs the images IMG1 IMG2, not --matches"));
  }
  auto ex = MakeExecutor(a.r.threads);
  if (!ex.ok()) return Fail(ex.status());

  PointCorrespondences m;
  Image<uint8_t> g1, g2;
  if (from_csv) {
    auto csv = ReadMatchesCsv(a.matches);
    if (!csv.ok()) return Fail(csv.status());
    m = std::move(*csv);
    if (Status st = CheckHomographyInput(m, *opt); !st.ok()) return Fail(st.WithContext(a.matches));
  } else {
    auto i1 = ReadGreyImage(a.images[0]);
    if (!i1.ok()) return Fail(i1.status());
    auto i2 = ReadGreyImage(a.images[1]);
    if (!i2.ok()) return Fail(i2.status());
    g1 = std::move(*i1), g2 = std::move(*i2);
  }
  const RegistrationOptions ropt{.ransac = *opt};
  HomographyEstimate est;
  HomographyWorkspace hws;
  RegistrationResult reg;
  RegistrationWorkspace rws;
  std::vector<double> gen, ver, fin;
  auto timed_ms = TimedRuns(a.repeat, [&](bool timed) {
    Status st = from_csv ? EstimateHomography(m, *opt, **ex, est, hws)
                         : RegisterImages(g1.cview(), g2.cview(), ropt, **ex, reg, rws);
    const HomographyEstimate& e = from_csv ? est : reg.estimate;
    if (st.ok() && timed) {
      gen.push_back(e.generation_ms), ver.push_back(e.verification_ms);
      fin.push_back(e.refinement_ms);
    }
    return st;
  });
  if (!timed_ms.ok()) return Fail(timed_ms.status());
  const std::vector<double>& ms = *timed_ms;
  // A CSV that cannot determine a homography (fewer than 4 correspondences, all points of one
  // image identical) is a bad input file for this command (exit 2), though the library answers
  // found = false for it.
  if (from_csv && (est.failure == HomographyFailure::kTooFewCorrespondences ||
                   est.failure == HomographyFailure::kIdenticalPoints)) {
    return Fail(InvalidArgumentError("EstimateHomography: " + est.failure_reason)
                    .WithContext(a.matches));
  }
  if (!from_csv) est = reg.estimate;
  if (!a.warped.empty() && est.found) {
    auto rgb1 = ReadRgb8(a.images[0]);
    if (!rgb1.ok()) return Fail(rgb1.status());
    auto warped = WarpToImage2(*rgb1, est.H, g2.width(), g2.height());
    if (!warped.ok()) return Fail(warped.status());
    if (Status st = WritePng(a.warped, warped->cview()); !st.ok()) return Fail(st);
  }
  const int correspondences = from_csv ? static_cast<int>(m.size()) : reg.matches;
  if (a.json) {
    Json j = {{"found", est.found},
              {"H", HJson(est)},
              {"inliers", est.inliers},
              {"correspondences", correspondences},
              {"stages", est.stages},
              {"hypotheses", est.hypotheses},
              {"median_ms", Median(ms)},
              {"generation_ms", Median(gen)},
              {"verification_ms", Median(ver)},
              {"refinement_ms", Median(fin)},
              {"threshold_px", opt->threshold_px},
              {"confidence", opt->confidence},
              {"seed", opt->seed},
              {"threads", (*ex)->NumWorkers()},
              {"simd_target", SimdTargetName()},
              {"kernel_targets",
               KernelTargetsJson(from_csv ? std::vector<Kernel>{Kernel::kHomography}
                                          : std::vector<Kernel>{Kernel::kHarris,
                                                                Kernel::kHomography})},
              {"repeat", a.repeat}};
    if (!from_csv) {
      j["features1"] = reg.features1;
      j["features2"] = reg.features2;
      j["detect_ms"] = reg.detect_ms;
      j["match_ms"] = reg.match_ms;
      j["model_inliers"] = reg.model_inliers;
      j["rejected"] = est.found ? Json(nullptr) : Json(RegistrationRejectionName(reg.rejection));
      j["rejected_reason"] = est.found ? Json(nullptr) : Json(reg.rejected_reason);
    }
    PrintJson(j);
  } else {
    std::printf("%s: %d correspondences, %d threads, SIMD %s\n",
                from_csv ? a.matches.c_str() : (a.images[0] + " -> " + a.images[1]).c_str(),
                correspondences, (*ex)->NumWorkers(), SimdTargetName());
    if (est.found) {
      std::printf("H = [%.9g %.9g %.9g; %.9g %.9g %.9g; %.9g %.9g %.9g]\n", est.H[0], est.H[1],
                  est.H[2], est.H[3], est.H[4], est.H[5], est.H[6], est.H[7], est.H[8]);
    } else if (from_csv) {
      std::printf("no consensus (best hypothesis: %d inliers)\n", est.ransac_inliers);
    } else {
      std::printf("no homography (%s): %s\n", RegistrationRejectionName(reg.rejection),
                  reg.rejected_reason.c_str());
    }
    std::printf("inliers %d, stages %d, hypotheses %lld; %.3f ms median of %d (generation %.3f ms, "
                "verification %.3f ms)\n",
                est.inliers, est.stages, static_cast<long long>(est.hypotheses), Median(ms),
                a.repeat, Median(gen), Median(ver));
  }
  // Valid images without a believable homography are an answer, not an error (exit 0), but
  // the requested file is missing, so say so where a script's log will show it.
  if (!a.warped.empty() && !est.found) {
    std::fprintf(stderr, "parvis: no homography (%s): -o %s not written\n",
                 RegistrationRejectionName(reg.rejection), a.warped.c_str());
  }
  return kExitOk;
}

int RunEvalHomography(const EvalArgs& a) {
  auto opt = MakeOptions(a.r);
  if (!opt.ok()) return Fail(opt.status());
  auto ex = MakeExecutor(a.r.threads);
  if (!ex.ok()) return Fail(ex.status());
  std::error_code ec;
  if (!fs::is_directory(a.dir, ec)) {
    return Fail(NotFoundError(a.dir + ": not a directory (expected img1.png, imgN.png, H1toNp)"));
  }
  const std::string first = FindImage(a.dir, 1);
  if (first.empty()) return Fail(NotFoundError(a.dir + ": no img1.png"));
  auto img1 = ReadGreyImage(first);
  if (!img1.ok()) return Fail(img1.status());
  const RegistrationOptions ropt{.ransac = *opt};
  RegistrationWorkspace rws;
  Json pairs = Json::array();
  double sum = 0;
  int failed = 0;
  for (int n = 2; n < 100; ++n) {
    const std::string hpath = (fs::path(a.dir) / ("H1to" + std::to_string(n) + "p")).string();
    const std::string path = FindImage(a.dir, n);
    if (path.empty() || !fs::is_regular_file(hpath, ec)) continue;
    auto H = ReadHomography(hpath);
    if (!H.ok()) return Fail(H.status());
    auto img = ReadGreyImage(path);
    if (!img.ok()) return Fail(img.status());
    RegistrationResult r;
    const auto t0 = Clock::now();
    if (Status st = RegisterImages(img1->cview(), img->cview(), ropt, **ex, r, rws); !st.ok()) {
      return Fail(st.WithContext(path));
    }
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    Json p = {{"pair", "1-" + std::to_string(n)}, {"found", r.estimate.found}};
    if (r.estimate.found) {
      auto err = MeanCornerErrorPx(r.estimate.H, *H, img1->width(), img1->height());
      if (!err.ok()) return Fail(err.status());
      p["mean_corner_error_px"] = *err;
      sum += *err;
    } else {
      p["mean_corner_error_px"] = nullptr;
      ++failed;
    }
    p["ms"] = ms;
    p["matches"] = r.matches;
    p["inliers"] = r.estimate.inliers;
    p["model_inliers"] = r.model_inliers;
    p["rejected"] = r.estimate.found ? Json(nullptr) : Json(RegistrationRejectionName(r.rejection));
    p["stages"] = r.estimate.stages;
    pairs.push_back(p);
  }
  if (pairs.empty()) {
    return Fail(NotFoundError(a.dir + ": no imgN with an H1toNp beside it (N >= 2)"));
  }
  // A pair without consensus has no error to average: the mean is then null (and `failed`
  // says how many), never a number that hides the failure.
  Json mean = failed ? Json(nullptr) : Json(sum / pairs.size());
  if (a.json) {
    PrintJson({{"sequence", a.dir},
               {"threshold_px", opt->threshold_px},
               {"confidence", opt->confidence},
               {"seed", opt->seed},
               {"threads", (*ex)->NumWorkers()},
               {"simd_target", SimdTargetName()},
               {"kernel_targets", KernelTargetsJson({Kernel::kHarris, Kernel::kHomography})},
               {"pairs", pairs},
               {"failed", failed},
               {"mean_corner_error_px", mean}});
    return kExitOk;
  }
  std::printf("%s: mean corner error (px) of the registration against H1toNp\n", a.dir.c_str());
  for (const auto& p : pairs) {
    if (p["found"].get<bool>()) {
      std::printf("  %-5s %8.3f px  (%d matches, %d inliers, %.0f ms)\n",
                  p["pair"].get<std::string>().c_str(), p["mean_corner_error_px"].get<double>(),
                  p["matches"].get<int>(), p["inliers"].get<int>(), p["ms"].get<double>());
    } else {
      std::printf("  %-5s no homography: %s (%d matches, model inliers %d)\n",
                  p["pair"].get<std::string>().c_str(), p["rejected"].get<std::string>().c_str(),
                  p["matches"].get<int>(), p["model_inliers"].get<int>());
    }
  }
  if (failed) {
    std::printf("  mean  undefined (%d pair(s) without consensus)\n", failed);
  } else {
    std::printf("  mean  %8.3f px\n", mean.get<double>());
  }
  return kExitOk;
}

}  // namespace

void AddHomographyCommand(CLI::App& app, std::vector<Command>& commands) {
  auto args = std::make_shared<HomographyArgs>();
  CLI::App* cmd = app.add_subcommand(
      "homography",
      "P-RANSAC homography image 1 -> image 2, from two images (ORB-like features, matching) "
      "or from a CSV of correspondences (docs/homography.md)");
  cmd->add_option("IMAGES", args->images, "IMG1 IMG2: 8-bit grey or RGB images")->expected(0, 2);
  cmd->add_option("--matches", args->matches,
                  "CSV of correspondences with the header x1,y1,x2,y2 (pixels, 0-based)");
  AddRansacOptions(cmd, args->r);
  AddRepeatOption(cmd, args->repeat, "estimates");
  cmd->add_option("-o", args->warped, "Write image 1 warped into image 2's frame (PNG)");
  cmd->add_flag("--json", args->json, "Print JSON");
  commands.push_back({cmd, [args] { return RunHomography(*args); }});
}

void AddEvalHomographyCommand(CLI::App& eval, std::vector<Command>& commands) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "homography",
      "Registration img1 -> imgN against the ground-truth homographies H1toNp (Oxford layout): "
      "mean distance of the four image corners");
  cmd->add_option("SEQ_DIR", args->dir, "Sequence folder: img1.png, imgN.png, H1toNp")
      ->required();
  AddRansacOptions(cmd, args->r);
  cmd->add_flag("--json", args->json, "Print JSON");
  commands.push_back({cmd, [args] { return RunEvalHomography(*args); }});
}

}  // namespace parvis::cli
