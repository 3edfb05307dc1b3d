// The pseudo-dynamic layer of the paper ("Delay modeling"): advection delays between turbines and
// the power of each turbine seeing every upstream yaw with its own delay; a yaw-history ring buffer.
#include <algorithm>
#include <cmath>
#include <new>
#include <vector>

#include "context.hpp"

using namespace libwake;

extern "C" lw_status lw_delay_matrix(const lw_context *context, double ws_mps, double wd_deg,
                                     double dt_s, double *delay_s_ji, int *delay_steps_ji) {
  if (!context) return LW_ERR_ARGUMENT;
  const int n = context->n_turbines;
  if (n <= 0) return LW_ERR_NO_LAYOUT;
  if (!std::isfinite(ws_mps) || !std::isfinite(wd_deg) || !std::isfinite(dt_s)) return LW_ERR_NONFINITE;
  if (!(ws_mps > 0.0) || !(dt_s > 0.0)) return LW_ERR_RANGE;
  // Paper Eq. (1) with theta = 270 - wd, the direction the flow goes to (wd 270 -> +x).
  const double theta = (270.0 - wd_deg) * kDegToRad;
  const double cos_t = std::cos(theta), sin_t = std::sin(theta);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double dx = context->x_m[i] - context->x_m[j], dy = context->y_m[i] - context->y_m[j];
      const double along_m = dx * cos_t + dy * sin_t;
      // j is upstream of i when the along-wind distance is positive beyond trigonometric round-off
      // (cos 270 deg is -1.8e-16, not 0: side-by-side turbines must not count as upstream).
      const double roundoff_m = 1e-12 * (std::fabs(dx) + std::fabs(dy));
      const double delay = (i != j && along_m > roundoff_m) ? along_m / ws_mps : 0.0;
      if (delay_s_ji) delay_s_ji[j * n + i] = delay;
      if (delay_steps_ji) {
        const double steps = std::round(delay / dt_s);
        delay_steps_ji[j * n + i] = steps > 1e9 ? 1000000000 : static_cast<int>(steps);
      }
    }
  }
  return LW_OK;
}

extern "C" lw_status lw_evaluate_delayed(lw_context *context, const lw_inflow *inflow,
                                         const double *yaw_deg_ki, int n_steps, int k,
                                         const int *delay_steps_ji, double *power_w_i) {
  if (!context || !inflow || !yaw_deg_ki || !delay_steps_ji || !power_w_i) return LW_ERR_ARGUMENT;
  lw_context &c = *context;
  if (n_steps < 1 || k < 0 || k >= n_steps) return LW_ERR_ARGUMENT;
  lw_status s = validate_case(c, *inflow, nullptr);
  if (s != LW_OK) return s;
  const int n = c.n_turbines;
  for (int i = 0; i < n * (k + 1); ++i)
    if (!std::isfinite(yaw_deg_ki[i])) return LW_ERR_NONFINITE;
  for (int i = 0; i < n * n; ++i)
    if (delay_steps_ji[i] < 0) return LW_ERR_RANGE;
  ensure_geometry(c, inflow->wd_deg);
  for (int pi = 0; pi < n; ++pi) {
    const int receiver = c.order[pi];
    // Receiver pi sees upstream turbine j as it was d_ji steps ago; itself as it is now.
    for (int p = 0; p < pi; ++p) {
      const int j = c.order[p];
      const int step = std::max(0, k - delay_steps_ji[j * n + receiver]);
      c.yaw_pos_deg[p] = yaw_deg_ki[static_cast<long>(step) * n + j];
    }
    c.yaw_pos_deg[pi] = yaw_deg_ki[static_cast<long>(k) * n + receiver];
    propagate(c, *inflow, pi);
    power_w_i[receiver] = c.power_pos[pi];
  }
  return LW_OK;
}

