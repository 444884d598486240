// Platform files: the JSON text of a simulated platform read into a PlatformModel (presence,
// types, unknown keys), then ValidatePlatformModel's range rules (simulator.cc); the loaders.
#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <nlohmann/json.hpp>

#include "core/strict_json.h"
#include "parvis/core/file_read.h"
#include "parvis/core/message_text.h"
#include "parvis/runtime/simulator.h"
#include "parvis_platform_xeon_phi.h"
#include "platform_limits.h"

namespace parvis::rtm {
namespace {

using Json = nlohmann::json;
using namespace platform_limits;

// ---- JSON reading: presence, type, unknown keys. Range rules live in ValidatePlatformModel. ----

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  Status TypeError(const std::string& key, const char* want, const Json& v) const {
    return InvalidArgumentError(source_ + ": key '" + key + "' must be " + want + ", got " +
                                internal::JsonForMessage(v) + " (" + internal::JsonTypeName(v) +
                                ")");
  }

  Status CheckKeys(const Json& obj, const std::string& prefix,
                   std::initializer_list<const char*> known) const {
    for (const auto& [key, value] : obj.items()) {
      bool found = false;
      for (const char* k : known) found = found || key == k;
      if (!found) {
        std::string list;
        for (const char* k : known) list += (list.empty() ? "" : ", ") + std::string(k);
        return InvalidArgumentError(source_ + ": unknown key " + QuoteForMessage(prefix + key) +
                                    " (known: " + list + ")");
      }
    }
    return Status::Ok();
  }

  // nullptr (and OK) when absent and optional.
  Result<const Json*> Find(const Json& obj, const std::string& prefix, const char* key,
                           bool required) const {
    auto it = obj.find(key);
    if (it == obj.end()) {
      if (required) return InvalidArgumentError(source_ + ": missing key '" + prefix + key + "'");
      return static_cast<const Json*>(nullptr);
    }
    return &*it;
  }

  Status Number(const Json& obj, const std::string& prefix, const char* key, double* out,
                bool required = true) const {
    Result<const Json*> v = Find(obj, prefix, key, required);
    if (!v.ok()) return v.status();
    if (*v == nullptr) return Status::Ok();
    if (!(*v)->is_number()) return TypeError(prefix + key, "a number", **v);
    *out = (*v)->get<double>();
    return Status::Ok();
  }

  Status Integer(const Json& obj, const std::string& prefix, const char* key, int* out) const {
    Result<const Json*> v = Find(obj, prefix, key, true);
    if (!v.ok()) return v.status();
    const Json& j = **v;
    if (!j.is_number_integer()) return TypeError(prefix + key, "an integer", j);
    // Range-checked before any conversion (get<int>() of 4294967297 would wrap to 1): values
    // that do not fit [1, kMaxCores] are refused here naming the file's value; the finer rules
    // (usable_cores <= core_count) are ValidatePlatformModel's.
    int64_t x = 0;
    if (!internal::JsonInteger(j, 1, kMaxCores, &x)) {
      return InvalidArgumentError(source_ + ": key '" + prefix + key +
                                  "' must be an integer in [1, " + std::to_string(kMaxCores) +
                                  "], got " + internal::JsonForMessage(j));
    }
    *out = static_cast<int>(x);
    return Status::Ok();
  }

  Status String(const Json& obj, const std::string& prefix, const char* key, std::string* out,
                bool required) const {
    Result<const Json*> v = Find(obj, prefix, key, required);
    if (!v.ok()) return v.status();
    if (*v == nullptr) return Status::Ok();
    if (!(*v)->is_string()) return TypeError(prefix + key, "a string", **v);
    *out = (*v)->get<std::string>();
    return Status::Ok();
  }

  Result<const Json*> Object(const Json& obj, const char* key, bool required) const {
    Result<const Json*> v = Find(obj, "", key, required);
    if (!v.ok() || *v == nullptr) return v;
    if (!(*v)->is_object()) return TypeError(key, "an object", **v);
    return v;
  }

  Result<const Json*> Array(const Json& obj, const char* key, bool required) const {
    Result<const Json*> v = Find(obj, "", key, required);
    if (!v.ok() || *v == nullptr) return v;
    if (!(*v)->is_array()) return TypeError(key, "an array", **v);
    return v;
  }

