#include "yaw_table.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

namespace ctrl {
namespace {

using nlohmann::json;

constexpr double kMaxTableYawDeg = 90.0;
// Keys lut.py writes besides the ones read here: descriptive, checked for presence of nothing.
const std::set<std::string> kDescriptiveKeys = {"turbine", "model", "ti", "optimiser", "gain", "command",
                                                "git_revision", "created", "what"};

bool fail(std::string *error, const std::string &why) {
  if (error) *error = why;
  return false;
}

// A JSON array of finite numbers, 1 .. max_len long.
bool numbers(const json &j, const char *key, size_t max_len, std::vector<double> *out, std::string *error) {
  if (!j.is_array() || j.empty() || j.size() > max_len)
    return fail(error, std::string("'") + key + "' must be an array of 1 to " + std::to_string(max_len) + " numbers");
  out->clear();
  for (const json &v : j) {
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      return fail(error, std::string("'") + key + "' holds a value that is not a finite number");
    out->push_back(v.get<double>());
  }
  return true;
}

bool ascending(const std::vector<double> &v, const char *key, std::string *error) {
  for (size_t k = 1; k < v.size(); ++k)
    if (!(v[k] > v[k - 1])) return fail(error, std::string("'") + key + "' must be strictly ascending");
  return true;
}

bool read_yaw(const json &j, YawTable *t, std::string *error) {
  const size_t L = t->ws_mps.size(), K = t->wd_deg.size(), N = t->x_m.size();
  if (!j.is_array() || j.size() != L) return fail(error, "'yaw_deg' must be [ws][wd][turbine]: " + std::to_string(L) + " rows of ws");
  t->yaw_deg.assign(L * K * N, 0.0);
  for (size_t l = 0; l < L; ++l) {
    if (!j[l].is_array() || j[l].size() != K) return fail(error, "'yaw_deg' row " + std::to_string(l) + ": one entry a wd needed");
    for (size_t k = 0; k < K; ++k) {
      const json &row = j[l][k];
      if (!row.is_array() || row.size() != N)
        return fail(error, "'yaw_deg' [" + std::to_string(l) + "][" + std::to_string(k) + "]: one offset a turbine needed");
      for (size_t i = 0; i < N; ++i) {
        const double y = row[i].is_number() ? row[i].get<double>() : std::nan("");
        if (!std::isfinite(y) || std::fabs(y) > kMaxTableYawDeg)
          return fail(error, "'yaw_deg' [" + std::to_string(l) + "][" + std::to_string(k) + "][" + std::to_string(i) +
                                 "]: not a finite offset within +/-90 deg");
        t->yaw_deg[(l * K + k) * N + i] = y;
      }
    }
  }
  return true;
}

bool read_axes(const json &j, YawTable *t, std::string *error) {
  if (!numbers(j["wd_deg"], "wd_deg", kMaxTableAxis, &t->wd_deg, error) || !ascending(t->wd_deg, "wd_deg", error)) return false;
  if (t->wd_deg.front() < 0.0 || t->wd_deg.back() >= 360.0) return fail(error, "'wd_deg' must lie within [0, 360)");
  if (!numbers(j["ws_mps"], "ws_mps", kMaxTableAxis, &t->ws_mps, error) || !ascending(t->ws_mps, "ws_mps", error)) return false;
  if (t->ws_mps.front() <= 0.0) return fail(error, "'ws_mps' must be positive");
  double step_max = 0.0;
  for (size_t k = 1; k < t->wd_deg.size(); ++k) step_max = std::max(step_max, t->wd_deg[k] - t->wd_deg[k - 1]);
  const double gap = t->wd_deg.front() + 360.0 - t->wd_deg.back();
  t->periodic = t->wd_deg.size() > 1 && gap <= step_max + 1e-9;
  return true;
}

// Linear weights of x on an ascending axis, clamped to its ends.
void bracket(const std::vector<double> &axis, double x, size_t *lo, double *w_hi) {
  if (axis.size() == 1 || x <= axis.front()) { *lo = 0; *w_hi = 0.0; return; }
  if (x >= axis.back()) { *lo = axis.size() - 1; *w_hi = 0.0; return; }
  const size_t hi = static_cast<size_t>(std::upper_bound(axis.begin(), axis.end(), x) - axis.begin());
  *lo = hi - 1;
  *w_hi = (x - axis[*lo]) / (axis[hi] - axis[*lo]);
}

}  // namespace

bool parse_yaw_table(const std::string &text, YawTable *out, std::string *error) {
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return fail(error, "not a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    static const std::set<std::string> read = {"format", "version", "layout", "wd_deg", "ws_mps", "yaw_deg"};
    if (!read.count(it.key()) && !kDescriptiveKeys.count(it.key())) return fail(error, "unknown key '" + it.key() + "'");
  }
  if (!j.contains("format") || j["format"] != kYawTableFormat) return fail(error, std::string("'format' is not ") + kYawTableFormat);
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"].get<int>() != kYawTableVersion)
    return fail(error, "'version' must be " + std::to_string(kYawTableVersion));
  for (const char *key : {"layout", "wd_deg", "ws_mps", "yaw_deg"})
    if (!j.contains(key)) return fail(error, std::string("'") + key + "' is missing");
  YawTable t;
  const json &layout = j["layout"];
  if (!layout.is_object() || !layout.contains("x_m") || !layout.contains("y_m") || layout.size() != 2)
    return fail(error, "'layout' must be {\"x_m\": [...], \"y_m\": [...]}");
  if (!numbers(layout["x_m"], "x_m", 1024, &t.x_m, error) || !numbers(layout["y_m"], "y_m", 1024, &t.y_m, error)) return false;
  if (t.x_m.size() != t.y_m.size()) return fail(error, "'layout': x_m and y_m differ in length");
  if (!read_axes(j, &t, error) || !read_yaw(j["yaw_deg"], &t, error)) return false;
  if (j.contains("model") && j["model"].is_string()) t.model = j["model"].get<std::string>();
  *out = std::move(t);
  return true;
}

bool load_yaw_table(const std::string &path, YawTable *out, std::string *error) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return fail(error, "yaw table " + path + ": cannot be read");
  std::ostringstream text;
  text << f.rdbuf();
  std::string why;
  if (!parse_yaw_table(text.str(), out, &why)) return fail(error, "yaw table " + path + ": " + why);
  return true;
}

