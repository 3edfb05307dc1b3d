// The MPC's cost evaluations (see mpc.hpp): the full per-receiver sum, and the incremental one of
// the sequential optimisation over the reach sets: while turbine j's parameters vary,
// only the receivers in R(j) are re-evaluated, each from a saved state of the sources that hold.
#include <algorithm>
#include <cmath>
#include <limits>

#include "mpc.hpp"

namespace ctrl {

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

// The wakes can reach nothing outside the yaw range the trajectories span (the plans stay within
// the limit, or between yaw0 and it), so that range bounds the deflection of lw_wake_reach.
bool Mpc::prepare_reach() {
  double yaw_bound_deg = cfg_.yaw_limit_deg;
  for (double yaw : traj_) yaw_bound_deg = std::max(yaw_bound_deg, std::fabs(yaw));
  const lw_inflow inflow{inflow_.ws_mps, inflow_.wd_deg, inflow_.ti};
  if (lw_wake_reach(wake_, &inflow, yaw_bound_deg, cfg_.reach_tolerance, cone_.data()) != LW_OK) return false;
  reach_.build(cone_.data(), order_.data());
  current_j_ = -1;
  for (int i = 0; i < n_; ++i)
    if (!receiver_sum_reach(i, &receiver_total_[i])) return false;
  return true;
}

// Its fixed sources: every turbine that can reach i; its only varying position: i itself.
bool Mpc::receiver_sum_reach(int i, double *sum_out) {
  const double *base = &traj_[0];
  const int total_steps = max_delay_ + n_steps_ + 1, pos_i = position_[i];
  const lw_inflow inflow{inflow_.ws_mps, inflow_.wd_deg, inflow_.ti};
  int n_fixed = 0;
  for (int p = 0; p < pos_i; ++p)
    if (reach_.reaches(order_[p], i)) fixed_pos_[n_fixed++] = p;
  double sum = 0.0, power = 0.0;
  for (int k = 1; k <= n_steps_; ++k) {
    const int row = max_delay_ + k;  // > every delay: no clamping
    bool same = k > 1 && base[static_cast<size_t>(row) * n_ + i] == base[static_cast<size_t>(row - 1) * n_ + i];
    for (int a = 0; same && a < n_fixed; ++a) {
      const int t = order_[fixed_pos_[a]], d = delay_to(t, i);
      same = base[static_cast<size_t>(row - d) * n_ + t] == base[static_cast<size_t>(row - 1 - d) * n_ + t];
    }
    if (!same) {
      if (lw_delayed_save_subset(wake_, &inflow, base, total_steps, row, delay_steps_.data(), i, fixed_pos_.data(),
                                 n_fixed, &pos_i, 1, cone_.data(), scratch_state_.data()) != LW_OK ||
          lw_delayed_resume_subset(wake_, &inflow, base, total_steps, row, delay_steps_.data(), i, &pos_i, 1,
                                   cone_.data(), scratch_state_.data(), &power) != LW_OK)
        return false;
    }
    sum += power * omega(base[static_cast<size_t>(row) * n_ + i]);
  }
  *sum_out = sum;
  return true;
}

bool Mpc::begin_subproblem(int j) {
  current_j_ = j;
  for (int i = 0; i < n_; ++i) {
    affected_[i] = reach_.reaches(j, i) ? 1 : 0;
    if (affected_[i] && !prepare_receiver(i)) {
      current_j_ = -1;
      return false;
    }
  }
  return true;
}

// Receiver i sees turbine t at trajectory row k - d_ti, itself at row k. Of the turbines that can
// reach i, those in R(j) vary with j's parameters (the varying list), the others hold: they are
// propagated once here, per step, and saved; a step whose delayed yaws of the holding ones repeat
// the previous step's shares its saved state.
bool Mpc::prepare_receiver(int i) {
  const int j = current_j_, pos_i = position_[i];
  const double *base = &traj_[0];
  const int total_steps = max_delay_ + n_steps_ + 1;
  const lw_inflow inflow{inflow_.ws_mps, inflow_.wd_deg, inflow_.ti};
  int *varying = &varying_pos_[static_cast<size_t>(i) * n_];
  int n_varying = 0, n_fixed = 0;
  for (int p = 0; p <= pos_i; ++p) {
    const int t = order_[p];
    if (reach_.reaches(t, i)) (reach_.reaches(j, t) ? varying[n_varying++] : fixed_pos_[n_fixed++]) = p;
  }
  varying_count_[i] = n_varying;
  auto yaw_at = [this, base](int row, int t) { return base[static_cast<size_t>(row) * n_ + t]; };
  auto repeats = [&](int row, int p) {
    const int t = order_[p], d = delay_to(t, i);
    return yaw_at(row - d, t) == yaw_at(row - 1 - d, t);
  };
  for (int k = 1; k <= n_steps_; ++k) {
    const size_t e = static_cast<size_t>(i) * n_steps_ + (k - 1);
    const int row = max_delay_ + k;  // >= max_delay_ + 1 > every delay: no clamping at row 0
    bool fixed_same = k > 1, rest_same = k > 1;
    for (int a = 0; fixed_same && a < n_fixed; ++a) fixed_same = repeats(row, fixed_pos_[a]);
    for (int a = 0; rest_same && a < n_varying; ++a) rest_same = order_[varying[a]] == j || repeats(row, varying[a]);
    j_row_[e] = row - delay_to(j, i);
    same_as_previous_[e] = fixed_same && rest_same;
    omega_fixed_[e] = i == j ? 0.0 : omega(yaw_at(row, i));
    memo_count_[e] = 0;
    memo_next_[e] = 0;
    if (fixed_same) {
      state_of_[e] = state_of_[e - 1];
    } else {
      state_of_[e] = static_cast<int>(e);
      if (lw_delayed_save_subset(wake_, &inflow, base, total_steps, row, delay_steps_.data(), i, fixed_pos_.data(),
                                 n_fixed, varying, n_varying, cone_.data(), &prefix_state_[e * state_size_]) != LW_OK)
        return false;
    }
  }
  return true;
}

// receiver_sum() of receiver i with j's trajectory the only input that changed since
// prepare_receiver(i): a step whose j-yaw repeats the previous step's (and whose other inputs do)
// reuses its term, a step whose j-yaw was seen before in this sub-problem takes it from the memo,
// the rest resume the saved state. The same terms P omega, summed in the same order.
double Mpc::affected_sum(int i) {
  const int j = current_j_;
  const double *base = &traj_[0];
  const int total_steps = max_delay_ + n_steps_ + 1;
  const lw_inflow inflow{inflow_.ws_mps, inflow_.wd_deg, inflow_.ti};
  const int *varying = &varying_pos_[static_cast<size_t>(i) * n_];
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
        if (lw_delayed_resume_subset(wake_, &inflow, base, total_steps, max_delay_ + k, delay_steps_.data(), i,
                                     varying, varying_count_[i], cone_.data(),
                                     &prefix_state_[static_cast<size_t>(state_of_[e]) * state_size_], &power) != LW_OK)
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
  double sum = 0.0;  // the receivers outside R(j): their sums at the plan (unchanged by j)
  for (int i = 0; i < n_; ++i) sum += affected_[i] ? affected_sum(i) : receiver_total_[i];
  return cfg_.dt_s * sum;
}

}  // namespace ctrl
