// The paper's MPC (see mpc.hpp).
#include "mpc.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace ctrl {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

double objective_callback(const double *x, void *data) {
  auto *self = static_cast<std::pair<Mpc *, int *> *>(data);
  ++*self->second;
  return self->first->turbine_objective(-1, x[0], x[1]) * 1e-9;  // GJ: DIRECT's tolerances are relative
}

}  // namespace

Mpc::Mpc(const MpcConfig &config, const std::vector<double> &x_m, const std::vector<double> &y_m)
    : cfg_(config), direct_(2, config.evals_per_turbine < 1 ? 1 : config.evals_per_turbine) {
  n_ = static_cast<int>(x_m.size());
  if (n_ < 1 || n_ > cfg_.max_turbines || y_m.size() != x_m.size())
    throw std::invalid_argument("MPC layout: 1 .. max_turbines turbines, x and y of equal length");
  if (!(cfg_.dt_s > 0) || !(cfg_.horizon_s >= cfg_.dt_s) || !(cfg_.t_ah_s > 0) || !(cfg_.yaw_rate_max_deg_s > 0) ||
      !(cfg_.yaw_limit_deg > 0) || cfg_.evals_per_turbine < 4 || cfg_.max_history_steps < 1 ||
      !(cfg_.reach_tolerance > 0 && cfg_.reach_tolerance < 1))
    throw std::invalid_argument("MPC configuration out of range");
  n_steps_ = static_cast<int>(std::lround(cfg_.horizon_s / cfg_.dt_s));
  lw_model_config model;
  if (lw_model_config_by_name(cfg_.model.c_str(), &model) != LW_OK)
    throw std::invalid_argument("unknown wake model '" + cfg_.model + "'");
  lw_turbine turbine = cfg_.turbine;
  if (turbine.diameter_m <= 0.0) lw_turbine_dtu10mw(&turbine);
  lw_status status;
  wake_ = lw_context_create(n_, &turbine, &model, &status);
  if (!wake_ || lw_set_layout(wake_, n_, x_m.data(), y_m.data()) != LW_OK)
    throw std::runtime_error(std::string("libwake: ") + lw_status_message(status));
  history_ = lw_yaw_history_create(n_, cfg_.max_history_steps);
  if (!history_) throw std::runtime_error("yaw history: out of memory");
  max_delay_ = cfg_.max_history_steps;  // delays are clamped to the history kept
  order_.assign(n_, 0);
  delay_steps_.assign(static_cast<size_t>(n_) * n_, 0);
  traj_.assign(static_cast<size_t>(max_delay_ + n_steps_ + 1) * n_, 0.0);
  yaw0_.assign(n_, 0.0);
  o_.assign(2 * static_cast<size_t>(n_), 0.5);
  plan_o_.assign(2 * static_cast<size_t>(n_), 0.5);
  prev_plan_o_.assign(2 * static_cast<size_t>(n_), 0.5);
  plan_yaw0_.assign(n_, 0.0);
  prev_plan_yaw0_.assign(n_, 0.0);
  power_step_.assign(static_cast<size_t>(n_steps_) * n_, 0.0);
  eff_prev_.assign(n_, 0.0);
  position_.assign(n_, 0);
  affected_.assign(n_, 0);
  reach_.init(n_);
  cone_.assign(static_cast<size_t>(n_) * n_, 0);
  receiver_total_.assign(n_, 0.0);
  varying_pos_.assign(static_cast<size_t>(n_) * n_, 0);
  varying_count_.assign(n_, 0);
  fixed_pos_.assign(n_, 0);
  frozen_.assign(n_, 0);
  out_of_service_.assign(n_, 0);
  const size_t entries = static_cast<size_t>(n_) * n_steps_;
  state_size_ = lw_delayed_state_size(wake_);
  prefix_state_.assign(entries * state_size_, 0.0);
  scratch_state_.assign(state_size_, 0.0);
  state_of_.assign(entries, 0);
  j_row_.assign(entries, 0);
  same_as_previous_.assign(entries, 0);
  omega_fixed_.assign(entries, 0.0);
  memo_yaw_.assign(entries * kMemo, 0.0);
  memo_term_.assign(entries * kMemo, 0.0);
  memo_count_.assign(entries, 0);
  memo_next_.assign(entries, 0);
  // Where the power does not drop with wind speed, less yaw never costs power (hold_is_optimal).
  const lw_turbine *table = lw_context_turbine(wake_);
  int rising = 0;
  while (rising + 1 < table->n_rows && table->power_w[rising + 1] >= table->power_w[rising]) ++rising;
  power_monotone_to_mps_ =
      rising + 1 == table->n_rows ? std::numeric_limits<double>::infinity() : table->ws_mps[rising];
}

