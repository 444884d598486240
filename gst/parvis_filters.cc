// parvisharris, parvisdetect, parvisregister: in-place video filters over RGB frames
// (docs/gstreamer.md). Each runs its kernel on the frame (under the run-time manager when
// target-fps > 0), draws the result on the frame and posts an element message with it.
// What the three share is FilterState and the functions below; each element adds its kernel,
// its properties, its drawing and its message.
#include <gst/gst.h>
#include <gst/video/gstvideofilter.h>
#include <gst/video/video.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <string>

#include "elements.h"
#include "parvis/pipeline/harris_kernel.h"
#include "parvis/pipeline/hog_kernel.h"
#include "parvis/pipeline/overlay.h"
#include "parvis/pipeline/registration_kernel.h"
#include "runner.h"
#include "video_frame.h"

namespace {

using parvis::gst::FrameRunner;

enum { kPropTargetFps = 1, kPropThreads, kPropFirstOwn };

// Per-instance C++ state (GObject instances are zero-filled C structs).
struct FilterState {
  double target_fps = 0;
  int threads = 0;
  int64_t frame_index = 0;
  std::unique_ptr<FrameRunner> runner;
  bool rebuild = true;  // a kernel property changed: make the kernel anew at the next frame
};

GstStaticPadTemplate kSink = GST_STATIC_PAD_TEMPLATE(
    "sink", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE("RGB")));
GstStaticPadTemplate kSrc = GST_STATIC_PAD_TEMPLATE(
    "src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(GST_VIDEO_CAPS_MAKE("RGB")));

void InstallCommon(GObjectClass* gobject, GstElementClass* element, const char* longname,
                   const char* description) {
  parvis::gst::InstallRunnerProperties(gobject, kPropTargetFps, kPropThreads);
  gst_element_class_add_static_pad_template(element, &kSink);
  gst_element_class_add_static_pad_template(element, &kSrc);
  gst_element_class_set_static_metadata(element, longname, "Filter/Effect/Video", description,
                                        "parvis maintainers");
}

bool SetCommon(GObject* object, FilterState& s, guint id, const GValue* value) {
  GST_OBJECT_LOCK(object);
  bool known = true;
  if (id == kPropTargetFps) s.target_fps = g_value_get_double(value);
  else if (id == kPropThreads) s.threads = g_value_get_int(value);
  else known = false;
  GST_OBJECT_UNLOCK(object);
  return known;
}

bool GetCommon(GObject* object, const FilterState& s, guint id, GValue* value) {
  GST_OBJECT_LOCK(object);
  bool known = true;
  if (id == kPropTargetFps) g_value_set_double(value, s.target_fps);
  else if (id == kPropThreads) g_value_set_int(value, s.threads);
  else known = false;
  GST_OBJECT_UNLOCK(object);
  return known;
}

// Runs the kernel `make` builds (anew after a property change) on the mapped RGB frame.
template <class MakeKernel>
GstFlowReturn RunOn(GstVideoFilter* filter, FilterState& s, GstVideoFrame* frame,
                    MakeKernel&& make, const char* element, double* latency_ms) {
  GST_OBJECT_LOCK(filter);
  const parvis::gst::RunnerOptions o{.threads = s.threads, .target_fps = s.target_fps};
  const bool rebuild = s.rebuild;
  s.rebuild = false;
  GST_OBJECT_UNLOCK(filter);
  if (rebuild || !s.runner) s.runner = std::make_unique<FrameRunner>(make());
  parvis::FrameView view{s.frame_index, 0, {}, parvis::gst::PlaneOf(*frame), {}};
  const parvis::Status st = s.runner->Run(view, o, latency_ms);
  if (!st.ok()) {
    parvis::gst::PostError(GST_ELEMENT(filter), st.WithContext(element));
    return GST_FLOW_ERROR;
  }
  return GST_FLOW_OK;
}

parvis::ImageView<parvis::Rgb8> Writable(GstVideoFrame* frame) {
  return {static_cast<parvis::Rgb8*>(GST_VIDEO_FRAME_PLANE_DATA(frame, 0)),
          GST_VIDEO_FRAME_WIDTH(frame), GST_VIDEO_FRAME_HEIGHT(frame),
          GST_VIDEO_FRAME_PLANE_STRIDE(frame, 0)};
}

void Post(GstVideoFilter* filter, GstStructure* s) {
  gst_element_post_message(GST_ELEMENT(filter),
                           gst_message_new_element(GST_OBJECT(filter), s));
}

GValue DoubleArray(const double* v, int n) {
  GValue array = G_VALUE_INIT;
  gst_value_array_init(&array, n);
  for (int i = 0; i < n; ++i) {
    GValue d = G_VALUE_INIT;
    g_value_init(&d, G_TYPE_DOUBLE);
    g_value_set_double(&d, v[i]);
    gst_value_array_append_and_take_value(&array, &d);
  }
  return array;
}

gboolean StopFilter(FilterState& s) {
  s.runner.reset();  // restores the knobs a managed run changed
  s.frame_index = 0;
  return TRUE;
}

}  // namespace

