// VideoWriter (video_writer.h): appsrc (RGB, timestamps as given) -> videoconvert -> capsfilter
// -> encoder -> muxer -> filesink on a temporary name, renamed on the muxer's end of stream; or
// appsrc -> videoconvert -> a parsed bin.
#include "parvis/video/video_writer.h"

#include <gst/app/gstappsrc.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>

#include "video/gst_util.h"

namespace parvis::video {
namespace {

using internal::MakeElement;
namespace fs = std::filesystem;

std::string LowerExtension(const std::string& spec) {
  std::string ext = fs::path(spec).extension().string();
  for (char& c : ext) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  return ext;
}

}  // namespace

Result<VideoOutputKind> VideoOutputKindOf(const std::string& spec, const std::string& option) {
  if (spec.rfind("gst:", 0) == 0) return VideoOutputKind::kDescription;
  const std::string ext = LowerExtension(spec);
  if (ext == ".mkv") return VideoOutputKind::kMkvFfv1;
  if (ext == ".webm") return VideoOutputKind::kWebmVp8;
  if (ext == ".mp4") return VideoOutputKind::kMp4Mpeg4;
  return InvalidArgumentError(option + " " + spec.substr(0, 200) + ": unknown extension \"" +
                              ext.substr(0, 32) +
                              "\" (known: .mkv (FFV1, lossless), .webm (VP8), .mp4 (MPEG-4), "
                              "or gst:DESCRIPTION)");
}

struct VideoWriter::State {
  std::string spec, path, temp;  // path/temp empty for gst:
  VideoWriterOptions options;
  VideoOutputKind kind = VideoOutputKind::kMkvFfv1;
  GstElement* pipeline = nullptr;
  GstElement* appsrc = nullptr;  // owned by the pipeline
  internal::BusWatch bus;
  int64_t frames = 0, first_pts_ns = 0, last_pts_ns = -1;
  bool finished = false;
  Status result;  // the outcome once finished

  ~State() {
    internal::StopAndUnref(pipeline);
    // Without a clean end of stream the video is incomplete: it never reaches `path`.
    if (!temp.empty()) ::unlink(temp.c_str());
  }
  std::string Who() const { return options.option + " " + spec.substr(0, 200); }
  Status Failed() {
    std::lock_guard<std::mutex> lock(bus.mu);
    return IoError(Who() + ": the video pipeline failed: " + bus.message);
  }
};

VideoWriter::VideoWriter(std::unique_ptr<State> state) : state_(std::move(state)) {}
VideoWriter::~VideoWriter() = default;
const std::string& VideoWriter::spec() const { return state_->spec; }
int64_t VideoWriter::frames() const { return state_->frames; }

Result<std::unique_ptr<VideoWriter>> VideoWriter::Open(const std::string& spec,
                                                       const VideoWriterOptions& options) {
  const std::string who = options.option + " " + spec.substr(0, 200);
  auto kind = VideoOutputKindOf(spec, options.option);
  if (!kind.ok()) return kind.status();
  const bool yuv420 = *kind == VideoOutputKind::kWebmVp8 || *kind == VideoOutputKind::kMp4Mpeg4;
  if (options.width < 2 || options.height < 2 || options.width > 16384 ||
      options.height > 16384 || (yuv420 && (options.width % 2 != 0 || options.height % 2 != 0))) {
    return InvalidArgumentError(who + ": frames must be 2..16384 pixels wide and high" +
                                std::string(yuv420 ? " and even (4:2:0 video)" : "") + ", got " +
                                std::to_string(options.width) + "x" +
                                std::to_string(options.height));
  }
  if (!(std::isfinite(options.fps) && options.fps > 0 && options.fps <= 1000)) {
    return InvalidArgumentError(who + ": fps must be in (0, 1000], got " +
                                std::to_string(options.fps));
  }
  if (options.timeout_ms < 1) return InvalidArgumentError(who + ": timeout_ms must be >= 1");
  PARVIS_RETURN_IF_ERROR(internal::EnsureGstInit());

  auto state = std::make_unique<State>();
  State& s = *state;
  s.spec = spec;
  s.options = options;
  s.kind = *kind;
  s.pipeline = gst_pipeline_new("parvis-writer");
  auto src = MakeElement("appsrc");
  auto convert = MakeElement("videoconvert");
  if (!src.ok()) return src.status();
  if (!convert.ok()) return convert.status();
  s.appsrc = *src;
  gst_bin_add_many(GST_BIN(s.pipeline), *src, *convert, nullptr);
  // The nominal rate as a fraction with a millisecond-exact denominator.
  const int fps_d = 1000;
  const int fps_n = static_cast<int>(std::lround(options.fps * fps_d));
  GstCaps* caps = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "RGB", "width",
                                      G_TYPE_INT, options.width, "height", G_TYPE_INT,
                                      options.height, "framerate", GST_TYPE_FRACTION, fps_n, fps_d,
                                      nullptr);
  // block: Write waits while 8 frames are queued, so a slow encoder is felt, not buffered.
  g_object_set(*src, "caps", caps, "format", GST_FORMAT_TIME, "block", TRUE, "max-bytes",
               static_cast<guint64>(8) * options.width * options.height * 3, nullptr);
  gst_caps_unref(caps);
  if (!gst_element_link(*src, *convert)) return InternalError(who + ": cannot link appsrc");

