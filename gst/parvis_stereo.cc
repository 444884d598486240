// parvisstereo: disparity of a stereo stream (docs/gstreamer.md). Two sink pads, sink_left
// (always) and sink_right (request), paired by the aggregator on their timestamps, or one
// side-by-side / top-bottom stream on sink_left alone; the output is the left view's disparity
// as GRAY16_LE with 4 fraction bits (16 d; 0 = invalid) or its jet colour map (RGB), with the
// left buffer's timestamps. With target-fps > 0 the run-time manager runs the kernel
// (pipeline::PacedLoop): it paces the stream to the target and picks the threads.
#include <gst/base/gstaggregator.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "elements.h"
#include "parvis/pipeline/colormap.h"
#include "parvis/io/calibration_file.h"
#include "parvis/pipeline/overlay.h"
#include "parvis/pipeline/rectifying_kernel.h"
#include "parvis/pipeline/stereo_kernels.h"
#include "runner.h"
#include "video_frame.h"

namespace {

using parvis::gst::FrameRunner;

enum StereoMethod { kMethodCvf, kMethodSsd, kMethodSsdMw5, kMethodSsdLr };
enum StereoOutput { kOutputDisparity16, kOutputColor };
enum StereoLayout { kLayoutSeparate, kLayoutSideBySide, kLayoutTopBottom };

GType MethodType() {
  static GType t = 0;
  if (g_once_init_enter(&t)) {
    static const GEnumValue values[] = {
        {kMethodCvf, "cost-volume filtering (guided filter), left-right check, weighted median",
         "cvf"},
        {kMethodSsd, "SSD block matching, winner-takes-all", "ssd"},
        {kMethodSsdMw5, "SSD with 5 windows", "ssd-mw5"},
        {kMethodSsdLr, "SSD with left-right check and background fill", "ssd-lr"},
        {0, nullptr, nullptr}};
    g_once_init_leave(&t, g_enum_register_static("ParvisStereoMethod", values));
  }
  return t;
}

GType OutputType() {
  static GType t = 0;
  if (g_once_init_enter(&t)) {
    static const GEnumValue values[] = {
        {kOutputDisparity16, "GRAY16_LE disparity x 16 (0 = invalid)", "disparity16"},
        {kOutputColor, "RGB jet colour map of 0 .. max-disp - 1 (invalid = black)", "color"},
        {0, nullptr, nullptr}};
    g_once_init_leave(&t, g_enum_register_static("ParvisStereoOutput", values));
  }
  return t;
}

GType LayoutType() {
  static GType t = 0;
  if (g_once_init_enter(&t)) {
    static const GEnumValue values[] = {
        {kLayoutSeparate, "left on sink_left, right on sink_right", "separate"},
        {kLayoutSideBySide, "one frame on sink_left: left half, right half", "side-by-side"},
        {kLayoutTopBottom, "one frame on sink_left: top half left, bottom half right",
         "top-bottom"},
        {0, nullptr, nullptr}};
    g_once_init_leave(&t, g_enum_register_static("ParvisStereoLayout", values));
  }
  return t;
}

}  // namespace

struct _ParvisStereo {
  GstAggregator parent;
  // Properties (read by the streaming thread under the object lock).
  gint method;
  gint max_disp;
  gint window;
  gdouble target_fps;
  gint threads;
  gint output;
  gint layout;
  gchar* calib;  // calibration file(s), comma-separated; null or empty: the input is rectified
  // Streaming state.
  GstAggregatorPad* left_pad;
  GstVideoInfo out_info;
  gboolean out_caps_set;
  std::unique_ptr<FrameRunner>* runner;  // C++ state behind a pointer: GObject zero-fills
  const parvis::DisparityKernel* disparity_kernel;  // the runner's, or the one it wraps
  gint runner_method, runner_max_disp, runner_window;
  std::string* runner_calib;
  gint64 frame_index;
};

G_DEFINE_TYPE(ParvisStereo, parvis_stereo, GST_TYPE_AGGREGATOR)

namespace {

enum {
  kPropMethod = 1,
  kPropMaxDisp,
  kPropWindow,
  kPropTargetFps,
  kPropThreads,
  kPropOutput,
  kPropLayout,
  kPropCalib,
};

GstStaticPadTemplate kSinkLeft = GST_STATIC_PAD_TEMPLATE(
    "sink_left", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE("{ RGB, GRAY8 }")));
GstStaticPadTemplate kSinkRight = GST_STATIC_PAD_TEMPLATE(
    "sink_right", GST_PAD_SINK, GST_PAD_REQUEST,
    GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE("{ RGB, GRAY8 }")));
