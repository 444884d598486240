// Helpers shared by the libFuzzer targets in fuzz/ (docs/fuzzing.md).
//
// A target calls one parser on the fuzzer's bytes and checks the parser's contract with
// FUZZ_CHECK: a broken invariant prints what broke and aborts, which libFuzzer reports as a crash
// and saves the input, exactly like a sanitizer report.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "parvis/core/status.h"

#if defined(__has_include)
#if __has_include(<sanitizer/allocator_interface.h>)
#include <sanitizer/allocator_interface.h>
#define PARVIS_FUZZ_HAVE_MALLOC_HOOKS 1
#endif
#endif

#define FUZZ_CHECK(cond, what)                                                          \
  do {                                                                                  \
    if (!(cond)) ::parvis::fuzz::Fail(__FILE__, __LINE__, #cond, std::string(what));    \
  } while (0)

namespace parvis::fuzz {

// Longest error message a parser may produce for a fuzz input (at most a few KiB): messages echo
// untrusted values through QuoteForMessage (64 bytes), so a long message means raw input echoed.
inline constexpr size_t kMaxMessageBytes = 1024;

[[noreturn]] inline void Fail(const char* file, int line, const char* cond,
                              const std::string& what) {
  std::fprintf(stderr, "\n==== parvis fuzz invariant broken at %s:%d\n  check: %s\n  %s\n", file,
               line, cond, what.c_str());
  std::abort();
}

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// PARVIS_FUZZ_LAX_MESSAGES=1 in the environment skips the message-shape checks (length, one
// line), to look past a known message bug for deeper ones; CI and scripts/fuzz.sh never set it.
inline bool LaxMessages() {
  static const bool lax = [] {
    const char* v = std::getenv("PARVIS_FUZZ_LAX_MESSAGES");
    return v != nullptr && std::string_view(v) == "1";
  }();
  return lax;
}

// The contract every failed parse must meet: an error code, a non-empty one-line message of
// bounded length that names the source it was given.
inline void CheckError(const Status& st, std::string_view source) {
  FUZZ_CHECK(!st.ok(), "CheckError on an ok status");
  const std::string& m = st.message();
  FUZZ_CHECK(!m.empty(), "empty error message, code " + std::to_string(static_cast<int>(st.code())));
  FUZZ_CHECK(m.find(source) != std::string::npos,
             "error message does not name the source '" + std::string(source) + "': " + m);
  if (LaxMessages()) return;
  FUZZ_CHECK(m.size() <= kMaxMessageBytes,
             "error message of " + std::to_string(m.size()) + " bytes: " + m.substr(0, 200));
  FUZZ_CHECK(m.find('\n') == std::string::npos,
             "error message spans several lines: " + m.substr(0, 200));
}

// The largest single allocation made while a LargestAllocation object lives (sanitizer malloc
// hooks; 0 where the sanitizer runtime has none). A decoder that allocates for the size a header
// declares before it has seen the data shows up here even when the allocation stays under
// libFuzzer's -malloc_limit_mb (a 161-byte PNG that asks for 1 GB).
class LargestAllocation {
 public:
  LargestAllocation() {
    Install();
    largest_ = 0;
    armed_ = true;
  }
  ~LargestAllocation() { armed_ = false; }
  LargestAllocation(const LargestAllocation&) = delete;
  LargestAllocation& operator=(const LargestAllocation&) = delete;
  size_t bytes() const { return largest_; }

 private:
  static void OnMalloc(const volatile void*, size_t size) {
    if (armed_ && size > largest_) largest_ = size;
  }
  static void OnFree(const volatile void*) {}
  static void Install() {
#ifdef PARVIS_FUZZ_HAVE_MALLOC_HOOKS
    static const bool installed = __sanitizer_install_malloc_and_free_hooks(OnMalloc, OnFree) > 0;
    (void)installed;
#endif
  }
  static inline bool armed_ = false;  // the targets are single-threaded
  static inline size_t largest_ = 0;
};

}  // namespace parvis::fuzz
