// A yaw look-up table (mode lut), as field wake-steering campaigns run: the steady optimum
// yaw offset of every turbine over wind direction (and optionally wind speed), made offline by
// `tools/wakesteer lut build` (python/wakesteer/evaluation/lut.py) from the MPC's steady wake model.
//
// File (JSON, written by lut.py; format "wakesteer-yaw-table", version 1):
//   layout {x_m, y_m}       the farm it was made for (must be the controller's, to kLayoutTolM)
//   wd_deg [K]              strictly ascending, within [0, 360); periodic when it closes the circle
//                           (first + 360 - last no larger than its largest step)
//   ws_mps [L]              strictly ascending (one value: no wind-speed dependence)
//   yaw_deg [L][K][N]       the offsets [deg], |yaw| <= 90
//   plus the descriptive keys lut.py writes (turbine, model, ti, optimiser, gain, command, git
//   revision); any other key is refused (a typo must not go unnoticed).
// Lookup: linear in wd (across 360 when periodic; outside a non-periodic axis: greedy, 0) and in ws
// (clamped to the axis' ends). Loading allocates; lookup() allocates nothing.
#ifndef WAKESTEER_CTRL_YAW_TABLE_HPP
#define WAKESTEER_CTRL_YAW_TABLE_HPP

#include <string>
#include <vector>

namespace ctrl {

constexpr const char *kYawTableFormat = "wakesteer-yaw-table";
constexpr int kYawTableVersion = 1;
constexpr double kLayoutTolM = 0.5;     // a table's layout against the controller's
constexpr int kMaxTableAxis = 36001;    // 0.01 deg over the circle

struct YawTable {
  std::vector<double> x_m, y_m, wd_deg, ws_mps;
  std::vector<double> yaw_deg;  // [(ws * K + wd) * N + turbine]
  bool periodic = false;
  std::string model;
  int n_turbines() const { return static_cast<int>(x_m.size()); }
  // n_turbines offsets for (wd, ws).
  void lookup(double wd_deg, double ws_mps, double *yaw_out) const;
};

// Parses and checks a table file; false with one line saying what is wrong (the file, the key, the
// value) for anything that is not a table of this format.
bool load_yaw_table(const std::string &path, YawTable *out, std::string *error);
bool parse_yaw_table(const std::string &text, YawTable *out, std::string *error);
// The table fits the controller's farm: same turbine count and positions.
bool yaw_table_fits(const YawTable &t, const std::vector<double> &x_m, const std::vector<double> &y_m,
                    std::string *error);

}  // namespace ctrl

#endif
