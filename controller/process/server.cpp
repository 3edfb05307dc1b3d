#include "server.hpp"

#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

#include "control.hpp"
#include "policy_file.h"
#include "wakesteer/cli_parse.hpp"
#include "wakesteer/farm_spec.hpp"
#include "wakesteer/signed_lcm.hpp"
#include "wakesteer_msgs/channels.h"
#include "wakesteer_msgs/check.hpp"
#include "wakesteer_msgs/controller_status_t.hpp"
#include "wakesteer_msgs/farm_measurements_t.hpp"
#include "wakesteer_msgs/inflow_estimate_t.hpp"
#include "wakesteer_msgs/inflow_truth_t.hpp"
#include "wakesteer_msgs/sim_state_t.hpp"
#include "wakesteer_msgs/yaw_command_t.hpp"
#include "wakesteer_msgs/yaw_rate_action_t.hpp"

namespace ctrl {
namespace {

namespace msg = wakesteer_msgs;
static_assert(wakesteer::cli::kMaxTurbines == msg::farm_measurements_t::MAX_TURBINES, "--layout limit");
// LCM queues at most this many undelivered messages a subscription (its default is 30, fewer than
// one burst of 30+ envs' measurements: the rest would be dropped while the process is busy).
constexpr int kLcmQueueCapacity = 4096;
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }


struct EnvState {
  std::unique_ptr<ControlCore> core;
  int64_t episode = -1;
  bool truth_valid = false;
  int64_t truth_episode = -1;
  double truth_t_s = -1.0;
  Inflow truth{};
  // Newest header.seq taken a channel (seq counts per run and never restarts at a reset): an equal
  // or older one is a duplicate or a stale message and is dropped.
  int64_t meas_seq = -1, truth_seq = -1, estimate_seq = -1, action_seq = -1;
  // An estimate (mpc-estimate) or rates (rl-direct) answering a measurement, and a measurement
  // waiting for one at a decision point.
  int64_t input_meas_seq = -1;
  Inflow estimate{};
  std::vector<double> rates;
  bool pending = false;
  std::vector<char> pending_bytes;
  std::chrono::steady_clock::time_point pending_since;
  // The trainer's input did not come within --input-timeout: decisions go ahead without waiting
  // until it speaks again (a dead trainer costs one timeout, not one a decision).
  bool input_silent = false;
  // Measurement watchdog (a dead or silent simulator): the newest valid measurement's header and wall time;
  // `silent` once none came for --meas-timeout (a dead or stopped simulator), counted in n_meas_gaps.
  bool have_meas = false, silent = false;
  msg::header_t last_meas{};
  std::chrono::steady_clock::time_point last_meas_wall;
  int64_t n_meas_gaps = 0;
  std::vector<double> ws, wd, yaw, heading, power;
  std::vector<int32_t> status;
  int64_t cmd_seq = -1, status_seq = -1;
  // The last command sent, for a simulator that repeats the measurement it answers (its answer was
  // lost): the same message goes out again, so the simulator takes it once whatever arrived.
  msg::yaw_command_t last_cmd{};
  bool have_last_cmd = false;
  int64_t n_repeats_answered = 0;
  int8_t status_mode = -1;        // the mode, flags and episode of the last status sent (--status events)
  int32_t status_flags = 0;
  int64_t status_episode = -1;
  int64_t n_solves = 0, n_rejected_meas = 0, n_rejected_truth = 0, n_rejected_inflow = 0, n_rejected_action = 0;
  int64_t n_deadline_misses = 0;
  int32_t last_evals = 0, last_reject = 0;
  double last_solve_ms = 0.0, max_solve_ms = 0.0;
  Inflow last_inflow{0.0, 0.0, 0.0};  // of the latest solve (reported in the status)
};

class Controller {
 public:
  Controller(const ControllerOptions &o, const ControlConfig &cc, lcm::LCM &lcm)
      : o_(o), cc_(cc), lcm_(lcm), bus_(lcm, "wakesteer-controller"), envs_(o.n_envs) {
    std::string why;
    if (!bus_.use_key(o.key_path, &why)) key_error_ = "--key: " + why;
    const int n = static_cast<int>(cc.x_m.size());
    for (EnvState &e : envs_) {  // everything is allocated here, before the loop
      e.core = std::make_unique<ControlCore>(cc);
      e.rates.assign(n, 0.0);
      e.ws.assign(n, 0.0);
      e.wd.assign(n, 0.0);
      e.yaw.assign(n, 0.0);
      e.heading.assign(n, 0.0);
      e.power.assign(n, 0.0);
      e.status.assign(n, 0);
      e.pending_bytes.reserve(8192);
    }
    bus_.subscribe(WAKESTEER_CHANNEL_MEAS, &Controller::on_measurement, this, kLcmQueueCapacity);
    bus_.subscribe(WAKESTEER_CHANNEL_TRUTH, &Controller::on_truth, this, kLcmQueueCapacity);
    bus_.subscribe(WAKESTEER_CHANNEL_INFLOW_EST, &Controller::on_estimate, this, kLcmQueueCapacity);
    bus_.subscribe(WAKESTEER_CHANNEL_YAW_RATE, &Controller::on_rates, this, kLcmQueueCapacity);
    bus_.subscribe(WAKESTEER_CHANNEL_SIM_STATE, &Controller::on_sim_state, this, kLcmQueueCapacity);
  }

