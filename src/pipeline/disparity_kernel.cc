#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <type_traits>

#include "parvis/io/image_io.h"
#include "parvis/pipeline/colormap.h"
#include "parvis/pipeline/stereo_kernels.h"

namespace parvis {

// Disparity as a grey PNG with `parvis stereo -o`'s default scale (docs/stereo-cli.md):
// S = max(1, floor(255 / (D-1))), 8 bits when S (D-1) <= 255, else 16 bits; non-finite -> 0.
Status WriteScaledDisparityPng(const std::string& path, ImageView<const float> d,
                               int num_disparities) {
  const int top = std::max(num_disparities - 1, 1);
  const double scale = std::max(1, 255 / top);
  const bool wide = scale * top > 255.0;
  auto quantise = [&](auto* out) {
    using T = std::remove_reference_t<decltype((*out)(0, 0))>;
    constexpr double kMax = std::numeric_limits<T>::max();
    for (int y = 0; y < d.height(); ++y) {
      const float* row = d.Row(y);
      T* o = out->Row(y);
      for (int x = 0; x < d.width(); ++x) {
        // Clamped before rounding so the conversion cannot overflow.
        o[x] = static_cast<T>(
            std::lround(std::isfinite(row[x]) ? std::clamp(row[x] * scale, 0.0, kMax) : 0.0));
      }
    }
  };
  if (!wide) {
    auto img = Image<uint8_t>::Create(d.width(), d.height());
    if (!img.ok()) return img.status();
    quantise(&*img);
    return WritePng(path, img->cview());
  }
  auto img = Image<uint16_t>::Create(d.width(), d.height());
  if (!img.ok()) return img.status();
  quantise(&*img);
  return WritePng(path, img->cview());
}

Status DisparityKernel::PrepareDisparity(int width, int height) {
  auto d = Image<float>::Create(width, height);
  if (!d.ok()) return d.status();
  disparity_ = std::move(*d);
  have_frame_ = false;
  return Status::Ok();
}

std::optional<double> DisparityKernel::NearDisparityPx(double percentile) const {
  if (!have_frame_) return std::nullopt;
  auto p = DisparityPercentile(disparity_.cview(), percentile);
  return p.ok() ? *p : std::nullopt;
}

Result<std::vector<std::string>> DisparityKernel::WriteOutputs(const std::string& dir) const {
  if (!have_frame_) {
    return InvalidArgumentError(std::string(name()) + ": no frame processed yet, nothing to write");
  }
  const std::filesystem::path base(dir);
  const std::string grey = (base / "disparity.png").string();
  const std::string color = (base / "disparity-color.png").string();
  PARVIS_RETURN_IF_ERROR(WriteScaledDisparityPng(grey, disparity_.cview(), num_disparities_));
  auto rgb = ColorizeDisparity(disparity_.cview(),
                               static_cast<float>(std::max(num_disparities_ - 1, 1)));
  if (!rgb.ok()) return rgb.status();
  PARVIS_RETURN_IF_ERROR(WritePng(color, rgb->cview()));
  return std::vector<std::string>{grey, color};
}

Status DisparityKernel::Render(Image<Rgb8>& out) const {
  if (!have_frame_) {
    return InvalidArgumentError(std::string(name()) + ": no frame processed yet, nothing to draw");
  }
  auto rgb = ColorizeDisparity(disparity_.cview(),
                               static_cast<float>(std::max(num_disparities_ - 1, 1)));
  if (!rgb.ok()) return rgb.status();
  out = std::move(*rgb);
  return Status::Ok();
}

Result<std::optional<double>> DisparityPercentile(ImageView<const float> disparity,
                                                  double percentile) {
  if (!std::isfinite(percentile) || percentile < 0 || percentile > 100) {
    return InvalidArgumentError("disparity percentile must be in [0, 100], got " +
                                std::to_string(percentile));
  }
  std::vector<float> v;
  v.reserve(static_cast<size_t>(disparity.width()) * std::max(disparity.height(), 0));
  for (int y = 0; y < disparity.height(); ++y) {
    const float* row = disparity.Row(y);
    for (int x = 0; x < disparity.width(); ++x) {
      if (std::isfinite(row[x])) v.push_back(row[x]);
    }
  }
  if (v.empty()) return std::optional<double>();
  // Nearest rank: the smallest value with at least P % of the values at or below it.
  const size_t n = v.size();
  size_t rank = static_cast<size_t>(std::ceil(percentile / 100.0 * static_cast<double>(n)));
  rank = std::clamp<size_t>(rank, 1, n);
  std::nth_element(v.begin(), v.begin() + static_cast<ptrdiff_t>(rank - 1), v.end());
  return std::optional<double>(v[rank - 1]);
}

}  // namespace parvis
