// libFuzzer target: HOG model files (ParseHogModel, include/parvis/detect/hog.h). A parsed model
// has exactly kHogDescriptorSize finite weights and a finite bias. docs/fuzzing.md.
#include <cmath>
#include <string>

#include "fuzz_util.h"
#include "parvis/detect/hog.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string kSource = "fuzz-model.txt";
  const std::string text(parvis::fuzz::AsText(data, size));
  auto model = parvis::ParseHogModel(text, kSource);
  if (!model.ok()) {
    parvis::fuzz::CheckError(model.status(), kSource);
    return 0;
  }
  FUZZ_CHECK(model->weights.size() == static_cast<size_t>(parvis::kHogDescriptorSize),
             "weights: " + std::to_string(model->weights.size()));
  for (size_t i = 0; i < model->weights.size(); ++i) {
    FUZZ_CHECK(std::isfinite(model->weights[i]), "weight " + std::to_string(i) + " not finite");
  }
  FUZZ_CHECK(std::isfinite(model->bias), "bias not finite");
  return 0;
}
