// Where `parvis run` gets its frames: one FrameSource interface with two implementations, the
// folders of image files here (FolderSource over FrameReader: the input layouts, and a reader
// thread that decodes frames ahead of the frame loop so file I/O does not land inside a frame's
// time) and the GStreamer inputs in run/video_input.h.
//
//   std::unique_ptr<parvis::cli::FrameSource> src = ...;   // FolderSource or OpenVideoInput
//   for (;;) {
//     auto f = src->Next();                    // Result<optional<SourceFrame>>; nullopt = end
//     if (!f.ok() || !*f) break;
//     loop.Push((*f)->view);                   // valid while (*f)->keep lives
//   }
//
//   auto input = parvis::cli::DiscoverInput("data/middlebury/tsukuba");    // Result<InputLayout>
//   parvis::cli::FrameReader reader(*input, {.loop = true, .max_frames = 100});
//   for (;;) {
//     auto f = reader.Next();                  // Result<shared_ptr<const Frame>>; null = end
//     if (!f.ok()) { /* names the file that failed; frames before it were delivered */ }
//     if (!*f) break;
//   }
//
// Layouts (docs/run.md): a scene folder (left.* and right.*: one stereo pair, repeated with
// --loop), a folder of stereo frames (left/ and right/ subfolders, paired in sorted name order),
// or a folder of mono frames (the image files in it, sorted by name). Image files: .png, .jpg,
// .jpeg, .ppm, .pgm, .pnm (any case).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "parvis/core/status.h"
#include "parvis/runtime/clock.h"
#include "pipeline.h"

namespace parvis::cli {

enum class InputKind { kScene, kStereoSequence, kMonoSequence };
const char* InputKindName(InputKind k);  // "scene", "stereo frames", "mono frames"

struct InputLayout {
  InputKind kind = InputKind::kScene;
  std::string path;                  // the folder given
  std::vector<std::string> left;     // stereo: left files; mono: the frames
  std::vector<std::string> right;    // stereo: right files (same count); mono: empty
  std::optional<int> meta_max_disp;  // `max_disp` of PATH/meta.json, where present
  bool stereo() const { return kind != InputKind::kMonoSequence; }
  size_t size() const { return left.size(); }
};

// Looks at `path` and finds the frames. Errors: NotFound (missing, or not a folder),
// InvalidArgument (no frames; left/ and right/ with different counts; a scene folder with only
// one of left/right), DataLoss (meta.json unreadable or its max_disp not an integer).
Result<InputLayout> DiscoverInput(const std::string& path);

struct FrameReaderOptions {
  bool loop = false;          // start again after the last frame
  int64_t max_frames = 0;     // stop after this many frames; 0 = no limit (without loop: all)
  int queue_frames = 3;       // decoded frames kept ready ahead of the loop, >= 1
};

// Decodes frames on its own thread into a bounded queue. Every frame is checked: left and right
// of a pair must have the same size, and every frame the size of the first. A scene folder is
// decoded once and handed out again on each repeat (nothing left to read). A sequence is read
// file by file on every pass.
// Thread-safety: Next() from one thread (the frame loop); the destructor stops the reader.
class FrameReader {
 public:
  FrameReader(InputLayout input, FrameReaderOptions options);
  ~FrameReader();
  FrameReader(const FrameReader&) = delete;
  FrameReader& operator=(const FrameReader&) = delete;

  // The next frame in order; nullptr at the end of the stream. An error (unreadable, corrupt or
  // mismatched frame, naming the file) comes after every frame before it and ends the stream.
  Result<std::shared_ptr<const Frame>> Next();
  // Stops the reader thread early (frames already queued are dropped).
  void Stop();

 private:
  void ReadLoop();
  Result<std::shared_ptr<const Frame>> ReadFrame(size_t file_index, int64_t frame_index);

  InputLayout input_;
  FrameReaderOptions options_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Result<std::shared_ptr<const Frame>>> queue_;
  bool done_ = false;     // the reader has pushed its last item
  bool stop_ = false;     // the consumer wants it to stop
  bool failed_ = false;   // an error was handed out; Next() then returns the end
  std::optional<std::pair<int, int>> size_;  // width, height of the first frame
  std::thread thread_;
};

// Checks a decoded pair: same size, and (where `expected` is given) the stream's size.
// InvalidArgument naming both files and sizes.
Status CheckFrameSize(const Frame& f, const std::string& right_name,
                      const std::optional<std::pair<int, int>>& expected);

// One frame of a FrameSource: `view` is valid while `keep` lives.
struct SourceFrame {
  FrameView view;
  std::shared_ptr<const void> keep;
  std::optional<int64_t> pts_ns;  // the stream's own timestamp (video inputs), for --out-video
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame; nullopt at the end. An error comes after every frame before it and ends
  // the stream.
  virtual Result<std::optional<SourceFrame>> Next() = 0;
  virtual void Stop() = 0;  // from the loop's thread: no more frames are wanted
  // A live source drops what is not taken: take a frame only once its slot has come.
  virtual bool live() const { return false; }
  // Capture times from here on are given on `clock` (FrameView::capture_ns).
  virtual void UseClock(rtm::Clock& clock) { (void)clock; }
};

// The folder layouts above through a FrameReader (behaviour as FrameReader's).
class FolderSource final : public FrameSource {
 public:
  FolderSource(InputLayout input, FrameReaderOptions options)
      : reader_(std::move(input), options) {}
  Result<std::optional<SourceFrame>> Next() override;
  void Stop() override { reader_.Stop(); }

 private:
  FrameReader reader_;
};

// True for a spec that names a video source by its form ("gst:..." or "scheme://...").
bool HasVideoScheme(const std::string& spec);

}  // namespace parvis::cli
