// VideoSource (video_source.h): filesrc/v4l2src/uridecodebin/a parsed bin -> videoconvert ->
// capsfilter (RGB or GRAY8) -> appsink, whose new-sample callback fills a small queue (files)
// or a one-frame mailbox (live: the newest frame wins, the one it replaces is counted).
#include "parvis/video/video_source.h"

#include <gst/app/gstappsink.h>
#include <gst/video/video.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <deque>

#include "video/gst_util.h"

namespace parvis::video {
namespace {

using internal::MakeElement;

int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

bool StartsWith(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// The scheme of "scheme://...", lower-cased; empty when there is none.
std::string SchemeOf(const std::string& spec) {
  const size_t colon = spec.find("://");
  if (colon == std::string::npos || colon == 0) return "";
  for (size_t i = 0; i < colon; ++i) {
    const char c = spec[i];
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                    (i > 0 && ((c >= '0' && c <= '9') || c == '+' || c == '-' || c == '.'));
    if (!ok) return "";
  }
  std::string s = spec.substr(0, colon);
  for (char& c : s) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  return s;
}

// A spec quoted for a message: at most 120 bytes, control characters as '?'.
std::string Quoted(const std::string& s) {
  std::string out = "\"";
  for (size_t i = 0; i < s.size() && i < 120; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    out += c < 0x20 || c == 0x7f ? '?' : static_cast<char>(c);
  }
  if (s.size() > 120) out += "...";
  return out + "\"";
}

}  // namespace

const char* SourceKindName(SourceKind kind) {
  switch (kind) {
    case SourceKind::kFile: return "file";
    case SourceKind::kV4l2: return "v4l2";
    case SourceKind::kRtsp: return "rtsp";
    case SourceKind::kDescription: return "gst";
  }
  return "?";
}

bool HasSourceScheme(const std::string& spec) {
  return StartsWith(spec, "gst:") || !SchemeOf(spec).empty();
}

Result<SourceSpec> ParseSourceSpec(const std::string& spec, const std::string& option) {
  const std::string who = option + " " + Quoted(spec);
  if (spec.empty()) return InvalidArgumentError(option + ": the source is empty");
  if (spec.find('\0') != std::string::npos || spec.find('\n') != std::string::npos) {
    return InvalidArgumentError(who + ": a source must not hold a NUL or newline byte");
  }
  if (StartsWith(spec, "gst:")) {
    std::string desc = spec.substr(4);
    if (desc.find_first_not_of(" \t") == std::string::npos) {
      return InvalidArgumentError(who + ": gst: needs a pipeline description, e.g. "
                                  "\"gst:videotestsrc is-live=true\"");
    }
    return SourceSpec{SourceKind::kDescription, std::move(desc)};
  }
  const std::string scheme = SchemeOf(spec);
  if (scheme.empty()) return SourceSpec{SourceKind::kFile, spec};
  const std::string rest = spec.substr(scheme.size() + 3);
  if (scheme == "file") {
    if (!StartsWith(rest, "/")) {
      return InvalidArgumentError(who + ": a file:// URI needs an absolute path (file:///PATH)");
    }
    // Percent-decoding is GStreamer's: g_filename_from_uri refuses malformed escapes.
    gchar* path = g_filename_from_uri(spec.c_str(), nullptr, nullptr);
    if (path == nullptr) return InvalidArgumentError(who + ": not a valid file:// URI");
    std::string p = path;
    g_free(path);
    return SourceSpec{SourceKind::kFile, std::move(p)};
  }
  if (scheme == "v4l2") {
    if (!StartsWith(rest, "/dev/") || rest.size() <= 5) {
      return InvalidArgumentError(who + ": expected v4l2:///dev/videoN");
    }
    return SourceSpec{SourceKind::kV4l2, rest};
  }
  if (scheme == "rtsp" || scheme == "rtsps" || scheme == "rtspt") {
    return SourceSpec{SourceKind::kRtsp, spec};
  }
  return InvalidArgumentError(who + ": unknown URI scheme \"" + scheme +
                              "://\" (known: a file path, file:///PATH, v4l2:///dev/videoN, "
                              "rtsp://HOST/PATH, gst:DESCRIPTION)");
}

// ---- frames ----

struct VideoFrame::Impl {
  GstSample* sample = nullptr;
  GstVideoFrame vframe{};
  bool mapped = false;
  PlaneView plane;
  int64_t index = 0, pts_ns = -1, capture_ns = 0, dropped = 0;
  ~Impl() {
    if (mapped) gst_video_frame_unmap(&vframe);
    if (sample != nullptr) gst_sample_unref(sample);
  }
};

VideoFrame::VideoFrame(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
VideoFrame::~VideoFrame() = default;
PlaneView VideoFrame::plane() const { return impl_->plane; }
int64_t VideoFrame::index() const { return impl_->index; }
int64_t VideoFrame::pts_ns() const { return impl_->pts_ns; }
int64_t VideoFrame::capture_steady_ns() const { return impl_->capture_ns; }
int64_t VideoFrame::dropped_before() const { return impl_->dropped; }

// ---- the source ----

struct Pending {
  GstSample* sample = nullptr;
  int64_t index = 0, pts_ns = -1, capture_ns = 0;
};

struct VideoSource::State {
  std::string spec;
  VideoSourceOptions options;
  SourceSpec parsed;
  GstElement* pipeline = nullptr;
  GstElement* convert = nullptr;
  internal::BusWatch bus;  // its mutex and condition guard everything below as well
  std::deque<Pending> queue;
  bool live = false;       // mailbox mode (live, or a realtime file)
  bool sink_eos = false, stop = false, done = false;
  int64_t produced = 0, dropped_total = 0, dropped_pending = 0;
  bool linked = false;     // decodebin's video pad found
  SourceInfo info;

  ~State() {
    {
      std::lock_guard<std::mutex> lock(bus.mu);
      stop = true;
      bus.cv.notify_all();
    }
    internal::StopAndUnref(pipeline);
    for (Pending& p : queue) gst_sample_unref(p.sample);
  }
  std::string Who() const { return options.option + " " + Quoted(spec); }
};

namespace {

GstFlowReturn OnNewSample(GstAppSink* sink, gpointer user) {
  auto* s = static_cast<VideoSource::State*>(user);
  GstSample* sample = gst_app_sink_pull_sample(sink);
  if (sample == nullptr) return GST_FLOW_EOS;
  Pending p;
  p.sample = sample;
  GstBuffer* buf = gst_sample_get_buffer(sample);
  const GstSegment* seg = gst_sample_get_segment(sample);
  GstClockTime running = GST_CLOCK_TIME_NONE;
  if (buf != nullptr && seg != nullptr && GST_BUFFER_PTS_IS_VALID(buf)) {
    running = gst_segment_to_running_time(seg, GST_FORMAT_TIME, GST_BUFFER_PTS(buf));
  }
  p.pts_ns = GST_CLOCK_TIME_IS_VALID(running) ? static_cast<int64_t>(running) : -1;
  std::unique_lock<std::mutex> lock(s->bus.mu);
  // Live: the buffer's running time plus the base time is when it was captured, on the
  // pipeline clock (the monotonic system clock, forced in Open, = std::chrono::steady_clock).
  if (s->live && GST_CLOCK_TIME_IS_VALID(running)) {
    p.capture_ns = static_cast<int64_t>(gst_element_get_base_time(s->pipeline) + running);
  } else {
    p.capture_ns = SteadyNowNs();
  }
  if (s->stop) {
    gst_sample_unref(sample);
    return GST_FLOW_FLUSHING;
  }
  if (s->live) {
    // The newest frame wins: the one still waiting gives way and is counted.
    while (!s->queue.empty()) {
      gst_sample_unref(s->queue.front().sample);
      s->queue.pop_front();
      ++s->dropped_pending;
      ++s->dropped_total;
    }
  } else {
    // Files: back-pressure on the decoder, nothing dropped.
    s->bus.cv.wait(lock, [&] {
      return s->stop || s->queue.size() < static_cast<size_t>(s->options.queue_frames);
    });
    if (s->stop) {
      gst_sample_unref(sample);
      return GST_FLOW_FLUSHING;
    }
  }
  p.index = s->produced++;
  s->queue.push_back(p);
  s->bus.cv.notify_all();
  return GST_FLOW_OK;
}

void OnEos(GstAppSink*, gpointer user) {
  auto* s = static_cast<VideoSource::State*>(user);
  std::lock_guard<std::mutex> lock(s->bus.mu);
  s->sink_eos = true;
  s->bus.cv.notify_all();
}

// decodebin / uridecodebin: the first video pad goes to videoconvert; others (audio, subtitles)
// stay unlinked and are ignored.
void OnPadAdded(GstElement*, GstPad* pad, gpointer user) {
  auto* s = static_cast<VideoSource::State*>(user);
  GstCaps* caps = gst_pad_get_current_caps(pad);
  if (caps == nullptr) caps = gst_pad_query_caps(pad, nullptr);
  bool video = false;
  if (caps != nullptr && gst_caps_get_size(caps) > 0) {
    const char* name = gst_structure_get_name(gst_caps_get_structure(caps, 0));
    video = g_str_has_prefix(name, "video/");
  }
  if (caps != nullptr) gst_caps_unref(caps);
  if (!video) return;
  std::lock_guard<std::mutex> lock(s->bus.mu);
  if (s->linked) return;
  GstPad* sink = gst_element_get_static_pad(s->convert, "sink");
  if (gst_pad_link(pad, sink) == GST_PAD_LINK_OK) s->linked = true;
  gst_object_unref(sink);
}

// The caps of a sample as a video info; DataLoss naming the source unless it is the format
// asked for and within max_frame_bytes.
Status InfoOf(const VideoSource::State& s, GstSample* sample, GstVideoInfo* info) {
  GstCaps* caps = gst_sample_get_caps(sample);
  if (caps == nullptr || !gst_video_info_from_caps(info, caps)) {
    return DataLossError(s.Who() + ": a frame without video caps");
  }
  const GstVideoFormat want =
      s.options.format == PixelFormat::kGrey8 ? GST_VIDEO_FORMAT_GRAY8 : GST_VIDEO_FORMAT_RGB;
  if (GST_VIDEO_INFO_FORMAT(info) != want) {
    return DataLossError(s.Who() + ": a frame in format " +
                         gst_video_format_to_string(GST_VIDEO_INFO_FORMAT(info)));
  }
  const int64_t bytes = int64_t{GST_VIDEO_INFO_PLANE_STRIDE(info, 0)} * GST_VIDEO_INFO_HEIGHT(info);
  if (GST_VIDEO_INFO_WIDTH(info) < 1 || GST_VIDEO_INFO_HEIGHT(info) < 1 ||
      bytes > s.options.max_frame_bytes) {
    return DataLossError(s.Who() + ": frames of " + std::to_string(GST_VIDEO_INFO_WIDTH(info)) +
                         "x" + std::to_string(GST_VIDEO_INFO_HEIGHT(info)) + " (" +
                         std::to_string(bytes) + " bytes) are over the limit of " +
                         std::to_string(s.options.max_frame_bytes) + " bytes");
  }
  return Status::Ok();
}

}  // namespace

VideoSource::VideoSource(std::unique_ptr<State> state) : state_(std::move(state)) {}
VideoSource::~VideoSource() = default;

Result<std::unique_ptr<VideoSource>> VideoSource::Open(const std::string& spec,
                                                       const VideoSourceOptions& options) {
  const std::string who = options.option + " " + Quoted(spec);
  if (options.format != PixelFormat::kRgb8 && options.format != PixelFormat::kGrey8) {
    return InvalidArgumentError(who + ": the format must be RGB or grey");
  }
  if (options.queue_frames < 1 || options.queue_frames > 16) {
    return InvalidArgumentError(who + ": queue_frames must be in [1, 16], got " +
                                std::to_string(options.queue_frames));
  }
  if (options.timeout_ms < 1 || options.max_frame_bytes < 1) {
    return InvalidArgumentError(who + ": timeout_ms and max_frame_bytes must be >= 1");
  }
  auto parsed = ParseSourceSpec(spec, options.option);
  if (!parsed.ok()) return parsed.status();
  if (parsed->kind == SourceKind::kFile) {
    struct stat st {};
    if (::stat(parsed->target.c_str(), &st) != 0) {
      return NotFoundError(who + ": no such file");
    }
    // A FIFO or a device would block filesrc or never end: only regular files are read.
    if (!S_ISREG(st.st_mode)) return DataLossError(who + ": not a regular file");
  }
  PARVIS_RETURN_IF_ERROR(internal::EnsureGstInit());

  auto state = std::make_unique<State>();
  State& s = *state;
  s.spec = spec;
  s.options = options;
  s.parsed = *parsed;
  s.pipeline = gst_pipeline_new("parvis-source");
  // One clock for every source of the process (live stereo pairs compare capture times), and
  // the one std::chrono::steady_clock reads.
  GstClock* clock = gst_system_clock_obtain();
  g_object_set(clock, "clock-type", GST_CLOCK_TYPE_MONOTONIC, nullptr);
  gst_pipeline_use_clock(GST_PIPELINE(s.pipeline), clock);
  gst_object_unref(clock);

  auto convert = MakeElement("videoconvert");
  auto filter = MakeElement("capsfilter");
  auto sink = MakeElement("appsink");
  for (const auto* e : {&convert, &filter, &sink}) {
    if (!e->ok()) return e->status();
  }
  s.convert = *convert;
  gst_bin_add_many(GST_BIN(s.pipeline), *convert, *filter, *sink, nullptr);
  GstCaps* caps = gst_caps_new_simple(
      "video/x-raw", "format", G_TYPE_STRING,
      options.format == PixelFormat::kGrey8 ? "GRAY8" : "RGB", nullptr);
  g_object_set(*filter, "caps", caps, nullptr);
  gst_caps_unref(caps);
  if (!gst_element_link_many(*convert, *filter, *sink, nullptr)) {
    return InternalError(who + ": cannot link videoconvert to the appsink");
  }
  GstAppSinkCallbacks callbacks{};
  callbacks.new_sample = OnNewSample;
  callbacks.eos = OnEos;
  gst_app_sink_set_callbacks(GST_APP_SINK(*sink), &callbacks, &s, nullptr);
  // The callback takes every sample at once: appsink's own queue never holds more than one.
  g_object_set(*sink, "max-buffers", 1u, "drop", FALSE, "sync", FALSE, "enable-last-sample",
               FALSE, nullptr);

  switch (s.parsed.kind) {
    case SourceKind::kFile:
    case SourceKind::kV4l2: {
      const bool file = s.parsed.kind == SourceKind::kFile;
      auto src = MakeElement(file ? "filesrc" : "v4l2src");
      if (!src.ok()) return src.status();
      auto decode = MakeElement("decodebin");
      if (!decode.ok()) {
        gst_object_unref(*src);
        return decode.status();
      }
      // A property, never a description: no byte of the name is parsed.
      g_object_set(*src, file ? "location" : "device", s.parsed.target.c_str(), nullptr);
      gst_bin_add_many(GST_BIN(s.pipeline), *src, *decode, nullptr);
      gst_element_link(*src, *decode);
      g_signal_connect(*decode, "pad-added", G_CALLBACK(OnPadAdded), &s);
      break;
    }
    case SourceKind::kRtsp: {
      auto decode = MakeElement("uridecodebin");
      if (!decode.ok()) return decode.status();
      g_object_set(*decode, "uri", s.parsed.target.c_str(), nullptr);
      gst_bin_add(GST_BIN(s.pipeline), *decode);
      g_signal_connect(*decode, "pad-added", G_CALLBACK(OnPadAdded), &s);
      break;
    }
    case SourceKind::kDescription: {
      // "DESCRIPTION ! identity": a trailing caps filter ("videotestsrc ! video/x-raw,...")
      // is a link filter and needs an element after it. The description comes from the
      // command line, never from a file.
      const std::string desc = s.parsed.target + " ! identity name=parvis_tail silent=true";
      GError* err = nullptr;
      GstElement* bin = gst_parse_bin_from_description_full(
          desc.c_str(), TRUE, nullptr, GST_PARSE_FLAG_FATAL_ERRORS, &err);
      if (bin == nullptr || err != nullptr) {
        if (bin != nullptr) gst_object_unref(bin);
        return InvalidArgumentError(who + ": the pipeline description does not parse: " +
                                    internal::TakeErrorText(err));
      }
      gst_bin_add(GST_BIN(s.pipeline), bin);
      GstPad* pad = gst_element_get_static_pad(bin, "src");
      if (pad == nullptr) {
        return InvalidArgumentError(who + ": the description has no free source pad to read "
                                    "frames from (it must not end in a sink)");
      }
      gst_object_unref(pad);
      if (!gst_element_link(bin, *convert)) {
        return InvalidArgumentError(who + ": the description's output cannot be converted to "
                                    "video (is it raw video?)");
      }
      s.linked = true;
      break;
    }
  }
  s.bus.Attach(s.pipeline);

  // PAUSED tells a live source (no preroll) from a file; the mode is fixed before PLAYING.
  const GstStateChangeReturn paused = gst_element_set_state(s.pipeline, GST_STATE_PAUSED);
  s.live = paused == GST_STATE_CHANGE_NO_PREROLL || s.parsed.kind == SourceKind::kV4l2 ||
           s.parsed.kind == SourceKind::kRtsp;
  const bool mailbox = s.live || options.realtime;
  // Realtime files are paced by the sink against the clock; live sources come at their rate.
  if (options.realtime && !s.live) g_object_set(*sink, "sync", TRUE, nullptr);
  {
    std::lock_guard<std::mutex> lock(s.bus.mu);
    s.live = mailbox;
  }
  s.info.live = mailbox;
  s.info.format = options.format;
  if (paused != GST_STATE_CHANGE_FAILURE) gst_element_set_state(s.pipeline, GST_STATE_PLAYING);

  // Wait for the first frame, an error, the end, or the timeout.
  std::unique_lock<std::mutex> lock(s.bus.mu);
  const bool woke = s.bus.cv.wait_for(lock, std::chrono::milliseconds(options.timeout_ms), [&] {
    return !s.queue.empty() || s.bus.error || s.sink_eos || s.bus.eos ||
           paused == GST_STATE_CHANGE_FAILURE;
  });
  if (s.queue.empty()) {
    const bool file = s.parsed.kind == SourceKind::kFile;
    if (s.bus.error || paused == GST_STATE_CHANGE_FAILURE) {
      const std::string why = s.bus.error ? s.bus.message : "the pipeline could not start";
      if (file) return DataLossError(who + ": not a video GStreamer can decode: " + why);
      return UnavailableError(who + ": cannot start: " + why);
    }
    if (!woke) {
      return UnavailableError(who + ": no frame within " + std::to_string(options.timeout_ms) +
                              " ms");
    }
    if (file) return DataLossError(who + ": holds no video frames");
    return UnavailableError(who + ": ended before its first frame");
  }
  GstVideoInfo vinfo;
  PARVIS_RETURN_IF_ERROR(InfoOf(s, s.queue.front().sample, &vinfo));
  s.info.width = GST_VIDEO_INFO_WIDTH(&vinfo);
  s.info.height = GST_VIDEO_INFO_HEIGHT(&vinfo);
  if (GST_VIDEO_INFO_FPS_N(&vinfo) > 0 && GST_VIDEO_INFO_FPS_D(&vinfo) > 0) {
    s.info.fps = static_cast<double>(GST_VIDEO_INFO_FPS_N(&vinfo)) / GST_VIDEO_INFO_FPS_D(&vinfo);
  }
  lock.unlock();
  return std::unique_ptr<VideoSource>(new VideoSource(std::move(state)));
}

Result<std::shared_ptr<const VideoFrame>> VideoSource::Next() {
  State& s = *state_;
  std::unique_lock<std::mutex> lock(s.bus.mu);
  if (s.done) return std::shared_ptr<const VideoFrame>();
  const bool woke = s.bus.cv.wait_for(lock, std::chrono::milliseconds(s.options.timeout_ms), [&] {
    return !s.queue.empty() || s.bus.error || s.sink_eos || s.bus.eos || s.stop;
  });
  if (s.stop) return std::shared_ptr<const VideoFrame>();
  if (s.queue.empty()) {
    s.done = true;
    if (s.bus.error) {
      return IoError(s.Who() + ": the source failed after " + std::to_string(s.produced) +
                     " frames: " + s.bus.message);
    }
    if (!woke) {
      return UnavailableError(s.Who() + ": no frame for " + std::to_string(s.options.timeout_ms) +
                              " ms");
    }
    return std::shared_ptr<const VideoFrame>();
  }
  Pending p = s.queue.front();
  s.queue.pop_front();
  const int64_t dropped = s.dropped_pending;
  s.dropped_pending = 0;
  s.bus.cv.notify_all();  // a decoder waiting for room
  lock.unlock();

  auto impl = std::make_unique<VideoFrame::Impl>();
  impl->sample = p.sample;  // owned by the frame from here on
  impl->index = p.index;
  impl->pts_ns = p.pts_ns;
  impl->capture_ns = p.capture_ns;
  impl->dropped = dropped;
  GstVideoInfo vinfo;
  Status st = InfoOf(s, p.sample, &vinfo);
  if (st.ok() && (GST_VIDEO_INFO_WIDTH(&vinfo) != s.info.width ||
                  GST_VIDEO_INFO_HEIGHT(&vinfo) != s.info.height)) {
    st = DataLossError(s.Who() + ": frame " + std::to_string(p.index) + " is " +
                       std::to_string(GST_VIDEO_INFO_WIDTH(&vinfo)) + "x" +
                       std::to_string(GST_VIDEO_INFO_HEIGHT(&vinfo)) +
                       " but the stream started with " + std::to_string(s.info.width) + "x" +
                       std::to_string(s.info.height) + "; every frame must have one size");
  }
  GstBuffer* buf = gst_sample_get_buffer(p.sample);
  if (st.ok() && (buf == nullptr ||
                  !gst_video_frame_map(&impl->vframe, &vinfo, buf, GST_MAP_READ))) {
    st = DataLossError(s.Who() + ": frame " + std::to_string(p.index) + " cannot be mapped");
  }
  if (!st.ok()) {
    std::lock_guard<std::mutex> relock(s.bus.mu);
    s.done = true;
    return st;
  }
  impl->mapped = true;
  const auto* data = static_cast<const uint8_t*>(GST_VIDEO_FRAME_PLANE_DATA(&impl->vframe, 0));
  const ptrdiff_t stride = GST_VIDEO_FRAME_PLANE_STRIDE(&impl->vframe, 0);
  if (s.options.format == PixelFormat::kGrey8) {
    impl->plane = PlaneView::Grey(ImageView<const uint8_t>(data, s.info.width, s.info.height, stride));
  } else {
    impl->plane = PlaneView::Rgb(ImageView<const Rgb8>(reinterpret_cast<const Rgb8*>(data),
                                                       s.info.width, s.info.height, stride));
  }
  return std::shared_ptr<const VideoFrame>(std::make_shared<VideoFrame>(std::move(impl)));
}

void VideoSource::Stop() {
  std::lock_guard<std::mutex> lock(state_->bus.mu);
  state_->stop = true;
  state_->bus.cv.notify_all();
}

const SourceInfo& VideoSource::info() const { return state_->info; }
const std::string& VideoSource::spec() const { return state_->spec; }
int64_t VideoSource::dropped_frames() const {
  std::lock_guard<std::mutex> lock(state_->bus.mu);
  return state_->dropped_total;
}

}  // namespace parvis::video
