// The embedded policies' observation, computed from every measurement the controller
// steps: per turbine the rolling means of the measured wind speed, wind direction and yaw offset
// over the last K measurements (WindGym's Mes/TurbMes convention, core/mes_class.py: a deque of the
// per-step samples, `ws_rolling_mean` / `wd_rolling_mean` over `window_length`), optionally
// followed by the policy's previous action. The trainer computes the same numbers in
// python/wakesteer/envs/obs.py (window_mean): the same double operations in the same order,
// then one rounding to float, so an exported actor sees here bit for bit what it was trained on.
//
// The policy file names its layout in obs_tag:
//   "raw ws,wd,yaw per turbine"                  one sample (K = 1): a file that names no window
//   "raw ws,wd,yaw per turbine mean 60s"         K = 60 s / dt measurements
//   "... +prev action"                           the previous action after the 3 N_T means
// Pure C++, no LCM; memory allocated by the constructor, push() and mean() allocate nothing.
#ifndef WAKESTEER_CTRL_OBSERVATION_HPP
#define WAKESTEER_CTRL_OBSERVATION_HPP

#include <string>
#include <vector>

#include "wakesteer/angles.h"

namespace ctrl {

constexpr int kMaxObsWindowSteps = 720;  // one hour of 5 s measurements
constexpr const char *kObsTagBase = "raw ws,wd,yaw per turbine";

struct ObsLayout {
  int window_steps = 1;      // K measurements averaged (1: the latest alone)
  bool prev_action = false;  // the previous action follows the means
};

// obs_tag -> layout for a controller stepping every dt_s; false with the reason for a tag of this
// grammar that it does not compute (a window that is not a whole number of steps, an unknown
// suffix). A tag outside the grammar (files of other tools) is read as one sample.
bool parse_obs_tag(const std::string &tag, double dt_s, ObsLayout *out, std::string *why);

// The farm's measured wind direction from a raw observation (3 per turbine, wd second): turbine
// 0's plus the mean of the others' differences to it wrapped to [-180, 180), wrapped to [0, 360),
// in double (obs.py farm_wd_reference: the same operations). The reference of a relative
// wind-direction action (POLICY_TAG_MPC_ESTIMATE_DWD).
double farm_wd_reference(const float *obs, int n_turbines);
// Angles in degrees: [-180, 180) and [0, 360) (common/include/wakesteer/angles.h).
using wakesteer::wrap180_deg;
using wakesteer::wrap360_deg;

class ObsWindow {
 public:
  ObsWindow(int n_turbines, int window_steps);
  int window_steps() const { return k_; }
  void clear() { count_ = 0; head_ = 0; }
  // One measurement (n_turbines values each), the oldest dropped once K are held.
  void push(const double *ws_mps, const double *wd_deg, const double *yaw_deg);
  // Per turbine (ws, wd, yaw) means over what is held (the newest alone after clear + one push),
  // 3 n_turbines floats: ws and yaw arithmetic means, wd the mean of the differences to the
  // newest sample wrapped to [-180, 180), added to it and wrapped to [0, 360).
  void mean(float *obs_out) const;
  bool empty() const { return count_ == 0; }

 private:
  int n_, k_;
  int count_ = 0, head_ = 0;  // head_: the slot the next push writes
  std::vector<double> ws_, wd_, yaw_;  // [slot * n + turbine]
};

}  // namespace ctrl

#endif
