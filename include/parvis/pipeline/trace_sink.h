// Where a paced loop's per-frame records go: a CSV file, a bounded in-memory ring, or a
// callback. The loop itself keeps no per-frame history, so memory stays flat on an endless
// stream whichever sink is used.
//
//   auto csv = parvis::CsvTraceSink::Create("trace.csv");   // Result<unique_ptr<CsvTraceSink>>
//   parvis::RingTraceSink last(1000);                       // the newest 1000 records
//   parvis::CallbackTraceSink cb([](const parvis::FrameRecord& r) { ...; return Status::Ok(); });
//
// CSV (docs/run.md, "Trace CSV"): rows go to <path>.partial, flushed after every frame; Finish
// renames it to <path>, so the final name never holds a half-written trace and a process killed
// outright still leaves every finished frame in the .partial file. Nothing is created before
// the first record: a stream that fails before its first frame leaves no file.
// Thread-safety: a sink has one writer (its loop).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "parvis/core/export.h"
#include "parvis/core/status.h"
#include "parvis/runtime/pacer.h"

namespace parvis {

// One processed frame: the pacer's slot record plus the frame's identity.
struct FrameRecord : rtm::SlotRecord {
  int64_t frame = 0;                   // FrameView::index
  std::string file;                    // FrameView::name
  std::optional<double> near_disp_px;  // content-driven targets: the percentile measured
  int64_t dropped = 0;                 // frames dropped since the last record: by the loop
                                       // (kDropOldest) and by the source (FrameView::dropped)
  std::optional<double> age_ms;        // kernel start minus FrameView::capture_ns; empty when
                                       // the capture time is unknown (0)
};

class PARVIS_API TraceSink {
 public:
  virtual ~TraceSink() = default;
  virtual Status Write(const FrameRecord& record) = 0;
  // The stream ended (normally or not): flush, close, publish. Idempotent.
  virtual Status Finish() { return Status::Ok(); }
};

// The trace as CSV: header and one line per record (the text CsvTraceSink writes).
PARVIS_API std::string TraceCsvHeader();
PARVIS_API std::string TraceCsvLine(const FrameRecord& record);

class PARVIS_API CsvTraceSink final : public TraceSink {
 public:
  // `option` names the path in messages ("--trace"). Nothing is opened yet.
  explicit CsvTraceSink(std::string path, std::string option = "trace");
  ~CsvTraceSink() override;  // Finish()es: an early return still keeps the frames written
  CsvTraceSink(const CsvTraceSink&) = delete;
  CsvTraceSink& operator=(const CsvTraceSink&) = delete;
  Status Write(const FrameRecord& record) override;  // IoError naming the file
  Status Finish() override;

 private:
  std::string path_, partial_, option_;
  std::FILE* file_ = nullptr;
  bool failed_ = false;
};

// The newest `capacity` records (>= 1; 0 is taken as 1).
class PARVIS_API RingTraceSink final : public TraceSink {
 public:
  explicit RingTraceSink(size_t capacity);
  Status Write(const FrameRecord& record) override;
  std::vector<FrameRecord> Records() const;  // oldest first
  int64_t written() const { return written_; }

 private:
  size_t capacity_;
  std::deque<FrameRecord> records_;
  int64_t written_ = 0;
};

class PARVIS_API CallbackTraceSink final : public TraceSink {
 public:
  using Fn = std::function<Status(const FrameRecord&)>;
  explicit CallbackTraceSink(Fn fn) : fn_(std::move(fn)) {}
  Status Write(const FrameRecord& record) override { return fn_ ? fn_(record) : Status::Ok(); }

 private:
  Fn fn_;
};

}  // namespace parvis
