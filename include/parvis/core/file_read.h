// Bounded reads of whole input files: the one way parvis reads a file it did not write.
//
//   auto text = parvis::ReadFileBounded("platform.json", 1 << 20, "platform file");
//   if (!text.ok()) return text.status();  // names the path, the rule and the value
//
// Every byte of an input file may come from an attacker, so before a byte is read the path must
// name a regular file (a FIFO would block forever, /dev/zero never ends, a folder is no file)
// and its size must be at most `max_bytes`; the read itself stops at max_bytes + 1 so a file that
// grows while it is read is refused as well.
//
// Errors (every message starts with the path):
//   NotFound         the path does not exist (also a dangling symbolic link)
//   InvalidArgument  not a regular file ("is a directory", "is a FIFO", ...), or larger than
//                    max_bytes (the message gives the size and the cap)
//   IoError          open or read refused by the system (permission, EIO), out of memory
// Thread-safety: reentrant.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "parvis/core/export.h"
#include "parvis/core/status.h"

namespace parvis {

// Caps used by parvis' own readers (bytes). Inputs larger than these are refused, not truncated.
inline constexpr uint64_t kMaxImageFileBytes = uint64_t{1} << 30;  // PNG/JPEG/PNM/PFM
inline constexpr uint64_t kMaxTextFileBytes = uint64_t{64} << 20;  // CSV, models, schedules
inline constexpr uint64_t kMaxJsonFileBytes = uint64_t{4} << 20;   // meta.json, platform files
inline constexpr uint64_t kMaxSysfsFileBytes = uint64_t{64} << 10;  // one sysfs attribute

// `what` names the kind of file in messages ("image file", "platform file").
PARVIS_API Result<std::string> ReadFileBounded(const std::string& path, uint64_t max_bytes,
                                               std::string_view what);

}  // namespace parvis
