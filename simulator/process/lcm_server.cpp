#include "lcm_server.hpp"

#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "wakesteer_msgs/channels.h"
#include "wakesteer_msgs/check.hpp"
#include "wakesteer_msgs/farm_measurements_t.hpp"
#include "wakesteer_msgs/flow_snapshot_t.hpp"
#include "wakesteer_msgs/inflow_truth_t.hpp"
#include "wakesteer_msgs/sim_control_t.hpp"
#include "wakesteer_msgs/sim_state_t.hpp"
#include "wakesteer_msgs/yaw_command_t.hpp"
#include "wakesteer/farm_spec.hpp"
#include "wakesteer/signed_lcm.hpp"

// --layout's limit is the messages' array size.
static_assert(wakesteer::cli::kMaxTurbines == wakesteer_msgs::farm_measurements_t::MAX_TURBINES, "--layout limit");

namespace sim {

std::string scenario_spec_for_id(int scenario_id, double wd_deg) {
  std::ostringstream s;
  switch (scenario_id) {
    case 0: return "constant";
    case 1: s << "wd-wander:" << wd_deg - 10.0 << ":" << wd_deg + 10.0; return s.str();
    case 2: s << "wd-step:" << wd_deg << ":" << wd_deg + 10.0 << ":300"; return s.str();
    case 3: s << "wd-ramp:" << wd_deg - 10.0 << ":" << wd_deg + 10.0 << ":0:600"; return s.str();
    default: return "";
  }
}

namespace {

using Clock = std::chrono::steady_clock;
namespace msg = wakesteer_msgs;
// LCM queues at most this many undelivered messages a subscription (its default is 30, fewer than
// one burst of 30+ envs' measurements: the rest would be dropped while the process is busy).
constexpr int kLcmQueueCapacity = 4096;

struct Env {
  std::unique_ptr<Farm> farm;
  bool ready = false;          // reset done
  int64_t episode = -1;
  int64_t step = 0;
  double duration_s = 0.0;
  int steps_remaining = 0;     // of the STEP being served
  int64_t ctrl_seq = -1;       // seq of that STEP
  Clock::time_point wait_since, next_deadline;
  // The newest accepted yaw command.
  int64_t cmd_meas_seq = -1;
  int64_t cmd_seq = -1;        // its header.seq (the controller's seq counts per run, never restarts)
  std::vector<double> cmd_yaw;
  std::vector<int8_t> cmd_valid;
  // Counters (per episode) and message sequence numbers (per run).
  int64_t n_late = 0, n_rejected = 0;
  int64_t late_run = 0;        // consecutive steps without a fresh command (a dead controller): logged once
  // The newest truth and measurement published: sent again when a lockstep wait times out, so that
  // a restarted controller (which never saw them) can answer.
  msg::inflow_truth_t last_truth{};
  bool last_truth_sent = true;  // last_truth went out with last_meas (--truth replies leaves some out)
  msg::farm_measurements_t last_meas{};
  int64_t meas_seq = -1, truth_seq = -1, state_seq = -1, flow_seq = -1;
  // The newest command taken (header.seq) and the reply sent to it: a client that lost the reply
  // sends the command again, and gets the reply again instead of a second execution.
  int64_t last_cmd_seq = -1;
  bool have_last_reply = false;
  msg::sim_state_t last_reply{};
};

class Server {
 public:
  Server(const SimOptions &o, lcm::LCM &lcm) : o_(o), lcm_(lcm), bus_(lcm, "wakesteer-sim"), envs_(o.n_envs) {
    std::string why;
    if (!bus_.use_key(o.key_path, &why)) key_error_ = "--key: " + why;
    for (Env &e : envs_) {
      e.farm = std::make_unique<Farm>(o.farm);
      for (const Failure &f : o.failures) e.farm->add_failure(f, nullptr);  // validated with the options
      e.cmd_yaw.assign(e.farm->n_turbines(), 0.0);
      e.cmd_valid.assign(e.farm->n_turbines(), 0);
    }
    for (const Failure &f : o.failures) std::fprintf(stderr, "wakesteer-sim: every env: failure %s\n", describe_failure(f).c_str());
    bus_.subscribe(WAKESTEER_CHANNEL_SIM_CTRL, &Server::on_control, this, kLcmQueueCapacity);
    bus_.subscribe(WAKESTEER_CHANNEL_YAW_CMD, &Server::on_yaw, this, kLcmQueueCapacity);
  }

