// Inflow scenarios: parsing, validation and evaluation over time. See scenario.hpp for the semantics.
#include "scenario.hpp"

#include <cctype>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <locale>
#include <sstream>
#include <utility>

#include "wakesteer/angles.h"

namespace sim {

namespace {

enum class Quantity { Ws, Wd, Ti };

const char *quantity_name(Quantity q) {
  switch (q) {
    case Quantity::Ws: return "ws";
    case Quantity::Wd: return "wd";
    case Quantity::Ti: return "ti";
  }
  return "?";
}

const char *kind_name(Schedule::Kind k) {
  switch (k) {
    case Schedule::Kind::Constant: return "constant";
    case Schedule::Kind::Step: return "step";
    case Schedule::Kind::Ramp: return "ramp";
    case Schedule::Kind::Wander: return "wander";
    case Schedule::Kind::Series: return "series";
  }
  return "?";
}

void set_error(std::string *error, const std::string &message) {
  if (error) *error = message;
}

// ---- Numbers, locale-independent -------------------------------------------------------------------

std::string trim(const std::string &s) {
  const char *ws = " \t\r\n\v\f";
  const std::size_t b = s.find_first_not_of(ws);
  if (b == std::string::npos) return std::string();
  const std::size_t e = s.find_last_not_of(ws);
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string &s, char sep) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  for (;;) {
    const std::size_t pos = s.find(sep, start);
    if (pos == std::string::npos) {
      parts.push_back(s.substr(start));
      return parts;
    }
    parts.push_back(s.substr(start, pos - start));
    start = pos + 1;
  }
}

// Reads one decimal number (C locale); the whole (trimmed) text must be the number and finite.
bool parse_number(const std::string &text, double *out, std::string *why) {
  const std::string t = trim(text);
  if (t.empty()) {
    *why = "empty value where a number was expected";
    return false;
  }
  std::string lower;
  for (char c : t) lower.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  if (lower.find("nan") != std::string::npos || lower.find("inf") != std::string::npos) {
    *why = "'" + t + "' is not a finite number";
    return false;
  }
  std::istringstream in(t);
  in.imbue(std::locale::classic());
  double v = 0.0;
  in >> v;
  if (in.fail()) {
    // On overflow the stream sets failbit and stores +-max (C++11) or +-inf; otherwise not a number.
    const bool overflow = std::isinf(v) || std::fabs(v) == std::numeric_limits<double>::max();
    *why = overflow ? "'" + t + "' is out of range (not a finite number)" : "'" + t + "' is not a number";
    return false;
  }
  in >> std::ws;
  if (!in.eof()) {
    *why = "'" + t + "' is not a number";
    return false;
  }
  if (!std::isfinite(v)) {
    *why = "'" + t + "' is not a finite number";
    return false;
  }
  *out = v;
  return true;
}

// Shortest decimal that reads back to the same double (15 digits if enough, else 17), C locale.
std::string fmt(double v) {
  if (!std::isfinite(v)) return "null";
  for (int digits : {15, 17}) {
    std::ostringstream os;
    os.imbue(std::locale::classic());
    os << std::setprecision(digits) << v;
    std::istringstream back(os.str());
    back.imbue(std::locale::classic());
    double r = 0.0;
    back >> r;
    if (r == v || digits == 17) return os.str();
  }
  return "null";
}

// ---- Portable transcendental functions (plain IEEE arithmetic, no libm) -------------------------------
// Bit-identical on every IEEE-754 machine (without FMA contraction); accurate to a few ulp, which is
// all the random path needs.

constexpr double kLn2 = 0.69314718055994530942;
constexpr double kLn2Hi = 6.93147180369123816490e-01;  // high 32 bits of ln 2 (exact k * kLn2Hi)
constexpr double kLn2Lo = 1.90821492927058770002e-10;
constexpr double kSqrtHalf = 0.70710678118654752440;

// Natural log for finite x > 0: x = m 2^e with m in [sqrt(1/2), sqrt(2)), log m = 2 atanh(s),
// s = (m - 1)/(m + 1), |s| <= 0.172, series to s^29 (error < 1e-23).
double portable_log(double x) {
  int e = 0;
  double m = std::frexp(x, &e);  // exact; m in [0.5, 1)
  if (m < kSqrtHalf) {
    m *= 2.0;
    e -= 1;
  }
  const double s = (m - 1.0) / (m + 1.0);
  const double s2 = s * s;
  double sum = 0.0;
  for (int k = 29; k >= 3; k -= 2) sum = (sum + 1.0 / k) * s2;
  sum = 2.0 * s * (1.0 + sum);
  return static_cast<double>(e) * kLn2 + sum;
}

// exp(x) for finite x <= 0 (all the OU decay needs): x = k ln2 + r, |r| <= ln2/2, Taylor to r^22.
double portable_exp_nonpositive(double x) {
  if (x > 0.0) x = 0.0;
  if (x < -745.0) return 0.0;
  const double k = std::floor(x / kLn2 + 0.5);
  const double r = (x - k * kLn2Hi) - k * kLn2Lo;
  double term = 1.0;
  for (int n = 22; n >= 1; --n) term = 1.0 + term * r / n;
  return std::ldexp(term, static_cast<int>(k));
}

// ---- splitmix64 for seeding independent streams ---------------------------------------------------

uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

uint64_t stream_seed(uint64_t seed, unsigned stream) {
  return splitmix64(seed + (static_cast<uint64_t>(stream) + 1u) * 0x9E3779B97F4A7C15ull);
}

// ---- Schedule arithmetic ---------------------------------------------------------------------------

// Signed short-way difference b - a in degrees, in (-180, 180]: exactly half a turn goes the
// positive way (the negated [-180, 180) wrap of a - b; fmod(-x) is -fmod(x), so this is exact).
double circular_diff_deg(double a, double b) { return -wakesteer::wrap180_deg(a - b); }

double lerp(double a, double b, double f, bool circular) {
  if (circular) return a + circular_diff_deg(a, b) * f;
  return a + (b - a) * f;
}

// Folds x into [low, high] by reflection at both bounds (period 2 (high - low)).
double reflect(double x, double low, double high) {
  const double w = high - low;
  if (!(w > 0.0)) return low;
  double y = std::fmod(x - low, 2.0 * w);
  if (y < 0.0) y += 2.0 * w;
  if (y > w) y = 2.0 * w - y;
  return low + y;
}

// ---- Validation ------------------------------------------------------------------------------------

// A value the schedule can produce: finite, and within the physical range of its quantity.
bool check_value(Quantity q, double v, const char *what, std::string *why) {
  std::ostringstream os;
  os.imbue(std::locale::classic());
  if (!std::isfinite(v)) {
    os << what << " is not finite";
    *why = os.str();
    return false;
  }
  if (q == Quantity::Ws && (v < 0.0 || v > kMaxWindSpeed_mps)) {
    os << what << " " << fmt(v) << " m/s is outside [0, " << fmt(kMaxWindSpeed_mps) << "] m/s";
    *why = os.str();
    return false;
  }
  if (q == Quantity::Ti && (v < 0.0 || v > 1.0)) {
    os << what << " " << fmt(v) << " is outside [0, 1] (TI is a fraction: 0.07 = 7 %)";
    *why = os.str();
    return false;
  }
  return true;
}

bool check_finite(double v, const char *what, std::string *why) {
  if (std::isfinite(v)) return true;
  *why = std::string(what) + " is not finite";
  return false;
}

bool validate_schedule(const Schedule &s, Quantity q, std::string *why) {
  switch (s.kind) {
    case Schedule::Kind::Constant:
      return check_value(q, s.value, "value", why);
    case Schedule::Kind::Step:
      return check_value(q, s.value, "value before the step", why) &&
             check_value(q, s.value_after, "value after the step", why) &&
             check_finite(s.t_start_s, "step time", why);
    case Schedule::Kind::Ramp:
      if (!(check_value(q, s.value, "ramp start value", why) &&
            check_value(q, s.value_after, "ramp end value", why) &&
            check_finite(s.t_start_s, "ramp start time", why) &&
            check_finite(s.t_end_s, "ramp end time", why)))
        return false;
      if (s.t_end_s < s.t_start_s) {
        *why = "ramp ends (t1 = " + fmt(s.t_end_s) + " s) before it starts (t0 = " + fmt(s.t_start_s) + " s)";
        return false;
      }
      return true;
    case Schedule::Kind::Wander:
      if (!(check_value(q, s.low, "wander low bound", why) && check_value(q, s.high, "wander high bound", why) &&
            check_finite(s.value, "wander start value", why) &&
            check_finite(s.wander_tau_s, "wander tau", why) &&
            check_finite(s.wander_sigma_per_sqrt_s, "wander sigma", why)))
        return false;
      if (s.low > s.high) {
        *why = "wander low bound " + fmt(s.low) + " is above the high bound " + fmt(s.high);
        return false;
      }
      if (q == Quantity::Wd && s.high - s.low > 360.0) {
        *why = "wander range " + fmt(s.low) + ".." + fmt(s.high) + " deg is wider than 360 deg";
        return false;
      }
      if (s.value < s.low || s.value > s.high) {
        *why = "wander start value " + fmt(s.value) + " is outside [" + fmt(s.low) + ", " + fmt(s.high) + "]";
        return false;
      }
      if (!(s.wander_tau_s > 0.0)) {
        *why = "wander tau " + fmt(s.wander_tau_s) + " s must be > 0";
        return false;
      }
      if (s.wander_sigma_per_sqrt_s < 0.0) {
        *why = "wander sigma " + fmt(s.wander_sigma_per_sqrt_s) + " must be >= 0";
        return false;
      }
      return true;
    case Schedule::Kind::Series: {
      if (s.series_t_s.empty()) {
        *why = "series is empty";
        return false;
      }
      if (s.series_t_s.size() != s.series_value.size()) {
        *why = "series has " + std::to_string(s.series_t_s.size()) + " times but " +
               std::to_string(s.series_value.size()) + " values";
        return false;
      }
      for (std::size_t i = 0; i < s.series_t_s.size(); ++i) {
        const std::string at = "series point " + std::to_string(i);
        if (!check_finite(s.series_t_s[i], (at + " time").c_str(), why)) return false;
        if (!check_value(q, s.series_value[i], (at + " value").c_str(), why)) return false;
        if (i > 0 && !(s.series_t_s[i] > s.series_t_s[i - 1])) {
          *why = "series times not strictly ascending (t = " + fmt(s.series_t_s[i]) + " s after " +
                 fmt(s.series_t_s[i - 1]) + " s)";
          return false;
        }
      }
      return true;
    }
  }
  *why = "unknown schedule kind";
  return false;
}

// ---- Spec items ------------------------------------------------------------------------------------

bool parse_values(const std::vector<std::string> &fields, std::vector<double> *values, std::string *why) {
  values->clear();
  for (const std::string &f : fields) {
    double v = 0.0;
    if (!parse_number(f, &v, why)) return false;
    values->push_back(v);
  }
  return true;
}

// Where a wander starts: the base value if it lies in [low, high] (for wd, any of base + 360 k),
// otherwise the centre of the range.
double wander_start(Quantity q, double base, double low, double high) {
  if (q == Quantity::Wd) {
    const double b = low + wakesteer::wrap360_deg(base - low);  // in [low, low+360)
    if (b >= low && b <= high) return b;
  } else if (base >= low && base <= high) {
    return base;
  }
  return 0.5 * (low + high);
}

double base_value(Quantity q, const InflowState &base) {
  switch (q) {
    case Quantity::Ws: return base.ws_mps;
    case Quantity::Wd: return base.wd_deg;
    case Quantity::Ti: return base.ti;
  }
  return 0.0;
}

// One "<q>-<kind>:..." item. On failure *why has the reason (without the item prefix).
bool parse_item(const std::string &item, const InflowState &base, Quantity *q_out, Schedule *out,
                std::string *why) {
  const std::size_t colon = item.find(':');
  const std::string head = item.substr(0, colon);
  std::vector<std::string> fields;
  if (colon != std::string::npos) fields = split(item.substr(colon + 1), ':');

  if (head == "constant") {
    *why = "'constant' takes no values";
    return false;
  }
  Quantity q;
  if (head.compare(0, 3, "ws-") == 0) q = Quantity::Ws;
  else if (head.compare(0, 3, "wd-") == 0) q = Quantity::Wd;
  else if (head.compare(0, 3, "ti-") == 0) q = Quantity::Ti;
  else {
    *why = "unknown scenario item '" + head +
           "' (expected constant, csv:PATH, or ws-/wd-/ti- followed by step, ramp or wander)";
    return false;
  }
  const std::string kind = head.substr(3);
  const std::string qn = quantity_name(q);
  std::vector<double> v;
  Schedule s;
  if (kind == "step") {
    if (fields.size() != 3) {
      *why = head + " needs 3 values FROM:TO:T, got " + std::to_string(fields.size());
      return false;
    }
    if (!parse_values(fields, &v, why)) return false;
    s.kind = Schedule::Kind::Step;
    s.value = v[0];
    s.value_after = v[1];
    s.t_start_s = v[2];
  } else if (kind == "ramp") {
    if (fields.size() != 4) {
      *why = head + " needs 4 values FROM:TO:T0:T1, got " + std::to_string(fields.size());
      return false;
    }
    if (!parse_values(fields, &v, why)) return false;
    s.kind = Schedule::Kind::Ramp;
    s.value = v[0];
    s.value_after = v[1];
    s.t_start_s = v[2];
    s.t_end_s = v[3];
  } else if (kind == "wander") {
    if (q == Quantity::Wd && colon == std::string::npos) {
      v = {kDefaultWdWanderLow_deg, kDefaultWdWanderHigh_deg};
    } else {
      if (fields.size() < 2 || fields.size() > 4) {
        *why = head + " needs 2 to 4 values LOW:HIGH[:TAU[:SIGMA]], got " +
               std::to_string(colon == std::string::npos ? 0 : fields.size());
        return false;
      }
      if (!parse_values(fields, &v, why)) return false;
    }
    s.kind = Schedule::Kind::Wander;
    s.low = v[0];
    s.high = v[1];
    s.wander_tau_s = v.size() > 2 ? v[2] : kDefaultWanderTau_s;
    // Check the range and tau before using them for the defaults.
    if (s.low > s.high) {
      *why = "wander low bound " + fmt(s.low) + " is above the high bound " + fmt(s.high);
      return false;
    }
    s.wander_sigma_per_sqrt_s =
        v.size() > 3 ? v[3]
                     : (s.wander_tau_s > 0.0 ? default_wander_sigma(s.low, s.high, s.wander_tau_s) : 0.0);
    s.value = wander_start(q, base_value(q, base), s.low, s.high);
  } else {
    *why = "unknown schedule kind '" + kind + "' for " + qn + " (expected step, ramp or wander)";
    return false;
  }
  if (!validate_schedule(s, q, why)) return false;
  *q_out = q;
  *out = s;
  return true;
}

Schedule constant_schedule(double v) {
  Schedule s;
  s.kind = Schedule::Kind::Constant;
  s.value = v;
  return s;
}

void describe_schedule(std::ostringstream &os, const Schedule &s) {
  os << "{\"kind\":\"" << kind_name(s.kind) << "\"";
  switch (s.kind) {
    case Schedule::Kind::Constant:
      os << ",\"value\":" << fmt(s.value);
      break;
    case Schedule::Kind::Step:
      os << ",\"from\":" << fmt(s.value) << ",\"to\":" << fmt(s.value_after) << ",\"t_s\":" << fmt(s.t_start_s);
      break;
    case Schedule::Kind::Ramp:
      os << ",\"from\":" << fmt(s.value) << ",\"to\":" << fmt(s.value_after) << ",\"t0_s\":" << fmt(s.t_start_s)
         << ",\"t1_s\":" << fmt(s.t_end_s);
      break;
    case Schedule::Kind::Wander:
      os << ",\"low\":" << fmt(s.low) << ",\"high\":" << fmt(s.high) << ",\"start\":" << fmt(s.value)
         << ",\"tau_s\":" << fmt(s.wander_tau_s) << ",\"sigma_per_sqrt_s\":" << fmt(s.wander_sigma_per_sqrt_s);
      break;
    case Schedule::Kind::Series: {
      os << ",\"n\":" << s.series_t_s.size();
      if (!s.series_t_s.empty() && s.series_value.size() == s.series_t_s.size()) {
        double lo = s.series_value[0], hi = s.series_value[0];
        for (double v : s.series_value) {
          if (v < lo) lo = v;
          if (v > hi) hi = v;
        }
        os << ",\"t_first_s\":" << fmt(s.series_t_s.front()) << ",\"t_last_s\":" << fmt(s.series_t_s.back())
           << ",\"min\":" << fmt(lo) << ",\"max\":" << fmt(hi);
      }
      break;
    }
  }
  os << "}";
}

}  // namespace