Mpc::~Mpc() {
  lw_yaw_history_destroy(history_);
  lw_context_destroy(wake_);
}

// psi(o1, o2, t) = 2 (o1 - 1/2) sat[0,1]((t / t_ah - t_sn(o2)) / (2 |o1 - 1/2|)) r_max t_ah,
// t_sn(o2) = o2 (1 - 2 |o1 - 1/2|): a ramp at r_max starting at t_sn t_ah (paper Eq. 3-4).
double Mpc::psi_deg(double o1, double o2, double t_s) const {
  const double a = o1 - 0.5;
  const double width = 2.0 * std::fabs(a);
  if (width <= 0.0) return 0.0;
  const double t_start = o2 * (1.0 - width);
  const double s = std::clamp((t_s / cfg_.t_ah_s - t_start) / width, 0.0, 1.0);
  return 2.0 * a * s * cfg_.yaw_rate_max_deg_s * cfg_.t_ah_s;
}

// omega = sigma(gamma_max - gamma) sigma(gamma - gamma_min), sigma(x) = tanh(50 x) / 2 + 1/2, x in rad.
double Mpc::omega(double yaw_deg) const {
  auto sigma = [this](double x_rad) { return 0.5 * std::tanh(cfg_.penalty_steepness * x_rad) + 0.5; };
  return sigma((cfg_.yaw_limit_deg - yaw_deg) * kDeg) * sigma((yaw_deg + cfg_.yaw_limit_deg) * kDeg);
}

bool Mpc::push_history(const double *yaw_deg) { return lw_yaw_history_push(history_, yaw_deg) == LW_OK; }
void Mpc::clear_history() { lw_yaw_history_clear(history_); }

// Inputs of a cost evaluation: delays and order for the inflow, the yaw before now (history, held
// at yaw0 where there is none), the planned trajectories.
bool Mpc::prepare(const Inflow &inflow, const double *yaw0_deg, const double *o) {
  current_j_ = -1;  // new inputs: the sub-problem data of begin_turbine() no longer apply
  if (!yaw0_deg || !o || !std::isfinite(inflow.ws_mps) || !std::isfinite(inflow.wd_deg) || !std::isfinite(inflow.ti) ||
      inflow.ws_mps <= 0.0 || inflow.ti < 0.0 || inflow.ti > 1.0)
    return false;
  for (int i = 0; i < n_; ++i) {
    if (!std::isfinite(yaw0_deg[i]) || std::fabs(yaw0_deg[i]) > 90.0) return false;
    if (!(o[2 * i] >= 0.0 && o[2 * i] <= 1.0 && o[2 * i + 1] >= 0.0 && o[2 * i + 1] <= 1.0)) return false;
  }
  inflow_ = inflow;
  if (lw_delay_matrix(wake_, inflow.ws_mps, inflow.wd_deg, cfg_.dt_s, nullptr, delay_steps_.data()) != LW_OK ||
      lw_downwind_order(wake_, inflow.wd_deg, order_.data()) != LW_OK)
    return false;
  for (int &d : delay_steps_) d = std::min(d, max_delay_);
  for (int p = 0; p < n_; ++p) position_[order_[p]] = p;
  std::copy(yaw0_deg, yaw0_deg + n_, yaw0_.begin());
  std::copy(o, o + 2 * n_, o_.begin());
  // Steps -max_delay .. -1 from the history (newest = step -1), held at yaw0 where there is none.
  const int have = lw_yaw_history_size(history_);
  for (int back = 1; back <= max_delay_; ++back) {
    double *row = &traj_[static_cast<size_t>(max_delay_ - back) * n_];
    for (int i = 0; i < n_; ++i) row[i] = have > 0 ? lw_yaw_history_get(history_, i, back - 1) : yaw0_[i];
  }
  for (int i = 0; i < n_; ++i) fill_trajectory(i);
  return true;
}