  void announce() {
    for (int e = 0; e < static_cast<int>(envs_.size()); ++e)
      reply(o_.env_offset + e, -1, 0, msg::sim_state_t::STATE_IDLE, 0);
  }

  int run() {
    if (!key_error_.empty()) {
      std::fprintf(stderr, "wakesteer-sim: %s\n", key_error_.c_str());
      return 2;
    }
    announce();
    while (!closing_) {
      const int wait_ms = next_wait_ms();
      const int rc = lcm_.handleTimeout(wait_ms);
      if (rc < 0) {
        std::fprintf(stderr, "wakesteer-sim: LCM error, exiting\n");
        return 1;
      }
      service_clock();
    }
    if (o_.worker)
      std::fprintf(stderr, "wakesteer-sim: envs %d-%d: ignored %ld messages for other workers' envs\n", o_.env_offset,
                   o_.env_offset + static_cast<int>(envs_.size()) - 1, n_others_);
    bus_.report();
    return 0;
  }

  bool closing() const { return closing_; }
  long n_rejected() const { return n_logged_; }
  void set_applied_observer(LcmServer::AppliedFn fn, void *user) {
    applied_fn_ = fn;
    applied_user_ = user;
  }

 private:
  const SimOptions &o_;
  lcm::LCM &lcm_;
  wakesteer::SignedLcm bus_;  // every message in and out: signed and verified when there is a key
  std::string key_error_;     // a refused --key: run() says it and exits 2
  std::vector<Env> envs_;
  bool closing_ = false;
  long n_logged_ = 0;
  long n_others_ = 0;  // messages for env ids another worker serves (--env-ids): not rejections
  LcmServer::AppliedFn applied_fn_ = nullptr;
  void *applied_user_ = nullptr;

  // Messages name global env ids; this process holds ids env_offset .. env_offset + n_envs - 1.
  bool owns(int env_id) const {
    return env_id >= o_.env_offset && env_id < o_.env_offset + static_cast<int>(envs_.size());
  }
  Env &env(int env_id) { return envs_[static_cast<size_t>(env_id - o_.env_offset)]; }

  void log_reject(const std::string &what) {
    ++n_logged_;
    // Rate-limited: the first 50, then every 1000th.
    if (n_logged_ <= 50 || n_logged_ % 1000 == 0)
      std::fprintf(stderr, "wakesteer-sim: rejected %s (%ld rejections so far)\n", what.c_str(), n_logged_);
  }

  // A message of another run names an env of its own experiment; counting it on ours shows in
  // sim_state_t that foreign traffic arrived and was ignored.
  void count_foreign(int env_id) {
    if (owns(env_id)) ++env(env_id).n_rejected;
  }

  bool paced() const { return o_.mode == "paced"; }

  int next_wait_ms() const {
    if (!paced()) return 50;
    auto now = Clock::now();
    long best = 50;
    for (const Env &e : envs_) {
      if (e.steps_remaining <= 0) continue;
      const long ms = std::chrono::duration_cast<std::chrono::milliseconds>(e.next_deadline - now).count();
      best = std::max(0L, std::min(best, ms));
    }
    return static_cast<int>(best);
  }

  void reply(int env_id, int64_t ack_seq, int8_t ack_cmd, int8_t state, int32_t error) {
    msg::sim_state_t s{};
    Env *e = owns(env_id) ? &env(env_id) : nullptr;
    s.header.run_id = o_.run_id;
    s.header.env_id = env_id;
    s.header.episode = e ? std::max<int64_t>(0, e->episode) : 0;
    s.header.seq = e ? ++e->state_seq : 0;
    s.header.t_s = e && e->ready ? e->farm->t_s() : 0.0;
    // A refused command may carry a negative seq or an unknown cmd: the reply must still pass its
    // own check (sim_state_t: ack_seq >= -1, ack_cmd a CMD_* or 0), so those are not echoed.
    s.ack_seq = std::max<int64_t>(-1, ack_seq);
    s.ack_cmd = ack_cmd >= msg::sim_control_t::CMD_RESET && ack_cmd <= msg::sim_control_t::CMD_FAILURE ? ack_cmd : 0;
    s.state = state;
    s.error = error;
    s.step = e ? e->step : 0;
    s.meas_seq = e ? e->meas_seq : -1;
    s.dt_s = o_.farm.dt_s;
    s.n_turbines = e ? e->farm->n_turbines() : static_cast<int32_t>(o_.farm.x_m.size());
    s.n_late_cmds = e ? e->n_late : 0;
    s.n_rejected_cmds = e ? e->n_rejected : 0;
    bus_.publish(WAKESTEER_CHANNEL_SIM_STATE, &s);
    if (e) {
      e->last_reply = s;
      e->have_last_reply = true;
    }
  }

