// One env's control law: from a farm measurement (plus the inflow or action its mode needs) to the
// yaw command, through the safety layer. Modes: greedy, fixed, mpc-ideal (inflow = truth),
// mpc-estimate (inflow = the trainer's estimate), mpc-policy (inflow = the embedded C policy),
// rl-direct (yaw rates from the trainer), rl-policy (yaw rates from the embedded C policy); the
// baselines without learning: mpc-measured (inflow = a classical estimate from the turbines' measurements, inflow_estimator.hpp),
// lut (a steady yaw table scheduled on the filtered measured wd, with hysteresis, yaw_table.hpp);
// mpc-adaptive and lut-adaptive (mpc-measured and lut on the adaptive-bandwidth estimate: the
// estimator's kAdaptive filter).
// Pure C++, no LCM, no clock: the process layer decodes, waits and publishes. All memory is
// allocated by the constructor; step() allocates nothing (a test counts).
#ifndef WAKESTEER_CTRL_CONTROL_HPP
#define WAKESTEER_CTRL_CONTROL_HPP

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "inflow_estimator.hpp"
#include "mpc.hpp"
#include "observation.hpp"
#include "plausibility.hpp"
#include "policy.h"
#include "safety.hpp"
#include "yaw_table.hpp"

namespace ctrl {

enum class Mode { kGreedy, kFixed, kMpcIdeal, kMpcEstimate, kMpcPolicy, kRlDirect, kRlPolicy, kMpcMeasured, kLut, kMpcAdaptive, kLutAdaptive };
bool parse_mode(const std::string &name, Mode *out);
const char *mode_name(Mode mode);
inline bool is_mpc(Mode m) {
  return m == Mode::kMpcIdeal || m == Mode::kMpcEstimate || m == Mode::kMpcPolicy || m == Mode::kMpcMeasured ||
         m == Mode::kMpcAdaptive;
}
inline bool is_lut(Mode m) { return m == Mode::kLut || m == Mode::kLutAdaptive; }
inline bool is_rl(Mode m) { return m == Mode::kRlDirect || m == Mode::kRlPolicy; }

// The same values as yaw_command_t.MODE_* and controller_status_t.FALLBACK_* (the process layer
// copies them into the messages; this core does not include LCM).
enum CommandMode : int8_t { kCmdGreedy = 0, kCmdFixed = 1, kCmdMpc = 2, kCmdRl = 3, kCmdHold = 4 };
enum Fallback : int32_t {
  kFallbackInflowStale = 1,
  kFallbackMeasStale = 2,
  kFallbackSolver = 4,
  kFallbackGreedy = 8,
  kFallbackTurbineFault = 16,
  kFallbackYawClipped = 32,
  kFallbackRateClipped = 64,
};

struct ControlConfig {
  Mode mode = Mode::kGreedy;
  std::vector<double> fixed_yaw_deg;            // kFixed
  std::vector<double> x_m{0.0, 891.5, 1783.0};  // layout (the MPC's model)
  std::vector<double> y_m{0.0, 0.0, 0.0};
  lw_turbine turbine{};                         // the farm's turbines (the MPC's model and the
                                                // plausibility checks); DTU 10 MW when diameter_m == 0
  MpcConfig mpc;                                // model, horizon, dt, budget
  double dt_s = 5.0;                            // command period (the simulator's step)
  double mpc_period_s = 60.0;                   // MPC re-solve period (the paper's loop)
  double rl_period_s = 10.0;                    // SAC-RL decision period
  double start_after_s = 0.0;                   // greedy before (burn-in)
  double yaw_limit_deg = 33.0;                  // safety layer and MPC bounds
  double yaw_rate_max_deg_s = 0.5;
  const policy_t *policy = nullptr;             // kMpcPolicy, kRlPolicy (raw-observation policy)
  bool plausibility = true;                     // check the measurements and react (plausibility.hpp)
  PlausibilityConfig plausibility_config;       // its dt and rate are set from the above
  InflowEstimatorConfig estimator;              // kMpcMeasured, kLut, corrections (its dt is set from the above)
  bool estimate_correction = false;             // kMpcEstimate: the input's inflow is a correction
                                                // (dws, dwd, dti) to the estimator's estimate
  const YawTable *yaw_table = nullptr;          // kLut; must fit the layout
  double lut_hysteresis_deg = 1.0;              // kLut: the table's wd input moves only by more
  double lut_hysteresis_mps = 0.5;              //   than this (field campaigns: 1-2 deg); ws likewise
};

// Everything step() reads. Pointers to n_turbines values each; truth/estimate/rates as their
// mode needs them, flagged invalid when missing.
struct ControlInput {
  double t_s = 0.0;
  const double *ws_mps = nullptr, *wd_deg = nullptr, *yaw_deg = nullptr;  // measured
  // For the plausibility checks (all null: no checks): nacelle heading, power, status bits.
  const double *heading_deg = nullptr, *power_w = nullptr;
  const int32_t *status = nullptr;
  bool inflow_valid = false;  // kMpcIdeal: truth of this step; kMpcEstimate: the estimate for it
  Inflow inflow{};
  bool rates_valid = false;   // kRlDirect: rates for this decision
  const double *yaw_rate_deg_s = nullptr;
};

struct ControlOutput {
  int8_t mode = kCmdGreedy;
  int32_t fallback_flags = 0;
  bool solved = false;        // an MPC solve ran at this step
  Inflow inflow{};            // the inflow that solve used (valid when solved)
  Mpc::Solve solve;
  const uint32_t *turbine_fault = nullptr;  // n TurbineFault bit sets (latched), or null
};

// Reactions to what the plausibility checks find, per turbine and for the farm:
//   yaw actuator stuck       left out of the MPC's optimisation, modelled and held at its measured
//                            offset (it cannot follow anyway); the others are planned around it
//   yaw actuator slow        flagged, still commanded: it turns (late) and the MPC re-plans from
//                            its measured offset at every solve
//   silent                   left out, held at its last command and modelled by it: nothing moves
//                            a turbine the controller cannot see
//   tripped                  out of service in the wake model (no power, no wake) and left out;
//                            the others are steered for the farm that is left; trainer-driven
//                            modes: greedy for the farm
//   anemometer / vane fault  mpc-measured and lut leave the faulted sensor out of their estimate;
//                            the embedded policies (mpc-policy, rl-policy) see the wind speed from
//                            the turbine's power curve (or its last good value) and the healthy
//                            vanes' median instead; trainer-driven modes (mpc-estimate, rl-direct)
//                            cannot clean the trainer's input: greedy for the farm; modes that read
//                            no wind sensor (greedy, fixed, mpc-ideal): flagged only

class ControlCore {
 public:
  explicit ControlCore(const ControlConfig &config);
  int n_turbines() const { return n_; }
  const ControlConfig &config() const { return cfg_; }
  // A new episode: the turbines are at yaw_deg now.
  void reset(const double *yaw_deg);
  // Decision points where the process must gather an input before calling step(): an MPC solve is
  // due (kMpcEstimate waits for the estimate) or an RL decision (kRlDirect waits for rates).
  bool solve_due(double t_s) const;
  bool rl_decision_due(double t_s) const;
  // The command for this step (n_turbines offsets [deg], already through the safety layer).
  const double *step(const ControlInput &in, ControlOutput *out);
  // The solve of the last step() overran its time budget: go back to the plan before it (a late
  // plan is no plan: keep the previous one) and recompute that step's command from it. Null when there was no
  // previous plan (the new one then stands).
  const double *redo_with_previous_plan(const ControlInput &in, ControlOutput *out);
  // The observation the policies see: per turbine (ws, wd, yaw), raw (the policy normalises),
  // with faulted sensors replaced (see the reactions above): rolling means over the policy's
  // window of measurements (observation.hpp; `in` itself before any was stepped), then the
  // previous action when its layout has one.
  void observation(const ControlInput &in, float *obs_out) const;
  const ObsLayout &obs_layout() const { return obs_layout_; }
  const PlausibilityMonitor *monitor() const { return monitor_.get(); }
  const InflowEstimator *estimator() const { return estimator_.get(); }  // kMpcMeasured, kLut
  // kLut: a table decision is due (the filtered wd is read every mpc_period_s), and the table's
  // present input (after the hysteresis).
  bool lut_decision_due(double t_s) const;
  double lut_wd_deg() const { return lut_wd_deg_; }

