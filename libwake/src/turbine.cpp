// Turbine model: tabulated power and thrust, yawed as PyWake's SimpleYawModel.
#include <cmath>
#include <cstring>

#include "libwake/libwake.h"
#include "physics.hpp"

namespace {

// DTU 10 MW as PyWake 2.6 tabulates it (py_wake.examples.data.dtu10mw, power incl. its 6 % loss).
// Rows at 4-1e-8 and 25+1e-8 are PyWake's cut-in/cut-out insertions. Source: tests/data/dtu10mw_pywake.csv.
constexpr int kDtuRows = 26;
constexpr double kDtuWs[kDtuRows] = {0, 3.99999999, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14,
                                     15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 25.00000001, 100};
constexpr double kDtuPower[kDtuRows] = {0, 0, 263388, 751154, 1440738, 2355734, 3506858,
                                        4993092, 6849310, 9116402, 10000754, 10009590, 10000942,
                                        10042678, 10003480, 10001600, 10001506, 10013632, 10007428,
                                        10005360, 10002728, 10001130, 10004984, 9997558, 0, 0};
constexpr double kDtuCt[kDtuRows] = {0.059, 0.059, 0.923, 0.919, 0.904, 0.858, 0.814,
                                     0.814, 0.814, 0.814, 0.577, 0.419, 0.323, 0.259,
                                     0.211, 0.175, 0.148, 0.126, 0.109, 0.095, 0.084,
                                     0.074, 0.066, 0.059, 0.059, 0.059};

}  // namespace

extern "C" void lw_turbine_dtu10mw(lw_turbine *turbine_out) {
  if (!turbine_out) return;
  std::memset(turbine_out, 0, sizeof(*turbine_out));
  turbine_out->diameter_m = 178.3;
  turbine_out->hub_height_m = 119.0;
  turbine_out->n_rows = kDtuRows;
  for (int r = 0; r < kDtuRows; ++r) {
    turbine_out->ws_mps[r] = kDtuWs[r];
    turbine_out->power_w[r] = kDtuPower[r];
    turbine_out->ct[r] = kDtuCt[r];
  }
}

extern "C" void lw_turbine_power_ct(const lw_turbine *turbine, double ws_mps, double yaw_deg,
                                    double *power_w, double *ct) {
  if (!turbine) return;
  const double yaw_rad = yaw_deg * (libwake::kPi / 180.0);
  libwake::turbine_power_ct(*turbine, ws_mps, std::cos(yaw_rad), power_w, ct);
}