  // The step's measurement, preceded by its truth unless --truth replies leaves it out (with_truth).
  void publish_state_of(int env_id, bool with_truth = true) {
    Env &e = env(env_id);
    const InflowState in = e.farm->truth();
    msg::inflow_truth_t truth{};
    truth.header = {o_.run_id, env_id, e.episode, ++e.truth_seq, e.farm->t_s()};
    truth.ws_mps = in.ws_mps;
    truth.wd_deg = in.wd_deg;
    truth.ti = in.ti;
    with_truth = with_truth || o_.truth_every_step || paced();
    if (with_truth) bus_.publish(WAKESTEER_CHANNEL_TRUTH, &truth);
    e.last_truth_sent = with_truth;
    const int n = e.farm->n_turbines();
    std::vector<TurbineMeasurement> m(n);
    e.farm->measurements(m.data());
    msg::farm_measurements_t meas{};
    meas.header = {o_.run_id, env_id, e.episode, ++e.meas_seq, e.farm->t_s()};
    meas.n_turbines = n;
    for (int i = 0; i < n; ++i) {
      meas.ws_mps[i] = m[i].ws_mps;
      meas.wd_deg[i] = m[i].wd_deg;
      meas.yaw_offset_deg[i] = m[i].yaw_offset_deg;
      meas.nacelle_heading_deg[i] = m[i].nacelle_heading_deg;
      meas.power_w[i] = m[i].power_w;
      // A reading outside the message's range (a 100 m/s inflow reads 100 + 1 ulp; the fuzz found
      // it) is flagged as that sensor's fault: the message stays valid and says which value is not.
      using M = msg::farm_measurements_t;
      int32_t status = M::STATUS_OK;
      if (msg::check::speed(m[i].ws_mps)) status |= M::STATUS_WS_FAULT;
      if (msg::check::direction(m[i].wd_deg)) status |= M::STATUS_WD_FAULT;
      if (msg::check::offset(m[i].yaw_offset_deg) || msg::check::direction(m[i].nacelle_heading_deg))
        status |= M::STATUS_YAW_FAULT;
      if (!std::isfinite(m[i].power_w)) status |= M::STATUS_POWER_FAULT;
      meas.status[i] = status;
    }
    bus_.publish(WAKESTEER_CHANNEL_MEAS, &meas);
    e.last_truth = truth;
    e.last_meas = meas;
  }

  // Hub-height flow on a 64 x 32 grid over the farm: 2 D upstream, 8 D downstream, 2.5 D aside.
  void publish_snapshot(int env_id, int64_t ack_seq) {
    Env &e = env(env_id);
    const FarmConfig &cfg = e.farm->config();
    const double d = cfg.turbine.diameter_m;
    double x_lo = 1e300, x_hi = -1e300, y_lo = 1e300, y_hi = -1e300;
    for (size_t i = 0; i < cfg.x_m.size(); ++i) {
      x_lo = std::min(x_lo, cfg.x_m[i]);
      x_hi = std::max(x_hi, cfg.x_m[i]);
      y_lo = std::min(y_lo, cfg.y_m[i]);
      y_hi = std::max(y_hi, cfg.y_m[i]);
    }
    msg::flow_snapshot_t f{};
    f.header = {o_.run_id, env_id, e.episode, ++e.flow_seq, e.farm->t_s()};
    f.ack_seq = ack_seq;
    f.nx = 64;
    f.ny = 32;
    f.x0_m = x_lo - 2.0 * d;
    f.dx_m = (x_hi - x_lo + 10.0 * d) / (f.nx - 1);
    f.y0_m = y_lo - 2.5 * d;
    f.dy_m = (y_hi - y_lo + 5.0 * d) / (f.ny - 1);
    f.z_m = cfg.turbine.hub_height_m;
    std::vector<double> px(static_cast<size_t>(f.nx * f.ny)), py(px.size());
    for (int j = 0; j < f.ny; ++j)
      for (int i = 0; i < f.nx; ++i) {
        px[static_cast<size_t>(j * f.nx + i)] = f.x0_m + i * f.dx_m;
        py[static_cast<size_t>(j * f.nx + i)] = f.y0_m + j * f.dy_m;
      }
    e.farm->flow_field(f.nx * f.ny, px.data(), py.data(), f.ws_mps);
    for (int k = 0; k < f.nx * f.ny; ++k) f.ws_mps[k] = std::clamp(f.ws_mps[k], -20.0, 100.0);
    bus_.publish(WAKESTEER_CHANNEL_FLOW, &f);
  }