// Planned yaw of turbine i at steps 0 .. n_steps: gamma_i(0) + psi(o_i, k dt). Not clipped: the
// penalty and the optimiser's bounds keep it in range.
void Mpc::fill_trajectory(int i) {
  for (int k = 0; k <= n_steps_; ++k)
    traj_[static_cast<size_t>(max_delay_ + k) * n_ + i] = yaw0_[i] + psi_deg(o_[2 * i], o_[2 * i + 1], k * cfg_.dt_s);
}

bool Mpc::cost(const Inflow &inflow, const double *yaw0_deg, const double *o, double *j_out, CostDetail *detail) {
  if (!j_out || !prepare(inflow, yaw0_deg, o)) return false;
  if (detail) {
    detail->power_w.assign(static_cast<size_t>(n_) * n_steps_, 0.0);
    detail->omega.assign(static_cast<size_t>(n_) * n_steps_, 0.0);
    detail->yaw_deg.assign(static_cast<size_t>(n_) * n_steps_, 0.0);
    for (int i = 0; i < n_; ++i)
      for (int k = 1; k <= n_steps_; ++k)
        detail->yaw_deg[static_cast<size_t>(i) * n_steps_ + (k - 1)] = traj_[static_cast<size_t>(max_delay_ + k) * n_ + i];
  }
  double sum = 0.0;
  for (int i = 0; i < n_; ++i)
    sum += receiver_sum(i, detail ? detail->power_w.data() : nullptr, detail ? detail->omega.data() : nullptr);
  *j_out = cfg_.dt_s * sum;  // J = dt sum_i sum_k P_i omega_i (paper Eq. 5)
  return true;
}

void Mpc::o1_bounds(int j, double *lo, double *hi) const {
  // The ramp ends at yaw0 + (2 o1 - 1) r_max t_ah: keep it within +/- the limit.
  const double span = cfg_.yaw_rate_max_deg_s * cfg_.t_ah_s;  // 50 deg
  *lo = std::clamp(0.5 + (-cfg_.yaw_limit_deg - yaw0_[j]) / (2.0 * span), 0.0, 1.0);
  *hi = std::clamp(0.5 + (cfg_.yaw_limit_deg - yaw0_[j]) / (2.0 * span), 0.0, 1.0);
}

bool Mpc::begin_turbine(const Inflow &inflow, const double *yaw0_deg, const double *o, int j) {
  return j >= 0 && j < n_ && prepare(inflow, yaw0_deg, o) && prepare_reach() && begin_subproblem(j);
}

Mpc::Solve Mpc::solve(const Inflow &inflow, const double *yaw0_deg) {
  Solve result;
  if (have_plan_) {  // kept for restore_previous_plan()
    prev_plan_o_ = plan_o_;
    prev_plan_yaw0_ = plan_yaw0_;
    have_prev_plan_ = true;
  }
  std::vector<double> &o = plan_o_;
  std::fill(o.begin(), o.end(), 0.5);  // hold
  if (!prepare(inflow, yaw0_deg, o.data()) || !prepare_reach()) return result;
  auto total = [this]() {  // J = dt sum_i sum_k P_i omega_i (paper Eq. 5), receivers in index order
    double sum = 0.0;
    for (int i = 0; i < n_; ++i) sum += receiver_total_[i];
    return cfg_.dt_s * sum;
  };
  result.j_hold = total();
  int evaluations = 0;
  // Back to front: the most downstream turbine first, each with the others at their current plan.
  for (int p = n_ - 1; p >= 0; --p) {
    const int j = order_[p];
    if (frozen_[j]) continue;  // held at its yaw0 (o = 0.5, 0.5)
    double x[2];
    if (!optimise_turbine(j, x, &evaluations)) return result;
    o[2 * j] = x[0];
    o[2 * j + 1] = x[1];
  }
  result.evaluations = evaluations;
  result.j_opt = total();  // the receivers' sums at the final plan (the incremental bookkeeping)
  result.ok = true;
  std::copy(yaw0_deg, yaw0_deg + n_, plan_yaw0_.begin());  // the plan starts from here
  have_plan_ = true;
  return result;
}

