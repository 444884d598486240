// The seed papers' performance figures that `parvis bench` prints beside this machine's,
// transcribed by hand from ../shared/papers (each array cites its table and rows). Nothing here
// is measured; the CSX700 and Xeon Phi numbers are the papers' own.
#pragma once

namespace parvis::cli::paper {

// 001_a959ee7f8a395dd1.txt, Table 1 "Performance of HCD on CSX700 Architecture Using 3x3 and
// 5x5 Gaussian Filter", rows 128x128 .. 1280x720; columns latency (ms), fps, sustained GFLOPS,
// each for HCD_3x3 then HCD_5x5.
struct HarrisRow {
  int width, height;
  double latency_ms[2], fps[2], gflops[2];  // [0] HCD_3x3, [1] HCD_5x5
};
inline constexpr HarrisRow kTable1[] = {
    {128, 128, {0.165, 0.224}, {6060, 4464}, {3.97, 4.68}},
    {352, 288, {0.8, 1.22}, {1250, 819}, {5.06, 5.31}},
    {512, 512, {1.74, 2.63}, {574, 380}, {6.02, 6.37}},
    {640, 480, {2.15, 3.28}, {465, 304}, {5.71, 5.99}},
    {1280, 720, {7.04, 10.89}, {142, 91}, {5.23, 5.41}},
};

// Table 3 "Performance of implemented Stereo Vision algorithms on CSX700 Architecture": rows
// 640x480 and 1280x720 x SSD, SSD_MW5, SSD_LR; columns latency (ms), fps, GFLOPS for
// beta (disparities) = 16 and 32.
struct SsdRow {
  int width, height;
  const char* algorithm;                    // parvis --method name: ssd, ssd-mw5, ssd-lr
  double latency_ms[2], fps[2], gflops[2];  // [0] beta = 16, [1] beta = 32
};
inline constexpr SsdRow kTable3[] = {
    {640, 480, "ssd", {5.57, 10.56}, {179, 94}, {6.17, 6.51}},
    {640, 480, "ssd-mw5", {12.5, 24.51}, {80, 40}, {4.71, 4.81}},
    {640, 480, "ssd-lr", {11.05, 21.07}, {90, 47}, {3.58, 3.74}},
    {1280, 720, "ssd", {14.72, 28.04}, {67, 35}, {7.01, 7.36}},
    {1280, 720, "ssd-mw5", {33.2, 65.18}, {30, 15}, {5.32, 5.42}},
    {1280, 720, "ssd-lr", {29.51, 56.58}, {33, 17}, {4.02, 4.18}},
};

// Table 4 "Comparison of Stereo Vision implementation on CSX and Conventional Architecture",
// rows SSD, SSD_MW5, SSD_LR: MPDs (columns x rows x max disparity x fps) "reported in [3]" (SSE
// on a conventional CPU, the text says) and "reported in [25]", which equals Table 3's CSX700
// 1280x720, beta = 32 row (1280 * 720 * 32 * 35 fps = 1032).
struct MpdsRow {
  const char* algorithm;
  double sse_mpds, csx_mpds;
};
inline constexpr MpdsRow kTable4[] = {
    {"ssd", 143, 1032},
    {"ssd-mw5", 75, 442},
    {"ssd-lr", 114, 501},
};

// Table 5 "Performance in One Stage: for Homography Estimation Number of Data=1024, Number of
// Model=192": rows Model Generation, Model Verification, Memory Overhead, Total; latency (ms),
// sustained GFLOPS (none for Memory Overhead: -1).
struct RansacRow {
  const char* step;
  double latency_ms, gflops;
};
inline constexpr RansacRow kTable5[] = {
    {"model generation", 2.053, 4.22},
    {"model verification", 0.2286, 20.21},
    {"memory overhead", 0.00052, -1},
    {"total", 2.282, 5.82},
};

// Table 6 "Performance of HOG-base Human detection on One core and Two Core of CSX": rows
// 1 core, 2 core; latency (ms), fps, sustained GFLOPS.
struct HogRow {
  int cores;
  double latency_ms, fps, gflops;
};
inline constexpr HogRow kTable6[] = {
    {1, 292.03, 3.4, 1.51},
    {2, 146.23, 6.8, 3},
};

// 000_721d96b6e0c644d7.txt: Figure 3 (fps over cores and frequency of the CVF disparity
// estimator, maxDis = 64, on the 61-core Xeon Phi) gives no numbers in the text; Table II
// "Normalized power and performance trade-offs" gives four of its operating points. The cores
// of p1 and p3 are blank in the transcription (0 here); p1's power reads "30 10" there (30.10).
struct OperatingPoint {
  const char* name;
  int cores;
  double mhz, fps, watts;
};
inline constexpr OperatingPoint kTableII[] = {
    {"p1", 0, 1238, 0.287, 30.10},
    {"p2", 16, 857, 0.327, 23.35},
    {"p3", 0, 1238, 0.149, 24.93},
    {"p4", 32, 667, 0.456, 23.01},
};
inline constexpr int kCvfDisparities = 64;  // Algorithm 1: maxDis = 64

}  // namespace parvis::cli::paper