  bool episode_over(const Env &e) const { return e.duration_s > 0.0 && e.farm->t_s() >= e.duration_s - 1e-9; }

  // Apply the pending command if it answers the latest measurement, advance one step, publish.
  void advance(int env_id, bool command_fresh) {
    Env &e = env(env_id);
    std::string error;
    if (command_fresh) {
      if (!e.farm->set_yaw_command(e.cmd_yaw.data(), e.cmd_valid.data(), &error)) {
        ++e.n_rejected;
        log_reject("yaw command for env " + std::to_string(env_id) + ": " + error);
      } else if (applied_fn_) {
        applied_fn_(applied_user_, env_id, e.farm->n_turbines(), e.cmd_yaw.data(), e.cmd_valid.data());
      }
    }
    if (!e.farm->step(&error)) {
      std::fprintf(stderr, "wakesteer-sim: env %d: %s\n", env_id, error.c_str());
      e.steps_remaining = 0;
      e.ready = false;
      reply(env_id, e.ctrl_seq, msg::sim_control_t::CMD_STEP, msg::sim_state_t::STATE_ERROR,
            msg::sim_state_t::ERR_SOLVER);
      return;
    }
    ++e.step;
    const bool over = episode_over(e);
    publish_state_of(env_id, e.steps_remaining <= 1 || over);  // the truth of the measurement a reply names
    --e.steps_remaining;
    if (e.steps_remaining <= 0 || over) {
      e.steps_remaining = 0;
      reply(env_id, e.ctrl_seq, msg::sim_control_t::CMD_STEP,
            over ? msg::sim_state_t::STATE_DONE : msg::sim_state_t::STATE_READY, 0);
    } else {
      e.wait_since = Clock::now();
    }
  }

  // Paced: a run of steps without a fresh command (a dead or late controller) is logged when it
  // starts and when commands resume; the farm holds the last valid command meanwhile.
  void note_late_run(int env_id, bool fresh) {
    Env &e = envs_[env_id];
    if (!fresh && e.late_run++ == 0)
      std::fprintf(stderr, "wakesteer-sim: env %d: no yaw command for step %lld: holding the last valid one\n", env_id,
                   static_cast<long long>(e.step));
    if (fresh && e.late_run > 0) {
      std::fprintf(stderr, "wakesteer-sim: env %d: yaw commands resume after %lld late steps\n", env_id,
                   static_cast<long long>(e.late_run));
      e.late_run = 0;
    }
  }

  void try_advance_lockstep(int env_id) {
    Env &e = env(env_id);
    while (!paced() && e.steps_remaining > 0 && e.cmd_meas_seq == e.meas_seq) advance(env_id, true);
  }

 public:
  void service_clock() {
    const auto now = Clock::now();
    for (int id = o_.env_offset; id < o_.env_offset + static_cast<int>(envs_.size()); ++id) {
      Env &e = env(id);
      if (e.steps_remaining <= 0) continue;
      if (paced()) {
        while (e.steps_remaining > 0 && now >= e.next_deadline) {
          const bool fresh = e.cmd_meas_seq == e.meas_seq;
          if (!fresh) ++e.n_late;  // a deadline miss: the previous target stays
          note_late_run(id, fresh);
          e.next_deadline += std::chrono::duration_cast<Clock::duration>(
              std::chrono::duration<double>(o_.farm.dt_s / o_.pace));
          advance(id, fresh);
        }
      } else if (std::chrono::duration<double>(now - e.wait_since).count() > o_.lockstep_timeout_s) {
        std::fprintf(stderr, "wakesteer-sim: env %d: no yaw command for measurement %lld within %.1f s\n", id,
                     static_cast<long long>(e.meas_seq), o_.lockstep_timeout_s);
        // Lockstep never advances without the answer (a run must not depend on wall time): the farm
        // holds its last valid command, the STEP is refused with ERR_TIMEOUT and the step counted
        // late; the latest measurement goes out again for a restarted controller, so that a STEP
        // sent again goes on once it answers.
        ++e.n_late;
        e.steps_remaining = 0;
        reply(id, e.ctrl_seq, msg::sim_control_t::CMD_STEP, msg::sim_state_t::STATE_ERROR,
              msg::sim_state_t::ERR_TIMEOUT);
        if (e.last_truth_sent) bus_.publish(WAKESTEER_CHANNEL_TRUTH, &e.last_truth);
        bus_.publish(WAKESTEER_CHANNEL_MEAS, &e.last_meas);
      }
    }
  }