// ---- parvisharris ----

struct _ParvisHarris {
  GstVideoFilter parent;
  FilterState* state;
  gint window;
  gdouble relative_threshold;
  gint max_corners;
};
G_DEFINE_TYPE(ParvisHarris, parvis_harris, GST_TYPE_VIDEO_FILTER)

namespace {
enum { kHarrisWindow = kPropFirstOwn, kHarrisRelative, kHarrisMax };

GstFlowReturn HarrisTransform(GstVideoFilter* filter, GstVideoFrame* frame) {
  ParvisHarris* self = PARVIS_HARRIS(filter);
  GST_OBJECT_LOCK(self);
  const parvis::HarrisOptions ho{.window = self->window,
                                 .relative_threshold = self->relative_threshold,
                                 .max_corners = self->max_corners};
  GST_OBJECT_UNLOCK(self);
  double latency_ms = 0;
  const GstFlowReturn r = RunOn(
      filter, *self->state, frame, [&] { return std::make_unique<parvis::HarrisKernel>(ho); },
      "parvisharris", &latency_ms);
  if (r != GST_FLOW_OK) return r;
  const auto& k = static_cast<const parvis::HarrisKernel&>(self->state->runner->kernel());
  const parvis::ImageView<parvis::Rgb8> out = Writable(frame);
  for (const parvis::HarrisCorner& c : k.corners()) {
    DrawCross(out, static_cast<int>(std::lround(c.x)), static_cast<int>(std::lround(c.y)), 3,
              {255, 0, 0});
  }
  Post(filter, gst_structure_new("parvis-harris", "frame", G_TYPE_INT64,
                                 self->state->frame_index++, "corners", G_TYPE_INT,
                                 static_cast<int>(k.corners().size()), "latency-ms",
                                 G_TYPE_DOUBLE, latency_ms, nullptr));
  return GST_FLOW_OK;
}

void HarrisSet(GObject* o, guint id, const GValue* v, GParamSpec* p) {
  ParvisHarris* self = PARVIS_HARRIS(o);
  if (SetCommon(o, *self->state, id, v)) return;
  GST_OBJECT_LOCK(o);
  if (id == kHarrisWindow) self->window = g_value_get_int(v);
  else if (id == kHarrisRelative) self->relative_threshold = g_value_get_double(v);
  else if (id == kHarrisMax) self->max_corners = g_value_get_int(v);
  else G_OBJECT_WARN_INVALID_PROPERTY_ID(o, id, p);
  self->state->rebuild = true;
  GST_OBJECT_UNLOCK(o);
}
void HarrisGet(GObject* o, guint id, GValue* v, GParamSpec* p) {
  ParvisHarris* self = PARVIS_HARRIS(o);
  if (GetCommon(o, *self->state, id, v)) return;
  GST_OBJECT_LOCK(o);
  if (id == kHarrisWindow) g_value_set_int(v, self->window);
  else if (id == kHarrisRelative) g_value_set_double(v, self->relative_threshold);
  else if (id == kHarrisMax) g_value_set_int(v, self->max_corners);
  else G_OBJECT_WARN_INVALID_PROPERTY_ID(o, id, p);
  GST_OBJECT_UNLOCK(o);
}
void HarrisFinalize(GObject* o) {
  delete PARVIS_HARRIS(o)->state;
  G_OBJECT_CLASS(parvis_harris_parent_class)->finalize(o);
}
gboolean HarrisStop(GstBaseTransform* t) { return StopFilter(*PARVIS_HARRIS(t)->state); }
}  // namespace