  if (s.kind == VideoOutputKind::kDescription) {
    // "identity ! DESCRIPTION": a leading caps filter needs an element before it.
    const std::string desc = "identity name=parvis_head silent=true ! " + spec.substr(4);
    GError* err = nullptr;
    GstElement* bin = gst_parse_bin_from_description_full(desc.c_str(), TRUE, nullptr,
                                                          GST_PARSE_FLAG_FATAL_ERRORS, &err);
    if (bin == nullptr || err != nullptr) {
      if (bin != nullptr) gst_object_unref(bin);
      return InvalidArgumentError(who + ": the pipeline description does not parse: " +
                                  internal::TakeErrorText(err));
    }
    gst_bin_add(GST_BIN(s.pipeline), bin);
    GstPad* pad = gst_element_get_static_pad(bin, "sink");
    if (pad == nullptr) {
      return InvalidArgumentError(who + ": the description has no free sink pad to take the "
                                  "frames (it must not start with a source)");
    }
    gst_object_unref(pad);
    if (!gst_element_link(*convert, bin)) {
      return InvalidArgumentError(who + ": the description does not take raw video");
    }
  } else {
    s.path = spec;
    const fs::path parent = fs::path(spec).parent_path();
    std::error_code ec;
    if (!parent.empty() && !fs::is_directory(parent, ec)) {
      return NotFoundError(who + ": the folder " + parent.string() + " does not exist");
    }
    // The temporary name, created here (O_EXCL, 0666 less the umask, as WriteFileAtomic) so
    // no other writer can take it; filesink then writes into it.
    std::string tmpl;
    int fd = -1;
    std::random_device rd;
    for (int attempt = 0; attempt < 16 && fd < 0; ++attempt) {
      char suffix[32];
      std::snprintf(suffix, sizeof(suffix), ".tmp.%08x", static_cast<unsigned>(rd()));
      tmpl = spec + suffix;
      fd = ::open(tmpl.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
      if (fd < 0 && errno != EEXIST) break;
    }
    if (fd < 0) {
      return IoError(who + ": cannot create a temporary file beside it: " + std::strerror(errno));
    }
    ::close(fd);
    s.temp = tmpl;
    const char* encoder = s.kind == VideoOutputKind::kMkvFfv1  ? "avenc_ffv1"
                          : s.kind == VideoOutputKind::kWebmVp8 ? "vp8enc"
                                                                : "avenc_mpeg4";
    const char* muxer = s.kind == VideoOutputKind::kMkvFfv1  ? "matroskamux"
                        : s.kind == VideoOutputKind::kWebmVp8 ? "webmmux"
                                                              : "mp4mux";
    auto filter = MakeElement("capsfilter");
    auto enc = MakeElement(encoder);
    auto mux = MakeElement(muxer);
    auto sink = MakeElement("filesink");
    for (const auto* e : {&filter, &enc, &mux, &sink}) {
      if (!e->ok()) return e->status();
    }
    // FFV1 is lossless only in an RGB format: BGRx is RGB reordered, nothing is lost; the
    // others are 4:2:0 codecs.
    GstCaps* fc = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING,
                                      s.kind == VideoOutputKind::kMkvFfv1 ? "BGRx" : "I420",
                                      nullptr);
    g_object_set(*filter, "caps", fc, nullptr);
    gst_caps_unref(fc);
    if (s.kind == VideoOutputKind::kWebmVp8) {
      // deadline 1 = realtime: the encoder keeps up with a frame loop on a small CPU.
      g_object_set(*enc, "deadline", static_cast<gint64>(1), nullptr);
    }
    g_object_set(*sink, "location", s.temp.c_str(), nullptr);
    gst_bin_add_many(GST_BIN(s.pipeline), *filter, *enc, *mux, *sink, nullptr);
    if (!gst_element_link_many(*convert, *filter, *enc, *mux, *sink, nullptr)) {
      return InternalError(who + ": cannot link " + encoder + " ! " + muxer);
    }
  }
  s.bus.Attach(s.pipeline);
  if (gst_element_set_state(s.pipeline, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) {
    std::lock_guard<std::mutex> lock(s.bus.mu);
    return UnavailableError(who + ": the video pipeline cannot start: " +
                            (s.bus.message.empty() ? std::string("no reason given")
                                                   : s.bus.message));
  }
  return std::unique_ptr<VideoWriter>(new VideoWriter(std::move(state)));
}

Status VideoWriter::Write(ImageView<const Rgb8> frame, int64_t pts_ns) {
  State& s = *state_;
  if (s.finished) return InvalidArgumentError(s.Who() + ": Write after Finish");
  if (frame.width() != s.options.width || frame.height() != s.options.height) {
    return InvalidArgumentError(s.Who() + ": frame of " + std::to_string(frame.width()) + "x" +
                                std::to_string(frame.height()) + ", the video is " +
                                std::to_string(s.options.width) + "x" +
                                std::to_string(s.options.height));
  }
  {
    std::lock_guard<std::mutex> lock(s.bus.mu);
    if (s.bus.error) {
      return IoError(s.Who() + ": the video pipeline failed: " + s.bus.message);
    }
  }
  if (s.frames == 0) s.first_pts_ns = pts_ns;
  const int64_t pts = pts_ns - s.first_pts_ns;
  if (pts < 0 || (s.last_pts_ns >= 0 && pts < s.last_pts_ns)) {
    return InvalidArgumentError(s.Who() + ": timestamps must not go back (frame " +
                                std::to_string(s.frames) + ": " + std::to_string(pts) +
                                " ns after the first, the previous " +
                                std::to_string(s.last_pts_ns) + " ns)");
  }
  // GStreamer's default RGB stride: rows padded to 4 bytes.
  const size_t row = static_cast<size_t>(frame.width()) * 3;
  const size_t stride = (row + 3) & ~size_t{3};
  GstBuffer* buf = gst_buffer_new_allocate(nullptr, stride * frame.height(), nullptr);
  if (buf == nullptr) return IoError(s.Who() + ": cannot allocate a frame buffer");
  GstMapInfo map;
  gst_buffer_map(buf, &map, GST_MAP_WRITE);
  for (int y = 0; y < frame.height(); ++y) {
    std::memcpy(map.data + y * stride, frame.Row(y), row);
    std::memset(map.data + y * stride + row, 0, stride - row);
  }
  gst_buffer_unmap(buf, &map);
  GST_BUFFER_PTS(buf) = static_cast<GstClockTime>(pts);
  GST_BUFFER_DTS(buf) = GST_CLOCK_TIME_NONE;
  GST_BUFFER_DURATION(buf) = GST_CLOCK_TIME_NONE;
  const GstFlowReturn flow = gst_app_src_push_buffer(GST_APP_SRC(s.appsrc), buf);  // takes buf
  if (flow != GST_FLOW_OK) {
    std::lock_guard<std::mutex> lock(s.bus.mu);
    return IoError(s.Who() + ": the video pipeline refused a frame (" + gst_flow_get_name(flow) +
                   ")" + (s.bus.message.empty() ? "" : ": " + s.bus.message));
  }
  s.last_pts_ns = pts;
  ++s.frames;
  return Status::Ok();
}

Status VideoWriter::Finish() {
  State& s = *state_;
  if (s.finished) return s.result;
  s.finished = true;
  gst_app_src_end_of_stream(GST_APP_SRC(s.appsrc));
  {
    std::unique_lock<std::mutex> lock(s.bus.mu);
    const bool woke = s.bus.cv.wait_for(lock, std::chrono::milliseconds(s.options.timeout_ms),
                                        [&] { return s.bus.eos || s.bus.error; });
    if (s.bus.error) {
      s.result = IoError(s.Who() + ": the video pipeline failed: " + s.bus.message);
    } else if (!woke) {
      s.result = IoError(s.Who() + ": the end of stream did not arrive within " +
                         std::to_string(s.options.timeout_ms) + " ms");
    }
  }
  gst_element_set_state(s.pipeline, GST_STATE_NULL);  // filesink closes the file
  if (!s.result.ok()) {
    if (!s.temp.empty()) ::unlink(s.temp.c_str());
    s.temp.clear();
    return s.result;
  }
  if (!s.temp.empty()) {
    if (std::rename(s.temp.c_str(), s.path.c_str()) != 0) {
      s.result = IoError(s.Who() + ": cannot rename " + s.temp + " into place: " +
                         std::strerror(errno));
      ::unlink(s.temp.c_str());
    }
    s.temp.clear();
  }
  return s.result;
}

}  // namespace parvis::video
