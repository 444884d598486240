// A frame as a paced loop sees it: a non-owning view of one image (mono) or a rectified pair
// (stereo), grey or RGB, with its index and capture time, so a camera's or a decoder's buffer is
// used where it lies, without a copy, and a grey camera is never converted to RGB and back.
//
//   parvis::FrameView f = parvis::FrameView::Stereo(left.cview(), right.cview());
//   f.index = 41;
//   f.capture_ns = buffer_pts_ns;       // on the loop's clock, or 0: unknown
//   auto r = loop.Push(f);              // the views must stay valid until Push returns
//
// Thread-safety: a plain value; the pixels belong to the caller.
#pragma once

#include <cstdint>
#include <string_view>

#include "parvis/core/export.h"
#include "parvis/core/image.h"
#include "parvis/core/status.h"

namespace parvis {

enum class PixelFormat { kNone, kGrey8, kRgb8 };

// One image of a frame: grey or RGB (exactly one of the views is set, per `format`).
struct PlaneView {
  PixelFormat format = PixelFormat::kNone;
  ImageView<const uint8_t> grey;
  ImageView<const Rgb8> rgb;

  static PlaneView Grey(ImageView<const uint8_t> v) { return {PixelFormat::kGrey8, v, {}}; }
  static PlaneView Rgb(ImageView<const Rgb8> v) { return {PixelFormat::kRgb8, {}, v}; }
  bool empty() const { return format == PixelFormat::kNone || width() <= 0 || height() <= 0; }
  int width() const { return format == PixelFormat::kGrey8 ? grey.width() : rgb.width(); }
  int height() const { return format == PixelFormat::kGrey8 ? grey.height() : rgb.height(); }
};

struct FrameView {
  int64_t index = 0;       // position in the stream, 0-based
  int64_t capture_ns = 0;  // capture time on the loop's clock (ns); 0 = unknown
  std::string_view name;   // the file or source, for messages and the trace (may be empty)
  PlaneView left;          // or the only image of a mono frame
  PlaneView right;         // empty for mono frames
  // Frames the source dropped since the previous frame it handed out (a live camera whose
  // newest frame wins); the loop adds them to the record's `dropped` and the summary.
  int64_t dropped = 0;

  static FrameView Mono(ImageView<const uint8_t> grey) {
    return {0, 0, {}, PlaneView::Grey(grey), {}, 0};
  }
  static FrameView Mono(ImageView<const Rgb8> rgb) {
    return {0, 0, {}, PlaneView::Rgb(rgb), {}, 0};
  }
  static FrameView Stereo(ImageView<const uint8_t> l, ImageView<const uint8_t> r) {
    return {0, 0, {}, PlaneView::Grey(l), PlaneView::Grey(r), 0};
  }
  static FrameView Stereo(ImageView<const Rgb8> l, ImageView<const Rgb8> r) {
    return {0, 0, {}, PlaneView::Rgb(l), PlaneView::Rgb(r), 0};
  }
  bool stereo() const { return !right.empty(); }
};

// The plane as grey: the view itself when it is grey, else converted (RgbToGrey) into
// `scratch`, which is (re)allocated only when its size differs. InvalidArgument for an empty
// plane.
PARVIS_API Result<ImageView<const uint8_t>> GreyOf(const PlaneView& plane,
                                                  Image<uint8_t>& scratch);
// The plane as RGB: the view itself, or grey replicated (GreyToRgb) into `scratch`.
PARVIS_API Result<ImageView<const Rgb8>> RgbOf(const PlaneView& plane, Image<Rgb8>& scratch);

}  // namespace parvis