 private:
  void on_control(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    msg::sim_control_t c{};
    if (c.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
      log_reject("sim_control_t: undecodable bytes (" + std::to_string(rbuf->data_size) + " bytes)");
      return;
    }
    if (c.header.run_id != o_.run_id) {  // another experiment's: counted on the env it names
      count_foreign(c.header.env_id);
      log_reject("sim_control_t of run " + std::to_string(c.header.run_id));
      return;
    }
    const int env_id = c.header.env_id;
    const bool close_all = c.cmd == msg::sim_control_t::CMD_CLOSE && env_id == msg::header_t::ENV_ALL;
    if (!close_all && o_.worker && !owns(env_id) && env_id >= 0 && env_id < msg::header_t::MAX_ENVS) {
      ++n_others_;  // another worker's env on the shared bus: not answered, not an error
      return;
    }
    if (!close_all && !owns(env_id)) {
      log_reject("sim_control_t for unknown env " + std::to_string(env_id));
      if (env_id >= 0 && env_id < msg::header_t::MAX_ENVS)
        reply(env_id, c.header.seq, c.cmd, msg::sim_state_t::STATE_ERROR, msg::sim_state_t::ERR_BAD_COMMAND);
      return;
    }
    const int reply_env = close_all ? o_.env_offset : env_id;
    if (const int rc = msg::check::sim_control(c)) {
      log_reject(std::string("sim_control_t: ") + wakesteer_check_name(rc));
      reply(reply_env, c.header.seq, c.cmd, msg::sim_state_t::STATE_ERROR, msg::sim_state_t::ERR_BAD_COMMAND);
      return;
    }
    if (c.cmd == msg::sim_control_t::CMD_CLOSE) {
      reply(reply_env, c.header.seq, c.cmd, msg::sim_state_t::STATE_CLOSED, 0);
      closing_ = true;
      return;
    }
    Env &e = env(env_id);
    if (c.header.seq <= e.last_cmd_seq && c.header.episode == e.episode) {
      // Seen before (a retransmission): the reply again if it was the newest command and is
      // answered; never a second execution.
      if (c.header.seq == e.last_cmd_seq && e.steps_remaining == 0 && e.have_last_reply &&
          e.last_reply.ack_seq == c.header.seq) {
        msg::sim_state_t again = e.last_reply;
        again.header.seq = ++e.state_seq;
        bus_.publish(WAKESTEER_CHANNEL_SIM_STATE, &again);
      } else {
        ++e.n_rejected;
        log_reject("sim_control_t " + std::to_string(c.header.seq) + " for env " + std::to_string(env_id) +
                   ": already taken (newest " + std::to_string(e.last_cmd_seq) + ")");
      }
      return;
    }
    e.last_cmd_seq = c.header.seq;
    if (c.cmd == msg::sim_control_t::CMD_RESET) {
      reset(env_id, c);
      return;
    }
    if (c.cmd == msg::sim_control_t::CMD_FAILURE) return inject_failure(env_id, c);
    if (c.cmd == msg::sim_control_t::CMD_SNAPSHOT) {
      if (!e.ready || c.header.episode != e.episode) {
        log_reject("snapshot of env " + std::to_string(env_id) + (e.ready ? " of another episode" : " before reset"));
        reply(env_id, c.header.seq, c.cmd, msg::sim_state_t::STATE_ERROR, msg::sim_state_t::ERR_BAD_COMMAND);
        return;
      }
      publish_snapshot(env_id, c.header.seq);
      reply(env_id, c.header.seq, c.cmd, episode_over(e) ? msg::sim_state_t::STATE_DONE : msg::sim_state_t::STATE_READY, 0);
      return;
    }
    // CMD_STEP
    if (!e.ready || c.header.episode != e.episode) {
      log_reject("step for env " + std::to_string(env_id) + (e.ready ? " of another episode" : " before reset"));
      reply(env_id, c.header.seq, c.cmd, msg::sim_state_t::STATE_ERROR, msg::sim_state_t::ERR_BAD_COMMAND);
      return;
    }
    if (episode_over(e)) {
      reply(env_id, c.header.seq, c.cmd, msg::sim_state_t::STATE_DONE, 0);
      return;
    }
    e.ctrl_seq = c.header.seq;
    e.steps_remaining = c.n_steps;
    e.wait_since = Clock::now();
    e.next_deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                         std::chrono::duration<double>(o_.farm.dt_s / o_.pace));
    try_advance_lockstep(env_id);
  }

