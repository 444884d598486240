#include "plot.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <type_traits>

namespace parvis::cli {
namespace {

namespace fs = std::filesystem;

// gnuplot SCRIPT in folder DIR (its working folder), stdout and stderr into DIR/gnuplot.log,
// started without a shell: no byte of a path reaches a command line. ENOENT from the spawn
// means gnuplot is not installed.
Status RunGnuplot(const std::string& png_path, const std::string& dir) {
  posix_spawn_file_actions_t actions;
  if (posix_spawn_file_actions_init(&actions) != 0) {
    return InternalError(png_path + ": plot: posix_spawn_file_actions_init failed");
  }
  const std::string log = dir + "/gnuplot.log";
  posix_spawn_file_actions_addchdir_np(&actions, dir.c_str());
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  char arg0[] = "gnuplot";
  char arg1[] = "plot.gp";
  char* argv[] = {arg0, arg1, nullptr};
  pid_t pid = -1;
  const int err = posix_spawnp(&pid, "gnuplot", &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  if (err == ENOENT) {
    return UnavailableError(png_path + ": cannot plot: gnuplot is not installed "
                            "(scripts/install-deps.sh installs gnuplot-nox)");
  }
  if (err != 0) {
    return IoError(png_path + ": cannot start gnuplot: " + std::strerror(err));
  }
  int wstatus = 0;
  while (waitpid(pid, &wstatus, 0) < 0) {
    if (errno != EINTR) return IoError(png_path + ": waiting for gnuplot failed");
  }
  if (WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) return Status::Ok();
  std::ifstream in(log, std::ios::binary);
  std::string text(4096, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<size_t>(in.gcount()));
  if (WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 127) {
    return UnavailableError(png_path + ": cannot plot: gnuplot could not be run: " + text);
  }
  return IoError(png_path + ": gnuplot failed: " + text);
}

// Removes the scratch folder on every return path.
class ScratchDir {
 public:
  ~ScratchDir() {
    if (path_.empty()) return;
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  Status Create(const std::string& png_path) {
    std::error_code ec;
    const fs::path tmp = fs::temp_directory_path(ec);
    if (ec) {
      return IoError(png_path + ": cannot plot: no usable temporary folder (TMPDIR): " +
                     ec.message());
    }
    std::string templ = (tmp / "parvis_plot_XXXXXX").string();
    if (::mkdtemp(templ.data()) == nullptr) {
      return IoError(png_path + ": cannot plot: cannot create a folder in " + tmp.string() +
                     ": " + std::strerror(errno));
    }
    path_ = templ;
    return Status::Ok();
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace

std::string GnuplotString(const std::string& s) {
  constexpr size_t kMaxBytes = 300;
  std::string out = "'";
  for (size_t i = 0; i < s.size() && i < kMaxBytes; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c == '\'') {
      out += "''";
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  if (s.size() > kMaxBytes) out += "...";
  return out + "'";
}

Status WriteTimeSeriesPlot(const std::string& png_path, const std::string& title,
                           const std::vector<PlotSeries>& series) {
  if (png_path.empty()) return InvalidArgumentError("plot: the PNG path is empty");
  if (series.empty()) return InvalidArgumentError(png_path + ": plot: no series given");
  for (const PlotSeries& s : series) {
    const size_t n = s.time_s.size();
    if (s.target_fps.size() != n || s.fps.size() != n || s.cores.size() != n ||
        s.freq_mhz.size() != n || s.power_w.size() != n || s.energy_j.size() != n) {
      return InvalidArgumentError(png_path + ": plot: series \"" + s.name +
                                  "\" has columns of different lengths");
    }
  }
  ScratchDir scratch;
  PARVIS_RETURN_IF_ERROR(scratch.Create(png_path));
  const fs::path dir = scratch.path();
  std::random_device rd;
  std::ostringstream script;
  script << "set terminal pngcairo size 1200,1000 font 'DejaVu Sans,10' noenhanced\n"
         << "set output 'plot.png'\n"
         << "set multiplot layout 3,1 title " << GnuplotString(title) << "\n"
         << "set grid\nset key outside right\nset datafile missing 'nan'\n"
         // Headroom so a series at the top of its range (all cores) stays visible.
         << "set offsets graph 0, graph 0, graph 0.08, graph 0\n"
         // Fixed margins so the three panels share one time axis whatever their keys' widths;
         // y from 0 so a series at its floor (one core) is not drawn on the axis itself.
         << "set lmargin at screen 0.08\nset rmargin at screen 0.80\nset yrange [0:*]\n";
  double t_min = 0, t_max = 0;
  bool have_t = false;
  for (const PlotSeries& s : series) {
    for (double t : s.time_s) {
      if (!std::isfinite(t)) continue;
      t_min = have_t ? std::min(t_min, t) : t;
      t_max = have_t ? std::max(t_max, t) : t;
      have_t = true;
    }
  }
  // The same x range in every panel, also one left without data.
  if (have_t && t_max > t_min) script << "set xrange [" << t_min << ":" << t_max << "]\n";
  std::vector<std::string> files;
  for (size_t i = 0; i < series.size(); ++i) {
    const PlotSeries& s = series[i];
    // Data files are named by the script relative to gnuplot's working folder (the scratch
    // folder), so no path from outside ever appears in the script.
    const std::string file = std::string("s").append(std::to_string(i)).append(".dat");
    std::ofstream out(dir / file);
    for (size_t k = 0; k < s.time_s.size(); ++k) {
      auto opt = [](const std::optional<double>& v) {
        return v && std::isfinite(*v) ? std::to_string(*v) : std::string("nan");
      };
      auto num = [](double v) { return std::isfinite(v) ? std::to_string(v) : std::string("nan"); };
      out << num(s.time_s[k]) << ' ' << num(s.target_fps[k]) << ' ' << num(s.fps[k]) << ' '
          << num(s.cores[k]) << ' ' << num(s.freq_mhz[k]) << ' ' << opt(s.power_w[k]) << ' '
          << opt(s.energy_j[k]) << '\n';
    }
    if (!out) return IoError(png_path + ": cannot write the plot data");
    files.push_back(file);
  }
  // gnuplot refuses a plot whose every point is missing, so a series without one finite value
  // (MHz without a frequency knob, power without a sensor) is left out, and a panel left with
  // nothing says why instead of failing the whole figure.
  struct Term {
    std::string text;
    bool has_data;
  };
  auto plot = [&](const std::string& ylabel, const std::vector<Term>& terms,
                  const std::string& empty_note) {
    script << "set ylabel " << GnuplotString(ylabel) << "\n";
    std::string list;
    for (const Term& t : terms) {
      if (t.has_data) list += (list.empty() ? "" : ", ") + t.text;
    }
    if (list.empty()) {
      script << "set label 1 " << GnuplotString(empty_note) << " at graph 0.5, graph 0.5 center\n"
             << "set yrange [0:1]\nplot 1/0 notitle\nunset label 1\nset yrange [0:*]\n";
    } else {
      script << "plot " << list << "\n";
    }
  };
  auto any = [](const auto& v) {
    for (const auto& x : v) {
      if constexpr (std::is_same_v<std::decay_t<decltype(x)>, double>) {
        if (std::isfinite(x)) return true;
      } else {
        if (x && std::isfinite(*x)) return true;
      }
    }
    return false;
  };
  std::vector<Term> fps_terms;
  if (!files.empty()) {
    fps_terms.push_back({GnuplotString(files[0]) + " using 1:2 with steps lw 2 lc 'black' title 'target'",
                         any(series[0].target_fps)});
  }
  for (size_t i = 0; i < files.size(); ++i) {
    fps_terms.push_back({GnuplotString(files[i]) + " using 1:3 with lines title " +
                             GnuplotString(series[i].name + " fps"),
                         any(series[i].fps)});
  }
  plot("frames per second", fps_terms, "no frames");
  std::vector<Term> knob_terms;
  for (size_t i = 0; i < files.size(); ++i) {
    knob_terms.push_back({GnuplotString(files[i]) + " using 1:4 with steps title " +
                              GnuplotString(series[i].name + " cores"),
                          any(series[i].cores)});
    knob_terms.push_back({GnuplotString(files[i]) + " using 1:($5/100) with steps dt 2 title " +
                              GnuplotString(series[i].name + " MHz/100"),
                          any(series[i].freq_mhz)});
  }
  plot("cores, MHz / 100", knob_terms, "no frames");
  std::vector<Term> power_terms;
  for (size_t i = 0; i < files.size(); ++i) {
    power_terms.push_back({GnuplotString(files[i]) + " using 1:6 with lines title " +
                               GnuplotString(series[i].name + " W"),
                           any(series[i].power_w)});
    power_terms.push_back({GnuplotString(files[i]) + " using 1:7 with lines dt 2 title " +
                               GnuplotString(series[i].name + " J/frame"),
                           any(series[i].energy_j)});
  }
  script << "set xlabel 'time (s)'\n";
  plot("power (W), energy per frame (J)", power_terms,
       "no power sensor (RAPL or hwmon) on this machine: power and energy not measured");
  script << "unset multiplot\n";
  {
    std::ofstream out(dir / "plot.gp");
    out << script.str();
    if (!out) return IoError(png_path + ": cannot write the gnuplot script");
  }
  PARVIS_RETURN_IF_ERROR(RunGnuplot(png_path, dir.string()));
  // Same folder as the target, then rename: no half-written PNG under the final name.
  std::error_code ec;
  const fs::path tmp = fs::path(png_path).concat(std::string(".tmp.").append(std::to_string(rd())));
  fs::copy_file(dir / "plot.png", tmp, fs::copy_options::overwrite_existing, ec);
  if (!ec) fs::rename(tmp, png_path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    return IoError(png_path + ": cannot write: " + ec.message());
  }
  return Status::Ok();
}

}  // namespace parvis::cli
