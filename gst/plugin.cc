// libgstparvis: registers the parvis elements (elements.h).
#include <gst/gst.h>

#include "elements.h"

#ifndef PACKAGE
#define PACKAGE "parvis"
#endif
#ifndef PARVIS_VERSION_STRING
#define PARVIS_VERSION_STRING "0"
#endif

static gboolean PluginInit(GstPlugin* plugin) {
  return gst_element_register(plugin, "parvisstereo", GST_RANK_NONE, PARVIS_TYPE_STEREO) &&
         gst_element_register(plugin, "parvisharris", GST_RANK_NONE, PARVIS_TYPE_HARRIS) &&
         gst_element_register(plugin, "parvisdetect", GST_RANK_NONE, PARVIS_TYPE_DETECT) &&
         gst_element_register(plugin, "parvisregister", GST_RANK_NONE, PARVIS_TYPE_REGISTER);
}

GST_PLUGIN_DEFINE(GST_VERSION_MAJOR, GST_VERSION_MINOR, parvis,
                  "parvis embedded-vision kernels: stereo disparity, Harris corners, HOG "
                  "detection, registration",
                  PluginInit, PARVIS_VERSION_STRING, "Proprietary", "parvis", "parvis")