// ---- Public free functions -------------------------------------------------------------------------

double default_wander_sigma(double low, double high, double tau_s) {
  return (high - low) / std::sqrt(tau_s);
}

bool validate_scenario(const Scenario &scenario, std::string *error) {
  std::string why;
  const struct {
    const Schedule *s;
    Quantity q;
  } all[] = {{&scenario.ws, Quantity::Ws}, {&scenario.wd, Quantity::Wd}, {&scenario.ti, Quantity::Ti}};
  for (const auto &e : all) {
    if (!validate_schedule(*e.s, e.q, &why)) {
      set_error(error, std::string(quantity_name(e.q)) + " (" + kind_name(e.s->kind) + "): " + why);
      return false;
    }
  }
  return true;
}

bool load_scenario_csv(const std::string &path, Scenario *out, std::string *error) {
  if (path.empty()) {
    set_error(error, "csv: no file name given (expected csv:PATH)");
    return false;
  }
  std::ifstream in(path);
  if (!in) {
    set_error(error, "cannot open scenario CSV '" + path + "'");
    return false;
  }
  static const char *const kColumns[4] = {"t_s", "ws_mps", "wd_deg", "ti"};
  int column_of[4] = {-1, -1, -1, -1};  // field index of t_s, ws_mps, wd_deg, ti
  bool have_header = false;
  Scenario sc;
  sc.ws.kind = sc.wd.kind = sc.ti.kind = Schedule::Kind::Series;
  std::string line;
  long line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line_no == 1 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);  // UTF-8 BOM
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::string where = path + ":" + std::to_string(line_no) + ": ";
    std::vector<std::string> fields = split(t, ',');
    if (!have_header) {
      bool ok = fields.size() == 4;
      for (std::size_t i = 0; ok && i < fields.size(); ++i) {
        const std::string name = trim(fields[i]);
        int c = -1;
        for (int k = 0; k < 4; ++k)
          if (name == kColumns[k]) c = k;
        if (c < 0 || column_of[c] >= 0) ok = false;
        else column_of[c] = static_cast<int>(i);
      }
      if (!ok) {
        set_error(error, where + "header must name the columns t_s,ws_mps,wd_deg,ti (got '" + t + "')");
        return false;
      }
      have_header = true;
      continue;
    }
    if (fields.size() != 4) {
      set_error(error, where + "expected 4 fields (t_s,ws_mps,wd_deg,ti), got " + std::to_string(fields.size()));
      return false;
    }
    double v[4];
    std::string why;
    for (int k = 0; k < 4; ++k) {
      if (!parse_number(fields[static_cast<std::size_t>(column_of[k])], &v[k], &why)) {
        set_error(error, where + "column " + kColumns[k] + ": " + why);
        return false;
      }
    }
    if (!sc.ws.series_t_s.empty() && !(v[0] > sc.ws.series_t_s.back())) {
      set_error(error, where + "t_s " + fmt(v[0]) + " is not after the previous row's " +
                           fmt(sc.ws.series_t_s.back()) + " (times must be strictly ascending)");
      return false;
    }
    if (!check_value(Quantity::Ws, v[1], "ws_mps", &why) || !check_value(Quantity::Wd, v[2], "wd_deg", &why) ||
        !check_value(Quantity::Ti, v[3], "ti", &why)) {
      set_error(error, where + why);
      return false;
    }
    for (Schedule *s : {&sc.ws, &sc.wd, &sc.ti}) s->series_t_s.push_back(v[0]);
    sc.ws.series_value.push_back(v[1]);
    sc.wd.series_value.push_back(v[2]);
    sc.ti.series_value.push_back(v[3]);
  }
  if (in.bad()) {
    set_error(error, "error reading scenario CSV '" + path + "'");
    return false;
  }
  if (!have_header) {
    set_error(error, path + ": no header line (expected t_s,ws_mps,wd_deg,ti)");
    return false;
  }
  if (sc.ws.series_t_s.empty()) {
    set_error(error, path + ": no data rows (the series is empty)");
    return false;
  }
  if (!validate_scenario(sc, error)) return false;
  *out = std::move(sc);
  return true;
}