  int run() {
    if (!key_error_.empty()) {
      std::fprintf(stderr, "wakesteer-controller: %s\n", key_error_.c_str());
      return 2;
    }
    while (!g_stop && !closing_) {
      if (lcm_.handleTimeout(20) < 0) {
        if (g_stop) break;  // SIGINT/SIGTERM interrupted the wait: not an LCM error
        std::fprintf(stderr, "wakesteer-controller: LCM error, exiting\n");
        return 1;
      }
      expire_pending(false);
      watch_measurements();
    }
    bus_.report();
    return 0;
  }

  // A simulator that stops sending (dead, stopped, cut off) is noticed --meas-timeout after its last
  // measurement: logged, counted and reported with a MODE_HOLD status (FALLBACK_MEAS_STALE); the
  // farm holds the last command meanwhile. A wait for the trainer's input is the trainer's silence,
  // not the simulator's: --input-timeout covers it.
  void watch_measurements() {
    const auto now = std::chrono::steady_clock::now();
    for (int id = 0; id < static_cast<int>(envs_.size()); ++id) {
      EnvState &e = envs_[id];
      if (!e.have_meas || e.silent || e.pending ||
          std::chrono::duration<double>(now - e.last_meas_wall).count() <= o_.meas_timeout_s)
        continue;
      e.silent = true;
      ++e.n_meas_gaps;
      std::fprintf(stderr, "wakesteer-controller: env %d: no measurement for %.1f s after t = %.1f s (gap %lld): "
                   "simulator dead or silent, holding\n", id, o_.meas_timeout_s, e.last_meas.t_s,
                   static_cast<long long>(e.n_meas_gaps));
      msg::farm_measurements_t m{};
      m.header = e.last_meas;
      publish_status(id, m, kCmdHold, kFallbackMeasStale);
    }
  }

