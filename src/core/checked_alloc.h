// Internal (not installed): checked sizes and checked aligned allocations for kernel scratch.
//
//   size_t floats = 0;
//   if (!CheckedMulSize({stride, h, 13}, &floats)) return InternalError("...: size overflows");
//   hwy::AlignedFreeUniquePtr<float[]> planes;
//   PARVIS_RETURN_IF_ERROR(AllocateAlignedChecked(floats, "StereoCvf guide planes", &planes));
//
// hwy::AllocateAligned returns null when memory runs out (or the byte count overflows); a
// kernel that writes through that pointer crashes. Every kernel allocation goes through
// AllocateAlignedChecked, which turns the null into
//   Internal: "<what>: out of memory allocating N bytes"
// so an oversized input under a memory limit is an error the caller can report, not SIGSEGV.
#pragma once

#include <hwy/aligned_allocator.h>

#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <string>

#include "parvis/core/status.h"

namespace parvis::internal {

// *out = the product of `factors`; false (and *out unchanged) when it does not fit size_t.
inline bool CheckedMulSize(std::initializer_list<size_t> factors, size_t* out) {
  size_t p = 1;
  for (size_t f : factors) {
    if (__builtin_mul_overflow(p, f, &p)) return false;
  }
  *out = p;
  return true;
}

// *out = a + b; false (and *out unchanged) when it does not fit size_t.
inline bool CheckedAddSize(size_t a, size_t b, size_t* out) {
  size_t s = 0;
  if (__builtin_add_overflow(a, b, &s)) return false;
  *out = s;
  return true;
}

inline Status OutOfMemoryError(const std::string& what, size_t items, size_t item_bytes) {
  size_t bytes = 0;
  const std::string amount = CheckedMulSize({items, item_bytes}, &bytes)
                                 ? std::to_string(bytes) + " bytes"
                                 : std::to_string(items) + " x " + std::to_string(item_bytes) +
                                       " bytes (more than the address space)";
  return InternalError(what + ": out of memory allocating " + amount);
}

// Allocates `items` elements (uninitialised) into *out; on failure *out is left as it was.
template <typename T>
Status AllocateAlignedChecked(size_t items, const std::string& what,
                              hwy::AlignedFreeUniquePtr<T[]>* out) {
  auto p = hwy::AllocateAligned<T>(items);
  if (!p) return OutOfMemoryError(what, items, sizeof(T));
  *out = std::move(p);
  return Status::Ok();
}

}  // namespace parvis::internal