GstStaticPadTemplate kSrc = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE("{ GRAY16_LE, RGB }")));

std::unique_ptr<parvis::Kernel> MakeKernel(int method, int max_disp, int window) {
  switch (method) {
    case kMethodCvf:
      return std::make_unique<parvis::CvfKernel>(parvis::CvfOptions{.num_disparities = max_disp});
    case kMethodSsdMw5:
      return std::make_unique<parvis::SsdKernel>(
          parvis::SsdOptions{.num_disparities = max_disp, .window = window, .multi_window = true});
    case kMethodSsdLr:
      return std::make_unique<parvis::SsdKernel>(
          parvis::SsdOptions{.num_disparities = max_disp, .window = window, .lr_check = true});
    default:
      return std::make_unique<parvis::SsdKernel>(
          parvis::SsdOptions{.num_disparities = max_disp, .window = window});
  }
}

// The video info of a sink pad's current caps; false before caps arrived.
bool PadInfo(GstAggregatorPad* pad, GstVideoInfo* info) {
  GstCaps* caps = gst_pad_get_current_caps(GST_PAD(pad));
  if (!caps) return false;
  const bool ok = gst_video_info_from_caps(info, caps);
  gst_caps_unref(caps);
  return ok;
}

GstAggregatorPad* RightPad(ParvisStereo* self) {
  GstAggregatorPad* right = nullptr;
  GST_OBJECT_LOCK(self);
  for (GList* l = GST_ELEMENT(self)->sinkpads; l; l = l->next) {
    if (l->data != self->left_pad) right = GST_AGGREGATOR_PAD(gst_object_ref(l->data));
  }
  GST_OBJECT_UNLOCK(self);
  return right;
}

GstFlowReturn Fail(ParvisStereo* self, const parvis::Status& st) {
  parvis::gst::PostError(GST_ELEMENT(self), st);
  return GST_FLOW_ERROR;
}

// Sets the src caps for a w x h disparity at the left stream's frame rate.
bool NegotiateOutput(ParvisStereo* self, const GstVideoInfo& left, int w, int h, int output) {
  GstVideoInfo out;
  gst_video_info_set_format(
      &out, output == kOutputColor ? GST_VIDEO_FORMAT_RGB : GST_VIDEO_FORMAT_GRAY16_LE, w, h);
  out.fps_n = left.fps_n, out.fps_d = left.fps_d;
  out.par_n = left.par_n, out.par_d = left.par_d;
  if (self->out_caps_set && gst_video_info_is_equal(&out, &self->out_info)) return true;
  GstCaps* caps = gst_video_info_to_caps(&out);
  gst_aggregator_set_src_caps(GST_AGGREGATOR(self), caps);
  gst_caps_unref(caps);
  self->out_info = out;
  self->out_caps_set = TRUE;
  return true;
}