bool Mpc::hold_is_optimal(int j) const {
  // P_tab(U cos gamma) omega(gamma) does not increase with |gamma| (omega is log-concave and
  // symmetric) where the table's power does not drop with speed: at yaw0 = 0 holding is best, and
  // the search would keep the plan. A misaligned turbine is still searched, so that the row's plans
  // stay those of before: turning it to 0 at once (its exact optimum, o2 = 0 on the bound) gave
  // J +0 to +0.02 % on 200 random row solves and halved the evaluations, but changes the plans;
  // the search costs little here (its own power only).
  return yaw0_[j] == 0.0 && inflow_.ws_mps <= power_monotone_to_mps_;
}

bool Mpc::optimise_turbine(int j, double *x, int *evaluations) {
  double lb[2], ub[2];
  o1_bounds(j, &lb[0], &ub[0]);
  lb[1] = 0.0;
  ub[1] = 1.0;
  x[0] = std::clamp(o_[2 * j], lb[0], ub[0]);
  x[1] = o_[2 * j + 1];
  const double start[2] = {x[0], x[1]};  // the plan's (the objective overwrites o_ while it runs)
  const bool alone = reach_.size(j) == 1;  // its wake reaches no one: its own power only
  if (out_of_service_[j] || (alone && hold_is_optimal(j))) {
    if (x[0] == o_[2 * j] && x[1] == o_[2 * j + 1]) return true;  // plan and sums unchanged
    o_[2 * j] = x[0];
    o_[2 * j + 1] = x[1];
    fill_trajectory(j);
    return receiver_sum_reach(j, &receiver_total_[j]);
  }
  if (!begin_subproblem(j)) return false;
  const double hold = turbine_objective(j, x[0], x[1]);
  if (ub[0] - lb[0] > 1e-12) {
    std::pair<Mpc *, int *> data{this, evaluations};
    double best = 0.0;
    const bool searched = direct_.maximise(objective_callback, &data, lb, ub, x, &best);
    if (!searched || best * 1e9 < hold) {  // keep the current plan unless DIRECT found better
      x[0] = start[0];
      x[1] = start[1];
    }
  }
  // The plan's trajectory for j, and the sums of the receivers it changes.
  o_[2 * j] = x[0];
  o_[2 * j + 1] = x[1];
  fill_trajectory(j);
  for (int i = 0; i < n_; ++i)
    if (affected_[i]) receiver_total_[i] = affected_sum(i);
  current_j_ = -1;
  return true;
}

void Mpc::set_frozen(const unsigned char *frozen) {
  for (int i = 0; i < n_; ++i) frozen_[i] = frozen ? frozen[i] : 0;
}

void Mpc::set_out_of_service(const unsigned char *out) {
  bool changed = false;
  for (int i = 0; i < n_; ++i) {
    const unsigned char o = out && out[i] ? 1 : 0;
    changed |= o != out_of_service_[i];
    out_of_service_[i] = o;
  }
  if (changed) lw_set_out_of_service(wake_, out_of_service_.data());
}

double Mpc::planned_yaw_deg(int i, double t_s) const {
  if (i < 0 || i >= n_) return 0.0;
  return plan_yaw0_[i] + psi_deg(plan_o_[2 * i], plan_o_[2 * i + 1], t_s);
}

bool Mpc::restore_previous_plan() {
  if (!have_prev_plan_) return false;
  plan_o_ = prev_plan_o_;  // same sizes: no allocation
  plan_yaw0_ = prev_plan_yaw0_;
  have_prev_plan_ = false;
  return true;
}

}  // namespace ctrl
