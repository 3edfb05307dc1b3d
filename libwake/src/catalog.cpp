// Named turbines and layouts, and turbine / layout specifications as the processes and tools take
// them (--turbine, --layout, wake-eval's "turbine"): the one place that knows them.
#include <cctype>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "libwake/libwake.h"
#include "text.hpp"
#include "turbine_csv.hpp"

namespace {

// Vestas V80 (2 MW) of Horns Rev 1 as PyWake 2.6.20 tabulates it (py_wake/examples/data/hornsrev1.py,
// its V80 table and wt_x/wt_y): PowerCtTabular, linear interpolation, the end
// values held outside the table (no separate cut-in or cut-out: power(26) = 2 MW, ct(26) = 0.053).
constexpr double kV80DiameterM = 80.0;
constexpr double kV80HubM = 70.0;
constexpr int kV80Rows = 23;
constexpr double kV80Ws[kV80Rows] = {3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25};
constexpr double kV80Power[kV80Rows] = {0,       66600,   154000,  282000,  460000,  696000,  996000,  1341000,
                                        1661000, 1866000, 1958000, 1988000, 1997000, 1999000, 2000000, 2000000,
                                        2000000, 2000000, 2000000, 2000000, 2000000, 2000000, 2000000};
constexpr double kV80Ct[kV80Rows] = {0,     0.818, 0.806, 0.804, 0.805, 0.806, 0.807, 0.793, 0.739, 0.709, 0.409, 0.314,
                                     0.249, 0.202, 0.167, 0.14,  0.119, 0.102, 0.088, 0.077, 0.067, 0.06,  0.053};

// Horns Rev 1, the 80 published positions (PyWake's hornsrev1.wt_x / wt_y, shifted so that
// min x = min y = 0) [m]: 10 columns of 8, about 7 D (560 m) apart both ways.
constexpr int kHornsRevTurbines = 80;
constexpr double kHornsRevX[kHornsRevTurbines] = {
    0,    68,   137,  205,  273,  341,  410,  478,  560,  628,  697,  765,  833,  901,  970,  1038,
    1120, 1188, 1257, 1325, 1393, 1461, 1530, 1598, 1680, 1748, 1817, 1885, 1953, 2021, 2090, 2158,
    2240, 2308, 2377, 2445, 2513, 2581, 2650, 2718, 2800, 2868, 2937, 3005, 3073, 3141, 3210, 3278,
    3360, 3428, 3497, 3565, 3633, 3701, 3770, 3838, 3920, 3988, 4057, 4125, 4193, 4261, 4330, 4398,
    4480, 4548, 4617, 4685, 4753, 4821, 4890, 4958, 5040, 5108, 5177, 5245, 5313, 5381, 5450, 5518};
constexpr double kHornsRevColumnY[8] = {3891, 3335, 2779, 2223, 1668, 1112, 556, 0};  // y repeats per column

const char *const kTurbineNames[] = {"dtu10mw", "v80", nullptr};
const char *const kLayoutNames[] = {"row3", "grid4x4", "hornsrev1", nullptr};

// The paper's row: 3 turbines 5 D apart along x. The grid: 4 x 4, 5 D along x, 4 D along y (the
// MPC and simulator benches' 16 turbines). Both in the farm's rotor diameters.
constexpr int kRowTurbines = 3, kRowSpacingD = 5;
constexpr int kGridSide = 4, kGridSpacingXD = 5, kGridSpacingYD = 4;

lw_status fill_layout(const char *name, double diameter_m, int capacity, int *n_out, double *x_m, double *y_m) {
  int n = 0;
  if (std::strcmp(name, "row3") == 0) n = kRowTurbines;
  else if (std::strcmp(name, "grid4x4") == 0) n = kGridSide * kGridSide;
  else if (std::strcmp(name, "hornsrev1") == 0) n = kHornsRevTurbines;
  else return LW_ERR_ARGUMENT;
  if (n > capacity) return LW_ERR_CAPACITY;
  for (int i = 0; i < n; ++i) {
    if (n == kRowTurbines) {  // (i * 5) * D: 0, 891.5, 1783 m for the DTU 10 MW, exactly as before
      x_m[i] = (i * kRowSpacingD) * diameter_m;
      y_m[i] = 0.0;
    } else if (n == kGridSide * kGridSide) {  // turbine i: column i % 4 along x, row i / 4 along y
      x_m[i] = ((i % kGridSide) * kGridSpacingXD) * diameter_m;
      y_m[i] = ((i / kGridSide) * kGridSpacingYD) * diameter_m;
    } else {
      x_m[i] = kHornsRevX[i];
      y_m[i] = kHornsRevColumnY[i % 8];
    }
  }
  *n_out = n;
  return LW_OK;
}

bool is_name(const char *const *names, const std::string &s) {
  for (int k = 0; names[k]; ++k)
    if (s == names[k]) return true;
  return false;
}

std::string joined(const char *const *names) {
  std::string out;
  for (int k = 0; names[k]; ++k) out += (k ? ", " : "") + std::string(names[k]);
  return out;
}

// Where turbine i came from, for errors: "FILE:LINE: " for a CSV, "" otherwise.
struct Origin {
  std::string file;
  std::vector<int> line_of;  // per turbine, 1-based; empty: not from a file
  std::string at(int i) const {
    return line_of.empty() ? "" : file + ":" + std::to_string(line_of[static_cast<size_t>(i)]) + ": ";
  }
  std::string turbine(int i) const {
    return "turbine " + std::to_string(i) + (line_of.empty() ? "" : " (line " + std::to_string(line_of[static_cast<size_t>(i)]) + ")");
  }
};

std::string point_text(double x, double y) { return "(" + libwake::number_text(x) + ", " + libwake::number_text(y) + ")"; }

lw_status validate_layout(int n, const double *x_m, const double *y_m, double min_spacing_m, int capacity,
                          const Origin &origin, std::string *error) {
  if (n < 1) {
    *error = (origin.file.empty() ? "" : origin.file + ": ") + "no turbine in the layout";
    return LW_ERR_ARGUMENT;
  }
  if (n > capacity) {
    *error = (origin.file.empty() ? "" : origin.file + ": ") + std::to_string(n) +
             " turbines is more than the maximum of " + std::to_string(capacity);
    return LW_ERR_CAPACITY;
  }
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(x_m[i]) || !std::isfinite(y_m[i])) {
      *error = origin.at(i) + origin.turbine(i) + ": its position is not finite";
      return LW_ERR_NONFINITE;
    }
  // O(n^2) over at most a few thousand pairs of a layout of 1024: at set-up only.
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < i; ++j) {
      const double d = std::hypot(x_m[i] - x_m[j], y_m[i] - y_m[j]);
      if (d == 0.0) {
        *error = origin.at(i) + origin.turbine(i) + " at " + point_text(x_m[i], y_m[i]) + " duplicates " +
                 origin.turbine(j);
        return LW_ERR_ARGUMENT;
      }
      if (d < min_spacing_m) {
        *error = origin.at(i) + origin.turbine(i) + " at " + point_text(x_m[i], y_m[i]) + " is " +
                 libwake::number_text(d) + " m from " + origin.turbine(j) + " at " + point_text(x_m[j], y_m[j]) +
                 ", closer than one rotor diameter (" + libwake::number_text(min_spacing_m) + " m)";
        return LW_ERR_RANGE;
      }
    }
  return LW_OK;
}