GstFlowReturn Aggregate(GstAggregator* agg, gboolean timeout) {
  ParvisStereo* self = PARVIS_STEREO(agg);
  (void)timeout;
  GST_OBJECT_LOCK(self);
  const int method = self->method, max_disp = self->max_disp, window = self->window;
  const int output = self->output, layout = self->layout, threads = self->threads;
  const double target_fps = self->target_fps;
  const std::string calib = self->calib ? self->calib : "";
  GST_OBJECT_UNLOCK(self);

  GstAggregatorPad* right_pad = layout == kLayoutSeparate ? RightPad(self) : nullptr;
  if (layout == kLayoutSeparate && !right_pad) {
    return Fail(self, parvis::InvalidArgumentError(
                          "parvisstereo: stereo-layout=separate needs sink_right linked (or set "
                          "stereo-layout=side-by-side|top-bottom for one stream)"));
  }
  GstBuffer* lbuf = gst_aggregator_pad_pop_buffer(self->left_pad);
  GstBuffer* rbuf = right_pad ? gst_aggregator_pad_pop_buffer(right_pad) : nullptr;
  auto cleanup = [&] {
    if (lbuf) gst_buffer_unref(lbuf);
    if (rbuf) gst_buffer_unref(rbuf);
    if (right_pad) gst_object_unref(right_pad);
  };
  const bool left_eos = gst_aggregator_pad_is_eos(self->left_pad);
  const bool right_eos = right_pad && gst_aggregator_pad_is_eos(right_pad);
  if (!lbuf || (right_pad && !rbuf)) {
    // One side ended: the pair stream ends (a lone frame has no partner).
    const bool eos = left_eos || right_eos;
    cleanup();
    return eos ? GST_FLOW_EOS : GST_AGGREGATOR_FLOW_NEED_DATA;
  }
  GstVideoInfo linfo, rinfo;
  if (!PadInfo(self->left_pad, &linfo) || (right_pad && !PadInfo(right_pad, &rinfo))) {
    cleanup();
    return Fail(self, parvis::InvalidArgumentError("parvisstereo: a buffer came before caps"));
  }
  if (right_pad && (GST_VIDEO_INFO_WIDTH(&linfo) != GST_VIDEO_INFO_WIDTH(&rinfo) ||
                    GST_VIDEO_INFO_HEIGHT(&linfo) != GST_VIDEO_INFO_HEIGHT(&rinfo) ||
                    GST_VIDEO_INFO_FORMAT(&linfo) != GST_VIDEO_INFO_FORMAT(&rinfo))) {
    cleanup();
    return Fail(self, parvis::InvalidArgumentError(
                          "parvisstereo: sink_left and sink_right must have the same size and "
                          "format, got " +
                          std::to_string(GST_VIDEO_INFO_WIDTH(&linfo)) + "x" +
                          std::to_string(GST_VIDEO_INFO_HEIGHT(&linfo)) + " " +
                          gst_video_format_to_string(GST_VIDEO_INFO_FORMAT(&linfo)) + " and " +
                          std::to_string(GST_VIDEO_INFO_WIDTH(&rinfo)) + "x" +
                          std::to_string(GST_VIDEO_INFO_HEIGHT(&rinfo)) + " " +
                          gst_video_format_to_string(GST_VIDEO_INFO_FORMAT(&rinfo))));
  }
  GstVideoFrame lf, rf;
  if (!gst_video_frame_map(&lf, &linfo, lbuf, GST_MAP_READ)) {
    cleanup();
    return Fail(self, parvis::InternalError("parvisstereo: cannot map the left buffer"));
  }
  if (rbuf && !gst_video_frame_map(&rf, &rinfo, rbuf, GST_MAP_READ)) {
    gst_video_frame_unmap(&lf);
    cleanup();
    return Fail(self, parvis::InternalError("parvisstereo: cannot map the right buffer"));
  }
  auto unmap = [&] {
    gst_video_frame_unmap(&lf);
    if (rbuf) gst_video_frame_unmap(&rf);
  };
  parvis::PlaneView l = parvis::gst::PlaneOf(lf), r;
  const int w = l.width(), h = l.height();
  if (layout == kLayoutSideBySide || layout == kLayoutTopBottom) {
    const bool sbs = layout == kLayoutSideBySide;
    if ((sbs ? w : h) % 2 != 0) {
      unmap();
      cleanup();
      return Fail(self, parvis::InvalidArgumentError(
                            std::string("parvisstereo: a ") + (sbs ? "side-by-side" : "top-bottom") +
                            " frame needs an even " + (sbs ? "width" : "height") + ", got " +
                            std::to_string(w) + "x" + std::to_string(h)));
    }
    const int vw = sbs ? w / 2 : w, vh = sbs ? h : h / 2;
    r = parvis::gst::SubPlane(l, sbs ? vw : 0, sbs ? 0 : vh, vw, vh);
    l = parvis::gst::SubPlane(l, 0, 0, vw, vh);
  } else {
    r = parvis::gst::PlaneOf(rf);
  }
  parvis::FrameView frame{self->frame_index, 0, {}, l, r};

  if (!self->runner->get() || self->runner_method != method || self->runner_max_disp != max_disp ||
      self->runner_window != window || *self->runner_calib != calib) {
    std::unique_ptr<parvis::Kernel> k = MakeKernel(method, max_disp, window);
    self->disparity_kernel = static_cast<const parvis::DisparityKernel*>(k.get());
    if (!calib.empty()) {
      std::vector<std::string> paths;
      for (size_t a = 0; a <= calib.size();) {
        const size_t b = std::min(calib.find(',', a), calib.size());
        paths.push_back(calib.substr(a, b - a));
        a = b + 1;
      }
      auto c = parvis::ReadStereoCalibration(paths);
      if (!c.ok()) {
        unmap();
        cleanup();
        return Fail(self, c.status().WithContext("parvisstereo calib"));
      }
      k = std::make_unique<parvis::RectifyingKernel>(std::move(k), *c, calib);
    }
    *self->runner = std::make_unique<FrameRunner>(std::move(k));
    self->runner_method = method, self->runner_max_disp = max_disp, self->runner_window = window;
    *self->runner_calib = calib;
  }
  FrameRunner& runner = **self->runner;
  parvis::Status st = runner.Run(frame, {.threads = threads, .target_fps = target_fps});
  unmap();
  if (!st.ok()) {
    cleanup();
    return Fail(self, st.WithContext("parvisstereo"));
  }
  const parvis::ImageView<const float> d = self->disparity_kernel->disparity();
  NegotiateOutput(self, linfo, d.width(), d.height(), output);
  GstBuffer* out = gst_buffer_new_allocate(nullptr, GST_VIDEO_INFO_SIZE(&self->out_info), nullptr);
  GstVideoFrame of;
  if (!out || !gst_video_frame_map(&of, &self->out_info, out, GST_MAP_WRITE)) {
    if (out) gst_buffer_unref(out);
    cleanup();
    return Fail(self, parvis::InternalError("parvisstereo: cannot allocate the output buffer"));
  }
  const int ostride = GST_VIDEO_FRAME_PLANE_STRIDE(&of, 0);
  void* odata = GST_VIDEO_FRAME_PLANE_DATA(&of, 0);
  if (output == kOutputColor) {
    parvis::ImageView<parvis::Rgb8> o(static_cast<parvis::Rgb8*>(odata), d.width(), d.height(),
                                      ostride);
    const float top = static_cast<float>(std::max(1, max_disp - 1));
    for (int y = 0; y < d.height(); ++y)
      for (int x = 0; x < d.width(); ++x) o(x, y) = parvis::ColorMap(d(x, y) / top);
  } else {
    st = parvis::DisparityToFixed16(
        d, parvis::ImageView<uint16_t>(static_cast<uint16_t*>(odata), d.width(), d.height(),
                                       ostride));
  }
  gst_video_frame_unmap(&of);
  if (!st.ok()) {
    gst_buffer_unref(out);
    cleanup();
    return Fail(self, st);
  }
  GST_BUFFER_PTS(out) = GST_BUFFER_PTS(lbuf);
  GST_BUFFER_DTS(out) = GST_BUFFER_DTS(lbuf);
  GST_BUFFER_DURATION(out) = GST_BUFFER_DURATION(lbuf);
  if (GST_BUFFER_PTS_IS_VALID(lbuf)) {
    GST_AGGREGATOR_PAD(agg->srcpad)->segment.position = GST_BUFFER_PTS(lbuf);
  }
  ++self->frame_index;
  cleanup();
  return gst_aggregator_finish_buffer(agg, out);
}

