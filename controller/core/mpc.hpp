// The paper's model-predictive controller (§2.3): yaw trajectories from two basis-function
// parameters per turbine, a pseudo-dynamic wake model (libwake with advection delays) over a 500 s
// horizon, a yaw penalty, and back-to-front sequential optimisation with DIRECT (direct.hpp).
// Pure C++: no LCM, no clock. Everything is allocated by the constructor.
#ifndef WAKESTEER_CTRL_MPC_HPP
#define WAKESTEER_CTRL_MPC_HPP

#include <libwake/libwake.h>

#include "direct.hpp"
#include "mpc_reach.hpp"

#include <string>
#include <vector>

namespace ctrl {

struct MpcConfig {
  std::string model = "niayifar-jimenez";  // libwake configuration of the internal model
  double horizon_s = 500.0;                // prediction horizon
  double dt_s = 5.0;                       // prediction step. 10 s halves the steps (50) and the
                                           // solve time (0.27 vs 0.6 ms, paper row); delays round to
                                           // 10 s; at wd 265 the same plan, J +0.1 % (coarser sum)
  double t_ah_s = 100.0;                   // basis-function time scale t_ah
  double yaw_rate_max_deg_s = 0.5;         // r_max
  double yaw_limit_deg = 33.0;             // gamma_max of the penalty and the optimiser's bounds
  double penalty_steepness = 50.0;         // sigma(x) = 0.5 tanh(steepness x) + 0.5, x in rad
  int evals_per_turbine = 40;              // DIRECT's budget for one turbine's (o1, o2)
  double reach_tolerance = 1e-12;          // a wake below this fraction of ws counts as not reaching
                                           // (the reach sets of the solve)
  int max_turbines = 128;
  int max_history_steps = 256;             // yaw history kept (>= the largest delay in steps)
  lw_turbine turbine{};                    // the farm's turbine type; DTU 10 MW when diameter_m == 0
};

struct Inflow {
  double ws_mps, wd_deg, ti;
};

// Per-step details of one cost evaluation, [turbine][step] row-major, k = 1 .. n_steps.
struct CostDetail {
  std::vector<double> power_w, omega, yaw_deg;
};

class Mpc {
 public:
  Mpc(const MpcConfig &config, const std::vector<double> &x_m, const std::vector<double> &y_m);
  ~Mpc();
  Mpc(const Mpc &) = delete;
  Mpc &operator=(const Mpc &) = delete;

  int n_turbines() const { return n_; }
  int n_steps() const { return n_steps_; }
  const MpcConfig &config() const { return cfg_; }

  // The basis function psi(o1, o2, t) [deg] (paper Eq. 3-4).
  double psi_deg(double o1, double o2, double t_s) const;
  // The penalty omega(gamma) (paper Eq. 2, its sign slip corrected: ~1 inside +/- gamma_max).
  double omega(double yaw_deg) const;

  // Record the yaw the turbines really had at the latest step (from the measurements); oldest steps
  // drop out. NaN entries are refused (false).
  bool push_history(const double *yaw_deg);
  void clear_history();

  // J = dt sum_i sum_k P_i(O, k) omega(gamma_i[k]) for parameters o (n x 2, row-major) from the
  // present yaw yaw0; false (J untouched) on invalid input. detail may be null.
  bool cost(const Inflow &inflow, const double *yaw0_deg, const double *o, double *j_out,
            CostDetail *detail = nullptr);

  struct Solve {
    double j_hold = 0.0;  // J of holding every yaw (o = 0.5, 0.5)
    double j_opt = 0.0;   // J of the plan found
    int evaluations = 0;  // cost evaluations (each turbine's own cost counts one)
    bool ok = false;
  };
  // Turbines left out of the optimisation (a failed actuator or a silent turbine): their plan is to
  // hold the yaw they start from. frozen: n flags, null for none.
  void set_frozen(const unsigned char *frozen);
  // Turbines out of service (tripped): the wake model gives them no power and no wake, so the
  // others are steered for the farm that is left. out: n flags, null for none.
  void set_out_of_service(const unsigned char *out);
  // Back-to-front sequential optimisation from the hold plan; the plan is kept for planned_yaw().
  Solve solve(const Inflow &inflow, const double *yaw0_deg);
  // Yaw of turbine i t_s after the last solve, by its planned trajectory.
  double planned_yaw_deg(int i, double t_s) const;
  const std::vector<double> &plan() const { return plan_o_; }
  // Go back to the plan before the last solve (a solve that overran its time budget); false when
  // there was none.
  bool restore_previous_plan();