  // CMD_FAILURE: add one to the env's farm (or clear them all); it acts from its start time of
  // every episode on. Any time, also between steps or before the first reset.
  void inject_failure(int env_id, const msg::sim_control_t &c) {
    Env &e = envs_[env_id];
    const int8_t ok_state = e.ready ? (episode_over(e) ? msg::sim_state_t::STATE_DONE : msg::sim_state_t::STATE_READY)
                                    : msg::sim_state_t::STATE_IDLE;
    if (c.failure_kind == msg::sim_control_t::FAILURE_CLEAR) {
      e.farm->clear_failures();
      std::fprintf(stderr, "wakesteer-sim: env %d: failures cleared\n", env_id);
      return reply(env_id, c.header.seq, c.cmd, ok_state, 0);
    }
    Failure f;
    f.kind = static_cast<FailureKind>(c.failure_kind);  // 1 .. 8 by its check: the same values
    f.turbine = c.failure_turbine;
    f.t_start_s = c.failure_t_start_s;
    f.duration_s = c.failure_duration_s;
    f.magnitude = c.failure_magnitude;
    std::string why;
    if (!e.farm->add_failure(f, &why)) {
      log_reject("failure for env " + std::to_string(env_id) + ": " + why);
      return reply(env_id, c.header.seq, c.cmd, msg::sim_state_t::STATE_ERROR, msg::sim_state_t::ERR_BAD_COMMAND);
    }
    std::fprintf(stderr, "wakesteer-sim: env %d: failure %s\n", env_id, describe_failure(f).c_str());
    reply(env_id, c.header.seq, c.cmd, ok_state, 0);
  }

  void reset(int env_id, const msg::sim_control_t &c) {
    Env &e = env(env_id);
    const int n = e.farm->n_turbines();
    auto refuse = [&](const std::string &why, int32_t code) {
      log_reject("reset of env " + std::to_string(env_id) + ": " + why);
      reply(env_id, c.header.seq, c.cmd, msg::sim_state_t::STATE_ERROR, code);
    };
    if (c.header.episode <= e.episode) return refuse("episode does not increase", msg::sim_state_t::ERR_BAD_COMMAND);
    if (c.n_turbines != 0 && c.n_turbines != n)
      return refuse("n_turbines " + std::to_string(c.n_turbines) + " for a farm of " + std::to_string(n),
                    msg::sim_state_t::ERR_BAD_SCENARIO);
    const bool by_spec = c.scenario_spec_len > 0;  // the message check bounded it
    const std::string spec =
        by_spec ? std::string(reinterpret_cast<const char *>(c.scenario_spec), static_cast<size_t>(c.scenario_spec_len))
                : scenario_spec_for_id(c.scenario_id, c.wd_deg);
    Scenario scenario;
    std::string error;
    if (spec.empty() || !parse_scenario(spec, InflowState{c.ws_mps, c.wd_deg, c.ti}, &scenario, &error))
      return refuse(spec.empty()  ? "unknown scenario " + std::to_string(c.scenario_id)
                    : by_spec     ? "scenario_spec '" + spec + "': " + error
                                  : error,
                    msg::sim_state_t::ERR_BAD_SCENARIO);
    std::vector<double> yaw0(n, 0.0);
    for (int i = 0; i < c.n_turbines; ++i) yaw0[i] = c.yaw_offset_init_deg[i];
    const int64_t field = c.field == msg::sim_control_t::FIELD_OF_SEED ? c.seed : c.field;
    if (!e.farm->reset(static_cast<uint64_t>(c.seed), static_cast<uint64_t>(field), scenario, yaw0.data(), &error))
      return refuse(error, msg::sim_state_t::ERR_BAD_SCENARIO);
    e.ready = true;
    e.episode = c.header.episode;
    e.step = 0;
    e.duration_s = c.duration_s;
    e.steps_remaining = 0;
    e.n_late = e.n_rejected = e.late_run = 0;
    e.cmd_meas_seq = -1;
    publish_state_of(env_id);
    reply(env_id, c.header.seq, c.cmd, msg::sim_state_t::STATE_READY, 0);
  }