GstAggregatorPad* CreateNewPad(GstAggregator* agg, GstPadTemplate* templ, const gchar* name,
                               const GstCaps* caps) {
  (void)name, (void)caps;
  if (g_strcmp0(GST_PAD_TEMPLATE_NAME_TEMPLATE(templ), "sink_right") != 0) return nullptr;
  for (GList* l = GST_ELEMENT(agg)->sinkpads; l; l = l->next) {
    if (g_strcmp0(GST_PAD_NAME(l->data), "sink_right") == 0) return nullptr;  // only one
  }
  return GST_AGGREGATOR_PAD(g_object_new(GST_TYPE_AGGREGATOR_PAD, "name", "sink_right",
                                         "direction", GST_PAD_SINK, "template", templ, nullptr));
}

gboolean Stop(GstAggregator* agg) {
  ParvisStereo* self = PARVIS_STEREO(agg);
  self->runner->reset();  // restores the knobs a managed run changed
  self->out_caps_set = FALSE;
  self->frame_index = 0;
  return TRUE;
}

void SetProperty(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  ParvisStereo* self = PARVIS_STEREO(object);
  GST_OBJECT_LOCK(self);
  switch (id) {
    case kPropMethod: self->method = g_value_get_enum(value); break;
    case kPropMaxDisp: self->max_disp = g_value_get_int(value); break;
    case kPropWindow: self->window = g_value_get_int(value); break;
    case kPropTargetFps: self->target_fps = g_value_get_double(value); break;
    case kPropThreads: self->threads = g_value_get_int(value); break;
    case kPropOutput: self->output = g_value_get_enum(value); break;
    case kPropLayout: self->layout = g_value_get_enum(value); break;
    case kPropCalib:
      g_free(self->calib);
      self->calib = g_value_dup_string(value);
      break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
  GST_OBJECT_UNLOCK(self);
}

void GetProperty(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  ParvisStereo* self = PARVIS_STEREO(object);
  GST_OBJECT_LOCK(self);
  switch (id) {
    case kPropMethod: g_value_set_enum(value, self->method); break;
    case kPropMaxDisp: g_value_set_int(value, self->max_disp); break;
    case kPropWindow: g_value_set_int(value, self->window); break;
    case kPropTargetFps: g_value_set_double(value, self->target_fps); break;
    case kPropThreads: g_value_set_int(value, self->threads); break;
    case kPropOutput: g_value_set_enum(value, self->output); break;
    case kPropLayout: g_value_set_enum(value, self->layout); break;
    case kPropCalib: g_value_set_string(value, self->calib); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec);
  }
  GST_OBJECT_UNLOCK(self);
}

