#include "parvis/core/file_read.h"

#include "core/errno_text.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <algorithm>
#include <cstring>
#include <new>

namespace parvis {
namespace {

using internal::ErrnoText;

const char* FileTypeName(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

}  // namespace

Result<std::string> ReadFileBounded(const std::string& path, uint64_t max_bytes,
                                    std::string_view what) {
  const std::string kind(what);
  if (path.empty()) return InvalidArgumentError("the " + kind + " path is empty");
  // O_NONBLOCK: opening a FIFO with no writer must not block before fstat can refuse it.
  Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY));
  if (fd.get() < 0) {
    const int err = errno;
    if (err == ENOENT) return NotFoundError(path + ": not found");
    if (err == ENOTDIR) {
      return NotFoundError(path + ": not found (a component of the path is not a directory)");
    }
    return IoError(path + ": cannot open the " + kind + " for reading: " + ErrnoText(err));
  }
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) {
    return IoError(path + ": cannot stat the " + kind + ": " + ErrnoText(errno));
  }
  if (!S_ISREG(st.st_mode)) {
    return InvalidArgumentError(path + ": is " + FileTypeName(st.st_mode) + "; the " + kind +
                                " must be a regular file");
  }
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  if (size > max_bytes) {
    return InvalidArgumentError(path + ": the " + kind + " is " + std::to_string(size) +
                                " bytes, more than the " + std::to_string(max_bytes) +
                                "-byte limit");
  }
  // A regular file never blocks, but clear O_NONBLOCK anyway so reads follow the usual rules.
  const int flags = ::fcntl(fd.get(), F_GETFL);
  if (flags >= 0) (void)::fcntl(fd.get(), F_SETFL, flags & ~O_NONBLOCK);
  std::string data;
  try {
    data.resize(static_cast<size_t>(size) + 1);
  } catch (const std::bad_alloc&) {
    return IoError(path + ": out of memory reading the " + kind + " (" + std::to_string(size) +
                   " bytes)");
  }
  size_t got = 0;
  for (;;) {
    if (got == data.size()) {
      // The file grew past its stat size: allow growth up to the cap, one more byte at a time
      // of the cap, so the cap still holds.
      if (got > max_bytes) break;
      try {
        data.resize(std::min<uint64_t>(max_bytes + 1, got + (uint64_t{1} << 16)));
      } catch (const std::bad_alloc&) {
        return IoError(path + ": out of memory reading the " + kind);
      }
    }
    const ssize_t n = ::read(fd.get(), data.data() + got, data.size() - got);
    if (n < 0) {
      if (errno == EINTR) continue;
      return IoError(path + ": read failed: " + ErrnoText(errno));
    }
    if (n == 0) break;
    got += static_cast<size_t>(n);
  }
  if (got > max_bytes) {
    return InvalidArgumentError(path + ": the " + kind + " grew past the " +
                                std::to_string(max_bytes) + "-byte limit while being read");
  }
  data.resize(got);
  return data;
}

}  // namespace parvis
