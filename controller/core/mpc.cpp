// The paper's MPC (see mpc.hpp).
#include "mpc.hpp"

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace ctrl {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

double objective_callback(unsigned n, const double *x, double *grad, void *data) {
  (void)n;
  (void)grad;  // DIRECT is derivative-free
  auto *self = static_cast<std::pair<Mpc *, int *> *>(data);
  ++*self->second;
  return self->first->turbine_objective(-1, x[0], x[1]) * 1e-9;  // GJ: DIRECT's tolerances are relative
}

}  // namespace

Mpc::Mpc(const MpcConfig &config, const std::vector<double> &x_m, const std::vector<double> &y_m)
    : cfg_(config) {
  n_ = static_cast<int>(x_m.size());
  if (n_ < 1 || n_ > cfg_.max_turbines || y_m.size() != x_m.size())
    throw std::invalid_argument("MPC layout: 1 .. max_turbines turbines, x and y of equal length");
  if (!(cfg_.dt_s > 0) || !(cfg_.horizon_s >= cfg_.dt_s) || !(cfg_.t_ah_s > 0) || !(cfg_.yaw_rate_max_deg_s > 0) ||
      !(cfg_.yaw_limit_deg > 0) || cfg_.evals_per_turbine < 4 || cfg_.max_history_steps < 1)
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
  fixed_part_.assign(n_, 0.0);
  affected_.assign(n_, 0);
  frozen_.assign(n_, 0);
  out_of_service_.assign(n_, 0);
  const size_t entries = static_cast<size_t>(n_) * n_steps_;
  state_size_ = lw_delayed_state_size(wake_);
  prefix_state_.assign(entries * state_size_, 0.0);
  state_of_.assign(entries, 0);
  j_row_.assign(entries, 0);
  same_as_previous_.assign(entries, 0);
  omega_fixed_.assign(entries, 0.0);
  memo_yaw_.assign(entries * kMemo, 0.0);
  memo_term_.assign(entries * kMemo, 0.0);
  memo_count_.assign(entries, 0);
  memo_next_.assign(entries, 0);
  // Plain DIRECT, not DIRECT-L: with 40 evaluations DIRECT-L's local bias keeps the upstream
  // turbine in a worse basin at wd 270 (-0.2 to -0.5 % J, measured), for +0.08 % at wd 265.
  nlopt_opt opt = nlopt_create(NLOPT_GN_DIRECT, 2);
  if (!opt) throw std::runtime_error("NLopt: cannot create DIRECT");
  opt_ = opt;
}

