// The measurements of `parvis bench` (cmd_bench.cc): one function per table of the seed papers,
// each timing parvis' own kernels through the library API on synthetic inputs of the paper's
// sizes (no file is read, no OpenCV) and returning the table as JSON, the paper's figures in
// `paper_*` columns beside this machine's. Contract: docs/bench.md.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "parvis/core/executor.h"
#include "parvis/core/status.h"

namespace parvis::cli::bench {

using Json = nlohmann::ordered_json;

// How long each cell is measured: after one untimed warm-up call (none when reps is 1), `reps`
// timed calls, stopping early once `cap_s` seconds of timed calls have passed (at least one
// timed call).
struct Budget {
  int reps = 11;
  double cap_s = 1.0;
};

struct BenchConfig {
  int threads = 1;  // workers for tables 1, 3, 4, 5 and the largest core count of the sweep
  bool quick = false;
  int reps = 0;  // > 0: replaces every table's repetition count (its time cap stays)
};

// The budget of a table given its full and quick settings and the configuration.
Budget BudgetFor(const BenchConfig& c, Budget full, Budget quick);

// Median wall-clock ms of the timed calls of run (see Budget); the first error otherwise.
// `count` (optional) receives the number of timed calls.
Result<double> MedianMs(const Budget& b, const std::function<Status()>& run, int* count = nullptr);

// A table: {"name", "title", "source", "columns": [keys], "rows": [{key: value}], "notes"}.
// Unknown values are null (printed as "-").
Result<Json> HarrisTable(const BenchConfig& c, Executor& ex);  // Table 1
Result<Json> SsdTable(const BenchConfig& c, Executor& ex);     // Table 3
// Table 4 from Table 3's rows at 1280x720, 32 disparities (measured here when `table3` is null).
Result<Json> MpdsTable(const BenchConfig& c, Executor& ex, const Json* table3);
Result<Json> RansacTable(const BenchConfig& c, Executor& ex);  // Table 5
Result<Json> HogTable(const BenchConfig& c);                   // Table 6: 1 and 2 workers
// Operating space (paper 000, Figure 3 / Table II): CVF fps for 1 .. c.threads active cores.
Result<Json> CoresTable(const BenchConfig& c, Executor& ex);

}  // namespace parvis::cli::bench