  // A decision that waited too long for its estimate or rates goes ahead without it (the
  // fallback flags say so): a dead trainer must not leave the farm without commands.
  void expire_pending(bool expire_all) {
    const auto now = std::chrono::steady_clock::now();
    for (int id = 0; id < static_cast<int>(envs_.size()); ++id) {
      EnvState &e = envs_[id];
      if (e.pending &&
          (expire_all || std::chrono::duration<double>(now - e.pending_since).count() > o_.input_timeout_s)) {
        ++e.n_deadline_misses;
        std::fprintf(stderr, "wakesteer-controller: env %d: no %s for measurement in %.1f s, fallback\n", id,
                     is_rl(cc_.mode) ? "yaw rates" : "inflow estimate", o_.input_timeout_s);
        e.pending = false;
        e.input_silent = true;
        msg::farm_measurements_t m{};
        if (m.decode(e.pending_bytes.data(), 0, static_cast<int>(e.pending_bytes.size())) >= 0) control(id, m, false);
        // The simulator's silence counts from this answer: in lockstep it waited for it (the wait
        // for the trainer is not the simulator's silence).
        e.last_meas_wall = std::chrono::steady_clock::now();
      }
    }
  }

  bool closing() const { return closing_; }
  long n_rejected() const { return n_logged_; }

 private:
  const ControllerOptions &o_;
  const ControlConfig &cc_;
  lcm::LCM &lcm_;
  wakesteer::SignedLcm bus_;  // every message in and out: signed and verified when there is a key
  std::string key_error_;     // a refused --key: run() says it and exits 2
  std::vector<EnvState> envs_;
  bool closing_ = false;
  long n_logged_ = 0;

  void log_reject(const std::string &what) {
    if (++n_logged_ <= 50 || n_logged_ % 1000 == 0)
      std::fprintf(stderr, "wakesteer-controller: rejected %s (%ld so far)\n", what.c_str(), n_logged_);
  }
  int n_turbines() const { return static_cast<int>(cc_.x_m.size()); }
  EnvState *env_of(int id) { return id >= 0 && id < static_cast<int>(envs_.size()) ? &envs_[id] : nullptr; }

  // Drops a message of another run: counted on the env it names (when that env exists here), so
  // a status shows that foreign traffic reached this controller and was ignored.
  void reject_foreign(const char *type, const msg::header_t &h, int64_t EnvState::*counter) {
    if (EnvState *e = env_of(h.env_id)) {
      ++(e->*counter);
      e->last_reject = WAKESTEER_CHECK_WRONG_RUN;
    }
    log_reject(std::string(type) + " of run " + std::to_string(h.run_id));
  }
  // An older episode, or a seq not newer than the last one taken in this episode: counted and
  // dropped. Messages are ordered by (episode, seq): a newer episode is fresh whatever its seq, so a
  // restarted simulator (its numbering starts again) is heard from its first reset on.
  bool stale(EnvState &e, const char *type, const msg::header_t &h, int64_t last_seq, int64_t EnvState::*counter) {
    if (h.episode > e.episode || (h.episode == e.episode && h.seq > last_seq)) return false;
    ++(e.*counter);
    e.last_reject = h.episode < e.episode ? WAKESTEER_CHECK_OLD_EPISODE : WAKESTEER_CHECK_STALE;
    log_reject(std::string(type) + " of env " + std::to_string(h.env_id) +
               (h.episode < e.episode ? ": old episode" : ": repeated or stale seq " + std::to_string(h.seq)));
    return true;
  }