namespace {

// Downwind position of a turbine in the cached order.
int position_of(const lw_context &c, int turbine) { return c.position[turbine]; }

// Yaw that the receiver at position pi sees from positions first..pi-1 (each as it was d_ji steps
// before k) and its own at k, into yaw_pos_deg; LW_ERR_RANGE for a negative delay, LW_ERR_NONFINITE
// for a yaw that is not finite.
lw_status gather_delayed_yaw(lw_context &c, const double *yaw_deg_ki, int k, const int *delay_steps_ji,
                             int receiver, int pi, int first) {
  const int n = c.n_turbines;
  for (int p = first; p < pi; ++p) {
    const int j = c.order[p];
    const int d = delay_steps_ji[j * n + receiver];
    if (d < 0) return LW_ERR_RANGE;
    const double yaw = yaw_deg_ki[static_cast<long>(std::max(0, k - d)) * n + j];
    if (!std::isfinite(yaw)) return LW_ERR_NONFINITE;
    c.yaw_pos_deg[p] = yaw;
  }
  const double own = yaw_deg_ki[static_cast<long>(k) * n + receiver];
  if (!std::isfinite(own)) return LW_ERR_NONFINITE;
  c.yaw_pos_deg[pi] = own;
  return LW_OK;
}

// The arguments every delayed single-receiver call shares; on LW_OK the geometry is current.
lw_status check_delayed_call(lw_context *context, const lw_inflow *inflow, const double *yaw_deg_ki,
                             int n_steps, int k, const int *delay_steps_ji, int receiver) {
  if (!context || !inflow || !yaw_deg_ki || !delay_steps_ji) return LW_ERR_ARGUMENT;
  const int n = context->n_turbines;
  if (n_steps < 1 || k < 0 || k >= n_steps || receiver < 0 || receiver >= n) return LW_ERR_ARGUMENT;
  const lw_status s = validate_case(*context, *inflow, nullptr);
  if (s != LW_OK) return s;
  ensure_geometry(*context, inflow->wd_deg);
  return LW_OK;
}

// Saved delayed state (see lw_delayed_state_size): a header, then the deficit accumulators and the
// added-TI maxima of positions n_sources .. receiver position.
enum StateField { kTag, kGeneration, kWs, kWd, kTi, kReceiver, kSources, kHeader };
constexpr double kStateTag = 76418.25;  // marks a buffer written by lw_delayed_save_prefix

void write_state_header(double *state, double tag, const lw_context &c, const lw_inflow &inflow, int receiver,
                        int n_sources) {
  state[kTag] = tag;
  state[kGeneration] = static_cast<double>(c.generation);
  state[kWs] = inflow.ws_mps;
  state[kWd] = inflow.wd_deg;
  state[kTi] = inflow.ti;
  state[kReceiver] = receiver;
  state[kSources] = n_sources;
}

// The state was written by the save call of `tag` for this layout and configuration, this inflow
// and this receiver.
bool state_header_matches(const double *state, double tag, const lw_context &c, const lw_inflow &inflow,
                          int receiver) {
  return state[kTag] == tag && state[kGeneration] == static_cast<double>(c.generation) &&
         state[kWs] == inflow.ws_mps && state[kWd] == inflow.wd_deg && state[kTi] == inflow.ti &&
         state[kReceiver] == receiver;
}

}  // namespace

extern "C" lw_status lw_evaluate_delayed_turbine(lw_context *context, const lw_inflow *inflow,
                                                 const double *yaw_deg_ki, int n_steps, int k,
                                                 const int *delay_steps_ji, int receiver, double *power_w) {
  if (!power_w) return LW_ERR_ARGUMENT;
  lw_status s = check_delayed_call(context, inflow, yaw_deg_ki, n_steps, k, delay_steps_ji, receiver);
  if (s != LW_OK) return s;
  lw_context &c = *context;
  const int pi = position_of(c, receiver);
  s = gather_delayed_yaw(c, yaw_deg_ki, k, delay_steps_ji, receiver, pi, 0);
  if (s != LW_OK) return s;
  propagate(c, *inflow, pi);
  *power_w = c.power_pos[pi];
  return LW_OK;
}