// "x,y" of a layout's row into (x, y); false with *why.
bool parse_point(const std::vector<std::string> &fields, double *x, double *y, std::string *why) {
  if (fields.size() != 2) {
    *why = std::to_string(fields.size()) + " value" + (fields.size() == 1 ? "" : "s") + ", expected 2 (x_m,y_m)";
    return false;
  }
  double *out[2] = {x, y};
  for (int c = 0; c < 2; ++c) {
    const libwake::NumberKind kind = libwake::parse_number(fields[static_cast<size_t>(c)], out[c]);
    if (kind != libwake::NumberKind::kOk) {
      *why = "'" + fields[static_cast<size_t>(c)] + "' is not a " +
             (kind == libwake::NumberKind::kNotFinite ? "finite number" : "number") + " (" + (c ? "y_m" : "x_m") + ")";
      return false;
    }
  }
  return true;
}

// A layout CSV: header line "x_m,y_m", then one turbine a row, '#' comments.
lw_status read_layout_csv(const std::string &path, int capacity, std::vector<double> *x, std::vector<double> *y,
                          Origin *origin, std::string *error) {
  std::vector<std::string> lines;
  bool too_long = false;
  origin->file = path;
  if (!libwake::read_lines(path.c_str(), 4 * static_cast<size_t>(capacity) + 64, &lines, &too_long)) {
    *error = "cannot read '" + path + "' (neither a layout name: " + joined(kLayoutNames) +
             ", nor 'x,y;x,y;...', nor a readable CSV file)";
    return LW_ERR_IO;
  }
  bool header_seen = false;
  for (size_t l = 0; l < lines.size(); ++l) {
    if (libwake::is_comment(lines[l])) continue;
    const std::string where = path + ":" + std::to_string(l + 1) + ": ";
    const std::vector<std::string> fields = libwake::split_fields(lines[l], ',');
    if (!header_seen) {
      header_seen = true;
      // Positions in metres, named in the header: a layout in km is refused, not read as metres.
      static constexpr libwake::HeaderColumn kHeader[2] = {{"x", {"x_m", nullptr}, "m"}, {"y", {"y_m", nullptr}, "m"}};
      std::string why;
      if (fields.size() != 2) {
        *error = where + "the header '" + libwake::trim(lines[l]) + "' is not 'x_m,y_m'";
        return LW_ERR_IO;
      }
      if (!libwake::check_header(fields, kHeader, 2, "x_m,y_m", &why)) {
        *error = where + "the header '" + libwake::trim(lines[l]) + "': " + why;
        return LW_ERR_IO;
      }
      continue;
    }
    double px = 0, py = 0;
    std::string why;
    if (!parse_point(fields, &px, &py, &why)) {
      *error = where + why;
      return LW_ERR_IO;
    }
    if (static_cast<int>(x->size()) >= capacity) {
      *error = where + "more than the maximum of " + std::to_string(capacity) + " turbines";
      return LW_ERR_CAPACITY;
    }
    x->push_back(px);
    y->push_back(py);
    origin->line_of.push_back(static_cast<int>(l + 1));
  }
  if (too_long) {
    *error = path + ": more lines than a layout of at most " + std::to_string(capacity) + " turbines";
    return LW_ERR_CAPACITY;
  }
  return LW_OK;
}