bool yaw_table_fits(const YawTable &t, const std::vector<double> &x_m, const std::vector<double> &y_m, std::string *error) {
  if (t.x_m.size() != x_m.size())
    return fail(error, "the yaw table is for " + std::to_string(t.x_m.size()) + " turbines, the farm has " + std::to_string(x_m.size()));
  for (size_t i = 0; i < x_m.size(); ++i)
    if (std::fabs(t.x_m[i] - x_m[i]) > kLayoutTolM || std::fabs(t.y_m[i] - y_m[i]) > kLayoutTolM)
      return fail(error, "the yaw table's turbine " + std::to_string(i) + " is not where the farm's is");
  return true;
}

void YawTable::lookup(double wd, double ws, double *yaw_out) const {
  const size_t N = x_m.size(), K = wd_deg.size();
  wd = wd - 360.0 * std::floor(wd / 360.0);
  if (!(wd < 360.0)) wd = 0.0;  // -tiny wraps to 360
  size_t k0 = 0, k1 = 0;
  double wk = 0.0;
  if (periodic && (wd < wd_deg.front() || wd > wd_deg.back())) {  // across 360
    const double span = wd_deg.front() + 360.0 - wd_deg.back();
    k0 = K - 1;
    wk = (wd >= wd_deg.back() ? wd - wd_deg.back() : wd + 360.0 - wd_deg.back()) / span;
  } else if (wd < wd_deg.front() || wd > wd_deg.back()) {  // outside the table's sector: greedy
    std::fill(yaw_out, yaw_out + N, 0.0);
    return;
  } else {
    bracket(wd_deg, wd, &k0, &wk);
  }
  k1 = (k0 + 1) % K;
  size_t l0 = 0;
  double wl = 0.0;
  bracket(ws_mps, ws, &l0, &wl);
  const size_t l1 = std::min(l0 + 1, ws_mps.size() - 1);
  for (size_t i = 0; i < N; ++i) {
    auto at = [&](size_t l, size_t k) { return yaw_deg[(l * K + k) * N + i]; };
    const double lo = (1.0 - wk) * at(l0, k0) + wk * at(l0, k1);
    const double hi = (1.0 - wk) * at(l1, k0) + wk * at(l1, k1);
    yaw_out[i] = (1.0 - wl) * lo + wl * hi;
  }
}

}  // namespace ctrl