  void on_sim_state(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    msg::sim_state_t s{};
    if (s.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    // Only a valid STATE_CLOSED of this run ends the process: a damaged one must not (the fuzz found it).
    if (s.header.run_id == o_.run_id && s.state == msg::sim_state_t::STATE_CLOSED && !msg::check::sim_state(s))
      closing_ = true;
  }

  void on_truth(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    msg::inflow_truth_t t{};
    if (t.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return log_reject("undecodable inflow_truth_t");
    if (t.header.run_id != o_.run_id) return reject_foreign("inflow_truth_t", t.header, &EnvState::n_rejected_truth);
    EnvState *e = env_of(t.header.env_id);
    if (!e) return log_reject("inflow_truth_t of unknown env");
    if (const int rc = msg::check::inflow_truth(t)) {
      ++e->n_rejected_truth;
      e->last_reject = rc;
      return log_reject(std::string("inflow_truth_t: ") + wakesteer_check_name(rc));
    }
    if (stale(*e, "inflow_truth_t", t.header, e->truth_seq, &EnvState::n_rejected_truth)) return;
    e->truth_seq = t.header.seq;
    e->truth = {t.ws_mps, t.wd_deg, t.ti};
    e->truth_episode = t.header.episode;  // may be newer than e->episode: it precedes its reset's measurement
    e->truth_t_s = t.header.t_s;
    e->truth_valid = t.ws_mps > 0.0;
  }

  // Why a checked estimate cannot be used here (null: it can), and its check code: a correction
  // where an estimate is due, or the other way round, would be read as what it is not.
  const char *estimate_mismatch(const msg::inflow_estimate_t &est, int *code) const {
    const bool is_correction = est.source == msg::inflow_estimate_t::SOURCE_CORRECTION;
    *code = WAKESTEER_CHECK_BAD_ENUM;
    if (is_correction && !cc_.estimate_correction)
      return "a correction, but this controller takes estimates (no --estimate-correction)";
    if (!is_correction && cc_.estimate_correction)
      return "an estimate, but this controller takes corrections (--estimate-correction)";
    *code = WAKESTEER_CHECK_OUT_OF_RANGE;
    return (!is_correction && !(est.ws_mps > 0.0)) ? "zero wind" : nullptr;
  }

  void on_estimate(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    msg::inflow_estimate_t est{};
    if (est.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0)
      return log_reject("undecodable inflow_estimate_t");
    if (est.header.run_id != o_.run_id)
      return reject_foreign("inflow_estimate_t", est.header, &EnvState::n_rejected_inflow);
    EnvState *e = env_of(est.header.env_id);
    if (!e) return log_reject("inflow_estimate_t of unknown env");
    const int rc = msg::check::inflow_estimate(est);
    int code = rc;
    const char *why = rc ? wakesteer_check_name(rc) : estimate_mismatch(est, &code);
    if (why) {
      ++e->n_rejected_inflow;
      e->last_reject = code;
      return log_reject(std::string("inflow_estimate_t: ") + why);
    }
    if (stale(*e, "inflow_estimate_t", est.header, e->estimate_seq, &EnvState::n_rejected_inflow)) return;
    e->estimate_seq = est.header.seq;
    e->input_silent = false;
    e->input_meas_seq = est.meas_seq;
    e->estimate = {est.ws_mps, est.wd_deg, est.ti};
    resume(est.header.env_id, est.meas_seq);
  }

  void on_rates(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    msg::yaw_rate_action_t a{};
    if (a.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return log_reject("undecodable yaw_rate_action_t");
    if (a.header.run_id != o_.run_id) return reject_foreign("yaw_rate_action_t", a.header, &EnvState::n_rejected_action);
    EnvState *e = env_of(a.header.env_id);
    if (!e) return log_reject("yaw_rate_action_t of unknown env");
    const int rc = msg::check::yaw_rate_action(a);
    if (rc || a.n_turbines != n_turbines()) {
      ++e->n_rejected_action;
      e->last_reject = rc ? rc : WAKESTEER_CHECK_BAD_COUNT;
      return log_reject(std::string("yaw_rate_action_t: ") + (rc ? wakesteer_check_name(rc) : "wrong size"));
    }
    if (stale(*e, "yaw_rate_action_t", a.header, e->action_seq, &EnvState::n_rejected_action)) return;
    e->action_seq = a.header.seq;
    e->input_silent = false;
    e->input_meas_seq = a.meas_seq;
    for (int i = 0; i < a.n_turbines; ++i) e->rates[i] = a.yaw_rate_deg_per_s[i];
    resume(a.header.env_id, a.meas_seq);
  }

  // The awaited input for a pending measurement arrived: decide now.
  void resume(int id, int64_t meas_seq) {
    EnvState &e = envs_[id];
    if (!e.pending) return;
    msg::farm_measurements_t m{};
    if (m.decode(e.pending_bytes.data(), 0, static_cast<int>(e.pending_bytes.size())) < 0 || m.header.seq != meas_seq)
      return;
    e.pending = false;
    control(id, m, true);
  }

  void publish_command(int id, const msg::farm_measurements_t &m, int8_t mode, const double *yaw, bool valid) {
    EnvState &e = envs_[id];
    msg::yaw_command_t c{};
    c.header = {o_.run_id, id, m.header.episode, ++e.cmd_seq, m.header.t_s};
    c.meas_seq = m.header.seq;
    c.mode = mode;
    c.n_turbines = m.n_turbines;
    for (int i = 0; i < m.n_turbines; ++i) {
      c.yaw_offset_deg[i] = valid ? yaw[i] : 0.0;
      c.valid[i] = valid ? 1 : 0;
    }
    bus_.publish(WAKESTEER_CHANNEL_YAW_CMD, &c);
    e.last_cmd = c;  // fixed-size arrays: a copy, no allocation
    e.have_last_cmd = true;
  }

  // The simulator sends its latest measurement again when its answer did not come within its
  // lockstep timeout (a lost datagram). Answered already: the same command goes out again (the
  // control law is not stepped twice). Still waiting for the trainer's input: nothing to send yet.
  // True when `m` was such a repeat.
  bool answered_repeat(int id, EnvState &e, const msg::farm_measurements_t &m) {
    if (msg::check::header(m.header) != WAKESTEER_CHECK_OK || m.header.episode != e.episode ||
        m.header.seq != e.meas_seq)
      return false;
    if (e.pending) return true;
    if (!e.have_last_cmd || e.last_cmd.meas_seq != m.header.seq || e.last_cmd.header.episode != m.header.episode)
      return false;
    bus_.publish(WAKESTEER_CHANNEL_YAW_CMD, &e.last_cmd);
    if (++e.n_repeats_answered <= 20 || e.n_repeats_answered % 1000 == 0)
      std::fprintf(stderr, "wakesteer-controller: env %d: measurement %lld came again (its answer was lost): "
                   "the same command sent again (%lld so far)\n", id, static_cast<long long>(m.header.seq),
                   static_cast<long long>(e.n_repeats_answered));
    return true;
  }

  void publish_status(int id, const msg::farm_measurements_t &m, int8_t mode, int32_t flags) {
    EnvState &e = envs_[id];
    msg::controller_status_t s{};
    s.header = {o_.run_id, id, std::max<int64_t>(0, m.header.episode), ++e.status_seq, m.header.t_s};
    s.mode = mode;
    s.inflow_source = cc_.mode == Mode::kMpcIdeal      ? msg::controller_status_t::INFLOW_TRUTH
                      : cc_.mode == Mode::kMpcEstimate ? msg::controller_status_t::INFLOW_ESTIMATE
                      : cc_.mode == Mode::kMpcPolicy   ? msg::controller_status_t::INFLOW_POLICY
                      : cc_.mode == Mode::kMpcMeasured || cc_.mode == Mode::kMpcAdaptive ? msg::controller_status_t::INFLOW_MEASURED
                                                       : msg::controller_status_t::INFLOW_NONE;
    s.fallback_flags = flags;
    s.cmd_seq = std::max<int64_t>(0, e.cmd_seq);
    s.n_solves = e.n_solves;
    s.last_solve_evals = e.last_evals;
    s.last_solve_time_ms = e.last_solve_ms;
    s.max_solve_time_ms = e.max_solve_ms;
    s.n_deadline_misses = e.n_deadline_misses;
    s.n_rejected_meas = e.n_rejected_meas;
    s.n_rejected_truth = e.n_rejected_truth;
    s.n_rejected_inflow = e.n_rejected_inflow;
    s.n_rejected_action = e.n_rejected_action;
    s.last_reject_reason = e.last_reject;
    s.mpc_ws_mps = e.last_inflow.ws_mps;
    s.mpc_wd_deg = e.last_inflow.wd_deg;
    s.mpc_ti = e.last_inflow.ti;
    // What the plausibility checks found (latched for the episode), also on a hold.
    if (const PlausibilityMonitor *monitor = e.core->monitor()) {
      s.n_turbines = n_turbines();
      for (int i = 0; i < s.n_turbines; ++i) s.turbine_fault[i] = static_cast<int32_t>(monitor->fault(i));
    }
    e.status_mode = mode;
    e.status_flags = flags;
    e.status_episode = s.header.episode;
    bus_.publish(WAKESTEER_CHANNEL_CTRL_STATUS, &s);
  }

  // The measured values the core sees. A sensor flagged faulty (status) may carry anything, NaN
  // or 1e19 deg included: its last good value is held instead (the fuzz found such a yaw reaching
  // the MPC's yaw history and libwake).
  void take_measurement(EnvState &e, const msg::farm_measurements_t &m) {
    using M = msg::farm_measurements_t;
    for (int i = 0; i < n_turbines(); ++i) {
      const int32_t s = m.status[i];
      if (!(s & M::STATUS_WS_FAULT)) e.ws[i] = m.ws_mps[i];
      if (!(s & M::STATUS_WD_FAULT)) e.wd[i] = m.wd_deg[i];
      if (!(s & M::STATUS_YAW_FAULT)) {
        e.yaw[i] = m.yaw_offset_deg[i];
        e.heading[i] = m.nacelle_heading_deg[i];
      }
      if (!(s & M::STATUS_POWER_FAULT)) e.power[i] = m.power_w[i];
      e.status[i] = s;
    }
  }

  // One control step for a valid measurement; `with_input` says the awaited estimate/rates came.
  void control(int id, const msg::farm_measurements_t &m, bool with_input) {
    EnvState &e = envs_[id];
    take_measurement(e, m);
    ControlInput in;
    in.t_s = m.header.t_s;
    in.ws_mps = e.ws.data();
    in.wd_deg = e.wd.data();
    in.yaw_deg = e.yaw.data();
    in.heading_deg = e.heading.data();
    in.power_w = e.power.data();
    in.status = e.status.data();
    if (cc_.mode == Mode::kMpcIdeal) {
      in.inflow_valid = e.truth_valid && e.truth_episode == m.header.episode &&
                        std::fabs(e.truth_t_s - m.header.t_s) < 1e-6;
      in.inflow = e.truth;
    } else if (cc_.mode == Mode::kMpcEstimate) {
      in.inflow_valid = with_input && e.input_meas_seq == m.header.seq;
      in.inflow = e.estimate;
    } else if (cc_.mode == Mode::kRlDirect) {
      in.rates_valid = with_input && e.input_meas_seq == m.header.seq;
      in.yaw_rate_deg_s = e.rates.data();
    }
    ControlOutput out;
    const auto t0 = std::chrono::steady_clock::now();
    const double *command = e.core->step(in, &out);  // may be replaced below
    if (out.solved) {
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      ++e.n_solves;
      e.last_inflow = out.inflow;
      e.last_evals = out.solve.evaluations;
      e.last_solve_ms = ms;
      e.max_solve_ms = std::max(e.max_solve_ms, ms);
      if (ms > o_.solve_budget_ms) {  // an overrun: counted, flagged, and the previous plan kept
        ++e.n_deadline_misses;
        out.fallback_flags |= kFallbackSolver;
        if (const double *previous = e.core->redo_with_previous_plan(in, &out)) command = previous;
      }
    }
    publish_command(id, m, out.mode, command, true);
    const bool event = out.solved || out.fallback_flags != e.status_flags || out.mode != e.status_mode ||
                       m.header.episode != e.status_episode;
    if (o_.status_every_step || event) publish_status(id, m, out.mode, out.fallback_flags);
  }

  // Measurements of the same episode after a silence (watch_measurements) or after a jump of the sim
  // time (more than kMaxLostSteps steps ahead, or back: a restarted or rewound simulator) must not
  // continue a plan made before: the core starts again from the turbines' present yaw, this one is
  // answered with a hold, then greedy until a new solve. True when it answered.
  bool resumed_after_gap(int id, EnvState &e, const msg::farm_measurements_t &m) {
    constexpr int kMaxLostSteps = 3;  // LCM may lose a few measurements under load: not a gap
    const bool same_episode = e.have_meas && m.header.episode == e.episode && m.header.episode == e.last_meas.episode;
    const double dt_s = m.header.t_s - e.last_meas.t_s;
    const bool jump = same_episode && (dt_s <= 0.0 || dt_s > (kMaxLostSteps + 1) * o_.dt_s + 1e-6);
    const bool after_silence = same_episode && e.silent;
    e.have_meas = true;
    e.silent = false;
    e.last_meas = m.header;
    e.last_meas_wall = std::chrono::steady_clock::now();
    if (!jump && !after_silence) return false;
    std::fprintf(stderr, "wakesteer-controller: env %d: measurements resume at t = %.1f s after %s: plan dropped, "
                 "hold, then greedy until a new solve\n", id, m.header.t_s,
                 jump ? "a jump of the sim time" : "a silence");
    take_measurement(e, m);
    e.core->reset(e.yaw.data());
    e.pending = false;
    e.input_meas_seq = -1;
    e.meas_seq = m.header.seq;
    publish_command(id, m, kCmdHold, nullptr, false);
    publish_status(id, m, kCmdHold, kFallbackMeasStale);
    return true;
  }

  void on_measurement(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    msg::farm_measurements_t m{};
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0)
      return log_reject("undecodable farm_measurements_t");
    if (m.header.run_id != o_.run_id)
      return reject_foreign("farm_measurements_t", m.header, &EnvState::n_rejected_meas);
    const int id = m.header.env_id;
    EnvState *ep = env_of(id);
    if (!ep) return log_reject("farm_measurements_t of unknown env");
    EnvState &e = *ep;
    if (answered_repeat(id, e, m)) return;
    // An older one (the simulator has moved on), or a repeat of one not answered as such: dropped
    // unanswered and counted, so no measurement steps the control law twice.
    if (msg::check::header(m.header) == WAKESTEER_CHECK_OK &&
        stale(e, "farm_measurements_t", m.header, e.meas_seq, &EnvState::n_rejected_meas))
      return;
    const int n = n_turbines();
    const int rc = msg::check::farm_measurements(m);
    if (rc || m.n_turbines != n) {
      ++e.n_rejected_meas;
      e.last_reject = rc ? rc : WAKESTEER_CHECK_BAD_COUNT;
      log_reject("farm_measurements_t of env " + std::to_string(id) + ": " +
                 (rc ? wakesteer_check_name(rc) : "wrong turbine count"));
      // Answer anyway when it is of this run and episode, so lockstep never stalls: hold. The hold
      // copies the header and the count, and must pass its own check: a broken header gets no answer.
      if (msg::check::header(m.header) == WAKESTEER_CHECK_OK && m.header.episode >= e.episode && m.n_turbines >= 1 &&
          m.n_turbines <= 128 && m.header.seq >= 0) {
        e.meas_seq = std::max(e.meas_seq, m.header.seq);
        publish_command(id, m, kCmdHold, nullptr, false);
        publish_status(id, m, kCmdHold, kFallbackMeasStale);
      }
      return;
    }
    if (resumed_after_gap(id, e, m)) return;
    if (m.header.episode > e.episode) {  // a new episode: start from what the turbines do now
      e.episode = m.header.episode;  // the truth stays: of this episode, it came just before
      e.last_inflow = Inflow{0.0, 0.0, 0.0};
      e.pending = false;
      e.input_silent = false;  // a new episode has a driver: wait for its input again
      e.input_meas_seq = -1;
      take_measurement(e, m);
      e.core->reset(e.yaw.data());
    }
    // Decision points of the trainer-driven modes wait for the trainer's input for this measurement.
    const bool waits = (cc_.mode == Mode::kMpcEstimate && e.core->solve_due(m.header.t_s)) ||
                       (cc_.mode == Mode::kRlDirect && e.core->rl_decision_due(m.header.t_s));
    e.meas_seq = m.header.seq;
    if (waits && e.input_meas_seq != m.header.seq && !e.input_silent) {
      // The wait counts from the first unanswered decision: a newer measurement replacing it (paced)
      // must not restart the clock, or a dead trainer would never time out.
      if (!e.pending) e.pending_since = std::chrono::steady_clock::now();
      e.pending = true;
      e.pending_bytes.assign(static_cast<const char *>(rbuf->data),
                             static_cast<const char *>(rbuf->data) + rbuf->data_size);
      return;
    }
    control(id, m, waits);
  }
};

}  // namespace

struct LcmController::Impl {
  Impl(const ControllerOptions &o, const ControlConfig &cc, lcm::LCM &lcm) : controller(o, cc, lcm) {}
  Controller controller;  // subscribed with its own address: built in place, never moved
};

LcmController::LcmController(const ControllerOptions &options, const ControlConfig &config, lcm::LCM &lcm)
    : impl_(std::make_unique<Impl>(options, config, lcm)) {}
LcmController::~LcmController() = default;
int LcmController::run() { return impl_->controller.run(); }
void LcmController::expire_pending(bool expire_all) { impl_->controller.expire_pending(expire_all); }
bool LcmController::closing() const { return impl_->controller.closing(); }
long LcmController::n_rejected() const { return impl_->controller.n_rejected(); }

int run_controller(const ControllerOptions &options) {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  ControlConfig cc = control_config(options);
  if (cc.mode == Mode::kMpcPolicy || cc.mode == Mode::kRlPolicy) {
    static policy_storage_t storage;  // ~1 MiB, once
    char err[256];
    if (!options.policy_path.empty()) {
      if (policy_load_file(options.policy_path.c_str(), &storage, err, sizeof err) != POLICY_OK) {
        std::fprintf(stderr, "wakesteer-controller: %s\n", err);
        return 2;
      }
      cc.policy = &storage.policy;
    } else {
      cc.policy = wakesteer_policy_builtin();
      if (!cc.policy) {
        std::fprintf(stderr, "wakesteer-controller: --mode %s needs --policy FILE (no policy is compiled in)\n",
                     options.mode.c_str());
        return 2;
      }
      if (policy_validate(cc.policy, err, sizeof err) != POLICY_OK) {
        std::fprintf(stderr, "wakesteer-controller: compiled-in policy: %s\n", err);
        return 2;
      }
    }
    if (cc.mode == Mode::kRlPolicy && !options.yaw_limit_given) cc.yaw_limit_deg = cc.policy->yaw_limit_deg;
  }
  static YawTable table;  // read once, before the loop: a bad file is one line and exit 2
  if (is_lut(cc.mode)) {
    std::string why;
    if (!load_yaw_table(options.lut_path, &table, &why) || !yaw_table_fits(table, cc.x_m, cc.y_m, &why)) {
      std::fprintf(stderr, "wakesteer-controller: --lut: %s\n", why.c_str());
      return 2;
    }
    cc.yaw_table = &table;
  }
  lcm::LCM lcm;
  if (!lcm.good()) {
    std::fprintf(stderr, "wakesteer-controller: LCM init failed (is multicast routed? see docs/lcm.md)\n");
    return 1;
  }
  LcmController controller(options, cc, lcm);
  return controller.run();
}

}  // namespace ctrl