extern "C" size_t lw_delayed_state_size(const lw_context *context) {
  return context ? kHeader + 2 * static_cast<size_t>(context->max_turbines) : 0;
}

extern "C" lw_status lw_delayed_save_prefix(lw_context *context, const lw_inflow *inflow,
                                            const double *yaw_deg_ki, int n_steps, int k,
                                            const int *delay_steps_ji, int receiver, int n_sources,
                                            double *state) {
  if (!state) return LW_ERR_ARGUMENT;
  lw_status s = check_delayed_call(context, inflow, yaw_deg_ki, n_steps, k, delay_steps_ji, receiver);
  if (s != LW_OK) return s;
  lw_context &c = *context;
  const int pi = position_of(c, receiver);
  if (n_sources < 0 || n_sources > pi) return LW_ERR_ARGUMENT;
  s = gather_delayed_yaw(c, yaw_deg_ki, k, delay_steps_ji, receiver, pi, 0);
  if (s != LW_OK) return s;
  // propagate(), stopped after the first n_sources sources.
  for (int q = 0; q <= pi; ++q) {
    c.deficit_acc[q] = 0.0;
    c.added_ti_max[q] = 0.0;
  }
  propagate_range(c, *inflow, 0, n_sources, pi);
  write_state_header(state, kStateTag, c, *inflow, receiver, n_sources);
  const int count = pi - n_sources + 1;
  std::copy(&c.deficit_acc[n_sources], &c.deficit_acc[n_sources] + count, state + kHeader);
  std::copy(&c.added_ti_max[n_sources], &c.added_ti_max[n_sources] + count, state + kHeader + count);
  return LW_OK;
}

extern "C" lw_status lw_delayed_resume_turbine(lw_context *context, const lw_inflow *inflow,
                                               const double *yaw_deg_ki, int n_steps, int k,
                                               const int *delay_steps_ji, int receiver,
                                               const double *state, double *power_w) {
  if (!state || !power_w) return LW_ERR_ARGUMENT;
  lw_status s = check_delayed_call(context, inflow, yaw_deg_ki, n_steps, k, delay_steps_ji, receiver);
  if (s != LW_OK) return s;
  lw_context &c = *context;
  // The state must come from this layout and configuration, this inflow and this receiver.
  if (!state_header_matches(state, kStateTag, c, *inflow, receiver)) return LW_ERR_ARGUMENT;
  const int pi = position_of(c, receiver);
  const int m = static_cast<int>(state[kSources]);
  if (m < 0 || m > pi) return LW_ERR_ARGUMENT;
  s = gather_delayed_yaw(c, yaw_deg_ki, k, delay_steps_ji, receiver, pi, m);
  if (s != LW_OK) return s;
  const int count = pi - m + 1;
  std::copy(state + kHeader, state + kHeader + count, &c.deficit_acc[m]);
  std::copy(state + kHeader + count, state + kHeader + 2 * count, &c.added_ti_max[m]);
  propagate_range(c, *inflow, m, pi + 1, pi);
  *power_w = c.power_pos[pi];
  return LW_OK;
}