  void on_yaw(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    msg::yaw_command_t y{};
    if (y.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
      log_reject("yaw_command_t: undecodable bytes (" + std::to_string(rbuf->data_size) + " bytes)");
      return;
    }
    if (y.header.run_id != o_.run_id) {
      count_foreign(y.header.env_id);
      log_reject("yaw_command_t of run " + std::to_string(y.header.run_id));
      return;
    }
    const int env_id = y.header.env_id;
    if (o_.worker && !owns(env_id) && env_id >= 0 && env_id < msg::header_t::MAX_ENVS) {
      ++n_others_;
      return;
    }
    if (!owns(env_id)) {
      log_reject("yaw_command_t for unknown env " + std::to_string(env_id));
      return;
    }
    Env &e = env(env_id);
    auto reject = [&](const std::string &why) {
      ++e.n_rejected;
      log_reject("yaw_command_t for env " + std::to_string(env_id) + ": " + why);
    };
    if (const int rc = msg::check::yaw_command(y)) return reject(wakesteer_check_name(rc));
    if (!e.ready || y.header.episode != e.episode) return reject("not of the current episode");
    if (y.n_turbines != e.farm->n_turbines()) return reject("wrong turbine count");
    if (y.meas_seq != e.meas_seq) return reject("stale: answers measurement " + std::to_string(y.meas_seq));
    if (y.meas_seq == e.cmd_meas_seq) return reject("measurement " + std::to_string(y.meas_seq) + " answered already");
    // A seq going back that answers the newest, unanswered measurement is a restarted controller
    // numbering from 0 again: taken (the meas_seq rules above keep one answer a measurement).
    if (y.header.seq <= e.cmd_seq)
      std::fprintf(stderr, "wakesteer-sim: env %d: yaw_command_t seq back from %lld to %lld: a restarted controller\n",
                   env_id, static_cast<long long>(e.cmd_seq), static_cast<long long>(y.header.seq));
    for (int i = 0; i < y.n_turbines; ++i)
      if (y.valid[i] && std::fabs(y.yaw_offset_deg[i]) > 90.0) return reject("offset beyond +/-90 deg");
    e.cmd_meas_seq = y.meas_seq;
    e.cmd_seq = y.header.seq;
    for (int i = 0; i < y.n_turbines; ++i) {
      e.cmd_yaw[i] = y.yaw_offset_deg[i];
      e.cmd_valid[i] = y.valid[i] ? 1 : 0;
    }
    try_advance_lockstep(env_id);
  }
};

}  // namespace

struct LcmServer::Impl {
  Impl(const SimOptions &options, lcm::LCM &lcm) : server(options, lcm) {}
  Server server;  // subscribed with its own address: built in place, never moved
};

LcmServer::LcmServer(const SimOptions &options, lcm::LCM &lcm) : impl_(std::make_unique<Impl>(options, lcm)) {}
LcmServer::~LcmServer() = default;
int LcmServer::run() { return impl_->server.run(); }
void LcmServer::announce() { impl_->server.announce(); }
void LcmServer::service_clock() { impl_->server.service_clock(); }
bool LcmServer::closing() const { return impl_->server.closing(); }
long LcmServer::n_rejected() const { return impl_->server.n_rejected(); }
void LcmServer::set_applied_observer(AppliedFn fn, void *user) { impl_->server.set_applied_observer(fn, user); }

int run_lcm_server(const SimOptions &options) {
  lcm::LCM lcm;  // LCM_DEFAULT_URL (the launcher sets a ttl=0 URL in a private namespace)
  if (!lcm.good()) {
    std::fprintf(stderr, "wakesteer-sim: LCM init failed (is multicast routed? see docs/lcm.md)\n");
    return 1;
  }
  LcmServer server(options, lcm);
  return server.run();
}

}  // namespace sim