// "x,y;x,y;...": the pairs in metres.
lw_status read_layout_inline(const std::string &spec, int capacity, std::vector<double> *x, std::vector<double> *y,
                             std::string *error) {
  const std::vector<std::string> pairs = libwake::split_fields(spec, ';');
  for (size_t p = 0; p < pairs.size(); ++p) {
    if (pairs[p].empty()) continue;  // "0,0;" : a trailing ';'
    double px = 0, py = 0;
    std::string why;
    if (!parse_point(libwake::split_fields(pairs[p], ','), &px, &py, &why)) {
      *error = "turbine " + std::to_string(x->size()) + " '" + pairs[p] + "': " + why;
      return LW_ERR_ARGUMENT;
    }
    if (static_cast<int>(x->size()) >= capacity) {
      *error = "more than the maximum of " + std::to_string(capacity) + " turbines";
      return LW_ERR_CAPACITY;
    }
    x->push_back(px);
    y->push_back(py);
  }
  return LW_OK;
}

}  // namespace

extern "C" const char *const *lw_turbine_names(void) { return kTurbineNames; }
extern "C" const char *const *lw_layout_names(void) { return kLayoutNames; }

extern "C" lw_status lw_turbine_by_name(const char *name, lw_turbine *turbine_out) {
  if (!name || !turbine_out) return LW_ERR_ARGUMENT;
  if (std::strcmp(name, "dtu10mw") == 0) {
    lw_turbine_dtu10mw(turbine_out);
    return LW_OK;
  }
  if (std::strcmp(name, "v80") != 0) return LW_ERR_ARGUMENT;
  std::memset(turbine_out, 0, sizeof(*turbine_out));
  turbine_out->diameter_m = kV80DiameterM;
  turbine_out->hub_height_m = kV80HubM;
  turbine_out->n_rows = kV80Rows;
  for (int r = 0; r < kV80Rows; ++r) {
    turbine_out->ws_mps[r] = kV80Ws[r];
    turbine_out->power_w[r] = kV80Power[r];
    turbine_out->ct[r] = kV80Ct[r];
  }
  return LW_OK;
}

