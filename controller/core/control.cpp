#include "control.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <cstring>
#include <string>


namespace ctrl {
namespace {

constexpr struct {
  Mode mode;
  const char *name;
} kModes[] = {{Mode::kGreedy, "greedy"},           {Mode::kFixed, "fixed"},         {Mode::kMpcIdeal, "mpc-ideal"},
              {Mode::kMpcEstimate, "mpc-estimate"}, {Mode::kMpcPolicy, "mpc-policy"}, {Mode::kRlDirect, "rl-direct"},
              {Mode::kRlPolicy, "rl-policy"},      {Mode::kMpcMeasured, "mpc-measured"}, {Mode::kLut, "lut"},
              {Mode::kMpcAdaptive, "mpc-adaptive"}, {Mode::kLutAdaptive, "lut-adaptive"}};


SafetyConfig safety_config(const ControlConfig &c) {
  SafetyConfig s;
  s.yaw_limit_deg = c.yaw_limit_deg;
  s.yaw_rate_max_deg_s = c.yaw_rate_max_deg_s;
  s.dt_s = c.dt_s;
  return s;
}

}  // namespace

bool parse_mode(const std::string &name, Mode *out) {
  for (const auto &m : kModes)
    if (name == m.name) {
      *out = m.mode;
      return true;
    }
  return false;
}

const char *mode_name(Mode mode) {
  for (const auto &m : kModes)
    if (m.mode == mode) return m.name;
  return "?";
}

ControlCore::ControlCore(const ControlConfig &config)
    : cfg_(config), n_(static_cast<int>(config.x_m.size())), safety_(safety_config(config), std::max(1, n_)) {
  if (n_ < 1 || config.y_m.size() != config.x_m.size()) throw std::invalid_argument("control: bad layout");
  if (cfg_.turbine.diameter_m <= 0.0) lw_turbine_dtu10mw(&cfg_.turbine);
  if (cfg_.mode == Mode::kFixed && static_cast<int>(cfg_.fixed_yaw_deg.size()) != n_)
    throw std::invalid_argument("control: fixed mode needs one offset per turbine");
  int obs_dim = 3 * n_;
  if (cfg_.mode == Mode::kMpcPolicy || cfg_.mode == Mode::kRlPolicy) {
    if (!cfg_.policy) throw std::invalid_argument("control: this mode needs a policy");
    std::string why;
    const std::string tag(cfg_.policy->obs_tag, strnlen(cfg_.policy->obs_tag, POLICY_TAG_LEN));
    if (!parse_obs_tag(tag, cfg_.dt_s, &obs_layout_, &why)) throw std::invalid_argument("control: the policy's " + why);
    const int act = static_cast<int>(cfg_.policy->act_dim);
    if ((cfg_.mode == Mode::kMpcPolicy && act != 3) || (cfg_.mode == Mode::kRlPolicy && act != n_))
      throw std::invalid_argument("control: the policy's action size does not fit the mode");
    obs_dim = 3 * n_ + (obs_layout_.prev_action ? act : 0);
    if (cfg_.policy->obs_input != POLICY_OBS_RAW || static_cast<int>(cfg_.policy->obs_dim) != obs_dim)
      throw std::invalid_argument("control: the policy takes " + std::to_string(cfg_.policy->obs_dim) +
                                  " inputs; its observation '" + tag + "' of " + std::to_string(n_) +
                                  " turbines is " + std::to_string(obs_dim) + " raw values");
    obs_window_ = std::make_unique<ObsWindow>(n_, obs_layout_.window_steps);
    wd_relative_ = cfg_.mode == Mode::kMpcPolicy &&
                   std::strncmp(cfg_.policy->action_tag, POLICY_TAG_MPC_ESTIMATE_DWD, POLICY_TAG_LEN) == 0;
    correction_ = cfg_.mode == Mode::kMpcPolicy &&
                  std::strncmp(cfg_.policy->action_tag, POLICY_TAG_MPC_CORRECTION, POLICY_TAG_LEN) == 0;
  }
  if (cfg_.estimate_correction) {
    if (cfg_.mode != Mode::kMpcEstimate) throw std::invalid_argument("control: estimate_correction is for mpc-estimate");
    correction_ = true;
  }
  if (is_mpc(cfg_.mode)) {
    cfg_.mpc.dt_s = cfg_.dt_s;
    cfg_.mpc.yaw_limit_deg = cfg_.yaw_limit_deg;
    cfg_.mpc.yaw_rate_max_deg_s = cfg_.yaw_rate_max_deg_s;
    cfg_.mpc.turbine = cfg_.turbine;
    mpc_ = std::make_unique<Mpc>(cfg_.mpc, cfg_.x_m, cfg_.y_m);
  }
  if (is_lut(cfg_.mode)) {
    std::string why;
    if (!cfg_.yaw_table) throw std::invalid_argument("control: the lut mode needs a yaw table");
    if (!yaw_table_fits(*cfg_.yaw_table, cfg_.x_m, cfg_.y_m, &why)) throw std::invalid_argument("control: " + why);
    lut_yaw_.assign(n_, 0.0);
  }
  if (cfg_.mode == Mode::kMpcAdaptive || cfg_.mode == Mode::kLutAdaptive)
    cfg_.estimator.filter = InflowEstimatorConfig::Filter::kAdaptive;
  if (cfg_.mode == Mode::kMpcMeasured || cfg_.mode == Mode::kMpcAdaptive || is_lut(cfg_.mode) || correction_) {
    cfg_.estimator.dt_s = cfg_.dt_s;
    lw_turbine turbine = cfg_.turbine;
    if (!(turbine.diameter_m > 0.0)) lw_turbine_dtu10mw(&turbine);
    cfg_.estimator.diameter_m = turbine.diameter_m;  // the wake cone's: the farm's turbines (the MPC's model)
    estimator_ = std::make_unique<InflowEstimator>(cfg_.estimator, cfg_.x_m, cfg_.y_m);
  }
  ws_usable_.assign(n_, 1);
  wd_usable_.assign(n_, 1);
  if (cfg_.plausibility) {
    cfg_.plausibility_config.dt_s = cfg_.dt_s;
    cfg_.plausibility_config.yaw_rate_max_deg_s = cfg_.yaw_rate_max_deg_s;
    monitor_ = std::make_unique<PlausibilityMonitor>(cfg_.plausibility_config, cfg_.turbine, n_);
  }
  for (auto *v : {&model_yaw_, &ws_clean_, &wd_clean_, &ws_last_good_, &wd_last_good_}) v->assign(n_, 0.0);
  frozen_.assign(n_, 0);
  out_of_service_.assign(n_, 0);
  proposed_.assign(n_, 0.0);
  command_.assign(n_, 0.0);
  rl_target_.assign(n_, 0.0);
  rates_.assign(n_, 0.0);
  obs_.assign(static_cast<size_t>(obs_dim), 0.0f);
  action_.assign(static_cast<size_t>(std::max(3, n_)), 0.0f);
  prev_action_.assign(action_.size(), 0.0f);
}

void ControlCore::reset(const double *yaw_deg) {
  safety_.reset(yaw_deg);
  if (mpc_) {
    mpc_->clear_history();
    mpc_->set_frozen(nullptr);
    mpc_->set_out_of_service(nullptr);
  }
  if (monitor_) monitor_->reset();
  std::fill(frozen_.begin(), frozen_.end(), 0);
  std::fill(out_of_service_.begin(), out_of_service_.end(), 0);
  have_command_ = false;
  have_plan_ = have_rl_target_ = false;
  episode_started_ = false;
  if (obs_window_) obs_window_->clear();
  if (estimator_) estimator_->clear();
  have_lut_ = false;
  std::fill(prev_action_.begin(), prev_action_.end(), 0.0f);
}

bool ControlCore::lut_decision_due(double t_s) const {
  return is_lut(cfg_.mode) && t_s >= cfg_.start_after_s &&
         (!have_lut_ || t_s - t_lut_s_ >= cfg_.mpc_period_s - 1e-9);
}

// The estimator takes the raw readings with the faulted ones masked: a replaced value (the power
// curve's wind, the healthy median) would feed the estimate with itself.
void ControlCore::push_estimator_sample(const ControlInput &raw) {
  for (int i = 0; i < n_; ++i) {
    const uint32_t fault = monitor_ && raw.heading_deg && raw.power_w ? monitor_->fault(i) : 0u;
    const int32_t status = raw.status ? raw.status[i] : 0;
    ws_usable_[i] = !(fault & (kFaultWsBad | kFaultSilent)) && !(status & kReportedWsFault);
    wd_usable_[i] = !(fault & (kFaultWdBias | kFaultSilent)) && !(status & kReportedWdFault);
  }
  estimator_->push(raw.ws_mps, raw.wd_deg, ws_usable_.data(), wd_usable_.data());
}

// The table's input moves only when the filtered wd (ws) leaves the hysteresis band around it; the
// set point stands between decisions (the safety layer ramps to it), greedy after two periods
// without an estimate.
void ControlCore::propose_from_table(const ControlInput &in, ControlOutput *o) {
  if (lut_decision_due(in.t_s)) {
    Inflow est{};
    if (estimator_->update(out_of_service_.data(), &est)) {
      if (!have_lut_ || std::fabs(wrap180_deg(est.wd_deg - lut_wd_deg_)) > cfg_.lut_hysteresis_deg) lut_wd_deg_ = est.wd_deg;
      if (!have_lut_ || std::fabs(est.ws_mps - lut_ws_mps_) > cfg_.lut_hysteresis_mps) lut_ws_mps_ = est.ws_mps;
      cfg_.yaw_table->lookup(lut_wd_deg_, lut_ws_mps_, lut_yaw_.data());
      have_lut_ = true;
      t_lut_s_ = in.t_s;
    } else {
      o->fallback_flags |= kFallbackInflowStale;
    }
  }
  if (have_lut_ && in.t_s - t_lut_s_ < 2.0 * cfg_.mpc_period_s) {
    std::copy(lut_yaw_.begin(), lut_yaw_.end(), proposed_.begin());
  } else {
    o->mode = kCmdGreedy;
    o->fallback_flags |= kFallbackGreedy;
  }
}

bool ControlCore::solve_due(double t_s) const {
  return is_mpc(cfg_.mode) && t_s >= cfg_.start_after_s && (!have_plan_ || t_s - t_plan_s_ >= cfg_.mpc_period_s - 1e-9);
}

bool ControlCore::rl_decision_due(double t_s) const {
  return is_rl(cfg_.mode) && t_s >= cfg_.start_after_s && (!have_rl_target_ || t_s - t_rl_s_ >= cfg_.rl_period_s - 1e-9);
}

const double *ControlCore::redo_with_previous_plan(const ControlInput &in, ControlOutput *out) {
  if (!mpc_ || !had_plan_before_ || !mpc_->restore_previous_plan()) return nullptr;
  t_plan_s_ = t_prev_plan_s_;
  had_plan_before_ = false;
  safety_.undo();
  ControlOutput o = out ? *out : ControlOutput{};
  o.fallback_flags |= kFallbackSolver;
  std::fill(proposed_.begin(), proposed_.end(), 0.0);
  propose_from_plan(in.t_s, &o);
  if (o.mode != kCmdGreedy) hold_faulted_turbines(in);
  return finish(&o, out);
}

bool ControlCore::check_measurements(const ControlInput &in) {
  if (!monitor_ || !in.heading_deg || !in.power_w) {
    std::copy(in.yaw_deg, in.yaw_deg + n_, model_yaw_.begin());
    std::copy(in.ws_mps, in.ws_mps + n_, ws_clean_.begin());
    std::copy(in.wd_deg, in.wd_deg + n_, wd_clean_.begin());
    return false;
  }
  MeasurementFrame f;
  f.t_s = in.t_s;
  f.ws_mps = in.ws_mps;
  f.wd_deg = in.wd_deg;
  f.yaw_deg = in.yaw_deg;
  f.heading_deg = in.heading_deg;
  f.power_w = in.power_w;
  f.status = in.status;
  if (!have_command_) {  // an episode's first frame: the last good values start here
    std::copy(in.ws_mps, in.ws_mps + n_, ws_last_good_.begin());
    std::copy(in.wd_deg, in.wd_deg + n_, wd_last_good_.begin());
  }
  const uint32_t all = monitor_->update(f, have_command_ ? command_.data() : nullptr);
  const double wd_median = monitor_->healthy_wd_median_deg();
  for (int i = 0; i < n_; ++i) {
    const uint32_t fault = monitor_->fault(i);
    // A silent turbine's yaw reading is stale: what it was told is the better model.
    model_yaw_[i] = (fault & kFaultSilent) && have_command_ ? command_[i] : in.yaw_deg[i];
    if (fault & (kFaultWsBad | kFaultSilent)) {
      const double ws_p = fault & (kFaultSilent | kFaultTripped) ? std::nan("") : monitor_->ws_from_power(in.power_w[i], in.yaw_deg[i]);
      ws_clean_[i] = std::isfinite(ws_p) ? ws_p : ws_last_good_[i];
    } else {
      ws_clean_[i] = ws_last_good_[i] = in.ws_mps[i];
    }
    if (fault & (kFaultWdBias | kFaultSilent)) {
      wd_clean_[i] = std::isfinite(wd_median) ? wd_median : wd_last_good_[i];
    } else {
      wd_clean_[i] = wd_last_good_[i] = in.wd_deg[i];
    }
    frozen_[i] = (fault & (kFaultSilent | kFaultTripped)) || monitor_->yaw_stuck(i) ? 1 : 0;
    out_of_service_[i] = fault & kFaultTripped ? 1 : 0;
  }
  if (mpc_) {
    mpc_->set_frozen(frozen_.data());
    mpc_->set_out_of_service(out_of_service_.data());
  }
  // The trainer's policy saw none of this: its actions are not to be trusted on faulted inputs.
  const bool trainer_driven = cfg_.mode == Mode::kMpcEstimate || cfg_.mode == Mode::kRlDirect;
  return trainer_driven && (all & (kFaultWsBad | kFaultWdBias | kFaultSilent | kFaultTripped));
}

// A stuck actuator is held where it is; a silent turbine keeps its last command (nothing moves a
// turbine the controller cannot see); a slow actuator is still commanded (it gets there, late).
void ControlCore::hold_faulted_turbines(const ControlInput &in) {
  if (!monitor_ || cfg_.mode == Mode::kGreedy) return;
  for (int i = 0; i < n_; ++i) {
    const uint32_t fault = monitor_->fault(i);
    if (fault & kFaultSilent) proposed_[i] = have_command_ ? command_[i] : 0.0;
    else if (monitor_->yaw_stuck(i)) proposed_[i] = in.yaw_deg[i];
  }
}

// The plan's yaw at the end of the coming step (the actuator follows the ramp at its rate), or
// greedy once no plan is younger than two periods (hold-then-greedy).
void ControlCore::propose_from_plan(double t_s, ControlOutput *o) {
  if (have_plan_ && t_s - t_plan_s_ < 2.0 * cfg_.mpc_period_s) {
    for (int i = 0; i < n_; ++i) proposed_[i] = mpc_->planned_yaw_deg(i, t_s - t_plan_s_ + cfg_.dt_s);
  } else {
    o->mode = kCmdGreedy;
    o->fallback_flags |= kFallbackGreedy;
  }
}

// The safety layer last, on every command.
const double *ControlCore::finish(ControlOutput *o, ControlOutput *out) {
  const uint32_t s = safety_.apply(proposed_.data(), command_.data());
  have_command_ = true;
  if (s & kSafetyYawClipped) o->fallback_flags |= kFallbackYawClipped;
  if (s & kSafetyRateClipped) o->fallback_flags |= kFallbackRateClipped;
  if (monitor_) {
    o->turbine_fault = monitor_->faults();
    for (int i = 0; i < n_; ++i)
      if (monitor_->fault(i)) o->fallback_flags |= kFallbackTurbineFault;
  }
  if (out) *out = *o;
  return command_.data();
}

void ControlCore::observation(const ControlInput &in, float *obs_out) const {
  if (obs_window_ && !obs_window_->empty()) {  // the policy's layout (observation.hpp)
    obs_window_->mean(obs_out);
  } else {
    for (int i = 0; i < n_; ++i) {  // the paper's s_env: per turbine (u, phi, gamma)
      obs_out[3 * i] = static_cast<float>(in.ws_mps[i]);
      obs_out[3 * i + 1] = static_cast<float>(in.wd_deg[i]);
      obs_out[3 * i + 2] = static_cast<float>(in.yaw_deg[i]);
    }
  }
  if (obs_layout_.prev_action && cfg_.policy)
    for (uint32_t j = 0; j < cfg_.policy->act_dim; ++j) obs_out[3 * n_ + j] = prev_action_[j];
}

void ControlCore::remember_action() {
  // The previous action as the trainer stores it: the policy's output clipped to [-1, 1].
  for (size_t j = 0; j < prev_action_.size(); ++j) prev_action_[j] = std::clamp(action_[j], -1.0f, 1.0f);
}

// SAC-MPC's "correction" action: the classical estimate of this decision (mpc-measured's)
// plus the agent's (dws, dwd, dti), kept within the estimator's plausible ranges. A zero correction
// is mpc-measured exactly, so a fresh policy starts at a good estimate and learns only the bias.
bool ControlCore::corrected_inflow(const Inflow &correction, Inflow *out) {
  Inflow base{};
  if (!estimator_->update(out_of_service_.data(), &base)) return false;
  const InflowEstimatorConfig &e = estimator_->config();
  out->ws_mps = std::max(base.ws_mps + correction.ws_mps, e.ws_min_mps);
  out->wd_deg = wrap360_deg(base.wd_deg + correction.wd_deg);
  out->ti = std::clamp(base.ti + correction.ti, e.ti_min, e.ti_max);
  return true;
}

const double *ControlCore::step(const ControlInput &raw, ControlOutput *out) {
  ControlOutput o;
  if (!episode_started_) {
    t_episode0_s_ = raw.t_s;
    episode_started_ = true;
  }
  // The measurements checked; from here on the core sees them cleaned of faulted readings.
  const bool farm_greedy = check_measurements(raw);
  ControlInput in = raw;
  in.yaw_deg = model_yaw_.data();
  in.ws_mps = ws_clean_.data();
  in.wd_deg = wd_clean_.data();
  if (mpc_) mpc_->push_history(in.yaw_deg);  // what the turbines really did
  if (obs_window_) obs_window_->push(in.ws_mps, in.wd_deg, in.yaw_deg);  // every measurement, burn-in too
  if (estimator_) push_estimator_sample(raw);                            // likewise
  std::fill(proposed_.begin(), proposed_.end(), 0.0);
  const bool acting = in.t_s >= cfg_.start_after_s;
  if (acting && farm_greedy && cfg_.mode != Mode::kGreedy) {
    o.mode = kCmdGreedy;
    o.fallback_flags |= kFallbackGreedy;
  } else if (acting && cfg_.mode == Mode::kFixed) {
    o.mode = kCmdFixed;
    std::copy(cfg_.fixed_yaw_deg.begin(), cfg_.fixed_yaw_deg.end(), proposed_.begin());
  } else if (acting && is_mpc(cfg_.mode)) {
    o.mode = kCmdMpc;
    if (solve_due(in.t_s)) {
      bool have_inflow = in.inflow_valid;
      Inflow inflow = in.inflow;
      if (cfg_.mode == Mode::kMpcPolicy) {  // the C policy's estimate of the inflow
        observation(in, obs_.data());
        double wd, ws, ti;
        have_inflow = policy_act(cfg_.policy, obs_.data(), action_.data()) == POLICY_OK &&
                      policy_denormalise_inflow(cfg_.policy, action_.data(), &wd, &ws, &ti) == POLICY_OK;
        if (have_inflow) remember_action();
        if (have_inflow && wd_relative_) wd = wrap360_deg(farm_wd_reference(obs_.data(), n_) + wd);
        inflow = {ws, wd, ti};
        if (have_inflow && correction_) have_inflow = corrected_inflow(inflow, &inflow);
      } else if (cfg_.mode == Mode::kMpcEstimate && correction_) {  // the trainer's correction
        if (have_inflow) have_inflow = corrected_inflow(inflow, &inflow);
      } else if (cfg_.mode == Mode::kMpcMeasured || cfg_.mode == Mode::kMpcAdaptive) {  // the turbines' own measurements
        have_inflow = estimator_->update(out_of_service_.data(), &inflow);
      }
      if (have_inflow) {
        had_plan_before_ = have_plan_;
        t_prev_plan_s_ = t_plan_s_;
        o.solve = mpc_->solve(inflow, in.yaw_deg);
        o.solved = true;
        o.inflow = inflow;
        if (o.solve.ok) {
          have_plan_ = true;
          t_plan_s_ = in.t_s;
        } else {
          o.fallback_flags |= kFallbackSolver;  // keep the previous plan
        }
      } else {
        o.fallback_flags |= kFallbackInflowStale;
      }
    }
    propose_from_plan(in.t_s, &o);
  } else if (acting && is_lut(cfg_.mode)) {
    o.mode = kCmdFixed;  // a scheduled set point (yaw_command_t has no mode of its own for it)
    propose_from_table(in, &o);
  } else if (acting && is_rl(cfg_.mode)) {
    o.mode = kCmdRl;
    if (rl_decision_due(in.t_s)) {
      bool have_rates = false;
      if (cfg_.mode == Mode::kRlDirect && in.rates_valid && in.yaw_rate_deg_s) {
        have_rates = true;
        for (int i = 0; i < n_; ++i) rates_[i] = in.yaw_rate_deg_s[i];
      } else if (cfg_.mode == Mode::kRlPolicy) {
        observation(in, obs_.data());
        have_rates = policy_act(cfg_.policy, obs_.data(), action_.data()) == POLICY_OK;
        if (have_rates) remember_action();
        for (int i = 0; i < n_ && have_rates; ++i) rates_[i] = action_[i] * cfg_.yaw_rate_max_deg_s;  // a r_max
      }
      if (have_rates) {
        // Paper: delta gamma = a r_max dt_env over the decision period; the safety layer limits it.
        for (int i = 0; i < n_; ++i) {
          const double r = std::isfinite(rates_[i]) ? std::clamp(rates_[i], -cfg_.yaw_rate_max_deg_s, cfg_.yaw_rate_max_deg_s) : 0.0;
          rl_target_[i] = in.yaw_deg[i] + r * cfg_.rl_period_s;
        }
        have_rl_target_ = true;
        t_rl_s_ = in.t_s;
      } else {
        o.fallback_flags |= kFallbackInflowStale;
      }
    }
    if (have_rl_target_ && in.t_s - t_rl_s_ < 2.0 * cfg_.rl_period_s) {
      std::copy(rl_target_.begin(), rl_target_.end(), proposed_.begin());
    } else if (have_rl_target_) {  // no fresh decision: hold where the turbines are, then greedy
      o.mode = kCmdGreedy;
      o.fallback_flags |= kFallbackGreedy;
    }
  }
  if (acting && o.mode != kCmdGreedy) hold_faulted_turbines(raw);
  return finish(&o, out);
}

}  // namespace ctrl
