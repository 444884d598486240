#include "run/frame_source.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "parvis/core/file_read.h"
#include "parvis/io/image_io.h"
#include "parvis/stereo/evaluation.h"
#include "parvis/core/message_text.h"

namespace parvis::cli {
namespace {

namespace fs = std::filesystem;

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool IsImageFile(const fs::path& p) {
  static const char* const kExt[] = {".png", ".jpg", ".jpeg", ".ppm", ".pgm", ".pnm"};
  const std::string ext = Lower(p.extension().string());
  return std::any_of(std::begin(kExt), std::end(kExt), [&](const char* e) { return ext == e; });
}

// Regular image files directly in `dir`, sorted bytewise by name (frame_0001 < frame_0002).
std::vector<std::string> ImagesIn(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_regular_file(ec) && IsImageFile(it->path())) out.push_back(it->path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// The first image file of `dir` whose stem is `stem` (left.png, left.ppm, ...).
std::optional<std::string> SceneFile(const fs::path& dir, const std::string& stem) {
  for (const std::string& f : ImagesIn(dir)) {
    if (fs::path(f).stem() == stem) return f;
  }
  return std::nullopt;
}

// max_disp of dir/meta.json when the file exists, parsed by the stereo evaluation's strict
// schema (one meta.json format for `eval stereo` and `run`); a meta.json that is not a regular
// file, too large or invalid is an error, not ignored.
Result<std::optional<int>> ReadMetaMaxDisp(const fs::path& dir) {
  const fs::path meta = dir / "meta.json";
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(meta, ec))) return std::optional<int>();
  Result<std::string> text = ReadFileBounded(meta.string(), kMaxJsonFileBytes, "scene meta file");
  if (!text.ok()) return text.status();
  Result<StereoSceneMeta> parsed = ParseStereoSceneMeta(*text, meta.string());
  if (!parsed.ok()) return parsed.status();
  return std::optional<int>(parsed->max_disp);
}

}  // namespace

const char* InputKindName(InputKind k) {
  switch (k) {
    case InputKind::kScene: return "scene";
    case InputKind::kStereoSequence: return "stereo frames";
    case InputKind::kMonoSequence: return "mono frames";
  }
  return "?";
}

Result<InputLayout> DiscoverInput(const std::string& path) {
  std::error_code ec;
  if (path.empty()) return InvalidArgumentError("--input: the path is empty");
  if (!fs::exists(path, ec)) return NotFoundError("--input " + path + ": does not exist");
  if (!fs::is_directory(path, ec)) {
    return NotFoundError("--input " + path +
                         ": is not a folder (expected a scene folder with left/right images, or "
                         "a folder of frames)");
  }
  InputLayout in;
  in.path = path;
  const fs::path dir(path);
  auto meta = ReadMetaMaxDisp(dir);
  if (!meta.ok()) return meta.status();
  in.meta_max_disp = *meta;

  const auto left_file = SceneFile(dir, "left"), right_file = SceneFile(dir, "right");
  if (left_file || right_file) {
    if (!left_file || !right_file) {
      return InvalidArgumentError("--input " + path + ": a scene folder needs both a left and a "
                                  "right image; found only " +
                                  (left_file ? *left_file : *right_file));
    }
    in.kind = InputKind::kScene;
    in.left = {*left_file};
    in.right = {*right_file};
    return in;
  }
  if (fs::is_directory(dir / "left", ec) || fs::is_directory(dir / "right", ec)) {
    if (!fs::is_directory(dir / "left", ec) || !fs::is_directory(dir / "right", ec)) {
      return InvalidArgumentError("--input " + path + ": stereo frames need both left/ and "
                                  "right/ subfolders; only one exists");
    }
    in.kind = InputKind::kStereoSequence;
    in.left = ImagesIn(dir / "left");
    in.right = ImagesIn(dir / "right");
    if (in.left.size() != in.right.size()) {
      return InvalidArgumentError("--input " + path + ": left/ has " +
                                  std::to_string(in.left.size()) + " frames but right/ has " +
                                  std::to_string(in.right.size()) + "; they must pair up");
    }
    if (in.left.empty()) {
      return InvalidArgumentError("--input " + path + ": left/ and right/ hold no image files "
                                  "(.png .jpg .jpeg .ppm .pgm .pnm)");
    }
    return in;
  }
  in.kind = InputKind::kMonoSequence;
  in.left = ImagesIn(dir);
  if (in.left.empty()) {
    return InvalidArgumentError("--input " + path +
                                ": no frames: expected left/right images (a scene), left/ and "
                                "right/ subfolders, or image files (.png .jpg .jpeg .ppm .pgm "
                                ".pnm)");
  }
  return in;
}

