#include "failures.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace sim {

namespace {

std::string short_number(double v) {  // 0.2, 50: not 0.200000, 50.000000
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

struct KindInfo {
  FailureKind kind;
  const char *name;
  double default_magnitude, min_magnitude, max_magnitude;
};
constexpr KindInfo kKinds[] = {
    {FailureKind::kAnemometerStuck, "anemometer-stuck", 0.0, 0.0, 0.0},
    {FailureKind::kAnemometerNoisy, "anemometer-noisy", 3.0, 0.0, 50.0},      // std [m/s]
    {FailureKind::kAnemometerGarbage, "anemometer-garbage", 40.0, 0.0, 100.0}, // upper bound [m/s]
    {FailureKind::kVaneBias, "vane-bias", 10.0, -180.0, 180.0},                // [deg]
    {FailureKind::kYawStuck, "yaw-stuck", 0.0, 0.0, 0.0},
    {FailureKind::kYawSlow, "yaw-slow", 0.2, 0.0, 1.0},                        // rate factor
    {FailureKind::kTrip, "trip", 0.0, 0.0, 0.0},
    {FailureKind::kSilent, "silent", 0.0, 0.0, 0.0},
};

const KindInfo *info(FailureKind kind) {
  for (const auto &k : kKinds)
    if (k.kind == kind) return &k;
  return nullptr;
}

bool parse_double(const std::string &text, double *out) {
  if (text.empty()) return false;
  char *end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

}  // namespace

const char *failure_kind_name(FailureKind kind) {
  const KindInfo *k = info(kind);
  return k ? k->name : "?";
}

bool parse_failure_kind(const std::string &name, FailureKind *out) {
  for (const auto &k : kKinds)
    if (name == k.name) {
      *out = k.kind;
      return true;
    }
  return false;
}

const char *failure_kind_list() {
  return "anemometer-stuck, anemometer-noisy, anemometer-garbage, vane-bias, yaw-stuck, yaw-slow, trip, silent";
}

double failure_default_magnitude(FailureKind kind) {
  const KindInfo *k = info(kind);
  return k ? k->default_magnitude : 0.0;
}

double failure_magnitude(const Failure &f) { return f.magnitude != 0.0 ? f.magnitude : failure_default_magnitude(f.kind); }

std::string describe_failure(const Failure &f) {
  const KindInfo *k = info(f.kind);
  std::string s = std::string(k ? k->name : "unknown") + " on turbine " + std::to_string(f.turbine) + " from t = " +
                  short_number(f.t_start_s) + " s " + (f.duration_s > 0.0 ? "for " + short_number(f.duration_s) + " s" : "to the end");
  if (k && k->max_magnitude > k->min_magnitude) s += " (magnitude " + short_number(failure_magnitude(f)) + ")";
  return s;
}

bool validate_failure(const Failure &f, int n_turbines, std::string *why) {
  const KindInfo *k = info(f.kind);
  if (!k) return *why = "unknown failure kind " + std::to_string(static_cast<int>(f.kind)), false;
  if (f.turbine < 0 || f.turbine >= n_turbines)
    return *why = std::string(k->name) + ": turbine " + std::to_string(f.turbine) + " is not in 0.." +
                  std::to_string(n_turbines - 1), false;
  if (!std::isfinite(f.t_start_s) || f.t_start_s < 0.0 || !std::isfinite(f.duration_s) || f.duration_s < 0.0)
    return *why = std::string(k->name) + ": start and duration must be finite and >= 0 s", false;
  if (!std::isfinite(f.magnitude) || (f.magnitude != 0.0 && (f.magnitude < k->min_magnitude || f.magnitude > k->max_magnitude)))
    return *why = std::string(k->name) + ": magnitude must be 0 (the default) or within [" + short_number(k->min_magnitude) +
                  ", " + short_number(k->max_magnitude) + "]", false;
  return true;
}

bool parse_failure(const std::string &spec, Failure *out, std::string *why) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (size_t colon; (colon = spec.find(':', start)) != std::string::npos; start = colon + 1)
    parts.push_back(spec.substr(start, colon - start));
  parts.push_back(spec.substr(start));
  if (parts.size() < 3 || parts.size() > 5)
    return *why = "'" + spec + "' is not KIND:TURBINE:T_START[:DURATION[:MAGNITUDE]]", false;
  Failure f;
  if (!parse_failure_kind(parts[0], &f.kind))
    return *why = "unknown failure kind '" + parts[0] + "' (known: " + failure_kind_list() + ")", false;
  double turbine = 0.0;
  if (!parse_double(parts[1], &turbine) || turbine != std::floor(turbine) || turbine < 0 || turbine > 1e6)
    return *why = "'" + spec + "': turbine '" + parts[1] + "' is not an index", false;
  f.turbine = static_cast<int>(turbine);
  if (!parse_double(parts[2], &f.t_start_s) || (parts.size() > 3 && !parse_double(parts[3], &f.duration_s)) ||
      (parts.size() > 4 && !parse_double(parts[4], &f.magnitude)))
    return *why = "'" + spec + "': start, duration and magnitude must be numbers", false;
  *out = f;
  return true;
}

}  // namespace sim
