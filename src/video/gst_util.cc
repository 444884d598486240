#include "video/gst_util.h"

#include <cstring>

namespace parvis::video::internal {

Status EnsureGstInit() {
  static std::once_flag once;
  static std::string failure;
  std::call_once(once, [] {
    GError* err = nullptr;
    if (!gst_init_check(nullptr, nullptr, &err)) failure = TakeErrorText(err);
  });
  if (!failure.empty()) return UnavailableError("GStreamer could not start: " + failure);
  return Status::Ok();
}

Result<GstElement*> MakeElement(const char* factory, const char* name) {
  GstElement* e = gst_element_factory_make(factory, name);
  if (e != nullptr) return e;
  // Where each element parvis builds by name comes from on Debian 12.
  static const struct { const char* prefix; const char* package; } kPackages[] = {
      {"avenc_", "gstreamer1.0-libav"}, {"avdec_", "gstreamer1.0-libav"},
      {"vp8enc", "gstreamer1.0-plugins-good"}, {"matroskamux", "gstreamer1.0-plugins-good"},
      {"webmmux", "gstreamer1.0-plugins-good"}, {"mp4mux", "gstreamer1.0-plugins-good"},
      {"v4l2src", "gstreamer1.0-plugins-good"}, {"rtsp", "gstreamer1.0-plugins-good"},
  };
  const char* package = "gstreamer1.0-plugins-base";
  for (const auto& p : kPackages) {
    if (std::strncmp(factory, p.prefix, std::strlen(p.prefix)) == 0) package = p.package;
  }
  return UnavailableError(std::string("GStreamer element \"") + factory +
                          "\" is not installed (Debian package " + package + ")");
}

std::string TakeErrorText(GError* err) {
  if (err == nullptr) return "unknown error";
  std::string s = err->message != nullptr ? err->message : "unknown error";
  g_error_free(err);
  return s;
}

void BusWatch::Attach(GstElement* pipeline) {
  GstBus* bus = gst_element_get_bus(pipeline);
  gst_bus_set_sync_handler(bus, &BusWatch::OnMessage, this, nullptr);
  gst_object_unref(bus);
}

GstBusSyncReply BusWatch::OnMessage(GstBus*, GstMessage* msg, gpointer self_ptr) {
  auto* self = static_cast<BusWatch*>(self_ptr);
  if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) {
    GError* err = nullptr;
    gchar* debug = nullptr;
    gst_message_parse_error(msg, &err, &debug);
    std::string text = std::string(GST_OBJECT_NAME(GST_MESSAGE_SRC(msg))) + ": " +
                       TakeErrorText(err);
    // The debug string names GStreamer's source file and the element path; its first line
    // is the useful part (a demuxer's "stream stopped, reason error", a decoder's bad frame).
    if (debug != nullptr) {
      std::string d = debug;
      const size_t nl = d.find('\n');
      text += " (" + d.substr(0, std::min<size_t>(nl, 300)) + ")";
      g_free(debug);
    }
    std::lock_guard<std::mutex> lock(self->mu);
    if (!self->error) {
      self->error = true;
      self->message = std::move(text);
    }
    self->cv.notify_all();
  } else if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_EOS) {
    std::lock_guard<std::mutex> lock(self->mu);
    self->eos = true;
    self->cv.notify_all();
  }
  return GST_BUS_DROP;
}

void StopAndUnref(GstElement* pipeline) {
  if (pipeline == nullptr) return;
  gst_element_set_state(pipeline, GST_STATE_NULL);
  GstBus* bus = gst_element_get_bus(pipeline);
  gst_bus_set_sync_handler(bus, nullptr, nullptr, nullptr);
  gst_object_unref(bus);
  gst_object_unref(pipeline);
}

}  // namespace parvis::video::internal
