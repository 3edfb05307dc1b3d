// Plausibility checks of the turbines' own measurements: each turbine against its
// neighbours and its own history, every step, to find the failures a farm throws at a controller
// when the turbine does not report them: an anemometer stuck, noisy or returning garbage, a vane
// bias, a yaw actuator stuck or slowed, a tripped turbine, a turbine whose readings went silent.
// Findings latch for the episode (no flapping in and out of the optimisation); the control core
// decides the reaction. Pure C++, no LCM, no clock; all memory is allocated by the constructor.
#ifndef WAKESTEER_CTRL_PLAUSIBILITY_HPP
#define WAKESTEER_CTRL_PLAUSIBILITY_HPP

#include <libwake/libwake.h>

#include <cstdint>
#include <vector>

namespace ctrl {

// Bits as controller_status_t.TFAULT_* (the process layer copies them).
enum TurbineFault : uint32_t {
  kFaultWsStuck = 1,        // the anemometer repeats its value while the neighbours' change
  kFaultWsImplausible = 2,  // it disagrees with the turbine's own power (power curve inverted)
  kFaultWdBias = 4,         // the vane keeps an offset from the other turbines' median
  kFaultYawActuator = 8,    // the nacelle does not follow the commands (stuck or slow)
  kFaultTripped = 16,       // no power in a wind that should give some
  kFaultSilent = 32,        // every reading repeats while the neighbours' change
  kFaultReported = 64,      // the measurement's own status bits flag a fault
};
constexpr uint32_t kFaultWsBad = kFaultWsStuck | kFaultWsImplausible;

struct PlausibilityConfig {
  double dt_s = 5.0;
  double yaw_rate_max_deg_s = 0.5;
  // Repeats: a reading equal to its previous one while some healthy neighbour's wind speed moved
  // by more than neighbour_change_mps, from a turbine whose own wind speed changed before (in
  // turbulence no reading repeats; in a steady free stream without turbulence every one does, and
  // nothing is flagged).
  int ws_repeat_steps = 4;            // ws alone: stuck after 4 repeats (20 s)
  int silent_repeat_steps = 3;        // ws, wd and power together: silent after 3 (15 s)
  double neighbour_change_mps = 0.01;
  int ws_changes_needed = 3;          // and only once the turbine's own wind speed changed 3 times
  // Wind speed against power: in partial load the power curve gives the rotor wind speed back.
  double ws_residual_mps = 2.0;       // |ws - ws(power)| counts as a miss above this
  int ws_window_steps = 6;            // implausible after ws_misses_needed misses in the last 6 steps
  int ws_misses_needed = 3;
  double partial_load_low = 0.02, partial_load_high = 0.97;  // of rated power: invertible there
  // Trip: power below trip_power_fraction of rated in a measured wind of at least trip_min_ws_mps.
  double trip_power_fraction = 0.01;
  double trip_min_ws_mps = 5.5;       // the DTU 10 MW gives >= 0.4 MW there even at 33 deg yaw
  int trip_steps = 2;
  // Vane: exponentially averaged offset from the median of the healthy turbines (needs >= 3).
  double wd_bias_deg = 6.0;
  double wd_tau_s = 120.0;
  double wd_warmup_s = 120.0;         // no verdict in an episode's first 2 minutes
  // Actuator: at a step where the last command asked for at least yaw_min_error_deg of motion,
  // the heading moved less than yaw_follow_fraction of what the rate limit allows.
  double yaw_min_error_deg = 1.0;
  double yaw_follow_fraction = 0.4;
  int yaw_steps = 3;
  // A flagged actuator that still turns by less than this fraction of the allowed motion is stuck
  // (the controller holds it); one that turns more is slow (it is still commanded).
  double yaw_stuck_fraction = 0.1;
};

// One step's measured values, n each. status: the measurement's STATUS_* bits per turbine.
struct MeasurementFrame {
  double t_s = 0.0;  // episode time
  const double *ws_mps = nullptr, *wd_deg = nullptr, *yaw_deg = nullptr, *heading_deg = nullptr, *power_w = nullptr;
  const int32_t *status = nullptr;  // may be null (all OK)
};

// The measurement's status bits (farm_measurements_t.STATUS_*; the core does not include LCM).
enum ReportedStatus : int32_t {
  kReportedTripped = 1, kReportedWsFault = 2, kReportedWdFault = 4, kReportedYawFault = 8, kReportedYawStuck = 16,
  kReportedPowerFault = 32,
};

class PlausibilityMonitor {
 public:
  PlausibilityMonitor(const PlausibilityConfig &config, const lw_turbine &turbine, int n_turbines);
  void reset();  // a new episode
  // One step. prev_command_deg: the offsets commanded after the previous measurement (NaN where
  // none was given, null before the first command). Returns the OR of every turbine's faults.
  uint32_t update(const MeasurementFrame &frame, const double *prev_command_deg);
  uint32_t fault(int i) const { return fault_[i]; }
  const uint32_t *faults() const { return fault_.data(); }
  double fault_t_s(int i) const { return fault_t_s_[i]; }  // when its first fault latched (NaN: none)
  // Rotor wind speed from the power curve (partial load), NaN when the power does not tell.
  // Of the latest run of steps whose motion fell short: the mean of moved / allowed (1 when the
  // last step followed); yaw_stuck(i): an actuator fault that barely moves.
  double yaw_follow_ratio(int i) const;
  bool yaw_stuck(int i) const;
  double ws_from_power(double power_w, double yaw_deg) const;
  // The median wd of the turbines without a wd fault (NaN: none).
  double healthy_wd_median_deg() const { return wd_median_deg_; }
  const PlausibilityConfig &config() const { return cfg_; }

 private:
  PlausibilityConfig cfg_;
  lw_turbine turbine_;
  int n_;
  double rated_w_ = 0.0;
  int steps_ = 0;  // in the episode
  double t_s_ = 0.0, t0_s_ = 0.0;  // now, and the episode's first update
  std::vector<uint32_t> fault_;
  std::vector<double> fault_t_s_;
  std::vector<double> prev_ws_, prev_wd_, prev_power_, prev_heading_, prev_yaw_;
  std::vector<int> ws_repeats_, silent_repeats_, trip_steps_, yaw_misses_;
  std::vector<int> ws_changes_;  // steps its wind speed changed in the episode (capped)
  std::vector<uint32_t> ws_miss_bits_;  // the last ws_window_steps verdicts, one bit each
  std::vector<double> wd_offset_avg_deg_;
  std::vector<double> yaw_follow_sum_;  // sum of moved / allowed over the current run of misses
  std::vector<double> scratch_;         // the median's sort buffer
  double wd_median_deg_ = 0.0;
  void latch(int i, uint32_t bits);
  void check_wd_bias(const MeasurementFrame &f);
};

}  // namespace ctrl

#endif
