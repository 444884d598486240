// Detection evaluation: IoU, greedy matching by score, AP on hand-made cases, annotations.
#include "parvis/detect/detection_eval.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <fstream>

#include "test_util.h"

namespace parvis {
namespace {

TEST(BoxIou, Cases) {
  EXPECT_DOUBLE_EQ(BoxIou({0, 0, 10, 10}, {0, 0, 10, 10}), 1.0);
  EXPECT_DOUBLE_EQ(BoxIou({0, 0, 10, 10}, {5, 0, 10, 10}), 50.0 / 150.0);
  EXPECT_DOUBLE_EQ(BoxIou({0, 0, 10, 10}, {20, 0, 10, 10}), 0.0);
  EXPECT_DOUBLE_EQ(BoxIou({0, 0, 0, 0}, {0, 0, 0, 0}), 0.0);
}

TEST(EvaluateDetections, GreedyByScoreAndAp) {
  // Image 0: two people; detections: a hit (0.9), a duplicate of it (0.8: false positive),
  // the second person (0.7). Image 1: one person, one miss-placed detection (0.95: FP).
  std::vector<ImageDetections> im(2);
  im[0].ground_truth = {{0, 0, 10, 20}, {50, 0, 10, 20}};
  im[0].detections = {{{0, 0, 10, 20}, 0.9}, {{1, 0, 10, 20}, 0.8}, {{50, 1, 10, 20}, 0.7}};
  im[1].ground_truth = {{0, 0, 10, 20}};
  im[1].detections = {{{100, 100, 10, 20}, 0.95}};
  auto m = EvaluateDetections(im, 0.5);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->images, 2);
  EXPECT_EQ(m->gt_boxes, 3);
  EXPECT_EQ(m->detections, 4);
  EXPECT_EQ(m->true_positives, 2);
  EXPECT_DOUBLE_EQ(m->precision, 0.5);
  EXPECT_DOUBLE_EQ(m->recall, 2.0 / 3);
  // Ranked: FP(0.95) TP(0.9) FP(0.8) TP(0.7): p = 0, 1/2, 1/3, 1/2; r = 0, 1/3, 1/3, 2/3.
  // Envelope: 1/2 at r = 1/3 and at r = 2/3 -> AP = 1/3 * 1/2 + 1/3 * 1/2.
  EXPECT_NEAR(m->average_precision, 1.0 / 3, 1e-12);
}

TEST(EvaluateDetections, EmptyAndBadArguments) {
  auto m = EvaluateDetections({}, 0.5);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->average_precision, 0.0);
  EXPECT_FALSE(EvaluateDetections({}, 0.0).ok());
  EXPECT_FALSE(EvaluateDetections({}, 1.5).ok());
  std::vector<ImageDetections> im(1);
  im[0].detections = {{{0, 0, -1, 2}, 1.0}};
  EXPECT_FALSE(EvaluateDetections(im, 0.5).ok());
  im[0].detections = {{{0, 0, 1, 2}, NAN}};
  EXPECT_FALSE(EvaluateDetections(im, 0.5).ok());
}

TEST(ReadBoxAnnotations, GroupsByFileAndRejectsMalformedRows) {
  parvis::testing::TempDir dir;
  parvis::testing::WriteText(dir.File("a.csv"),
                             "file,x,y,w,h\na.jpg,1,2,3,4\nb.jpg,0,0,5,5\na.jpg,9,9,1,1\n");
  auto a = ReadBoxAnnotations(dir.File("a.csv"));
  ASSERT_TRUE(a.ok()) << a.status().message();
  ASSERT_EQ(a->size(), 2u);
  EXPECT_EQ((*a)[0].file, "a.jpg");
  ASSERT_EQ((*a)[0].boxes.size(), 2u);
  EXPECT_EQ((*a)[0].boxes[1].x, 9);
  parvis::testing::WriteText(dir.File("b.csv"), "file,x,y,w,h\na.jpg,1,2,3\n");
  EXPECT_EQ(ReadBoxAnnotations(dir.File("b.csv")).status().code(), StatusCode::kDataLoss);
  parvis::testing::WriteText(dir.File("c.csv"), "a.jpg,1,2,x,4\n");
  EXPECT_EQ(ReadBoxAnnotations(dir.File("c.csv")).status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(ReadBoxAnnotations(dir.File("none.csv")).status().code(), StatusCode::kNotFound);
}

// Issue 14: NaN said "must hold 4 numbers"-like generic text, a 5 MB bad value was echoed whole,
// and the reader had no regular-file check or size cap.
TEST(ParseBoxAnnotations, NonFiniteAndHugeValuesAreNamed) {
  struct Case {
    std::string csv;
    std::vector<std::string> needles;
  } cases[] = {
      {"file,x,y,w,h\na.jpg,nan,2,3,4\n", {"a.csv: line 2: x \"nan\" is not a finite number"}},
      {"a.jpg,1,inf,3,4\n", {"line 1: y \"inf\" is not a finite number"}},
      {"a.jpg,1,2,1e400,4\n", {"line 1: w \"1e400\" is not a finite number"}},
      {"a.jpg,1,2,3,-INFINITY\n", {"h \"-INFINITY\" is not a finite number"}},
      {"a.jpg,1,2,3,x\n", {"h \"x\" is not a number"}},
      {"a.jpg,1,2,-3,4\n", {"w \"-3\" is not a valid size (>= 0)"}},
      {"a.jpg,1,2,3\n", {"line 1: expected 5 cells", "got 4"}},
      {"a.jpg,1,2,3,4,5\n", {"got 6"}},
      {",1,2,3,4\n", {"expected 5 cells"}},
      {"a\x1b.jpg,1,2,3,4\n", {"control characters", "\\x1b"}},
      {"a.jpg,1,2,3," + std::string(5 << 20, '9') + "x\n", {"is not a number", "bytes)"}},
  };
  for (const Case& c : cases) {
    auto a = ParseBoxAnnotations(c.csv, "a.csv");
    const std::string shown = c.csv.substr(0, 60);
    ASSERT_FALSE(a.ok()) << shown;
    EXPECT_EQ(a.status().code(), StatusCode::kDataLoss) << shown;
    EXPECT_LT(a.status().message().size(), 300u) << shown;
    for (const std::string& n : c.needles) {
      EXPECT_NE(a.status().message().find(n), std::string::npos)
          << shown << ": '" << n << "' not in " << a.status().message();
    }
  }
  // CRLF, blank lines, spaces around numbers, no final newline.
  auto ok = ParseBoxAnnotations("file,x,y,w,h\r\na.jpg, 1 ,2,3,4\r\n\nb.jpg,0,0,0,0", "a.csv");
  ASSERT_TRUE(ok.ok()) << ok.status().message();
  ASSERT_EQ(ok->size(), 2u);
  EXPECT_EQ((*ok)[0].boxes[0].x, 1);
  EXPECT_EQ((*ok)[1].file, "b.jpg");
}

TEST(ReadBoxAnnotations, NotARegularFileIsInvalidArgument) {
  parvis::testing::TempDir dir;
  EXPECT_EQ(ReadBoxAnnotations(dir.path().string()).status().code(), StatusCode::kInvalidArgument);
  ASSERT_EQ(::mkfifo(dir.File("fifo.csv").c_str(), 0600), 0);
  EXPECT_EQ(ReadBoxAnnotations(dir.File("fifo.csv")).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ReadBoxAnnotations("/dev/zero").status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace parvis