 private:
  ControlConfig cfg_;
  int n_ = 0;
  std::unique_ptr<Mpc> mpc_;
  SafetyLayer safety_;
  bool have_plan_ = false, have_rl_target_ = false;
  double t_plan_s_ = 0.0, t_rl_s_ = 0.0, t_episode0_s_ = 0.0, t_prev_plan_s_ = 0.0;
  bool had_plan_before_ = false;
  bool episode_started_ = false;
  std::vector<double> proposed_, command_, rl_target_, rates_;
  std::unique_ptr<PlausibilityMonitor> monitor_;
  bool have_command_ = false;                       // command_ went out (the monitor's reference)
  std::vector<double> model_yaw_, ws_clean_, wd_clean_, ws_last_good_, wd_last_good_;
  std::vector<unsigned char> frozen_, out_of_service_;
  // The monitor's step and the inputs cleaned of faulted readings; true: greedy for the farm.
  bool check_measurements(const ControlInput &in);
  void hold_faulted_turbines(const ControlInput &in);
  std::vector<float> obs_, action_, prev_action_;
  ObsLayout obs_layout_;
  std::unique_ptr<ObsWindow> obs_window_;  // the embedded policy's rolling means (policy modes)
  bool wd_relative_ = false;               // mpc-policy: the wd action is relative to the measured wd
  bool correction_ = false;                // the inflow (input or policy) corrects the estimator's
  void remember_action();
  std::unique_ptr<InflowEstimator> estimator_;
  std::vector<unsigned char> ws_usable_, wd_usable_;
  bool have_lut_ = false;
  double t_lut_s_ = 0.0, lut_wd_deg_ = 0.0, lut_ws_mps_ = 0.0;
  std::vector<double> lut_yaw_;
  void push_estimator_sample(const ControlInput &raw);
  bool corrected_inflow(const Inflow &correction, Inflow *out);  // false: no estimate to correct yet
  void propose_from_table(const ControlInput &in, ControlOutput *o);
  void propose_from_plan(double t_s, ControlOutput *o);
  const double *finish(ControlOutput *o, ControlOutput *out);
};

}  // namespace ctrl

#endif