bool parse_scenario(const std::string &spec, const InflowState &base, Scenario *out, std::string *error) {
  const std::string s = trim(spec);
  if (s.empty()) {
    set_error(error, "empty scenario spec (use \"constant\" for the base state)");
    return false;
  }
  Scenario sc;
  sc.ws = constant_schedule(base.ws_mps);
  sc.wd = constant_schedule(base.wd_deg);
  sc.ti = constant_schedule(base.ti);
  {
    std::string why;
    if (!validate_scenario(sc, &why)) {
      set_error(error, "base state: " + why);
      return false;
    }
  }
  if (s.compare(0, 4, "csv:") == 0) {
    if (!load_scenario_csv(trim(s.substr(4)), &sc, error)) return false;
    *out = std::move(sc);
    return true;
  }
  bool seen[3] = {false, false, false};
  for (const std::string &raw : split(s, ',')) {
    const std::string item = trim(raw);
    if (item.empty()) {
      set_error(error, "empty item in scenario spec '" + s + "'");
      return false;
    }
    if (item == "constant") continue;
    if (item.compare(0, 4, "csv:") == 0) {
      set_error(error, "'" + item + "': csv:PATH must be the whole scenario spec, not combined with other items");
      return false;
    }
    Quantity q = Quantity::Ws;
    Schedule sched;
    std::string why;
    if (!parse_item(item, base, &q, &sched, &why)) {
      set_error(error, "'" + item + "': " + why);
      return false;
    }
    const int qi = static_cast<int>(q);
    if (seen[qi]) {
      set_error(error, "'" + item + "': " + quantity_name(q) + " is scheduled twice in '" + s + "'");
      return false;
    }
    seen[qi] = true;
    (q == Quantity::Ws ? sc.ws : q == Quantity::Wd ? sc.wd : sc.ti) = sched;
  }
  *out = std::move(sc);
  return true;
}

