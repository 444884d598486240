#include "parvis/core/file_write.h"

#include "core/errno_text.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace parvis {
namespace {

using internal::ErrnoText;

// Unique enough across threads and processes; O_EXCL makes a collision a retry, not a clash.
std::string TempSuffix() {
  static std::atomic<uint64_t> counter{0};
  uint64_t x = counter.fetch_add(1, std::memory_order_relaxed) * 0x9e3779b97f4a7c15ull;
  x ^= static_cast<uint64_t>(::getpid()) << 32;
  x ^= static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
  // splitmix64 finaliser: spreads the bits so names look random and rarely share a prefix.
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  x ^= x >> 31;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(x));
  return buf;
}

}  // namespace

Status WriteFileAtomic(const std::string& path, const std::string& bytes) {
  if (path.empty()) return InvalidArgumentError("WriteFileAtomic: path is empty");
  std::string tmp;
  int fd = -1;
  int err = 0;
  for (int attempt = 0; attempt < 16 && fd < 0; ++attempt) {
    tmp = path + ".tmp." + TempSuffix();
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    err = errno;
    if (fd < 0 && err != EEXIST) break;
  }
  if (fd < 0) {
    return IoError(path + ": cannot create the temporary file " + tmp + ": " + ErrnoText(err));
  }
  auto fail = [&](const char* step) {
    const int e = errno;
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    return IoError(path + ": " + step + " failed: " + ErrnoText(e));
  };
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail("write");
    }
    done += static_cast<size_t>(n);
  }
  // Without fsync a crash soon after the rename can leave an empty file under the final name.
  if (::fsync(fd) != 0) return fail("fsync");
  const int rc = ::close(fd);
  fd = -1;
  if (rc != 0) return fail("close");
  if (::rename(tmp.c_str(), path.c_str()) != 0) return fail("rename");
  return Status::Ok();
}

}  // namespace parvis