  // Evaluate one turbine's share of the cost: the internal objective of the sequential optimiser
  // (public for tests that compare it with a dense grid search). j must be the turbine of the last
  // begin_turbine() (or -1 for it); NaN otherwise.
  double turbine_objective(int j, double o1, double o2);
  // Prepare turbine_objective() for turbine j with the others at plan o (n x 2): the inputs, the
  // reach sets and every receiver's sum, then j's sub-problem.
  bool begin_turbine(const Inflow &inflow, const double *yaw0_deg, const double *o, int j);
  // The reach sets of the last prepared inflow (tests: conservative against the full evaluation).
  const ReachSets &reach() const { return reach_; }
  // Bounds on o1 that keep turbine j's planned yaw within the limit.
  void o1_bounds(int j, double *lo, double *hi) const;

 private:
  MpcConfig cfg_;
  int n_ = 0, n_steps_ = 0, max_delay_ = 0;
  lw_context *wake_ = nullptr;
  lw_yaw_history *history_ = nullptr;
  std::vector<int> order_;        // turbines by downwind position, for the current wd
  std::vector<int> delay_steps_;  // [j][i]
  std::vector<double> traj_;      // [step][turbine], steps -max_delay .. n_steps
  std::vector<double> yaw0_, o_, plan_o_, power_step_, eff_prev_;
  std::vector<double> plan_yaw0_, prev_plan_o_, prev_plan_yaw0_;  // the plan's start, and the last one
  bool have_prev_plan_ = false, have_plan_ = false;
  std::vector<int> position_;     // [turbine]: its position in order_
  std::vector<unsigned char> affected_;  // [receiver]: in R(current_j_)
  std::vector<unsigned char> frozen_;  // [turbine]: held, not optimised
  std::vector<unsigned char> out_of_service_;  // [turbine]: as last given to the wake model
  Inflow inflow_{};
  int current_j_ = -1;
  // Plain DIRECT, not DIRECT-L: with 40 evaluations DIRECT-L's local bias keeps the upstream
  // turbine in a worse basin at wd 270 (-0.2 to -0.5 % J, measured), for +0.08 % at wd 265.
  Direct direct_;                   // (o1, o2) of one turbine, its storage sized here

  // Turbine j's sub-problem: only j's trajectory changes between evaluations, so each affected
  // receiver's power at a step is a function of the one yaw of j it sees then. Per [receiver][step]:
  size_t state_size_ = 0;               // doubles of one libwake delayed state
  std::vector<double> prefix_state_;    // the propagation through the turbines before j, saved
  std::vector<int> state_of_;           // the entry whose saved state serves (prefix yaws repeat)
  std::vector<int> j_row_;              // the trajectory row of j's yaw that the receiver sees
  std::vector<unsigned char> same_as_previous_;  // all inputs but j's equal the previous step's
  std::vector<double> omega_fixed_;     // the receiver's penalty (receivers other than j)
  static constexpr int kMemo = 8;       // terms P omega remembered per entry, by j's yaw
  std::vector<double> memo_yaw_, memo_term_;  // [receiver][step][kMemo]
  std::vector<unsigned char> memo_count_, memo_next_;

  // The solve's reach sets and the receivers' sums at the current plan.
  ReachSets reach_;
  std::vector<unsigned char> cone_;     // [source][receiver]: direct wake reach at the inflow
  std::vector<double> receiver_total_;  // [receiver]: its sum at the current plan
  std::vector<int> varying_pos_;        // [receiver][n]: positions varying in j's sub-problem
  std::vector<int> varying_count_;      // [receiver]
  std::vector<int> fixed_pos_;          // scratch: a receiver's fixed sources
  std::vector<double> scratch_state_;   // one libwake delayed state
  double power_monotone_to_mps_ = 0.0;  // the power table does not decrease up to this wind speed

  bool prepare(const Inflow &inflow, const double *yaw0_deg, const double *o);
  // Turbine t's advection delay to receiver i in steps (0 for i itself).
  int delay_to(int t, int i) const { return t == i ? 0 : delay_steps_[static_cast<size_t>(t) * n_ + i]; }
  // Reach sets for the prepared inflow and trajectories, then every receiver's sum (receiver_total_).
  bool prepare_reach();
  // receiver_sum() over the turbines that can reach i only (its reach-set influencers).
  bool receiver_sum_reach(int i, double *sum);
  // Turbine j's sub-problem: its affected receivers and their per-step data.
  bool begin_subproblem(int j);
  // Turbine j's best (o1, o2) into x (from the plan's), its receivers' sums updated.
  bool optimise_turbine(int j, double *x, int *evaluations);
  // For a turbine whose wake reaches no one: whether holding its yaw is its exact optimum.
  bool hold_is_optimal(int j) const;
  void fill_trajectory(int i);
  // Sum over steps of turbine i's penalised power [W], reusing steps whose inputs repeat.
  double receiver_sum(int i, double *power_out, double *omega_out);
  // The per-step data above for affected receiver i of turbine current_j_'s sub-problem.
  bool prepare_receiver(int i);
  // receiver_sum() of affected receiver i inside the sub-problem, from that data.
  double affected_sum(int i);
};

}  // namespace ctrl

#endif
