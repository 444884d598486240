// Atomic whole-file writes: the one way parvis writes an output file (images, CSV, JSON).
//
//   PARVIS_RETURN_IF_ERROR(parvis::WriteFileAtomic("trace.csv", csv_text));
//
// The bytes go to "<path>.tmp.<random>" in the same directory (created with O_EXCL), are
// fsync'ed, and the file is renamed over <path>; so a reader never sees a half-written file and
// a failed write leaves nothing behind. Any byte values are written as they are (binary-safe).
//
// Errors (every message starts with the path):
//   InvalidArgument  `path` is empty
//   IoError          the temporary file cannot be created, or write/fsync/close/rename fails
//                    (the message names the step and the system's reason)
// Thread-safety: reentrant; concurrent calls on different paths are safe.
#pragma once

#include <string>

#include "parvis/core/export.h"
#include "parvis/core/status.h"

namespace parvis {

PARVIS_API Status WriteFileAtomic(const std::string& path, const std::string& bytes);

}  // namespace parvis
