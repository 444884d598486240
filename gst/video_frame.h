// GStreamer video frames as parvis views: a mapped GstVideoFrame of GRAY8 or RGB becomes a
// PlaneView over the buffer's memory (no copy; the frame must stay mapped while it is used),
// and a parvis Status becomes an element error.
#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>

#include "parvis/core/status.h"
#include "parvis/pipeline/frame.h"

namespace parvis::gst {

// GRAY8 or RGB (the formats the sink templates accept); an empty plane for any other.
PlaneView PlaneOf(const GstVideoFrame& frame);
// The w x h window of `plane` at (x, y) (side-by-side and top-bottom halves); the caller keeps
// it inside the plane.
PlaneView SubPlane(const PlaneView& plane, int x, int y, int w, int h);
// GST_ELEMENT_ERROR with the status message; the code picks the GStreamer error domain.
void PostError(GstElement* element, const Status& status);

}  // namespace parvis::gst
