// GstVideoFrame <-> parvis views (contract in video_frame.h).
#include "video_frame.h"

namespace parvis::gst {

PlaneView PlaneOf(const GstVideoFrame& frame) {
  const int w = GST_VIDEO_FRAME_WIDTH(&frame), h = GST_VIDEO_FRAME_HEIGHT(&frame);
  const size_t stride = GST_VIDEO_FRAME_PLANE_STRIDE(&frame, 0);
  void* data = GST_VIDEO_FRAME_PLANE_DATA(&frame, 0);
  switch (GST_VIDEO_FRAME_FORMAT(&frame)) {
    case GST_VIDEO_FORMAT_GRAY8:
      return PlaneView::Grey(ImageView<const uint8_t>(static_cast<const uint8_t*>(data), w, h,
                                                      stride));
    case GST_VIDEO_FORMAT_RGB:
      return PlaneView::Rgb(ImageView<const Rgb8>(static_cast<const Rgb8*>(data), w, h, stride));
    default:
      return {};
  }
}

PlaneView SubPlane(const PlaneView& plane, int x, int y, int w, int h) {
  if (plane.format == PixelFormat::kGrey8) {
    auto v = plane.grey.SubView(x, y, w, h);
    return v.ok() ? PlaneView::Grey(*v) : PlaneView{};
  }
  if (plane.format == PixelFormat::kRgb8) {
    auto v = plane.rgb.SubView(x, y, w, h);
    return v.ok() ? PlaneView::Rgb(*v) : PlaneView{};
  }
  return {};
}

void PostError(GstElement* element, const Status& status) {
  const std::string& m = status.message();
  switch (status.code()) {
    case StatusCode::kInvalidArgument:
      GST_ELEMENT_ERROR(element, STREAM, FORMAT, ("%s", m.c_str()), (nullptr));
      break;
    case StatusCode::kNotFound:
    case StatusCode::kDataLoss:
    case StatusCode::kIoError:
    case StatusCode::kPermissionDenied:
      GST_ELEMENT_ERROR(element, RESOURCE, READ, ("%s", m.c_str()), (nullptr));
      break;
    default:
      GST_ELEMENT_ERROR(element, STREAM, FAILED, ("%s", m.c_str()), (nullptr));
  }
}

}  // namespace parvis::gst