std::string describe_scenario(const Scenario &scenario) {
  std::ostringstream os;
  os.imbue(std::locale::classic());
  os << "{\"ws\":";
  describe_schedule(os, scenario.ws);
  os << ",\"wd\":";
  describe_schedule(os, scenario.wd);
  os << ",\"ti\":";
  describe_schedule(os, scenario.ti);
  os << "}";
  return os.str();
}

// ---- ScenarioClock ---------------------------------------------------------------------------------

ScenarioClock::ScenarioClock(const Scenario &scenario, uint64_t seed) : scenario_(scenario) {
  init_track(scenario_.ws, stream_seed(seed, 0), &ws_);
  init_track(scenario_.wd, stream_seed(seed, 1), &wd_);
  init_track(scenario_.ti, stream_seed(seed, 2), &ti_);
  state_.ws_mps = evaluate(scenario_.ws, &ws_, false);
  state_.wd_deg = wakesteer::wrap360_deg(evaluate(scenario_.wd, &wd_, true));
  state_.ti = evaluate(scenario_.ti, &ti_, false);
}

void ScenarioClock::init_track(const Schedule &s, uint64_t seed, Track *tr) {
  tr->rng.seed(seed);
  tr->step = 0;
  tr->cursor = 0;
  tr->has_spare = false;
  if (s.kind == Schedule::Kind::Wander) {
    // Exact OU transition over kWanderDt_s: x' = c + (x - c) a + sigma sqrt(tau/2 (1 - a^2)) N(0, 1).
    const double tau = s.wander_tau_s > 0.0 ? s.wander_tau_s : kWanderDt_s;
    tr->decay = portable_exp_nonpositive(-kWanderDt_s / tau);
    tr->noise = s.wander_sigma_per_sqrt_s * std::sqrt(0.5 * tau * (1.0 - tr->decay * tr->decay));
    tr->x_prev = reflect(s.value, s.low, s.high);
    tr->x_next = wander_next(s, tr->x_prev, tr);
  }
}

