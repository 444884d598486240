// An in-memory sysfs tree built from fuzz input, for the cpufreq / hwmon / RAPL readers
// (fuzz_sysfs.cc). The input is text, one entry per header line:
//
//   --- devices/system/cpu/cpufreq/policy0/scaling_governor
//   schedutil
//   --- class/powercap/intel-rapl:0/energy_uj
//   1000
//   +++
//   900                      (a second read gets the next version: counters that move or wrap)
//   --- devices/system/cpu/cpu0/cpufreq ->devices/system/cpu/cpufreq/policy0   (a symlink)
//   --- class/hwmon/hwmon0/power1_input !eacces     (reads fail: !eacces, !eio)
//   --- devices/system/cpu/cpufreq/policy0/scaling_max_freq !ro   (writes: !ro, !einval, !ignore)
//
// A file's content is every line up to the next header, newlines included. Folders exist where
// some entry lies below them. Paths are relative to kRoot. Headers starting with '@' are options
// for the harness, not files (see fuzz_sysfs.cc).
#pragma once

#include <algorithm>
#include <list>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "parvis/runtime/cpufreq.h"

namespace parvis::fuzz {

class FakeSysfs final : public rtm::SysfsFs {
 public:
  static constexpr const char* kRoot = "/fuzz-sys";

  struct Entry {
    std::vector<std::string> versions;  // successive reads; the last one repeats
    size_t reads = 0;
    std::string link;  // non-empty: a symlink to kRoot/link
    bool read_eacces = false, read_eio = false;
    bool write_ro = false, write_einval = false, write_ignore = false;
  };

  explicit FakeSysfs(std::string_view text) {
    Entry* cur = nullptr;
    std::string* content = nullptr;
    size_t pos = 0;
    while (pos < text.size()) {
      size_t eol = text.find('\n', pos);
      const size_t end = eol == std::string_view::npos ? text.size() : eol + 1;
      std::string_view line = text.substr(pos, end - pos);
      pos = end;
      if (line.substr(0, 4) == "--- ") {
        std::string_view h = line.substr(4);
        while (!h.empty() && (h.back() == '\n' || h.back() == '\r')) h.remove_suffix(1);
        std::istringstream words{std::string(h)};
        std::string path;
        words >> path;
        if (path.empty()) {
          cur = nullptr;
          content = nullptr;
          continue;
        }
        if (path[0] == '@') {
          options_.emplace_back(path, std::string());
          cur = nullptr;
          content = &options_.back().second;
          continue;
        }
        cur = &entries_[Full(path)];
        *cur = Entry{};
        cur->versions.emplace_back();
        content = &cur->versions.back();
        for (std::string w; words >> w;) {
          if (w.rfind("->", 0) == 0) cur->link = Full(w.substr(2));
          if (w == "!eacces") cur->read_eacces = true;
          if (w == "!eio") cur->read_eio = true;
          if (w == "!ro") cur->write_ro = true;
          if (w == "!einval") cur->write_einval = true;
          if (w == "!ignore") cur->write_ignore = true;
        }
        continue;
      }
      if (cur != nullptr && (line == "+++\n" || line == "+++")) {
        cur->versions.emplace_back();
        content = &cur->versions.back();
        continue;
      }
      if (content != nullptr) content->append(line);
    }
  }

  // The content of option header "--- @name", or "" when there is none.
  std::string Option(const std::string& name) const {
    for (const auto& [k, v] : options_) {
      if (k == "@" + name) return v;
    }
    return "";
  }

  Result<std::string> ReadFile(const std::string& path) override {
    auto it = entries_.find(ResolveLinks(path));
    if (it == entries_.end() || !it->second.link.empty()) {
      if (IsDir(ResolveLinks(path))) return IoError(path + ": cannot read: Is a directory (EISDIR)");
      return NotFoundError(path + ": cannot open for reading: No such file (ENOENT)");
    }
    Entry& e = it->second;
    if (e.read_eacces) return PermissionDeniedError(path + ": cannot open for reading (EACCES)");
    if (e.read_eio) return IoError(path + ": cannot read (EIO)");
    const std::string& v = e.versions[std::min(e.reads, e.versions.size() - 1)];
    ++e.reads;
    return v;
  }

  Status WriteFile(const std::string& path, const std::string& text) override {
    const std::string real = ResolveLinks(path);
    auto it = entries_.find(real);
    if (it == entries_.end() || !it->second.link.empty()) {
      return NotFoundError(path + ": cannot open for writing: No such file (ENOENT)");
    }
    Entry& e = it->second;
    if (e.write_ro) return PermissionDeniedError(path + ": cannot open for writing (EACCES)");
    if (e.write_einval) return IoError(path + ": cannot write: Invalid argument (EINVAL)");
    ++writes_;
    written_.insert(real);
    if (e.write_ignore) return Status::Ok();
    e.versions.assign(1, text);
    e.reads = 0;
    return Status::Ok();
  }

  Result<std::vector<std::string>> ListDir(const std::string& path) override {
    const std::string dir = ResolveLinks(path);
    if (!IsDir(dir)) return NotFoundError(path + ": no such directory");
    std::set<std::string> names;
    const std::string prefix = dir + "/";
    for (auto it = entries_.lower_bound(prefix);
         it != entries_.end() && it->first.compare(0, prefix.size(), prefix) == 0; ++it) {
      const std::string rest = it->first.substr(prefix.size());
      const std::string name = rest.substr(0, rest.find('/'));
      if (!name.empty()) names.insert(name);
    }
    return std::vector<std::string>(names.begin(), names.end());
  }

  std::string Resolve(const std::string& path) override { return ResolveLinks(path); }

  int writes() const { return writes_; }
  bool Written(const std::string& path) { return written_.count(ResolveLinks(path)) > 0; }

 private:
  static std::string Full(const std::string& rel) {
    std::string r = rel;
    while (!r.empty() && r.front() == '/') r.erase(0, 1);
    while (!r.empty() && r.back() == '/') r.pop_back();
    return r.empty() ? std::string(kRoot) : std::string(kRoot) + "/" + r;
  }

  bool IsDir(const std::string& dir) const {
    if (dir == kRoot) return true;
    auto f = entries_.find(dir);
    if (f != entries_.end() && f->second.link.empty()) return false;  // a file
    const std::string prefix = dir + "/";
    auto it = entries_.lower_bound(prefix);
    return it != entries_.end() && it->first.compare(0, prefix.size(), prefix) == 0;
  }

  // Replaces the longest symlinked prefix of `path`, at most 8 times (link loops stop there).
  std::string ResolveLinks(std::string path) const {
    while (path.size() > 1 && path.back() == '/') path.pop_back();
    for (int hop = 0; hop < 8; ++hop) {
      bool replaced = false;
      for (size_t cut = path.size(); cut != std::string::npos && cut > 0;
           cut = path.rfind('/', cut - 1)) {
        auto it = entries_.find(path.substr(0, cut));
        if (it != entries_.end() && !it->second.link.empty()) {
          path = it->second.link + path.substr(cut);
          replaced = true;
          break;
        }
      }
      if (!replaced) break;
    }
    return path;
  }

  std::map<std::string, Entry> entries_;
  std::list<std::pair<std::string, std::string>> options_;  // stable addresses while parsing
  std::set<std::string> written_;
  int writes_ = 0;
};

}  // namespace parvis::fuzz
