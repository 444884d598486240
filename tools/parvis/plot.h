// Figure-9-style time-series plots (target vs measured fps; cores and frequency; power and
// energy per frame), drawn by gnuplot (Debian's gnuplot-nox) into a PNG.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "parvis/core/status.h"

namespace parvis::cli {

struct PlotSeries {
  std::string name;  // e.g. "rtm", "dvfs-only"
  std::vector<double> time_s, target_fps, fps, cores, freq_mhz;  // same length each
  std::vector<std::optional<double>> power_w, energy_j;
};

// Every string that reaches the gnuplot script (titles, series names) goes through here; paths
// never do: gnuplot runs in a scratch folder, without a shell, on files named there. gnuplot reads
// a single-quoted string up to the next unpaired "'" and does no backslash, backquote or macro
// expansion inside it, but a newline ends the command and what follows would run as gnuplot
// commands (`system "..."`, `!cmd`). So "'" is doubled and every control byte (newline, CR, tab,
// DEL, ...) is written as visible text (\n, \x1b), which also shows an odd name literally in the
// figure; text past 300 bytes is cut with "...". The result is a single-quoted gnuplot literal.
std::string GnuplotString(const std::string& text);

// Shared by `parvis rtm simulate --plot` and `parvis run --plot` / `parvis demo`.
// Three panels over time_s: target (of the first series) and measured fps; cores and MHz / 100;
// power (W) and energy per frame (J). NaN / empty values are gaps; a series with no value at
// all (MHz without a frequency knob, power without a sensor) is left out, and a panel with
// nothing left says so in its middle.
// Writes `png_path` (atomically: a temporary file renamed into place). Fails with
// InvalidArgument for an empty path, no series, or a series whose columns differ in length;
// Unavailable when gnuplot is not installed, IoError when it fails or when no temporary folder
// can be made (TMPDIR); the message says which. The scratch folder is removed on every path.
Status WriteTimeSeriesPlot(const std::string& png_path, const std::string& title,
                           const std::vector<PlotSeries>& series);

}  // namespace parvis::cli