Mpc::~Mpc() {
  if (opt_) nlopt_destroy(static_cast<nlopt_opt>(opt_));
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

// Sum_k P_i(k) omega(gamma_i(k)) over the horizon. Turbine i's power at step k depends only on its
// own yaw then and on each upstream turbine's yaw d_ji steps earlier; where those inputs equal the
// previous step's (before the ramps arrive, after they have settled) the power is reused.
double Mpc::receiver_sum(int i, double *power_out, double *omega_out) {
  const double *base = &traj_[0];
  const int total_steps = max_delay_ + n_steps_ + 1;
  double sum = 0.0, power = 0.0;
  bool have_previous = false;
  // Only the turbines propagated before i (and i) enter its power.
  const int pos_i = position_[i];
  for (int k = 1; k <= n_steps_; ++k) {
    const int row = max_delay_ + k;
    bool same = have_previous;
    for (int p = 0; p <= pos_i; ++p) {
      const int j = order_[p];
      const int d = j == i ? 0 : delay_steps_[static_cast<size_t>(j) * n_ + i];
      const double yaw = base[static_cast<size_t>(std::max(0, row - d)) * n_ + j];
      if (!have_previous || yaw != eff_prev_[j]) same = false;
      eff_prev_[j] = yaw;
    }
    if (!same) {
      if (lw_evaluate_delayed_turbine(wake_, reinterpret_cast<const lw_inflow *>(&inflow_), base, total_steps, row,
                                      delay_steps_.data(), i, &power) != LW_OK)
        power = 0.0;
      have_previous = true;
    }
    const double w = omega(base[static_cast<size_t>(row) * n_ + i]);
    if (power_out) power_out[static_cast<size_t>(i) * n_steps_ + (k - 1)] = power;
    if (omega_out) omega_out[static_cast<size_t>(i) * n_steps_ + (k - 1)] = w;
    sum += power * w;
  }
  return sum;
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
  if (j < 0 || j >= n_ || !prepare(inflow, yaw0_deg, o)) return false;
  current_j_ = j;
  // Receivers whose power can depend on turbine j: j itself and every turbine downstream of it.
  for (int i = 0; i < n_; ++i) affected_[i] = i == j || delay_steps_[static_cast<size_t>(j) * n_ + i] > 0;
  for (int p = position_[j] + 1; p < n_; ++p) affected_[order_[p]] = 1;  // later in the propagation order
  for (int i = 0; i < n_; ++i) {
    fixed_part_[i] = affected_[i] ? 0.0 : receiver_sum(i, nullptr, nullptr);
    if (affected_[i] && !prepare_receiver(i)) {
      current_j_ = -1;
      return false;
    }
  }
  return true;
}

// Receiver i sees turbine t (at position p <= its own) at trajectory row k - d_ti, itself at row k.
// The turbines before j in the order are propagated once here, per step, and saved; a step whose
// delayed yaws of those turbines repeat the previous step's shares its saved state.
bool Mpc::prepare_receiver(int i) {
  const int j = current_j_, pos_i = position_[i], pos_j = position_[j];
  const double *base = &traj_[0];
  const int total_steps = max_delay_ + n_steps_ + 1;
  auto delay = [this, i](int t) { return t == i ? 0 : delay_steps_[static_cast<size_t>(t) * n_ + i]; };
  auto yaw_at = [this, base](int row, int t) { return base[static_cast<size_t>(row) * n_ + t]; };
  for (int k = 1; k <= n_steps_; ++k) {
    const size_t e = static_cast<size_t>(i) * n_steps_ + (k - 1);
    const int row = max_delay_ + k;  // >= max_delay_ + 1 > every delay: no clamping at row 0
    bool prefix_same = k > 1, rest_same = k > 1;
    for (int p = 0; k > 1 && p <= pos_i; ++p) {
      const int t = order_[p];
      if (t == j || yaw_at(row - delay(t), t) == yaw_at(row - 1 - delay(t), t)) continue;
      (p < pos_j ? prefix_same : rest_same) = false;
    }
    j_row_[e] = row - delay(j);
    same_as_previous_[e] = prefix_same && rest_same;
    omega_fixed_[e] = i == j ? 0.0 : omega(yaw_at(row, i));
    memo_count_[e] = 0;
    memo_next_[e] = 0;
    if (prefix_same) {
      state_of_[e] = state_of_[e - 1];
    } else {
      state_of_[e] = static_cast<int>(e);
      if (lw_delayed_save_prefix(wake_, reinterpret_cast<const lw_inflow *>(&inflow_), base, total_steps, row,
                                 delay_steps_.data(), i, pos_j, &prefix_state_[e * state_size_]) != LW_OK)
        return false;
    }
  }
  return true;
}

// receiver_sum(i) with j's trajectory the only input that changed since prepare_receiver(i): a step
// whose j-yaw repeats the previous step's (and whose other inputs do) reuses its term, a step whose
// j-yaw was seen before in this sub-problem takes it from the memo, the rest resume the saved state.
// The same terms P omega, summed in the same order, as receiver_sum().
double Mpc::affected_sum(int i) {
  const int j = current_j_;
  const double *base = &traj_[0];
  const int total_steps = max_delay_ + n_steps_ + 1;
  double sum = 0.0, term = 0.0, yaw_previous = 0.0;
  for (int k = 1; k <= n_steps_; ++k) {
    const size_t e = static_cast<size_t>(i) * n_steps_ + (k - 1);
    const double yaw_j = base[static_cast<size_t>(j_row_[e]) * n_ + j];
    if (!(k > 1 && same_as_previous_[e] && yaw_j == yaw_previous)) {
      double *memo_yaw = &memo_yaw_[e * kMemo], *memo_term = &memo_term_[e * kMemo];
      int hit = -1;
      for (int m = 0; m < memo_count_[e]; ++m)
        if (memo_yaw[m] == yaw_j) hit = m;
      if (hit >= 0) {
        term = memo_term[hit];
      } else {
        double power = 0.0;
        if (lw_delayed_resume_turbine(wake_, reinterpret_cast<const lw_inflow *>(&inflow_), base, total_steps,
                                      max_delay_ + k, delay_steps_.data(), i,
                                      &prefix_state_[static_cast<size_t>(state_of_[e]) * state_size_],
                                      &power) != LW_OK)
          power = 0.0;
        // Receiver j's own yaw is yaw_j; the others' is fixed.
        term = power * (i == j ? omega(yaw_j) : omega_fixed_[e]);
        const int slot = memo_next_[e];  // round robin: the oldest goes
        memo_yaw[slot] = yaw_j;
        memo_term[slot] = term;
        memo_next_[e] = static_cast<unsigned char>((slot + 1) % kMemo);
        if (memo_count_[e] < kMemo) ++memo_count_[e];
      }
    }
    yaw_previous = yaw_j;
    sum += term;
  }
  return sum;
}

double Mpc::turbine_objective(int j, double o1, double o2) {
  if (j < 0) j = current_j_;
  if (j < 0 || j != current_j_) return std::numeric_limits<double>::quiet_NaN();
  o_[2 * j] = o1;
  o_[2 * j + 1] = o2;
  fill_trajectory(j);
  double sum = 0.0;
  for (int i = 0; i < n_; ++i) sum += affected_[i] ? affected_sum(i) : fixed_part_[i];
  return cfg_.dt_s * sum;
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
  if (!cost(inflow, yaw0_deg, o.data(), &result.j_hold)) return result;
  nlopt_opt opt = static_cast<nlopt_opt>(opt_);
  int evaluations = 0;
  std::pair<Mpc *, int *> data{this, &evaluations};
  // Back to front: the most downstream turbine first, each with the others at their current plan.
  const std::vector<int> order = order_;
  for (int p = n_ - 1; p >= 0; --p) {
    const int j = order[p];
    if (frozen_[j]) continue;  // held at its yaw0 (o = 0.5, 0.5)
    if (!begin_turbine(inflow, yaw0_deg, o.data(), j)) return result;
    double lb[2], ub[2];
    o1_bounds(j, &lb[0], &ub[0]);
    lb[1] = 0.0;
    ub[1] = 1.0;
    double x[2] = {std::clamp(o[2 * j], lb[0], ub[0]), o[2 * j + 1]};
    const double hold = turbine_objective(j, x[0], x[1]);
    if (ub[0] - lb[0] > 1e-12) {
      nlopt_set_lower_bounds(opt, lb);
      nlopt_set_upper_bounds(opt, ub);
      nlopt_set_max_objective(opt, objective_callback, &data);
      nlopt_set_maxeval(opt, cfg_.evals_per_turbine);
      double best = 0.0;
      const nlopt_result rc = nlopt_optimize(opt, x, &best);
      if (rc < 0 || best * 1e9 < hold) {  // keep the current plan unless DIRECT found better
        x[0] = std::clamp(o[2 * j], lb[0], ub[0]);
        x[1] = o[2 * j + 1];
      }
    }
    o[2 * j] = x[0];
    o[2 * j + 1] = x[1];
  }
  result.evaluations = evaluations;
  result.ok = cost(inflow, yaw0_deg, o.data(), &result.j_opt);
  std::copy(yaw0_deg, yaw0_deg + n_, plan_yaw0_.begin());  // the plan starts from here
  have_plan_ = true;
  return result;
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
