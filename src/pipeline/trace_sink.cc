#include "parvis/pipeline/trace_sink.h"

#include <cstdio>
#include <filesystem>

namespace parvis {
namespace {

std::string OptNum(const std::optional<double>& v) {
  if (!v) return "";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g", *v);
  return buf;
}

}  // namespace

std::string TraceCsvHeader() {
  return "frame,file,time_s,target_fps,slot_ms,latency_ms,wait_ms,fps,late,cores,freq_mhz,"
         "power_w,energy_j,training,near_disp_px,dropped,age_ms\n";
}

std::string TraceCsvLine(const FrameRecord& r) {
  // File names are quoted only when they need it (RFC 4180).
  std::string file = r.file;
  if (file.find_first_of(",\"\n\r") != std::string::npos) {
    std::string q = "\"";
    for (char c : file) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    file = q + "\"";
  }
  char buf[512];
  std::snprintf(buf, sizeof(buf), ",%.6f,%.6g,%.4f,%.4f,%.4f,%.4f,%d,%d,%s,%s,%s,%d,%s,%lld,%s\n",
                r.time_s, r.target_fps, r.slot_ms, r.latency_ms, r.wait_ms, 1000.0 / r.latency_ms,
                r.late ? 1 : 0, r.knobs.cores,
                r.knobs.freq_khz != 0 ? OptNum(r.knobs.freq_khz / 1000.0).c_str() : "",
                OptNum(r.power_w).c_str(), OptNum(r.energy_j).c_str(), r.training ? 1 : 0,
                OptNum(r.near_disp_px).c_str(), static_cast<long long>(r.dropped),
                OptNum(r.age_ms).c_str());
  return std::to_string(r.frame) + "," + file + buf;
}

CsvTraceSink::CsvTraceSink(std::string path, std::string option)
    : path_(std::move(path)), partial_(path_ + ".partial"), option_(std::move(option)) {}

CsvTraceSink::~CsvTraceSink() { (void)Finish(); }

Status CsvTraceSink::Write(const FrameRecord& record) {
  if (failed_) return IoError(option_ + " " + partial_ + ": an earlier write failed");
  if (file_ == nullptr) {
    file_ = std::fopen(partial_.c_str(), "w");
    if (file_ == nullptr) {
      failed_ = true;
      return IoError(option_ + " " + partial_ + ": cannot create the file");
    }
    const std::string header = TraceCsvHeader();
    if (std::fputs(header.c_str(), file_) < 0) {
      failed_ = true;
      return IoError(option_ + " " + partial_ + ": write failed");
    }
  }
  const std::string line = TraceCsvLine(record);
  if (std::fputs(line.c_str(), file_) < 0 || std::fflush(file_) != 0) {
    failed_ = true;
    return IoError(option_ + " " + partial_ + ": write failed");
  }
  return Status::Ok();
}

Status CsvTraceSink::Finish() {
  if (file_ == nullptr) return Status::Ok();
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!closed) return IoError(option_ + " " + partial_ + ": write failed");
  std::error_code ec;
  std::filesystem::rename(partial_, path_, ec);
  if (ec) {
    return IoError(option_ + " " + path_ + ": cannot rename " + partial_ + ": " + ec.message());
  }
  return Status::Ok();
}

RingTraceSink::RingTraceSink(size_t capacity) : capacity_(capacity == 0 ? 1 : capacity) {}

Status RingTraceSink::Write(const FrameRecord& record) {
  if (records_.size() == capacity_) records_.pop_front();
  records_.push_back(record);
  ++written_;
  return Status::Ok();
}

std::vector<FrameRecord> RingTraceSink::Records() const {
  return {records_.begin(), records_.end()};
}

}  // namespace parvis