namespace {

constexpr double kSubsetStateTag = 76418.75;  // marks a buffer written by lw_delayed_save_subset

// A position list for receiver position pi: strictly ascending, within 0 .. pi, ending at pi when
// it is the varying list (ends_at_receiver), before pi otherwise.
bool valid_positions(const int *pos, int count, int pi, bool ends_at_receiver) {
  if (count < 0 || count > pi + 1 || (count > 0 && !pos)) return false;
  if (ends_at_receiver && (count < 1 || pos[count - 1] != pi)) return false;
  for (int a = 0; a < count; ++a)
    if (pos[a] < 0 || pos[a] > pi || (a > 0 && pos[a] <= pos[a - 1]) || (!ends_at_receiver && pos[a] == pi))
      return false;
  return true;
}

// Delayed yaws of the listed positions for the receiver at position pi (gather_delayed_yaw's rule).
lw_status gather_listed_yaw(lw_context &c, const double *yaw_deg_ki, int k, const int *delay_steps_ji,
                            int receiver, int pi, const int *pos, int count) {
  const int n = c.n_turbines;
  for (int a = 0; a < count; ++a) {
    const int p = pos[a], j = c.order[p];
    const int d = p == pi ? 0 : delay_steps_ji[j * n + receiver];
    if (d < 0) return LW_ERR_RANGE;
    const double yaw = yaw_deg_ki[static_cast<long>(std::max(0, k - d)) * n + j];
    if (!std::isfinite(yaw)) return LW_ERR_NONFINITE;
    c.yaw_pos_deg[p] = yaw;
  }
  return LW_OK;
}

}  // namespace

extern "C" lw_status lw_delayed_save_subset(lw_context *context, const lw_inflow *inflow,
                                            const double *yaw_deg_ki, int n_steps, int k,
                                            const int *delay_steps_ji, int receiver, const int *fixed_pos,
                                            int n_fixed, const int *varying_pos, int n_varying,
                                            const unsigned char *reach_ji, double *state) {
  if (!state) return LW_ERR_ARGUMENT;
  lw_status s = check_delayed_call(context, inflow, yaw_deg_ki, n_steps, k, delay_steps_ji, receiver);
  if (s != LW_OK) return s;
  lw_context &c = *context;
  const int pi = position_of(c, receiver);
  if (!valid_positions(fixed_pos, n_fixed, pi, false) || !valid_positions(varying_pos, n_varying, pi, true))
    return LW_ERR_ARGUMENT;
  // The targets: both lists merged (they must not share a position).
  int a = 0, b = 0, m = 0;
  while (a < n_fixed || b < n_varying) {
    const bool take_fixed = b == n_varying || (a < n_fixed && fixed_pos[a] < varying_pos[b]);
    if (a < n_fixed && b < n_varying && fixed_pos[a] == varying_pos[b]) return LW_ERR_ARGUMENT;
    const int p = take_fixed ? fixed_pos[a++] : varying_pos[b++];
    c.subset_pos[m++] = p;
    c.deficit_acc[p] = 0.0;
    c.added_ti_max[p] = 0.0;
  }
  s = gather_listed_yaw(c, yaw_deg_ki, k, delay_steps_ji, receiver, pi, fixed_pos, n_fixed);
  if (s != LW_OK) return s;
  propagate_subset(c, *inflow, fixed_pos, n_fixed, c.subset_pos.data(), m, pi, reach_ji);
  write_state_header(state, kSubsetStateTag, c, *inflow, receiver, n_varying);
  for (b = 0; b < n_varying; ++b) {
    state[kHeader + b] = c.deficit_acc[varying_pos[b]];
    state[kHeader + n_varying + b] = c.added_ti_max[varying_pos[b]];
  }
  return LW_OK;
}

extern "C" lw_status lw_delayed_resume_subset(lw_context *context, const lw_inflow *inflow,
                                              const double *yaw_deg_ki, int n_steps, int k,
                                              const int *delay_steps_ji, int receiver, const int *varying_pos,
                                              int n_varying, const unsigned char *reach_ji, const double *state,
                                              double *power_w) {
  if (!state || !power_w) return LW_ERR_ARGUMENT;
  lw_status s = check_delayed_call(context, inflow, yaw_deg_ki, n_steps, k, delay_steps_ji, receiver);
  if (s != LW_OK) return s;
  lw_context &c = *context;
  if (!state_header_matches(state, kSubsetStateTag, c, *inflow, receiver) || state[kSources] != n_varying)
    return LW_ERR_ARGUMENT;
  const int pi = position_of(c, receiver);
  if (!valid_positions(varying_pos, n_varying, pi, true)) return LW_ERR_ARGUMENT;
  s = gather_listed_yaw(c, yaw_deg_ki, k, delay_steps_ji, receiver, pi, varying_pos, n_varying);
  if (s != LW_OK) return s;
  for (int b = 0; b < n_varying; ++b) {
    c.deficit_acc[varying_pos[b]] = state[kHeader + b];
    c.added_ti_max[varying_pos[b]] = state[kHeader + n_varying + b];
  }
  propagate_subset(c, *inflow, varying_pos, n_varying, varying_pos, n_varying, pi, reach_ji);
  *power_w = c.power_pos[pi];
  return LW_OK;
}