// Marsaglia's polar method on 53-bit uniforms; normals come in pairs.
double ScenarioClock::normal(Track *tr) {
  if (tr->has_spare) {
    tr->has_spare = false;
    return tr->spare_normal;
  }
  double u = 0.0, v = 0.0, s = 0.0;
  do {
    u = 2.0 * (static_cast<double>(tr->rng() >> 11) * 0x1.0p-53) - 1.0;
    v = 2.0 * (static_cast<double>(tr->rng() >> 11) * 0x1.0p-53) - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double f = std::sqrt(-2.0 * portable_log(s) / s);
  tr->spare_normal = v * f;
  tr->has_spare = true;
  return u * f;
}

double ScenarioClock::wander_next(const Schedule &s, double x_now, Track *tr) {
  const double c = 0.5 * (s.low + s.high);
  const double x = c + (x_now - c) * tr->decay + tr->noise * normal(tr);
  return reflect(x, s.low, s.high);
}

double ScenarioClock::evaluate(const Schedule &s, Track *tr, bool circular) {
  const double t = t_s_;
  switch (s.kind) {
    case Schedule::Kind::Constant:
      return s.value;
    case Schedule::Kind::Step:
      return t < s.t_start_s ? s.value : s.value_after;
    case Schedule::Kind::Ramp:
      if (t >= s.t_end_s) return s.value_after;  // first, so t_end == t_start is a step at t_start
      if (t <= s.t_start_s) return s.value;
      return lerp(s.value, s.value_after, (t - s.t_start_s) / (s.t_end_s - s.t_start_s), circular);
    case Schedule::Kind::Wander: {
      const double frac = t / kWanderDt_s - static_cast<double>(tr->step);
      return frac <= 0.0 ? tr->x_prev : tr->x_prev + (tr->x_next - tr->x_prev) * frac;
    }
    case Schedule::Kind::Series: {
      const std::vector<double> &ts = s.series_t_s;
      const std::vector<double> &vs = s.series_value;
      const std::size_t n = ts.size() < vs.size() ? ts.size() : vs.size();
      if (n == 0) return 0.0;
      if (t <= ts[0]) return vs[0];
      while (tr->cursor + 1 < n && t >= ts[tr->cursor + 1]) ++tr->cursor;
      const std::size_t i = tr->cursor;
      if (i + 1 >= n) return vs[n - 1];
      return lerp(vs[i], vs[i + 1], (t - ts[i]) / (ts[i + 1] - ts[i]), circular);
    }
  }
  return s.value;
}

bool ScenarioClock::advance_to(double t_s) {
  if (!std::isfinite(t_s) || t_s < t_s_) return false;
  t_s_ = t_s;
  for (auto pr : {std::make_pair(&scenario_.ws, &ws_), std::make_pair(&scenario_.wd, &wd_),
                  std::make_pair(&scenario_.ti, &ti_)}) {
    const Schedule &s = *pr.first;
    Track *tr = pr.second;
    if (s.kind != Schedule::Kind::Wander) continue;
    while (static_cast<double>(tr->step + 1) * kWanderDt_s <= t_s) {
      ++tr->step;
      tr->x_prev = tr->x_next;
      tr->x_next = wander_next(s, tr->x_prev, tr);
    }
  }
  state_.ws_mps = evaluate(scenario_.ws, &ws_, false);
  state_.wd_deg = wakesteer::wrap360_deg(evaluate(scenario_.wd, &wd_, true));
  state_.ti = evaluate(scenario_.ti, &ti_, false);
  return true;
}

InflowState ScenarioClock::current() const { return state_; }

}  // namespace sim
