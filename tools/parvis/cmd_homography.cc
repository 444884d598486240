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
  int min_inliers = 4;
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
  int seeds = 1;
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
  cmd->add_flag("--refine,!--no-refine", r.refine,
                "Final Levenberg-Marquardt refinement of the transfer error on the inliers "
                "(default off)");
  cmd->add_option("--min-inliers", r.min_inliers,
                  "Fewest inliers of an accepted model, >= 4 (default 4: any non-degenerate "
                  "sample's model)")
      ->default_val(4);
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
  o.min_inliers = a.min_inliers;
  if (Status st = CheckRansacOptions(o); !st.ok()) {
    return InvalidArgumentError("--min-inliers must be >= 4, got " + std::to_string(a.min_inliers));
  }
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
  // A CSV that cannot determine a homography (fewer than 4 correspondences, identical or
  // collinear points) is valid input without an answer: found = false with the library's
  // reason, exit 0.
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
    Json j = {
        {"found", est.found},
        {"H", HJson(est)},
        {"inliers", est.inliers},
        {"correspondences", correspondences},
        {"failure", est.found ? Json(nullptr) : Json(HomographyFailureName(est.failure))},
        {"failure_reason", est.found ? Json(nullptr) : Json(est.failure_reason)},
        {"stages", est.stages},
        {"hypotheses", est.hypotheses},
        {"stage_cap_hit", est.stage_cap_hit},
        {"local_optimisations", est.local_optimisations},
        {"preempted", est.preempted},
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
                                    : std::vector<Kernel>{Kernel::kHarris, Kernel::kHomography})},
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
      std::printf("no homography (%s): %s\n", HomographyFailureName(est.failure),
                  est.failure_reason.c_str());
    } else {
      std::printf("no homography (%s): %s\n", RegistrationRejectionName(reg.rejection),
                  reg.rejected_reason.c_str());
    }
    std::printf(
        "inliers %d, stages %d, hypotheses %lld%s; %.3f ms median of %d (generation %.3f "
        "ms, verification %.3f ms)\n",
        est.inliers, est.stages, static_cast<long long>(est.hypotheses),
        est.stage_cap_hit ? " (stage cap hit)" : "", Median(ms), a.repeat, Median(gen),
        Median(ver));
  }
  // Valid images without a believable homography are an answer, not an error (exit 0), but
  // the requested file is missing, so say so where a script's log will show it.
  if (!a.warped.empty() && !est.found) {
    std::fprintf(stderr, "parvis: no homography (%s): -o %s not written\n",
                 RegistrationRejectionName(reg.rejection), a.warped.c_str());
  }
  return kExitOk;
}

// The pair folders of a CMP "homogr" layout: DIR itself when it holds matches.txt, else its
// sub-folders that do (sorted by name). Empty: not that layout.
std::vector<std::string> HomogrPairs(const std::string& dir) {
  std::error_code ec;
  if (fs::is_regular_file(fs::path(dir) / "matches.txt", ec)) return {dir};
  std::vector<std::string> pairs;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_directory(ec) && fs::is_regular_file(e.path() / "matches.txt", ec)) {
      pairs.push_back(e.path().string());
    }
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(pos);
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - static_cast<double>(lo));
}