  const std::string& source() const { return source_; }

 private:
  std::string source_;
};

Status ReadModel(const Json& root, const Reader& r, PlatformModel* m) {
  PARVIS_RETURN_IF_ERROR(r.CheckKeys(
      root, "",
      {"name", "description", "core_count", "usable_cores", "freq_mhz", "voltage_coefficients",
       "core_types", "latency", "power", "noise", "transition", "events"}));
  PARVIS_RETURN_IF_ERROR(r.String(root, "", "name", &m->name, true));
  PARVIS_RETURN_IF_ERROR(r.String(root, "", "description", &m->description, false));
  // Checked here, not only in ValidatePlatformModel, so the value is echoed cut and quoted.
  if (m->name.empty() || m->name.size() > kMaxNameBytes || HasControlByte(m->name)) {
    return InvalidArgumentError(
        r.source() + ": key 'name' must be 1.." + std::to_string(kMaxNameBytes) +
        " bytes without control characters, got " + QuoteForMessage(m->name));
  }
  if (m->description.size() > kMaxDescriptionBytes || HasControlByte(m->description)) {
    return InvalidArgumentError(
        r.source() + ": key 'description' must be at most " + std::to_string(kMaxDescriptionBytes) +
        " bytes without control characters, got " + QuoteForMessage(m->description));
  }
  PARVIS_RETURN_IF_ERROR(r.Integer(root, "", "core_count", &m->core_count));
  PARVIS_RETURN_IF_ERROR(r.Integer(root, "", "usable_cores", &m->usable_cores));

  Result<const Json*> freq = r.Array(root, "freq_mhz", true);
  if (!freq.ok()) return freq.status();
  if ((*freq)->empty() || (*freq)->size() > static_cast<size_t>(kMaxLevels)) {
    return InvalidArgumentError(r.source() + ": key 'freq_mhz' must hold 1.." +
                                std::to_string(kMaxLevels) + " levels, got " +
                                std::to_string((*freq)->size()));
  }
  m->freq_khz.clear();
  for (size_t i = 0; i < (*freq)->size(); ++i) {
    const Json& v = (**freq)[i];
    const std::string key = "freq_mhz[" + std::to_string(i) + "]";
    if (!v.is_number()) return r.TypeError(key, "a number (MHz)", v);
    const double mhz = v.get<double>();
    if (!(mhz > 0 && mhz <= kMaxFreqMhz)) {
      return InvalidArgumentError(r.source() + ": key '" + key + "' must be in (0, " +
                                  NumText(kMaxFreqMhz, 10) + "] MHz, got " +
                                  internal::JsonForMessage(v));
    }
    m->freq_khz.push_back(static_cast<int>(std::lround(mhz * 1000.0)));
  }

  Result<const Json*> volt = r.Array(root, "voltage_coefficients", true);
  if (!volt.ok()) return volt.status();
  m->voltage_coefficients.clear();
  for (size_t i = 0; i < (*volt)->size(); ++i) {
    const Json& v = (**volt)[i];
    if (!v.is_number()) {
      return r.TypeError("voltage_coefficients[" + std::to_string(i) + "]", "a number", v);
    }
    m->voltage_coefficients.push_back(v.get<double>());
  }

  Result<const Json*> types = r.Array(root, "core_types", false);
  if (!types.ok()) return types.status();
  m->core_types.clear();
  if (*types != nullptr) {
    for (size_t i = 0; i < (*types)->size(); ++i) {
      const Json& t = (**types)[i];
      const std::string prefix = "core_types[" + std::to_string(i) + "].";
      if (!t.is_object()) return r.TypeError(prefix.substr(0, prefix.size() - 1), "an object", t);
      PARVIS_RETURN_IF_ERROR(r.CheckKeys(t, prefix, {"count", "speed", "power"}));
      CoreType ct;
      PARVIS_RETURN_IF_ERROR(r.Integer(t, prefix, "count", &ct.count));
      PARVIS_RETURN_IF_ERROR(r.Number(t, prefix, "speed", &ct.speed));
      PARVIS_RETURN_IF_ERROR(r.Number(t, prefix, "power", &ct.power));
      m->core_types.push_back(ct);
    }
    if (m->core_types.empty()) {
      return InvalidArgumentError(r.source() +
                                  ": key 'core_types' must hold at least one group (or be "
                                  "left out: all usable cores alike)");
    }
  } else {
    m->core_types.push_back({.count = m->usable_cores, .speed = 1.0, .power = 1.0});
  }

  Result<const Json*> lat = r.Object(root, "latency", true);
  if (!lat.ok()) return lat.status();
  PARVIS_RETURN_IF_ERROR(
      r.CheckKeys(**lat, "latency.",
                  {"fixed_s", "serial_gcycles", "parallel_gcycles", "memory_floor_s",
                   "roofline_sharpness", "contention_mcycles_per_pair"}));
  LatencyParams& l = m->latency;
  PARVIS_RETURN_IF_ERROR(r.Number(**lat, "latency.", "fixed_s", &l.fixed_s));
  PARVIS_RETURN_IF_ERROR(r.Number(**lat, "latency.", "serial_gcycles", &l.serial_gcycles));
  PARVIS_RETURN_IF_ERROR(r.Number(**lat, "latency.", "parallel_gcycles", &l.parallel_gcycles));
  PARVIS_RETURN_IF_ERROR(r.Number(**lat, "latency.", "memory_floor_s", &l.memory_floor_s));
  PARVIS_RETURN_IF_ERROR(r.Number(**lat, "latency.", "roofline_sharpness", &l.roofline_sharpness));
  PARVIS_RETURN_IF_ERROR(
      r.Number(**lat, "latency.", "contention_mcycles_per_pair", &l.contention_mcycles_per_pair));

  Result<const Json*> pow = r.Object(root, "power", true);
  if (!pow.ok()) return pow.status();
  PARVIS_RETURN_IF_ERROR(r.CheckKeys(**pow, "power.",
                                     {"static_w", "leakage_w_per_v2", "uncore_w_per_ghz_v2",
                                      "core_w_per_ghz_v2", "stall_activity"}));
  PowerParams& p = m->power;
  PARVIS_RETURN_IF_ERROR(r.Number(**pow, "power.", "static_w", &p.static_w));
  PARVIS_RETURN_IF_ERROR(r.Number(**pow, "power.", "leakage_w_per_v2", &p.leakage_w_per_v2));
  PARVIS_RETURN_IF_ERROR(r.Number(**pow, "power.", "uncore_w_per_ghz_v2", &p.uncore_w_per_ghz_v2));
  PARVIS_RETURN_IF_ERROR(r.Number(**pow, "power.", "core_w_per_ghz_v2", &p.core_w_per_ghz_v2));
  PARVIS_RETURN_IF_ERROR(r.Number(**pow, "power.", "stall_activity", &p.stall_activity));

  Result<const Json*> noise = r.Object(root, "noise", true);
  if (!noise.ok()) return noise.status();
  PARVIS_RETURN_IF_ERROR(r.CheckKeys(**noise, "noise.", {"latency_sigma", "power_sigma", "seed"}));
  PARVIS_RETURN_IF_ERROR(r.Number(**noise, "noise.", "latency_sigma", &m->noise.latency_sigma));
  PARVIS_RETURN_IF_ERROR(r.Number(**noise, "noise.", "power_sigma", &m->noise.power_sigma));
  Result<const Json*> seed = r.Find(**noise, "noise.", "seed", true);
  if (!seed.ok()) return seed.status();
  if (!(*seed)->is_number_unsigned()) {
    return r.TypeError("noise.seed", "an integer in [0, 2^64)", **seed);
  }
  m->noise.seed = (*seed)->get<uint64_t>();

  Result<const Json*> tr = r.Object(root, "transition", false);
  if (!tr.ok()) return tr.status();
  if (*tr != nullptr) {
    PARVIS_RETURN_IF_ERROR(r.CheckKeys(**tr, "transition.", {"freq_change_ms", "cores_change_ms"}));
    PARVIS_RETURN_IF_ERROR(
        r.Number(**tr, "transition.", "freq_change_ms", &m->transition.freq_change_ms, false));
    PARVIS_RETURN_IF_ERROR(
        r.Number(**tr, "transition.", "cores_change_ms", &m->transition.cores_change_ms, false));
  }

  Result<const Json*> events = r.Array(root, "events", false);
  if (!events.ok()) return events.status();
  m->events.clear();
  if (*events != nullptr) {
    // Counted before reading so a huge array is refused without building it.
    if ((*events)->size() > static_cast<size_t>(kMaxEvents)) {
      return InvalidArgumentError(r.source() + ": key 'events' must hold 0.." +
                                  std::to_string(kMaxEvents) + " events, got " +
                                  std::to_string((*events)->size()));
    }
    for (size_t i = 0; i < (*events)->size(); ++i) {
      const Json& e = (**events)[i];
      const std::string prefix = "events[" + std::to_string(i) + "].";
      if (!e.is_object()) return r.TypeError(prefix.substr(0, prefix.size() - 1), "an object", e);
      PARVIS_RETURN_IF_ERROR(
          r.CheckKeys(e, prefix, {"time_s", "parallel_gcycles_scale", "max_freq_mhz"}));
      PlatformEvent ev;
      PARVIS_RETURN_IF_ERROR(r.Number(e, prefix, "time_s", &ev.time_s));
      double scale = 0, mhz = 0;
      if (e.contains("parallel_gcycles_scale")) {
        PARVIS_RETURN_IF_ERROR(r.Number(e, prefix, "parallel_gcycles_scale", &scale));
        ev.parallel_gcycles_scale = scale;
      }
      if (e.contains("max_freq_mhz")) {
        PARVIS_RETURN_IF_ERROR(r.Number(e, prefix, "max_freq_mhz", &mhz));
        // Range-checked before the conversion to kHz (a huge double would not fit an int).
        if (!(mhz > 0 && mhz <= kMaxFreqMhz)) {
          return InvalidArgumentError(r.source() + ": key '" + prefix +
                                      "max_freq_mhz' must be in (0, " + NumText(kMaxFreqMhz, 10) +
                                      "] MHz, got " + internal::JsonForMessage(e["max_freq_mhz"]));
        }
        ev.max_freq_khz = static_cast<int>(std::lround(mhz * 1000.0));
      }
      if (!ev.parallel_gcycles_scale && !ev.max_freq_khz) {
        return InvalidArgumentError(r.source() + ": key '" + prefix.substr(0, prefix.size() - 1) +
                                    "' must set parallel_gcycles_scale or max_freq_mhz (or both), "
                                    "got only time_s");
      }
      m->events.push_back(ev);
    }
  }
  return Status::Ok();
}

}  // namespace

