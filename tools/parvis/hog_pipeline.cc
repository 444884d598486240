// The `hog` pipeline of `parvis run` (registered in pipeline.cc): per frame, HogDetect with the
// embedded people SVM and the defaults of docs/hog.md (scale step 1.05, hit threshold 0,
// grouping threshold 2, person boxes, BFDH schedule), workspace reused from frame to frame;
// writes the last frame's detections as an overlay (people.png) and a CSV
// (people.csv: x,y,w,h,score, score descending).
#include <cmath>
#include <filesystem>
#include <memory>
#include <sstream>
#include <vector>

#include "parvis/core/image_io.h"
#include "parvis/detect/hog.h"
#include "pipeline.h"

namespace parvis::cli {
namespace {

class HogPipeline final : public Pipeline {
 public:
  Status Prepare(int width, int height) override {
    PARVIS_RETURN_IF_ERROR(CheckHogDetectOptions(options_, width, height));
    width_ = width, height_ = height;
    have_frame_ = false;
    return Status::Ok();
  }

  Status Process(const Frame& frame, Executor& executor) override {
    if (frame.left.width() != width_ || frame.left.height() != height_) {
      return InvalidArgumentError(
          "hog: frame " + frame.name + " is " + std::to_string(frame.left.width()) + "x" +
          std::to_string(frame.left.height()) + ", not the size given to Prepare");
    }
    PARVIS_RETURN_IF_ERROR(HogDetect(frame.left.cview(), DefaultPeopleHogModel(), options_,
                                     executor, detections_, workspace_));
    last_ = frame.left.Clone();
    have_frame_ = true;
    return Status::Ok();
  }

  Result<std::vector<std::string>> WriteOutputs(const std::string& dir) const override {
    if (!have_frame_) return InvalidArgumentError("hog: no frame processed yet, nothing to write");
    const std::filesystem::path base(dir);
    const std::string png = (base / "people.png").string();
    const std::string csv = (base / "people.csv").string();
    Image<Rgb8> rgb = last_.Clone();
    std::ostringstream text;
    text << "x,y,w,h,score\n";
    text.precision(10);
    auto put = [&](int x, int y) {
      if (x >= 0 && y >= 0 && x < rgb.width() && y < rgb.height()) rgb(x, y) = {0, 255, 0};
    };
    for (const HogDetection& d : detections_) {
      text << d.x << "," << d.y << "," << d.w << "," << d.h << "," << d.score << "\n";
      const int x0 = static_cast<int>(std::lround(d.x)), y0 = static_cast<int>(std::lround(d.y));
      const int x1 = static_cast<int>(std::lround(d.x + d.w)) - 1;
      const int y1 = static_cast<int>(std::lround(d.y + d.h)) - 1;
      for (int x = x0; x <= x1; ++x) put(x, y0), put(x, y1);
      for (int y = y0; y <= y1; ++y) put(x0, y), put(x1, y);
    }
    PARVIS_RETURN_IF_ERROR(WritePng(png, rgb.cview()));
    PARVIS_RETURN_IF_ERROR(WriteFileAtomic(csv, text.str()));
    return std::vector<std::string>{png, csv};
  }

 private:
  HogDetectOptions options_;
  HogWorkspace workspace_;
  std::vector<HogDetection> detections_;
  Image<Rgb8> last_;
  int width_ = 0, height_ = 0;
  bool have_frame_ = false;
};

}  // namespace

Result<std::unique_ptr<Pipeline>> MakeHogPipeline(const PipelineConfig&) {
  return std::unique_ptr<Pipeline>(std::make_unique<HogPipeline>());
}

}  // namespace parvis::cli