Json NumOrNull(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

// CMP homogr layout: the tentative matches (flag 0) in, the mean transfer error over the
// validation points (flag 1) out, per pair over seeds seed .. seed + seeds - 1.
int RunEvalHomogr(const EvalArgs& a, const RansacOptions& opt, Executor& ex,
                  const std::vector<std::string>& dirs) {
  Json pairs = Json::array();
  std::vector<double> medians;
  int64_t lost_total = 0, capped_total = 0;
  HomographyWorkspace ws;
  for (const std::string& dir : dirs) {
    const std::string path = (fs::path(dir) / "matches.txt").string();
    auto data = ReadHomogrMatches(path);
    if (!data.ok()) return Fail(data.status());
    if (data->validation.size() == 0) {
      return Fail(DataLossError(path + ": no validation points (flag 1)"));
    }
    std::vector<double> errors, ms;
    int lost = 0, capped = 0;
    for (int k = 0; k < a.seeds; ++k) {
      RansacOptions o = opt;
      o.seed = opt.seed + static_cast<uint64_t>(k);
      HomographyEstimate est;
      const auto t0 = Clock::now();
      if (Status st = EstimateHomography(data->tentative, o, ex, est, ws); !st.ok()) {
        return Fail(st.WithContext(path));
      }
      ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      capped += est.stage_cap_hit;
      if (!est.found) {
        ++lost;
        continue;
      }
      auto err = MeanTransferErrorPx(est.H, data->validation);
      if (!err.ok()) return Fail(err.status());
      errors.push_back(*err);
    }
    const double median = Percentile(errors, 0.5);
    if (std::isfinite(median)) medians.push_back(median);
    lost_total += lost, capped_total += capped;
    pairs.push_back({{"pair", fs::path(dir).filename().string()},
                     {"tentative", data->tentative.size()},
                     {"validation", data->validation.size()},
                     {"lost", lost},
                     {"stage_cap_hit", capped},
                     {"median_error_px", NumOrNull(median)},
                     {"min_error_px", NumOrNull(Percentile(errors, 0))},
                     {"p90_error_px", NumOrNull(Percentile(errors, 0.9))},
                     {"max_error_px", NumOrNull(Percentile(errors, 1))},
                     {"median_ms", NumOrNull(Percentile(ms, 0.5))}});
  }
  const double overall = Percentile(medians, 0.5);
  if (a.json) {
    PrintJson({{"dataset", a.dir},
               {"layout", "homogr"},
               {"threshold_px", opt.threshold_px},
               {"confidence", opt.confidence},
               {"first_seed", opt.seed},
               {"seeds", a.seeds},
               {"refine", opt.refine},
               {"threads", ex.NumWorkers()},
               {"simd_target", SimdTargetName()},
               {"pairs", pairs},
               {"lost", lost_total},
               {"stage_cap_hit", capped_total},
               {"median_of_pair_medians_px", NumOrNull(overall)}});
    return kExitOk;
  }
  std::printf(
      "%s: validation-point error (px) over seeds %llu..%llu, threshold %g px, "
      "confidence %g\n",
      a.dir.c_str(), static_cast<unsigned long long>(opt.seed),
      static_cast<unsigned long long>(opt.seed + a.seeds - 1), opt.threshold_px, opt.confidence);
  std::printf("  %-14s %5s %5s %8s %8s %8s %8s %8s\n", "pair", "n", "lost", "median", "min", "p90",
              "max", "ms");
  auto num = [](const Json& j) { return j.is_null() ? std::nan("") : j.get<double>(); };
  for (const auto& p : pairs) {
    std::printf("  %-14s %5d %5d %8.3f %8.3f %8.3f %8.3f %8.3f\n",
                p["pair"].get<std::string>().c_str(), p["tentative"].get<int>(),
                p["lost"].get<int>(), num(p["median_error_px"]), num(p["min_error_px"]),
                num(p["p90_error_px"]), num(p["max_error_px"]), num(p["median_ms"]));
  }
  std::printf(
      "  lost models %lld of %lld runs; stage cap hit %lld; median of pair medians "
      "%.3f px\n",
      static_cast<long long>(lost_total),
      static_cast<long long>(a.seeds) * static_cast<long long>(dirs.size()),
      static_cast<long long>(capped_total), overall);
  return kExitOk;
}

int RunEvalHomography(const EvalArgs& a) {
  auto opt = MakeOptions(a.r);
  if (!opt.ok()) return Fail(opt.status());
  if (a.seeds < 1 || a.seeds > 100000) {
    return Fail(
        InvalidArgumentError("--seeds must be in [1, 100000], got " + std::to_string(a.seeds)));
  }
  auto ex = MakeExecutor(a.r.threads);
  if (!ex.ok()) return Fail(ex.status());
  std::error_code ec;
  if (fs::is_directory(a.dir, ec)) {
    const std::vector<std::string> homogr = HomogrPairs(a.dir);
    if (!homogr.empty()) return RunEvalHomogr(a, *opt, **ex, homogr);
  }
  if (a.seeds != 1) {
    return Fail(InvalidArgumentError("--seeds: only for the homogr layout (matches.txt)"));
  }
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
      "Oxford layout (img1.png, imgN.png, H1toNp): registration img1 -> imgN, mean distance of "
      "the four image corners. CMP homogr layout (DIR or its sub-folders hold matches.txt): "
      "EstimateHomography on the tentative matches, mean error on the validation points, per "
      "pair and median, over --seeds seeds");
  cmd->add_option("SEQ_DIR", args->dir,
                  "Sequence folder (img1.png, imgN.png, H1toNp) or homogr folder (matches.txt)")
      ->required();
  AddRansacOptions(cmd, args->r);
  cmd->add_option("--seeds", args->seeds,
                  "homogr layout: run seeds --seed .. --seed + N - 1 and report the lost-model "
                  "count and the error spread (default 1)")
      ->default_val(1);
  cmd->add_flag("--json", args->json, "Print JSON");
  commands.push_back({cmd, [args] { return RunEvalHomography(*args); }});
}

}  // namespace parvis::cli
