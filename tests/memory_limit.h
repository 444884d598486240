// Test helper: run a call with the address space capped, inside a gtest death-test child.
//
//   EXPECT_EXIT(parvis::testing::ExitWithStatusUnderMemoryLimit(
//                   256 << 20, [&] { return ReadImage(path).status(); }),
//               ::testing::ExitedWithCode(0), "DataLoss: .*1032:1");
//
// The child (re-executed with death_test_style "threadsafe", so no other thread's lock is
// inherited) lowers its soft RLIMIT_AS to its current size plus `extra_bytes`, runs `body`,
// prints "status: <Status::ToString()>" to stderr and exits 0 if `body` failed, 1 if it
// succeeded (ExitWithCodeUnderMemoryLimit: `body` returns the exit code itself). A crash (SIGSEGV
// from a null allocation, SIGABRT from an uncaught bad_alloc) or an allocation above the cap that
// is not turned into an error fails the EXPECT_EXIT. The soft limit is lowered, not the hard one,
// so `body` may raise it again (RaiseMemoryLimit).
//
// Under AddressSanitizer/ThreadSanitizer the shadow memory reserves terabytes of address space,
// and qemu-user does not apply RLIMIT_AS: there PARVIS_MEMORY_LIMIT_TESTS is 0 and the tests are
// not compiled in (wrap each in `#if PARVIS_MEMORY_LIMIT_TESTS`). Anywhere else where the cap
// does not hold, MemoryLimitUsable() is false and the tests skip themselves, naming
// MemoryLimitUnusableReason(); CI fails on that skip.
#pragma once

#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>

namespace parvis::testing {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define PARVIS_ADDRESS_SPACE_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define PARVIS_ADDRESS_SPACE_SANITIZER 1
#endif
#endif
#ifndef PARVIS_ADDRESS_SPACE_SANITIZER
#define PARVIS_ADDRESS_SPACE_SANITIZER 0
#endif
inline constexpr bool kAddressSpaceSanitizer = PARVIS_ADDRESS_SPACE_SANITIZER;

// 0 where RLIMIT_AS is known not to cap allocations: a sanitizer build, or a cross build whose
// tests run under qemu-user (CMake defines PARVIS_CLI_EMULATOR there).
#if PARVIS_ADDRESS_SPACE_SANITIZER || defined(PARVIS_CLI_EMULATOR)
#define PARVIS_MEMORY_LIMIT_TESTS 0
#else
#define PARVIS_MEMORY_LIMIT_TESTS 1
#endif

// VmSize of this process in bytes (0 if /proc is unreadable).
inline uint64_t AddressSpaceBytes() {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == "VmSize:") {
      uint64_t kib = 0;
      in >> kib;
      return kib * 1024;
    }
    std::string rest;
    std::getline(in, rest);
  }
  return 0;
}

// Soft RLIMIT_AS = current size + extra_bytes; false if it could not be set.
inline bool LimitMemoryGrowth(uint64_t extra_bytes) {
  const uint64_t now = AddressSpaceBytes();
  rlimit rl{};
  if (now == 0 || ::getrlimit(RLIMIT_AS, &rl) != 0) return false;
  rl.rlim_cur = now + extra_bytes;
  return ::setrlimit(RLIMIT_AS, &rl) == 0;
}

// Soft RLIMIT_AS back to the hard limit.
inline bool RaiseMemoryLimit() {
  rlimit rl{};
  if (::getrlimit(RLIMIT_AS, &rl) != 0) return false;
  rl.rlim_cur = rl.rlim_max;
  return ::setrlimit(RLIMIT_AS, &rl) == 0;
}

// Why RLIMIT_AS cannot cap this process's allocations here, or "" where it can. Probed once:
// the soft limit is set to the current size + 64 MiB, a 512 MiB mapping must then fail, and the
// limit is restored. qemu-user accepts setrlimit(RLIMIT_AS) but does not apply it (the limit
// would bind the emulator itself), so the ARM tests under emulation see the probe's mapping
// succeed. Tests that need the cap skip themselves with this reason.
inline const std::string& MemoryLimitUnusableReason() {
  static const std::string reason = [] () -> std::string {
    if (kAddressSpaceSanitizer) {
      return "RLIMIT_AS is unusable under ASan/TSan/MSan (shadow memory reserves terabytes)";
    }
    constexpr size_t kProbeBytes = size_t{512} << 20;
    rlimit before{};
    if (::getrlimit(RLIMIT_AS, &before) != 0) return "getrlimit(RLIMIT_AS) failed";
    if (!LimitMemoryGrowth(uint64_t{64} << 20)) return "setrlimit(RLIMIT_AS) failed";
    void* p = ::mmap(nullptr, kProbeBytes, PROT_NONE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE,
                     -1, 0);
    const bool enforced = p == MAP_FAILED;
    if (!enforced) ::munmap(p, kProbeBytes);
    if (::setrlimit(RLIMIT_AS, &before) != 0) return "setrlimit(RLIMIT_AS) could not be restored";
    return enforced ? std::string()
                    : "RLIMIT_AS is not enforced here (a 512 MiB mapping above the limit "
                      "succeeded; qemu-user ignores the limit)";
  }();
  return reason;
}

inline bool MemoryLimitUsable() { return MemoryLimitUnusableReason().empty(); }

// Runs `body` (returning the exit code) under the cap, then _exits with that code.
template <typename F>
[[noreturn]] void ExitWithCodeUnderMemoryLimit(uint64_t extra_bytes, F body) {
  if (!LimitMemoryGrowth(extra_bytes)) {
    std::fprintf(stderr, "setrlimit(RLIMIT_AS) failed\n");
    std::fflush(stderr);
    ::_exit(3);
  }
  const int code = body();
  std::fflush(stderr);
  ::_exit(code);
}

template <typename F>
[[noreturn]] void ExitWithStatusUnderMemoryLimit(uint64_t extra_bytes, F body) {
  ExitWithCodeUnderMemoryLimit(extra_bytes, [&] {
    const auto status = body();
    std::fprintf(stderr, "status: %s\n", status.ToString().c_str());
    return status.ok() ? 1 : 0;
  });
}

}  // namespace parvis::testing