static void parvis_harris_class_init(ParvisHarrisClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  gobject->set_property = HarrisSet;
  gobject->get_property = HarrisGet;
  gobject->finalize = HarrisFinalize;
  InstallCommon(gobject, GST_ELEMENT_CLASS(klass), "parvis Harris corners",
                "Harris corners of each frame (parvis HarrisCorners), drawn as red crosses; "
                "message parvis-harris per frame");
  const auto flags = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS);
  g_object_class_install_property(
      gobject, kHarrisWindow,
      g_param_spec_int("window", "Window", "Gaussian window: 3 or 5", 3, 5, 3, flags));
  g_object_class_install_property(
      gobject, kHarrisRelative,
      g_param_spec_double("relative-threshold", "Relative threshold",
                          "Corners above this fraction of the frame's largest response", 0.0, 1.0,
                          0.01, flags));
  g_object_class_install_property(
      gobject, kHarrisMax,
      g_param_spec_int("max-corners", "Max corners", "At most this many corners (0: all)", 0,
                       1000000, 0, flags));
  GST_BASE_TRANSFORM_CLASS(klass)->stop = HarrisStop;
  GST_VIDEO_FILTER_CLASS(klass)->transform_frame_ip = HarrisTransform;
}

static void parvis_harris_init(ParvisHarris* self) {
  self->state = new FilterState();
  self->window = 3;
  self->relative_threshold = 0.01;
  self->max_corners = 0;
}

// ---- parvisdetect ----

struct _ParvisDetect {
  GstVideoFilter parent;
  FilterState* state;
  gdouble scale_step;
  gdouble hit_threshold;
};
G_DEFINE_TYPE(ParvisDetect, parvis_detect, GST_TYPE_VIDEO_FILTER)

namespace {
enum { kDetectScaleStep = kPropFirstOwn, kDetectHitThreshold };

GstFlowReturn DetectTransform(GstVideoFilter* filter, GstVideoFrame* frame) {
  ParvisDetect* self = PARVIS_DETECT(filter);
  GST_OBJECT_LOCK(self);
  parvis::HogDetectOptions ho;
  ho.scale_step = self->scale_step;
  ho.hit_threshold = self->hit_threshold;
  GST_OBJECT_UNLOCK(self);
  double latency_ms = 0;
  const GstFlowReturn r = RunOn(
      filter, *self->state, frame, [&] { return std::make_unique<parvis::HogKernel>(ho); },
      "parvisdetect", &latency_ms);
  if (r != GST_FLOW_OK) return r;
  const auto& k = static_cast<const parvis::HogKernel&>(self->state->runner->kernel());
  const parvis::ImageView<parvis::Rgb8> out = Writable(frame);
  GValue boxes = G_VALUE_INIT;
  gst_value_array_init(&boxes, static_cast<guint>(k.detections().size()));
  for (const parvis::HogDetection& d : k.detections()) {
    // Two pixels wide, inside the box (corners inclusive, clamped to stay in int range).
    auto px = [](double v) { return static_cast<int>(std::lround(std::clamp(v, -1e9, 1e9))); };
    const int x0 = px(d.x), y0 = px(d.y), x1 = px(d.x + d.w) - 1, y1 = px(d.y + d.h) - 1;
    DrawRect(out, x0, y0, x1, y1, {0, 255, 0});
    DrawRect(out, x0 + 1, y0 + 1, x1 - 1, y1 - 1, {0, 255, 0});
    const double v[5] = {d.x, d.y, d.w, d.h, d.score};
    GValue box = DoubleArray(v, 5);
    gst_value_array_append_and_take_value(&boxes, &box);
  }
  GstStructure* s = gst_structure_new("parvis-detect", "frame", G_TYPE_INT64,
                                      self->state->frame_index++, "count", G_TYPE_INT,
                                      static_cast<int>(k.detections().size()), "latency-ms",
                                      G_TYPE_DOUBLE, latency_ms, nullptr);
  gst_structure_take_value(s, "boxes", &boxes);  // each: x, y, w, h, score
  Post(filter, s);
  return GST_FLOW_OK;
}

void DetectSet(GObject* o, guint id, const GValue* v, GParamSpec* p) {
  ParvisDetect* self = PARVIS_DETECT(o);
  if (SetCommon(o, *self->state, id, v)) return;
  GST_OBJECT_LOCK(o);
  if (id == kDetectScaleStep) self->scale_step = g_value_get_double(v);
  else if (id == kDetectHitThreshold) self->hit_threshold = g_value_get_double(v);
  else G_OBJECT_WARN_INVALID_PROPERTY_ID(o, id, p);
  self->state->rebuild = true;
  GST_OBJECT_UNLOCK(o);
}
void DetectGet(GObject* o, guint id, GValue* v, GParamSpec* p) {
  ParvisDetect* self = PARVIS_DETECT(o);
  if (GetCommon(o, *self->state, id, v)) return;
  GST_OBJECT_LOCK(o);
  if (id == kDetectScaleStep) g_value_set_double(v, self->scale_step);
  else if (id == kDetectHitThreshold) g_value_set_double(v, self->hit_threshold);
  else G_OBJECT_WARN_INVALID_PROPERTY_ID(o, id, p);
  GST_OBJECT_UNLOCK(o);
}
void DetectFinalize(GObject* o) {
  delete PARVIS_DETECT(o)->state;
  G_OBJECT_CLASS(parvis_detect_parent_class)->finalize(o);
}
gboolean DetectStop(GstBaseTransform* t) { return StopFilter(*PARVIS_DETECT(t)->state); }
}  // namespace