extern "C" lw_status lw_turbine_from_spec(const char *spec, lw_turbine *turbine_out, char *error, size_t error_size) {
  if (!spec || !turbine_out) {
    libwake::put_error(error, error_size, "turbine: no specification given");
    return LW_ERR_ARGUMENT;
  }
  const std::string s = spec;
  if (is_name(kTurbineNames, s)) return lw_turbine_by_name(spec, turbine_out);
  // PATH:D=<m>:hub=<m>: the options are the trailing ':'-separated key=value parts.
  const std::string usage = "a turbine is a name (" + joined(kTurbineNames) +
                            ") or a CSV table with its rotor diameter and hub height, PATH:D=<m>:hub=<m>";
  std::string path = s;
  double diameter_m = NAN, hub_m = NAN;
  while (true) {
    const size_t colon = path.rfind(':');
    if (colon == std::string::npos) break;
    const std::string part = path.substr(colon + 1);
    const size_t eq = part.find('=');
    if (eq == std::string::npos) break;
    const std::string key = part.substr(0, eq), text = part.substr(eq + 1);
    double v = 0;
    if ((key != "D" && key != "hub") || libwake::parse_number(text, &v) != libwake::NumberKind::kOk || !(v > 0)) {
      libwake::put_error(error, error_size,
                         "turbine '" + s + "': '" + part + "' is neither D=<m> nor hub=<m> with a positive number (" +
                             usage + ")");
      return LW_ERR_ARGUMENT;
    }
    (key == "D" ? diameter_m : hub_m) = v;
    path = path.substr(0, colon);
  }
  if (std::isnan(diameter_m) || std::isnan(hub_m)) {
    const bool looks_like_file = s.find('/') != std::string::npos || s.find('.') != std::string::npos ||
                                 s.find(':') != std::string::npos;
    libwake::put_error(error, error_size,
                       looks_like_file ? "turbine '" + s + "': a CSV table needs its rotor diameter and hub height (" +
                                             usage + ")"
                                       : "unknown turbine '" + s + "' (" + usage + ")");
    return LW_ERR_ARGUMENT;
  }
  std::string why;
  const lw_status status = libwake::load_turbine_csv(path.c_str(), diameter_m, hub_m, turbine_out, &why);
  if (status != LW_OK) libwake::put_error(error, error_size, why);
  return status;
}

extern "C" lw_status lw_layout_by_name(const char *name, double diameter_m, int capacity, int *n_out, double *x_m,
                                       double *y_m) {
  if (!name || !n_out || !x_m || !y_m || capacity < 1 || !std::isfinite(diameter_m) || !(diameter_m > 0))
    return LW_ERR_ARGUMENT;
  return fill_layout(name, diameter_m, capacity, n_out, x_m, y_m);
}

extern "C" lw_status lw_layout_validate(int n_turbines, const double *x_m, const double *y_m, double min_spacing_m,
                                        int capacity, char *error, size_t error_size) {
  if ((n_turbines > 0 && (!x_m || !y_m)) || !std::isfinite(min_spacing_m) || min_spacing_m < 0) {
    libwake::put_error(error, error_size, "layout: invalid arguments");
    return LW_ERR_ARGUMENT;
  }
  std::string why;
  const lw_status status = validate_layout(n_turbines, x_m, y_m, min_spacing_m, capacity, Origin{}, &why);
  if (status != LW_OK) libwake::put_error(error, error_size, why);
  return status;
}

extern "C" lw_status lw_layout_from_spec(const char *spec, double diameter_m, int capacity, int *n_out, double *x_m,
                                         double *y_m, char *error, size_t error_size) {
  if (!spec || !n_out || !x_m || !y_m || capacity < 1 || !std::isfinite(diameter_m) || !(diameter_m > 0)) {
    libwake::put_error(error, error_size, "layout: invalid arguments");
    return LW_ERR_ARGUMENT;
  }
  const std::string s = spec;
  if (is_name(kLayoutNames, s)) {
    const lw_status status = fill_layout(spec, diameter_m, capacity, n_out, x_m, y_m);
    if (status == LW_ERR_CAPACITY)
      libwake::put_error(error, error_size, "layout '" + s + "' has more turbines than the maximum of " +
                                                std::to_string(capacity));
    if (status != LW_OK) return status;
    std::string why;  // a named layout in the rotor diameters of a large turbine may still be too tight
    const lw_status valid = validate_layout(*n_out, x_m, y_m, diameter_m, capacity, Origin{}, &why);
    if (valid != LW_OK) libwake::put_error(error, error_size, "layout '" + s + "': " + why);
    return valid;
  }
  std::vector<double> x, y;
  Origin origin;
  std::string why;
  const bool inline_pairs = s.find(';') != std::string::npos || s.find(',') != std::string::npos;
  lw_status status = inline_pairs ? read_layout_inline(s, capacity, &x, &y, &why)
                                  : read_layout_csv(s, capacity, &x, &y, &origin, &why);
  if (status == LW_OK)
    status = validate_layout(static_cast<int>(x.size()), x.data(), y.data(), diameter_m, capacity, origin, &why);
  if (status != LW_OK) {
    libwake::put_error(error, error_size, inline_pairs ? "layout '" + s + "': " + why : why);
    return status;
  }
  for (size_t i = 0; i < x.size(); ++i) {
    x_m[i] = x[i];
    y_m[i] = y[i];
  }
  *n_out = static_cast<int>(x.size());
  return LW_OK;
}
