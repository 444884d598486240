// What the video sources and the writer share: GStreamer's one-time init, element creation
// with a message naming the Debian package, and the pipeline bus turned into a first error.
#pragma once

#include <gst/gst.h>

#include <condition_variable>
#include <mutex>
#include <string>

#include "parvis/core/status.h"

namespace parvis::video::internal {

// gst_init_check once per process; Unavailable with GStreamer's reason when it fails.
Status EnsureGstInit();

// gst_element_factory_make, or Unavailable naming the element and the package that has it.
Result<GstElement*> MakeElement(const char* factory, const char* name = nullptr);

// The first error (or end of stream) a pipeline posted, recorded from GStreamer's threads by
// a bus sync handler (no main loop is needed).
struct BusWatch {
  std::mutex mu;
  std::condition_variable cv;
  bool error = false, eos = false;
  std::string message;  // "element: message (debug)"

  void Attach(GstElement* pipeline);  // before the pipeline starts
  static GstBusSyncReply OnMessage(GstBus* bus, GstMessage* msg, gpointer self);
};

// Text of a GError (and frees it); "unknown error" for null.
std::string TakeErrorText(GError* err);

// Unrefs a pipeline after taking it to NULL (joins its streaming threads).
void StopAndUnref(GstElement* pipeline);

}  // namespace parvis::video::internal
