// One env's control law: from a farm measurement (plus the inflow or action its mode needs) to the
// yaw command, through the safety layer. Modes (issue 4): greedy, fixed, mpc-ideal (inflow = truth),
// mpc-estimate (inflow = the trainer's estimate), mpc-policy (inflow = the embedded C policy),
// rl-direct (yaw rates from the trainer), rl-policy (yaw rates from the embedded C policy).
// Pure C++, no LCM, no clock: the process layer decodes, waits and publishes. All memory is
// allocated by the constructor; step() allocates nothing (a test counts).
#ifndef WAKESTEER_CTRL_CONTROL_HPP
#define WAKESTEER_CTRL_CONTROL_HPP

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mpc.hpp"
#include "policy.h"
#include "safety.hpp"

namespace ctrl {

enum class Mode { kGreedy, kFixed, kMpcIdeal, kMpcEstimate, kMpcPolicy, kRlDirect, kRlPolicy };
bool parse_mode(const std::string &name, Mode *out);
const char *mode_name(Mode mode);
inline bool is_mpc(Mode m) { return m == Mode::kMpcIdeal || m == Mode::kMpcEstimate || m == Mode::kMpcPolicy; }
inline bool is_rl(Mode m) { return m == Mode::kRlDirect || m == Mode::kRlPolicy; }

// The same values as yaw_command_t.MODE_* and controller_status_t.FALLBACK_* (the process layer
// copies them into the messages; this core does not include LCM).
enum CommandMode : int8_t { kCmdGreedy = 0, kCmdFixed = 1, kCmdMpc = 2, kCmdRl = 3, kCmdHold = 4 };
enum Fallback : int32_t {
  kFallbackInflowStale = 1,
  kFallbackMeasStale = 2,
  kFallbackSolver = 4,
  kFallbackGreedy = 8,
  kFallbackYawClipped = 32,
  kFallbackRateClipped = 64,
};

struct ControlConfig {
  Mode mode = Mode::kGreedy;
  std::vector<double> fixed_yaw_deg;            // kFixed
  std::vector<double> x_m{0.0, 891.5, 1783.0};  // layout (the MPC's model)
  std::vector<double> y_m{0.0, 0.0, 0.0};
  MpcConfig mpc;                                // model, horizon, dt, budget
  double dt_s = 5.0;                            // command period (the simulator's step)
  double mpc_period_s = 60.0;                   // MPC re-solve period (the paper's loop)
  double rl_period_s = 10.0;                    // SAC-RL decision period
  double start_after_s = 0.0;                   // greedy before (burn-in)
  double yaw_limit_deg = 33.0;                  // safety layer and MPC bounds
  double yaw_rate_max_deg_s = 0.5;
  const policy_t *policy = nullptr;             // kMpcPolicy, kRlPolicy (raw-observation policy)
};

// Everything step() reads. Pointers to n_turbines values each; truth/estimate/rates as their
// mode needs them, flagged invalid when missing.
struct ControlInput {
  double t_s = 0.0;
  const double *ws_mps = nullptr, *wd_deg = nullptr, *yaw_deg = nullptr;  // measured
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
};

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
  // The solve of the last step() overran its time budget: go back to the plan before it (issue 4:
  // keep the previous plan) and recompute that step's command from it. Null when there was no
  // previous plan (the new one then stands).
  const double *redo_with_previous_plan(const ControlInput &in, ControlOutput *out);
  // The observation the policies see: per turbine (ws, wd, yaw), raw (the policy normalises).
  void observation(const ControlInput &in, float *obs_out) const;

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
  std::vector<float> obs_, action_;
  void propose_from_plan(double t_s, ControlOutput *o);
  const double *finish(ControlOutput *o, ControlOutput *out);
};

}  // namespace ctrl

#endif
