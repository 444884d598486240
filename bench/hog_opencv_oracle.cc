// OpenCV oracle for `parvis eval detect`: cv::HOGDescriptor::detectMultiScale with the default
// people SVM on every image of a folder (default ../shared/data/people), scored by parvis'
// own EvaluateDetections (IoU 0.5, greedy by score, all-points AP), so the two AP figures come
// from the same evaluation code.
//
//   build/bench/bench_hog_oracle [DIR] [--upscale U]
//
// Settings: hitThreshold 0, winStride 8x8, padding 0, scale 1.05, groupThreshold 2 (OpenCV's
// defaults), boxes shrunk to the person as OpenCV's peopledetect sample draws them
// (x + 0.1w, y + 0.07h, 0.8w, 0.8h). Detections are ranked by OpenCV's returned weights when
// it returns them, else by the number of merged hits (printed which). cv::setNumThreads(2).
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <string>
#include <vector>

#include "parvis/detect/detection_eval.h"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  std::string dir = std::string(PARVIS_SHARED_DATA_DIR) + "/people";
  double upscale = 1.0;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--upscale") == 0 && i + 1 < argc) {
      upscale = std::atof(argv[++i]);
    } else {
      dir = argv[i];
    }
  }
  auto ann = parvis::ReadBoxAnnotations(dir + "/annotations.csv");
  if (!ann.ok()) {
    std::fprintf(stderr, "oracle: %s\n", ann.status().message().c_str());
    return 2;
  }
  std::map<std::string, std::vector<parvis::Box>> gt;
  for (const auto& f : *ann) gt[f.file] = f.boxes;
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".jpg" || ext == ".png") files.push_back(e.path().filename().string());
  }
  std::sort(files.begin(), files.end());
  cv::setNumThreads(2);
  cv::HOGDescriptor hog;
  hog.setSVMDetector(cv::HOGDescriptor::getDefaultPeopleDetector());
  std::vector<parvis::ImageDetections> per_image;
  bool weights_returned = true;
  std::vector<double> ms;
  for (const std::string& file : files) {
    cv::Mat img = cv::imread(dir + "/" + file, cv::IMREAD_COLOR);
    if (img.empty()) {
      std::fprintf(stderr, "oracle: cannot read %s\n", file.c_str());
      return 2;
    }
    if (upscale != 1.0) cv::resize(img, img, cv::Size(), upscale, upscale, cv::INTER_LINEAR);
    std::vector<cv::Rect> found;
    std::vector<double> weights;
    const int64 t0 = cv::getTickCount();
    hog.detectMultiScale(img, found, weights, 0, cv::Size(8, 8), cv::Size(0, 0), 1.05, 2);
    ms.push_back((cv::getTickCount() - t0) * 1e3 / cv::getTickFrequency());
    if (weights.size() != found.size()) weights_returned = false;
    parvis::ImageDetections im;
    for (size_t i = 0; i < found.size(); ++i) {
      const cv::Rect& r = found[i];
      const double x = r.x / upscale, y = r.y / upscale, w = r.width / upscale,
                   h = r.height / upscale;
      const double score = i < weights.size() ? weights[i] : 0.0;
      im.detections.push_back({{x + 0.1 * w, y + 0.07 * h, 0.8 * w, 0.8 * h}, score});
    }
    if (auto it = gt.find(file); it != gt.end()) im.ground_truth = it->second;
    per_image.push_back(std::move(im));
  }
  auto m = parvis::EvaluateDetections(per_image, 0.5);
  if (!m.ok()) {
    std::fprintf(stderr, "oracle: %s\n", m.status().message().c_str());
    return 1;
  }
  std::sort(ms.begin(), ms.end());
  std::printf(
      "OpenCV %s detectMultiScale on %s (upscale %g, ranked by %s): %d images, %d people, "
      "%d detections, %d TP: precision %.3f recall %.3f AP %.3f (IoU 0.5), "
      "%.1f ms median per image (2 threads)\n",
      CV_VERSION, dir.c_str(), upscale,
      weights_returned ? "returned weights" : "nothing (weights missing)", m->images, m->gt_boxes,
      m->detections, m->true_positives, m->precision, m->recall, m->average_precision,
      ms.empty() ? 0.0 : ms[ms.size() / 2]);
  return 0;
}
