// The parvis GStreamer elements (plugin.cc registers them; docs/gstreamer.md):
//   parvisstereo    disparity of a stereo stream (GstAggregator: sink_left + sink_right, or one
//                   side-by-side / top-bottom stream)
//   parvisharris    Harris corners, drawn in place (red crosses)
//   parvisdetect    HOG people detection, drawn in place (green boxes)
//   parvisregister  frame-to-frame registration, the previous frame's outline drawn in place
// Each posts an element message per frame with its results ("parvis-stereo", "parvis-harris",
// "parvis-detect", "parvis-register") and runs under the run-time manager when target-fps > 0.
#pragma once

#include <gst/base/gstaggregator.h>
#include <gst/video/gstvideofilter.h>

G_BEGIN_DECLS

#define PARVIS_TYPE_STEREO (parvis_stereo_get_type())
G_DECLARE_FINAL_TYPE(ParvisStereo, parvis_stereo, PARVIS, STEREO, GstAggregator)

#define PARVIS_TYPE_HARRIS (parvis_harris_get_type())
G_DECLARE_FINAL_TYPE(ParvisHarris, parvis_harris, PARVIS, HARRIS, GstVideoFilter)

#define PARVIS_TYPE_DETECT (parvis_detect_get_type())
G_DECLARE_FINAL_TYPE(ParvisDetect, parvis_detect, PARVIS, DETECT, GstVideoFilter)

#define PARVIS_TYPE_REGISTER (parvis_register_get_type())
G_DECLARE_FINAL_TYPE(ParvisRegister, parvis_register, PARVIS, REGISTER, GstVideoFilter)

G_END_DECLS
