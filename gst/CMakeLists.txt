# libgstparvis: the parvis GStreamer elements (docs/gstreamer.md). Built with
# PARVIS_WITH_GSTREAMER (PARVIS_BUILD_GST_PLUGIN); a thin layer over parvis::pipeline.
# In the build tree the plugin lies in build/<preset>/gst (GST_PLUGIN_PATH=build/<preset>/gst);
# `cmake --install` puts it in <libdir>/gstreamer-1.0.
add_library(gstparvis MODULE plugin.cc parvis_stereo.cc parvis_filters.cc runner.cc
                             video_frame.cc)
target_link_libraries(gstparvis PRIVATE parvis::pipeline PkgConfig::GST parvis_warnings)
target_compile_definitions(gstparvis PRIVATE PACKAGE="parvis"
                                             PARVIS_VERSION_STRING="${PROJECT_VERSION}")
set_target_properties(gstparvis PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
install(TARGETS gstparvis LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/gstreamer-1.0)