void Finalize(GObject* object) {
  ParvisStereo* self = PARVIS_STEREO(object);
  delete self->runner;
  delete self->runner_calib;
  g_free(self->calib);
  G_OBJECT_CLASS(parvis_stereo_parent_class)->finalize(object);
}

}  // namespace

static void parvis_stereo_class_init(ParvisStereoClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  GstElementClass* element = GST_ELEMENT_CLASS(klass);
  GstAggregatorClass* agg = GST_AGGREGATOR_CLASS(klass);
  gobject->set_property = SetProperty;
  gobject->get_property = GetProperty;
  gobject->finalize = Finalize;
  const auto flags = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS |
                                              GST_PARAM_MUTABLE_PLAYING);
  g_object_class_install_property(
      gobject, kPropMethod,
      g_param_spec_enum("method", "Method", "Stereo matching method", MethodType(), kMethodCvf,
                        flags));
  g_object_class_install_property(
      gobject, kPropMaxDisp,
      g_param_spec_int("max-disp", "Disparities",
                       "Number of disparities D (0 .. D - 1 pixels), 1 <= D < frame width",
                       1, 1024, 64, flags));
  g_object_class_install_property(
      gobject, kPropWindow,
      g_param_spec_int("window", "Window", "SSD window size (odd), ssd methods only", 1, 31, 9,
                       flags));
  parvis::gst::InstallRunnerProperties(gobject, kPropTargetFps, kPropThreads);
  g_object_class_install_property(
      gobject, kPropOutput,
      g_param_spec_enum("output", "Output", "What the src pad carries", OutputType(),
                        kOutputDisparity16, flags));
  g_object_class_install_property(
      gobject, kPropLayout,
      g_param_spec_enum("stereo-layout", "Stereo layout", "How the two views arrive",
                        LayoutType(), kLayoutSeparate, flags));
  g_object_class_install_property(
      gobject, kPropCalib,
      g_param_spec_string("calib", "Calibration",
                          "Raw input: rectify each pair with this calibration first (an OpenCV "
                          "FileStorage YAML/XML file, or LEFT.yaml,RIGHT.yaml ROS camera_info "
                          "files; docs/calibration.md). Empty: the input is rectified",
                          nullptr, flags));
  gst_element_class_add_static_pad_template_with_gtype(element, &kSinkLeft,
                                                       GST_TYPE_AGGREGATOR_PAD);
  gst_element_class_add_static_pad_template_with_gtype(element, &kSinkRight,
                                                       GST_TYPE_AGGREGATOR_PAD);
  gst_element_class_add_static_pad_template_with_gtype(element, &kSrc, GST_TYPE_AGGREGATOR_PAD);
  gst_element_class_set_static_metadata(
      element, "parvis stereo disparity", "Filter/Video",
      "Disparity of a rectified stereo stream (parvis CVF / SSD kernels, optionally under the "
      "run-time manager)",
      "parvis maintainers");
  agg->aggregate = Aggregate;
  agg->create_new_pad = CreateNewPad;
  agg->stop = Stop;
  gst_type_mark_as_plugin_api(MethodType(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(OutputType(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(LayoutType(), static_cast<GstPluginAPIFlags>(0));
}

static void parvis_stereo_init(ParvisStereo* self) {
  self->method = kMethodCvf;
  self->max_disp = 64;
  self->window = 9;
  self->target_fps = 0;
  self->threads = 0;
  self->output = kOutputDisparity16;
  self->layout = kLayoutSeparate;
  self->runner = new std::unique_ptr<FrameRunner>();
  self->runner_calib = new std::string();
  GstPadTemplate* templ =
      gst_element_class_get_pad_template(GST_ELEMENT_GET_CLASS(self), "sink_left");
  self->left_pad = GST_AGGREGATOR_PAD(g_object_new(GST_TYPE_AGGREGATOR_PAD, "name", "sink_left",
                                                   "direction", GST_PAD_SINK, "template", templ,
                                                   nullptr));
  gst_element_add_pad(GST_ELEMENT(self), GST_PAD(self->left_pad));
}
