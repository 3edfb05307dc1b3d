// wakesteer-controller over LCM: one process serves every env of a vector. Per env it keeps an MPC
// (with the yaw history of what the turbines really did) and a safety layer; for every farm
// measurement it answers exactly one yaw command (lockstep never stalls), after the safety layer.
//
// The control law of every mode is controller/core/control.hpp (pure); this layer decodes, checks,
// waits and publishes. In mpc-estimate and rl-direct, a measurement at a decision point waits for
// the trainer's inflow_estimate_t / yaw_rate_action_t that answers it (same meas_seq); after
// --input-timeout wall seconds without one it is decided without it (fallback flags, a deadline
// miss). A measurement that fails its check is answered with MODE_HOLD, all valid = 0
// (FALLBACK_MEAS_STALE). Messages of another run, of an old episode or undecodable are dropped and
// counted. The process exits when the simulator of its run reports STATE_CLOSED, or on SIGINT/SIGTERM.
#ifndef WAKESTEER_CTRL_SERVER_HPP
#define WAKESTEER_CTRL_SERVER_HPP

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "control.hpp"
#include "libwake/libwake.h"

#ifndef WAKESTEER_DEFAULT_LUT
#define WAKESTEER_DEFAULT_LUT "models/lut/row3.json"
#endif

namespace lcm {
class LCM;
}

namespace ctrl {

struct ControllerOptions {
  std::string mode = "greedy";
  std::vector<double> fixed_yaw_deg;
  std::vector<double> x_m{0.0, 891.5, 1783.0}, y_m{0.0, 0.0, 0.0};
  lw_turbine turbine{};  // --turbine (DTU 10 MW when diameter_m == 0)
  std::string model = "niayifar-jimenez";
  int n_envs = 1;
  int64_t run_id = 0;
  double dt_s = 5.0;
  double period_s = 60.0;           // MPC re-plans, table decisions (the paper's 60 s)
  double start_after_s = 0.0;
  bool plausibility = true;  // --no-plausibility turns the measurement checks off
  double yaw_limit_deg = 33.0;
  bool yaw_limit_given = false;
  double rl_period_s = 10.0;
  double input_timeout_s = 5.0;
  double meas_timeout_s = 10.0;  // wall time without a measurement: the simulator is dead or silent
  double solve_budget_ms = 1000.0;
  bool status_every_step = true;  // --status events: a status only when something happened
  std::string policy_path;
  std::string key_path;  // --key FILE (default WAKESTEER_KEY_FILE); "": unsigned
  InflowEstimatorConfig estimator;  // mpc-measured, lut: --estimate-* (windows, EMA weight, vanes)
  bool estimate_correction = false; // mpc-estimate: --estimate-correction
  double lut_hysteresis_deg = 1.0;
  std::string lut_path = WAKESTEER_DEFAULT_LUT;  // --mode lut: the yaw table (the shipped one by default)
  bool help = false;
};

bool parse_controller_options(int argc, char **argv, ControllerOptions *out, std::string *error);
const char *controller_usage();
// The control law the options ask for; the policy of mpc-policy / rl-policy is left to the caller
// (run_controller loads --policy or the compiled-in one).
ControlConfig control_config(const ControllerOptions &options);
int run_controller(const ControllerOptions &options);

// The process's LCM layer on a caller's LCM: run_controller passes LCM_DEFAULT_URL's, a test
// "memq://" (in-process), so that the handlers can be driven without a network (tests/fuzz/).
// Single-threaded: every handler runs inside lcm.handle*(). options and config must outlive it.
class LcmController {
 public:
  LcmController(const ControllerOptions &options, const ControlConfig &config, lcm::LCM &lcm);
  ~LcmController();
  LcmController(const LcmController &) = delete;
  LcmController &operator=(const LcmController &) = delete;

  int run();  // until the simulator of its run closes or SIGINT/SIGTERM (0), or an LCM error (1)
  // Decisions that waited for the trainer's input longer than --input-timeout (every waiting one
  // with expire_all) go ahead without it; run() calls it after every wait.
  void expire_pending(bool expire_all);
  bool closing() const;     // the simulator of its run reported STATE_CLOSED
  long n_rejected() const;  // inputs rejected (and logged) so far, all envs and channels

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ctrl

#endif