Status CheckFrameSize(const Frame& f, const std::string& right_name,
                      const std::optional<std::pair<int, int>>& expected) {
  const int w = f.left.width(), h = f.left.height();
  if (f.stereo() && (f.right.width() != w || f.right.height() != h)) {
    return InvalidArgumentError("left image " + f.name + " is " + SizeText(w, h) +
                                " but right image " + right_name + " is " +
                                SizeText(f.right.width(), f.right.height()) +
                                "; a stereo pair must have one size");
  }
  if (expected && (expected->first != w || expected->second != h)) {
    return InvalidArgumentError("frame " + f.name + " is " + SizeText(w, h) +
                                " but the stream started with " +
                                SizeText(expected->first, expected->second) +
                                "; every frame must have the same size");
  }
  return Status::Ok();
}

FrameReader::FrameReader(InputLayout input, FrameReaderOptions options)
    : input_(std::move(input)), options_(options) {
  options_.queue_frames = std::max(1, options_.queue_frames);
  thread_ = std::thread([this] { ReadLoop(); });
}

FrameReader::~FrameReader() {
  Stop();
  if (thread_.joinable()) thread_.join();
}

void FrameReader::Stop() {
  std::lock_guard<std::mutex> lock(mu_);
  stop_ = true;
  cv_.notify_all();
}

Result<std::shared_ptr<const Frame>> FrameReader::ReadFrame(size_t file_index,
                                                            int64_t frame_index) {
  auto f = std::make_shared<Frame>();
  f->index = frame_index;
  f->name = input_.left[file_index];
  auto left = ReadRgb8(input_.left[file_index]);
  if (!left.ok()) return left.status();
  f->left = std::move(*left);
  if (input_.stereo()) {
    auto right = ReadRgb8(input_.right[file_index]);
    if (!right.ok()) return right.status();
    f->right = std::move(*right);
  }
  const std::string right_name = input_.stereo() ? input_.right[file_index] : std::string();
  PARVIS_RETURN_IF_ERROR(CheckFrameSize(*f, right_name, size_));
  if (!size_) size_ = std::make_pair(f->left.width(), f->left.height());
  return std::shared_ptr<const Frame>(std::move(f));
}

void FrameReader::ReadLoop() {
  const size_t files = input_.size();
  // A scene is one pair: decode it once; every repeat gets its own copy of the pixels (a memcpy
  // here, off the frame loop), as frames from a camera would arrive in fresh buffers.
  std::shared_ptr<const Frame> scene;
  for (int64_t i = 0;; ++i) {
    if (options_.max_frames > 0 && i >= options_.max_frames) break;
    if (!options_.loop && static_cast<size_t>(i) >= files) break;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] {
        return stop_ || queue_.size() < static_cast<size_t>(options_.queue_frames);
      });
      if (stop_) break;
    }
    Result<std::shared_ptr<const Frame>> item = std::shared_ptr<const Frame>();
    if (input_.kind == InputKind::kScene && scene) {
      auto f = std::make_shared<Frame>();
      f->index = i;
      f->name = scene->name;
      f->left = scene->left.Clone();
      f->right = scene->right.Clone();
      item = std::shared_ptr<const Frame>(std::move(f));
    } else {
      item = ReadFrame(static_cast<size_t>(i) % files, i);
      if (item.ok() && input_.kind == InputKind::kScene) scene = *item;
    }
    const bool failed = !item.ok();
    {
      std::lock_guard<std::mutex> lock(mu_);
      queue_.push_back(std::move(item));
      cv_.notify_all();
    }
    if (failed) break;
  }
  std::lock_guard<std::mutex> lock(mu_);
  done_ = true;
  cv_.notify_all();
}

Result<std::optional<SourceFrame>> FolderSource::Next() {
  auto f = reader_.Next();
  if (!f.ok()) return f.status();
  if (!*f) return std::optional<SourceFrame>();
  return std::optional<SourceFrame>(SourceFrame{(*f)->view(), *f, std::nullopt});
}

bool HasVideoScheme(const std::string& spec) {
  if (spec.rfind("gst:", 0) == 0) return true;
  const size_t sep = spec.find("://");
  if (sep == std::string::npos || sep == 0) return false;
  for (size_t i = 0; i < sep; ++i) {
    const unsigned char c = static_cast<unsigned char>(spec[i]);
    if (!(std::isalpha(c) || (i > 0 && (std::isdigit(c) || c == '+' || c == '-' || c == '.')))) {
      return false;
    }
  }
  return true;
}

Result<std::shared_ptr<const Frame>> FrameReader::Next() {
  std::unique_lock<std::mutex> lock(mu_);
  if (failed_) return std::shared_ptr<const Frame>();
  cv_.wait(lock, [&] { return !queue_.empty() || done_ || stop_; });
  if (queue_.empty()) return std::shared_ptr<const Frame>();
  Result<std::shared_ptr<const Frame>> item = std::move(queue_.front());
  queue_.pop_front();
  if (!item.ok()) failed_ = true;
  cv_.notify_all();
  return item;
}

}  // namespace parvis::cli
