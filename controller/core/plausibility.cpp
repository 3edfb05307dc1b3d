#include "plausibility.hpp"

#include <algorithm>
#include <bitset>
#include <cmath>
#include <stdexcept>

#include "wakesteer/angles.h"

namespace ctrl {

using wakesteer::wrap180_deg;
using wakesteer::wrap360_deg;

PlausibilityMonitor::PlausibilityMonitor(const PlausibilityConfig &config, const lw_turbine &turbine, int n_turbines)
    : cfg_(config), turbine_(turbine), n_(n_turbines) {
  if (n_ < 1 || !(cfg_.dt_s > 0.0) || cfg_.ws_window_steps < 1 || cfg_.ws_window_steps > 32 ||
      cfg_.ws_misses_needed < 1 || cfg_.ws_misses_needed > cfg_.ws_window_steps || !(cfg_.wd_tau_s > 0.0) ||
      turbine_.n_rows < 2)
    throw std::invalid_argument("plausibility: >= 1 turbine, dt > 0, 1 <= misses <= window <= 32, tau > 0, a power table");
  for (int r = 0; r < turbine_.n_rows; ++r) rated_w_ = std::max(rated_w_, turbine_.power_w[r]);
  const size_t n = static_cast<size_t>(n_);
  fault_.assign(n, 0);
  fault_t_s_.assign(n, std::nan(""));
  for (auto *v : {&prev_ws_, &prev_wd_, &prev_power_, &prev_heading_, &prev_yaw_, &wd_offset_avg_deg_, &scratch_, &yaw_follow_sum_})
    v->assign(n, 0.0);
  for (auto *v : {&ws_repeats_, &silent_repeats_, &trip_steps_, &yaw_misses_, &ws_changes_}) v->assign(n, 0);
  ws_miss_bits_.assign(n, 0);
  reset();
}

void PlausibilityMonitor::reset() {
  steps_ = 0;
  std::fill(fault_.begin(), fault_.end(), 0u);
  std::fill(fault_t_s_.begin(), fault_t_s_.end(), std::nan(""));
  for (auto *v : {&ws_repeats_, &silent_repeats_, &trip_steps_, &yaw_misses_, &ws_changes_})
    std::fill(v->begin(), v->end(), 0);
  std::fill(ws_miss_bits_.begin(), ws_miss_bits_.end(), 0u);
  std::fill(wd_offset_avg_deg_.begin(), wd_offset_avg_deg_.end(), 0.0);
  std::fill(yaw_follow_sum_.begin(), yaw_follow_sum_.end(), 0.0);
  wd_median_deg_ = std::nan("");
}

double PlausibilityMonitor::yaw_follow_ratio(int i) const {
  return yaw_misses_[i] > 0 ? yaw_follow_sum_[i] / yaw_misses_[i] : 1.0;
}

bool PlausibilityMonitor::yaw_stuck(int i) const {
  return (fault_[i] & kFaultYawActuator) && yaw_follow_ratio(i) < cfg_.yaw_stuck_fraction;
}

void PlausibilityMonitor::latch(int i, uint32_t bits) {
  if (!fault_[i] && bits) fault_t_s_[i] = t_s_;
  fault_[i] |= bits;
}

// P = P_tab(ws cos(yaw)) (libwake's yaw model): invert the table where it rises, then undo the yaw.
double PlausibilityMonitor::ws_from_power(double power_w, double yaw_deg) const {
  if (!(power_w > cfg_.partial_load_low * rated_w_ && power_w < cfg_.partial_load_high * rated_w_)) return std::nan("");
  const double c = std::cos(yaw_deg * 3.14159265358979323846 / 180.0);
  if (!(c > 0.2)) return std::nan("");
  for (int r = 1; r < turbine_.n_rows; ++r) {
    const double p0 = turbine_.power_w[r - 1], p1 = turbine_.power_w[r];
    if (p1 >= power_w && p1 > p0) {
      const double f = std::clamp((power_w - p0) / (p1 - p0), 0.0, 1.0);
      return (turbine_.ws_mps[r - 1] + f * (turbine_.ws_mps[r] - turbine_.ws_mps[r - 1])) / c;
    }
  }
  return std::nan("");
}

uint32_t PlausibilityMonitor::update(const MeasurementFrame &f, const double *prev_command_deg) {
  t_s_ = f.t_s;
  if (steps_ == 0) t0_s_ = f.t_s;
  const bool have_previous = steps_ > 0;
  for (int i = 0; i < n_; ++i) {  // what the turbine says of itself
    const int32_t s = f.status ? f.status[i] : 0;
    if (!s) continue;
    uint32_t bits = kFaultReported;
    if (s & kReportedTripped) bits |= kFaultTripped;
    if (s & kReportedWsFault) bits |= kFaultWsImplausible;
    if (s & kReportedWdFault) bits |= kFaultWdBias;
    if (s & (kReportedYawStuck | kReportedYawFault)) bits |= kFaultYawActuator;
    latch(i, bits);
  }
  if (have_previous) {
    for (int i = 0; i < n_; ++i) {
      // Did some healthy neighbour's wind speed move? Without that, a repeat says nothing.
      bool neighbour_moved = false;
      for (int j = 0; j < n_ && !neighbour_moved; ++j)
        neighbour_moved = j != i && !(fault_[j] & (kFaultSilent | kFaultWsBad)) &&
                          std::fabs(f.ws_mps[j] - prev_ws_[j]) > cfg_.neighbour_change_mps;
      const bool same_ws = f.ws_mps[i] == prev_ws_[i];
      const bool same_all = same_ws && f.wd_deg[i] == prev_wd_[i] && f.power_w[i] == prev_power_[i];
      // A repeat is evidence only from an anemometer that moved before: a turbine in a steady free
      // stream (a simulation without turbulence) reads the same wind every step, yawing or not.
      if (!same_ws && ws_changes_[i] < cfg_.ws_changes_needed) ++ws_changes_[i];
      neighbour_moved = neighbour_moved && ws_changes_[i] >= cfg_.ws_changes_needed;
      silent_repeats_[i] = same_all && neighbour_moved ? silent_repeats_[i] + 1 : 0;
      if (silent_repeats_[i] >= cfg_.silent_repeat_steps) latch(i, kFaultSilent);
      if (fault_[i] & kFaultSilent) continue;  // its readings tell nothing more
      ws_repeats_[i] = same_ws && neighbour_moved && !same_all ? ws_repeats_[i] + 1 : 0;
      if (ws_repeats_[i] >= cfg_.ws_repeat_steps) latch(i, kFaultWsStuck);
      // Tripped: no power in a wind that should give some (read from a trusted anemometer).
      const bool ws_trusted = !(fault_[i] & kFaultWsBad);
      const bool no_power = f.power_w[i] < cfg_.trip_power_fraction * rated_w_;
      trip_steps_[i] = no_power && ws_trusted && f.ws_mps[i] >= cfg_.trip_min_ws_mps ? trip_steps_[i] + 1 : 0;
      if (trip_steps_[i] >= cfg_.trip_steps) latch(i, kFaultTripped);
      // Anemometer against the power curve (skipped for a stopped turbine and outside partial load).
      if (!(fault_[i] & kFaultTripped) && !no_power) {
        const double ws_p = ws_from_power(f.power_w[i], f.yaw_deg[i]);
        bool miss = false, verdict = false;
        if (std::isfinite(ws_p)) {
          miss = std::fabs(f.ws_mps[i] - ws_p) > cfg_.ws_residual_mps;
          verdict = true;
        } else if (f.power_w[i] >= cfg_.partial_load_high * rated_w_) {  // rated: the wind is at least
          const double ws_rated = ws_from_power(0.999 * cfg_.partial_load_high * rated_w_, f.yaw_deg[i]);
          miss = std::isfinite(ws_rated) && f.ws_mps[i] < ws_rated - cfg_.ws_residual_mps;
          verdict = true;
        }
        if (verdict) {
          const uint32_t window = (1u << cfg_.ws_window_steps) - 1u;
          ws_miss_bits_[i] = ((ws_miss_bits_[i] << 1) | (miss ? 1u : 0u)) & window;
          if (static_cast<int>(std::bitset<32>(ws_miss_bits_[i]).count()) >= cfg_.ws_misses_needed)
            latch(i, kFaultWsImplausible);
        }
      }
      // Actuator: the last command asked the nacelle to turn by |e|; the rate limit allows r dt.
      if (prev_command_deg && std::isfinite(prev_command_deg[i])) {
        const double asked = std::fabs(prev_yaw_[i] - prev_command_deg[i]);
        if (asked >= cfg_.yaw_min_error_deg) {
          const double allowed = std::min(asked, cfg_.yaw_rate_max_deg_s * cfg_.dt_s);
          const double moved = std::fabs(wrap180_deg(f.heading_deg[i] - prev_heading_[i]));
          const bool miss = moved < cfg_.yaw_follow_fraction * allowed;
          yaw_misses_[i] = miss ? yaw_misses_[i] + 1 : 0;
          yaw_follow_sum_[i] = miss ? yaw_follow_sum_[i] + moved / allowed : 0.0;
          if (yaw_misses_[i] >= cfg_.yaw_steps) latch(i, kFaultYawActuator);
        }
      }
    }
  }
  check_wd_bias(f);
  for (int i = 0; i < n_; ++i) {
    prev_ws_[i] = f.ws_mps[i];
    prev_wd_[i] = f.wd_deg[i];
    prev_power_[i] = f.power_w[i];
    prev_heading_[i] = f.heading_deg[i];
    prev_yaw_[i] = f.yaw_deg[i];
  }
  ++steps_;
  uint32_t all = 0;
  for (uint32_t b : fault_) all |= b;
  return all;
}

// Each vane against the median of the healthy ones (offsets taken around the first healthy vane,
// so the median is circular-safe within +/-180 deg of it).
void PlausibilityMonitor::check_wd_bias(const MeasurementFrame &f) {
  int reference = -1, count = 0;
  for (int i = 0; i < n_; ++i) {
    if (fault_[i] & (kFaultSilent | kFaultWdBias)) continue;
    if (reference < 0) reference = i;
    scratch_[count++] = wrap180_deg(f.wd_deg[i] - f.wd_deg[reference]);
  }
  if (reference < 0) {
    wd_median_deg_ = std::nan("");
    return;
  }
  std::nth_element(scratch_.begin(), scratch_.begin() + count / 2, scratch_.begin() + count);
  double median = scratch_[count / 2];
  if (count % 2 == 0) median = 0.5 * (median + *std::max_element(scratch_.begin(), scratch_.begin() + count / 2));
  wd_median_deg_ = wrap360_deg(f.wd_deg[reference] + median);
  if (count < 3) return;  // two vanes cannot tell which one is off
  const double alpha = std::min(1.0, cfg_.dt_s / cfg_.wd_tau_s);
  for (int i = 0; i < n_; ++i) {
    if (fault_[i] & (kFaultSilent | kFaultWdBias)) continue;
    wd_offset_avg_deg_[i] += alpha * (wrap180_deg(f.wd_deg[i] - wd_median_deg_) - wd_offset_avg_deg_[i]);
    if (t_s_ - t0_s_ >= cfg_.wd_warmup_s && std::fabs(wd_offset_avg_deg_[i]) > cfg_.wd_bias_deg) latch(i, kFaultWdBias);
  }
}

}  // namespace ctrl