static void parvis_detect_class_init(ParvisDetectClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  gobject->set_property = DetectSet;
  gobject->get_property = DetectGet;
  gobject->finalize = DetectFinalize;
  InstallCommon(gobject, GST_ELEMENT_CLASS(klass), "parvis HOG people detection",
                "HOG pedestrian detection on each frame (parvis HogDetect, INRIA people model), "
                "drawn as green boxes; message parvis-detect per frame");
  const auto flags = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS);
  g_object_class_install_property(
      gobject, kDetectScaleStep,
      g_param_spec_double("scale-step", "Scale step", "Pyramid scale step, in (1, 4]", 1.0001,
                          4.0, 1.05, flags));
  g_object_class_install_property(
      gobject, kDetectHitThreshold,
      g_param_spec_double("hit-threshold", "Hit threshold", "SVM score a window must reach",
                          -100.0, 100.0, 0.0, flags));
  GST_BASE_TRANSFORM_CLASS(klass)->stop = DetectStop;
  GST_VIDEO_FILTER_CLASS(klass)->transform_frame_ip = DetectTransform;
}

static void parvis_detect_init(ParvisDetect* self) {
  self->state = new FilterState();
  self->scale_step = 1.05;
  self->hit_threshold = 0.0;
}

// ---- parvisregister ----

struct _ParvisRegister {
  GstVideoFilter parent;
  FilterState* state;
  gdouble threshold_px;
};
G_DEFINE_TYPE(ParvisRegister, parvis_register, GST_TYPE_VIDEO_FILTER)