extern "C" lw_status lw_downwind_order(lw_context *context, double wd_deg, int *order_out) {
  if (!context || !order_out) return LW_ERR_ARGUMENT;
  if (context->n_turbines <= 0) return LW_ERR_NO_LAYOUT;
  if (!std::isfinite(wd_deg)) return LW_ERR_NONFINITE;
  ensure_geometry(*context, wd_deg);
  std::copy(context->order.begin(), context->order.begin() + context->n_turbines, order_out);
  return LW_OK;
}

struct lw_yaw_history {
  int n_turbines = 0;
  int capacity = 0;
  int size = 0;
  int newest = -1;  // row of the newest step
  std::vector<double> rows;
};

extern "C" lw_yaw_history *lw_yaw_history_create(int n_turbines, int capacity_steps) {
  if (n_turbines < 1 || capacity_steps < 1 || n_turbines > 100000 || capacity_steps > 10000000)
    return nullptr;
  lw_yaw_history *h = new (std::nothrow) lw_yaw_history;
  if (!h) return nullptr;
  try {
    h->rows.assign(static_cast<size_t>(n_turbines) * capacity_steps, 0.0);
  } catch (const std::bad_alloc &) {
    delete h;
    return nullptr;
  }
  h->n_turbines = n_turbines;
  h->capacity = capacity_steps;
  return h;
}

extern "C" void lw_yaw_history_destroy(lw_yaw_history *history) { delete history; }

extern "C" void lw_yaw_history_clear(lw_yaw_history *history) {
  if (!history) return;
  history->size = 0;
  history->newest = -1;
}

extern "C" lw_status lw_yaw_history_push(lw_yaw_history *history, const double *yaw_deg_i) {
  if (!history || !yaw_deg_i) return LW_ERR_ARGUMENT;
  for (int i = 0; i < history->n_turbines; ++i)
    if (!std::isfinite(yaw_deg_i[i])) return LW_ERR_NONFINITE;
  history->newest = (history->newest + 1) % history->capacity;
  std::copy(yaw_deg_i, yaw_deg_i + history->n_turbines,
            history->rows.begin() + static_cast<long>(history->newest) * history->n_turbines);
  history->size = std::min(history->size + 1, history->capacity);
  return LW_OK;
}

extern "C" int lw_yaw_history_size(const lw_yaw_history *history) {
  return history ? history->size : 0;
}

extern "C" double lw_yaw_history_get(const lw_yaw_history *history, int turbine, int steps_ago) {
  if (!history || history->size == 0 || turbine < 0 || turbine >= history->n_turbines) return 0.0;
  const int back = std::clamp(steps_ago, 0, history->size - 1);
  const int row = (history->newest - back + history->capacity) % history->capacity;
  return history->rows[static_cast<long>(row) * history->n_turbines + turbine];
}

extern "C" lw_status lw_yaw_history_copy_recent(const lw_yaw_history *history, int n_steps,
                                                double *out_ki) {
  if (!history || !out_ki || n_steps < 1 || history->size == 0) return LW_ERR_ARGUMENT;
  const int n = history->n_turbines;
  for (int k = 0; k < n_steps; ++k) {
    const int steps_ago = n_steps - 1 - k;
    for (int i = 0; i < n; ++i) out_ki[static_cast<long>(k) * n + i] = lw_yaw_history_get(history, i, steps_ago);
  }
  return LW_OK;
}