// ---- loading ----

Result<PlatformModel> ParsePlatformModel(std::string_view json_text, const std::string& source) {
  Result<Json> root = internal::ParseStrictJson(json_text, source);
  if (!root.ok()) return root.status();
  if (!root->is_object()) {
    return DataLossError(source + ": must hold a JSON object, got " +
                         internal::JsonTypeName(*root));
  }
  PlatformModel m;
  // The reader only calls non-throwing accessors on checked types; the catch is the last line
  // of defence so that no nlohmann exception ever leaves the library.
  try {
    PARVIS_RETURN_IF_ERROR(ReadModel(*root, Reader(source), &m));
  } catch (const std::exception& e) {
    return InvalidArgumentError(
        source + ": cannot read the platform model: " + QuoteForMessage(e.what(), 160));
  }
  PARVIS_RETURN_IF_ERROR(ValidatePlatformModel(m, source));
  return m;
}

Result<PlatformModel> LoadPlatformModel(const std::string& path) {
  Result<std::string> text = ReadFileBounded(path, kMaxJsonFileBytes, "platform file");
  if (!text.ok()) return text.status();
  return ParsePlatformModel(*text, path);
}

std::vector<std::string> BuiltinPlatformNames() { return {"xeon-phi"}; }

Result<PlatformModel> BuiltinPlatform(const std::string& name) {
  if (name == "xeon-phi") {
    return ParsePlatformModel(embedded::kXeonPhiJson, "built-in platform 'xeon-phi'");
  }
  std::string known;
  for (const std::string& n : BuiltinPlatformNames()) known += (known.empty() ? "" : ", ") + n;
  return InvalidArgumentError("unknown built-in platform '" + name + "' (known: " + known +
                              "; other platforms: --platform FILE, e.g. data/platforms/*.json)");
}

}  // namespace parvis::rtm