namespace {
enum { kRegisterThreshold = kPropFirstOwn };

// The previous frame's outline mapped by H (previous -> this frame) into this frame.
void DrawOutline(parvis::ImageView<parvis::Rgb8> out, const parvis::Homography& H) {
  const double w = out.width() - 1, h = out.height() - 1;
  const double corners[4][2] = {{0, 0}, {w, 0}, {w, h}, {0, h}};
  double p[4][2];
  for (int i = 0; i < 4; ++i) {
    const double x = corners[i][0], y = corners[i][1];
    const double z = H[6] * x + H[7] * y + H[8];
    p[i][0] = (H[0] * x + H[1] * y + H[2]) / z;
    p[i][1] = (H[3] * x + H[4] * y + H[5]) / z;
  }
  for (int i = 0; i < 4; ++i) {
    const int j = (i + 1) % 4;
    DrawLine(out, p[i][0], p[i][1], p[j][0], p[j][1], {255, 255, 0});
  }
}

GstFlowReturn RegisterTransform(GstVideoFilter* filter, GstVideoFrame* frame) {
  ParvisRegister* self = PARVIS_REGISTER(filter);
  GST_OBJECT_LOCK(self);
  parvis::RegistrationOptions ro;
  ro.ransac.threshold_px = self->threshold_px;
  GST_OBJECT_UNLOCK(self);
  double latency_ms = 0;
  const GstFlowReturn r = RunOn(
      filter, *self->state, frame,
      [&] { return std::make_unique<parvis::RegistrationKernel>(ro); }, "parvisregister",
      &latency_ms);
  if (r != GST_FLOW_OK) return r;
  const auto& k = static_cast<const parvis::RegistrationKernel&>(self->state->runner->kernel());
  const parvis::HomographyEstimate& e = k.estimate();
  if (e.found) DrawOutline(Writable(frame), e.H);
  GstStructure* s = gst_structure_new(
      "parvis-register", "frame", G_TYPE_INT64, self->state->frame_index++, "found",
      G_TYPE_BOOLEAN, e.found, "matches", G_TYPE_INT, k.matches(), "inliers", G_TYPE_INT,
      e.inliers, "latency-ms", G_TYPE_DOUBLE, latency_ms, nullptr);
  if (e.found) {
    GValue h = DoubleArray(e.H.data(), 9);  // row-major, previous frame -> this frame
    gst_structure_take_value(s, "homography", &h);
  }
  Post(filter, s);
  return GST_FLOW_OK;
}

void RegisterSet(GObject* o, guint id, const GValue* v, GParamSpec* p) {
  ParvisRegister* self = PARVIS_REGISTER(o);
  if (SetCommon(o, *self->state, id, v)) return;
  GST_OBJECT_LOCK(o);
  if (id == kRegisterThreshold) self->threshold_px = g_value_get_double(v);
  else G_OBJECT_WARN_INVALID_PROPERTY_ID(o, id, p);
  self->state->rebuild = true;
  GST_OBJECT_UNLOCK(o);
}
void RegisterGet(GObject* o, guint id, GValue* v, GParamSpec* p) {
  ParvisRegister* self = PARVIS_REGISTER(o);
  if (GetCommon(o, *self->state, id, v)) return;
  GST_OBJECT_LOCK(o);
  if (id == kRegisterThreshold) g_value_set_double(v, self->threshold_px);
  else G_OBJECT_WARN_INVALID_PROPERTY_ID(o, id, p);
  GST_OBJECT_UNLOCK(o);
}
void RegisterFinalize(GObject* o) {
  delete PARVIS_REGISTER(o)->state;
  G_OBJECT_CLASS(parvis_register_parent_class)->finalize(o);
}
gboolean RegisterStop(GstBaseTransform* t) { return StopFilter(*PARVIS_REGISTER(t)->state); }
}  // namespace

static void parvis_register_class_init(ParvisRegisterClass* klass) {
  GObjectClass* gobject = G_OBJECT_CLASS(klass);
  gobject->set_property = RegisterSet;
  gobject->get_property = RegisterGet;
  gobject->finalize = RegisterFinalize;
  InstallCommon(gobject, GST_ELEMENT_CLASS(klass), "parvis frame registration",
                "Registers each frame to the one before (features, matching, P-RANSAC "
                "homography); draws the previous frame's outline in yellow; message "
                "parvis-register per frame with the homography");
  g_object_class_install_property(
      gobject, kRegisterThreshold,
      g_param_spec_double("threshold", "Inlier threshold", "RANSAC inlier threshold in pixels",
                          0.01, 100.0, 3.0,
                          static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS)));
  GST_BASE_TRANSFORM_CLASS(klass)->stop = RegisterStop;
  GST_VIDEO_FILTER_CLASS(klass)->transform_frame_ip = RegisterTransform;
}

static void parvis_register_init(ParvisRegister* self) {
  self->state = new FilterState();
  self->threshold_px = 3.0;
}
