// Turbine tables from CSV files (see turbine_csv.hpp).
#include "turbine_csv.hpp"

#include <cstring>
#include <vector>

#include "text.hpp"

namespace libwake {
namespace {

constexpr const char *kColumns = "ws_mps,power_w,ct";
// The table's units are m/s, W and - (dimensionless), named in the header.
constexpr HeaderColumn kHeader[3] = {{"ws", {"ws_mps", "ws_m_s"}, "m/s"},
                                     {"power", {"power_w", nullptr}, "W"},
                                     {"ct", {"ct", nullptr}, "dimensionless"}};

}  // namespace

lw_status load_turbine_csv(const char *path, double diameter_m, double hub_height_m, lw_turbine *turbine_out,
                           std::string *error) {
  const std::string file = path ? path : "(null)";
  if (!path || !turbine_out) {
    *error = "turbine: no file given";
    return LW_ERR_ARGUMENT;
  }
  if (!std::isfinite(diameter_m) || !std::isfinite(hub_height_m)) {
    *error = file + ": the rotor diameter and hub height must be finite";
    return LW_ERR_NONFINITE;
  }
  if (diameter_m <= 0 || hub_height_m <= 0) {
    *error = file + ": the rotor diameter and hub height must be positive (D " + number_text(diameter_m) +
             " m, hub " + number_text(hub_height_m) + " m)";
    return LW_ERR_RANGE;
  }
  std::vector<std::string> lines;
  bool too_long = false;
  // Bounded: the table's rows plus as many comment lines again and a little more.
  if (!read_lines(path, 2 * LW_MAX_TABLE_ROWS + 64, &lines, &too_long)) {
    *error = file + ": cannot read the turbine table";
    return LW_ERR_IO;
  }
  lw_turbine t;
  std::memset(&t, 0, sizeof(t));
  t.diameter_m = diameter_m;
  t.hub_height_m = hub_height_m;
  bool header_seen = false;
  for (size_t l = 0; l < lines.size(); ++l) {
    const std::string where = file + ":" + std::to_string(l + 1) + ": ";
    if (is_comment(lines[l])) continue;
    const std::vector<std::string> fields = split_fields(lines[l], ',');
    if (fields.size() != 3) {
      *error = where + std::to_string(fields.size()) + " column" + (fields.size() == 1 ? "" : "s") +
               ", expected 3 (" + kColumns + ")";
      return LW_ERR_IO;
    }
    if (!header_seen) {  // the first line of data names the columns
      header_seen = true;
      std::string why;
      if (!check_header(fields, kHeader, 3, kColumns, &why)) {
        *error = where + "the header '" + trim(lines[l]) + "': " + why;
        return LW_ERR_IO;
      }
      continue;
    }
    if (t.n_rows >= LW_MAX_TABLE_ROWS) {
      *error = where + "more than " + std::to_string(LW_MAX_TABLE_ROWS) + " rows";
      return LW_ERR_CAPACITY;
    }
    double v[3];
    for (int c = 0; c < 3; ++c) {
      const NumberKind kind = parse_number(fields[c], &v[c]);
      if (kind == NumberKind::kNotANumber) {
        *error = where + "'" + fields[c] + "' is not a number (column " + std::to_string(c + 1) + " of " + kColumns + ")";
        return LW_ERR_IO;
      }
      if (kind == NumberKind::kNotFinite) {
        *error = where + "'" + fields[c] + "' is not finite (column " + std::to_string(c + 1) + " of " + kColumns + ")";
        return LW_ERR_NONFINITE;
      }
    }
    if (v[0] < 0 || v[1] < 0 || v[2] < 0) {
      *error = where + "negative " + (v[0] < 0 ? "wind speed" : v[1] < 0 ? "power" : "Ct") +
               " (ws, power and Ct must be >= 0)";
      return LW_ERR_RANGE;
    }
    if (t.n_rows > 0 && v[0] <= t.ws_mps[t.n_rows - 1]) {
      *error = where + "ws " + number_text(v[0]) + " m/s does not follow " + number_text(t.ws_mps[t.n_rows - 1]) +
               " m/s (the table must be sorted by ws, strictly ascending)";
      return LW_ERR_RANGE;
    }
    t.ws_mps[t.n_rows] = v[0];
    t.power_w[t.n_rows] = v[1];
    t.ct[t.n_rows] = v[2];
    ++t.n_rows;
  }
  if (too_long) {
    *error = file + ": too many lines for a turbine table (at most " + std::to_string(LW_MAX_TABLE_ROWS) + " rows)";
    return LW_ERR_CAPACITY;
  }
  if (t.n_rows < 2) {
    *error = file + ": " + (header_seen ? "fewer than 2 rows" : "no header line (" + std::string(kColumns) + ")") +
             " in the turbine table";
    return LW_ERR_IO;
  }
  *turbine_out = t;
  return LW_OK;
}

}  // namespace libwake

extern "C" lw_status lw_turbine_load_csv(const char *path, double diameter_m, double hub_height_m,
                                         lw_turbine *turbine_out) {
  std::string error;
  return libwake::load_turbine_csv(path, diameter_m, hub_height_m, turbine_out, &error);
}
