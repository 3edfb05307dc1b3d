#include "fuzz_sim.hpp"

#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "fuzz_gen.hpp"
#include "fuzz_sim_msgs.hpp"
#include "lcm_server.hpp"
#include "wakesteer/angles.h"
#include "wakesteer_msgs/channels.h"
#include "wakesteer_msgs/check.hpp"
#include "wakesteer_msgs/farm_measurements_t.hpp"
#include "wakesteer_msgs/flow_snapshot_t.hpp"
#include "wakesteer_msgs/inflow_truth_t.hpp"
#include "wakesteer_msgs/sim_control_t.hpp"
#include "wakesteer_msgs/sim_state_t.hpp"
#include "wakesteer_msgs/yaw_command_t.hpp"

namespace fuzz {
namespace {

namespace msg = wakesteer_msgs;
constexpr int64_t kRunId = 4242;
constexpr int kEnvs = 2;
constexpr int kTurbines = 3;
constexpr double kDtS = 5.0;
constexpr double kActuatorLimitDeg = 90.0;  // Farm::set_yaw_command refuses more
constexpr double kYawRateDegS = 0.5;        // FarmConfig::yaw_rate_max_deg_s
constexpr long kSessionInputs = 20000;      // a fresh simulator now and then: no state piles up
constexpr int kMaxStepsPerEpisode = 40;     // then the driver resets (bounded particles and time)
constexpr int kAnswersPerInput = 4;         // driver yaw commands per input (bounds the steps)
constexpr int64_t kEpisodeCeiling = std::numeric_limits<int64_t>::max() / 2;

struct EnvView {  // an env as the rig sees it from the simulator's messages
  int64_t episode = 0;  // of the newest accepted reset
  bool ready = false;   // reset and not over
  bool stepping = false;
  int stalled_inputs = 0;  // inputs while stepping without a new measurement
  int64_t meas_seq = -1, answered_seq = -1;
  double t_s = 0.0;
  int steps = 0;  // since the reset
  bool have_heading = false;
  int64_t heading_episode = -1, heading_seq = -1;
  double heading_deg[kTurbines] = {};
  int heading_repeats[kTurbines] = {};  // steps since the heading last changed
};

template <class M>
bool decode(const lcm::ReceiveBuffer *rbuf, M *m) {
  return m->decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) >= 0;
}

class SimRig {
 public:
  SimRig(bool control_handler, uint64_t seed, Report *report)
      : control_handler_(control_handler), rng_(seed), r_(*report) {
    options_.n_envs = kEnvs;
    options_.run_id = kRunId;
    options_.farm.dt_s = kDtS;
    options_.farm.ambient_turbulence = false;
    options_.farm.added_turbulence = false;
    r_.yaw_limit_deg = kActuatorLimitDeg;
  }
  ~SimRig() { end_session(); }

  void run(long inputs) {
    for (long k = 0; k < inputs; ++k) {
      if (k % kSessionInputs == 0 || episodes_ > kEpisodeCeiling) new_session();
      ++r_.inputs;
      if (control_handler_) {
        fuzz_control();
        for (int a = 0; a < kAnswersPerInput; ++a) answer_measurements();
      } else {
        keep_busy();
        fuzz_yaw();
      }
      server_->service_clock();
      watch_stalls();
      if (server_->closing()) new_session();  // the process would exit here
    }
  }

 private:
  bool control_handler_;
  Rng rng_;
  Report &r_;
  sim::SimOptions options_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<sim::LcmServer> server_;
  EnvView env_[kEnvs];
  bool maybe_silent_[kEnvs][kTurbines] = {};  // a silent failure was sent for it (see fuzz_control)
  int64_t seq_ = 0;       // of everything the rig sends
  int64_t episodes_ = 0;  // the highest episode asked for or seen
  Damage damage_;

  void end_session() {
    if (!server_) return;
    r_.rejected += server_->n_rejected();
    server_.reset();  // before its LCM
    lcm_.reset();
  }

  void new_session() {
    end_session();
    ++r_.sessions;
    for (EnvView &e : env_) e = EnvView{};
    episodes_ = 0;
    lcm_ = std::make_unique<lcm::LCM>("memq://");
    if (!lcm_->good()) {
      r_.violation("memq:// LCM failed");
      return;
    }
    lcm_->subscribe(WAKESTEER_CHANNEL_SIM_STATE, &SimRig::on_state, this)->setQueueCapacity(4096);
    lcm_->subscribe(WAKESTEER_CHANNEL_MEAS, &SimRig::on_meas, this)->setQueueCapacity(4096);
    lcm_->subscribe(WAKESTEER_CHANNEL_TRUTH, &SimRig::on_truth, this)->setQueueCapacity(4096);
    lcm_->subscribe(WAKESTEER_CHANNEL_FLOW, &SimRig::on_flow, this)->setQueueCapacity(4096);
    server_ = std::make_unique<sim::LcmServer>(options_, *lcm_);
    server_->set_applied_observer(&SimRig::on_applied, this);
    server_->announce();
    drain(*lcm_, &r_);
  }

  void publish(const char *channel, const std::vector<uint8_t> &bytes) {
    lcm_->publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
    drain(*lcm_, &r_);
  }

  // ------------------------------------------------------------------ valid messages (driver)
  msg::sim_control_t control(int env, int8_t cmd) {
    msg::sim_control_t c{};
    c.header = {kRunId, env, env_[env].episode, ++seq_, env_[env].t_s};
    c.cmd = cmd;
    c.n_steps = 1;
    return c;
  }

  msg::sim_control_t reset_message(int env) {
    msg::sim_control_t c = control(env, msg::sim_control_t::CMD_RESET);
    c.header.episode = episodes_ < kEpisodeCeiling ? ++episodes_ : episodes_;
    c.header.t_s = 0.0;
    c.seed = static_cast<int64_t>(rng_.next() >> 1);
    c.scenario_id = static_cast<int32_t>(rng_.below(4));
    c.ws_mps = rng_.uniform(4.0, 16.0);
    c.wd_deg = rng_.uniform(0.0, 360.0);
    c.ti = rng_.uniform(0.05, 0.09);  // few Ainslie tables to build (each costs ~0.1 s)
    c.duration_s = rng_.chance(0.3) ? 0.0 : kDtS * static_cast<double>(rng_.between(2, kMaxStepsPerEpisode));
    c.n_turbines = rng_.chance(0.5) ? 0 : kTurbines;
    for (int i = 0; i < kTurbines; ++i) c.yaw_offset_init_deg[i] = rng_.uniform(-30.0, 30.0);
    return c;
  }

  msg::sim_control_t step_message(int env) {
    msg::sim_control_t c = control(env, msg::sim_control_t::CMD_STEP);
    c.n_steps = static_cast<int32_t>(rng_.between(1, 6));
    return c;
  }

  msg::yaw_command_t yaw_message(int env, double max_abs_deg) {
    const EnvView &e = env_[env];
    msg::yaw_command_t y{};
    y.header = {kRunId, env, e.episode, ++seq_, e.t_s};
    y.meas_seq = std::max<int64_t>(0, e.meas_seq);
    y.mode = static_cast<int8_t>(rng_.between(0, 4));
    y.n_turbines = kTurbines;
    for (int i = 0; i < kTurbines; ++i) {
      y.yaw_offset_deg[i] = rng_.chance(0.1) ? (rng_.chance(0.5) ? max_abs_deg : -max_abs_deg)
                                             : rng_.uniform(-max_abs_deg, max_abs_deg);
      y.valid[i] = rng_.chance(0.85) ? 1 : 0;
    }
    for (int i = kTurbines; i < 128; ++i) {  // beyond n_turbines: garbage that must not be read
      y.yaw_offset_deg[i] = nasty_double(rng_, -180.0, 180.0);
      y.valid[i] = static_cast<int8_t>(rng_.next());
    }
    return y;
  }

  void send(const msg::sim_control_t &c) {
    if (c.cmd == msg::sim_control_t::CMD_STEP) env_[c.header.env_id].stepping = true;
    publish(WAKESTEER_CHANNEL_SIM_CTRL, encode(c));
  }

  // Yaw-command run: every env reset and stepping, so that the fuzzed commands meet a waiting farm.
  void keep_busy() {
    for (int id = 0; id < kEnvs; ++id) {
      EnvView &e = env_[id];
      if (!e.ready || e.steps >= kMaxStepsPerEpisode || e.stalled_inputs > 50) {
        send(reset_message(id));
      } else if (!e.stepping) {
        send(step_message(id));
      }
    }
  }

  // Sim-control run: the driver answers each new measurement of a stepping env.
  void answer_measurements() {
    for (int id = 0; id < kEnvs; ++id) {
      EnvView &e = env_[id];
      if (!e.stepping || e.meas_seq <= e.answered_seq) continue;
      e.answered_seq = e.meas_seq;
      publish(WAKESTEER_CHANNEL_YAW_CMD, encode(yaw_message(id, 30.0)));
    }
  }

  // A STEP that never runs (a duplicate seq, an old episode) leaves the driver waiting: reset.
  void watch_stalls() {
    for (EnvView &e : env_) {
      if (!e.stepping) continue;
      if (++e.stalled_inputs > (control_handler_ ? 3 : 60)) {
        e.stepping = false;
        e.ready = false;
      }
    }
  }

  // ------------------------------------------------------------------ fuzz inputs
  void fuzz_control() {
    const int id = static_cast<int>(rng_.below(kEnvs));
    EnvView &e = env_[id];
    msg::sim_control_t c;
    const double u = rng_.unit();
    if (!e.ready || u < 0.25) {
      c = reset_message(id);
    } else if (u < 0.85) {
      c = step_message(id);
    } else if (u < 0.88) {
      c = control(id, msg::sim_control_t::CMD_SNAPSHOT);
    } else if (u < 0.885) {
      c = control(id, msg::sim_control_t::CMD_CLOSE);
      if (rng_.chance(0.5)) c.header.env_id = msg::header_t::ENV_ALL;
    } else if (u < 0.91) {  // failure injection: every kind, any turbine, times and magnitudes at their edges
      c = control(id, msg::sim_control_t::CMD_FAILURE);
      c.failure_kind = static_cast<int8_t>(rng_.between(-1, 9));
      c.failure_turbine = static_cast<int32_t>(rng_.between(-1, kTurbines));
      c.failure_t_start_s = rng_.chance(0.5) ? e.t_s + 5.0 * static_cast<double>(rng_.below(20)) : nasty_double(rng_, 0.0, 1e4);
      c.failure_duration_s = rng_.chance(0.5) ? 0.0 : nasty_double(rng_, 0.0, 1e3);
      c.failure_magnitude = rng_.chance(0.5) ? 0.0 : nasty_double(rng_, 0.0, 50.0);
    } else {
      c = control(id, static_cast<int8_t>(rng_.between(-1, 6)));
    }
    const bool fields = rng_.chance(0.45);
    if (fields) mutate_control(rng_, &c, kEnvs, kTurbines);
    bool damaged = false;
    const std::vector<uint8_t> bytes = maybe_damaged(rng_, c, damage_, &damaged);
    if (fields || damaged) ++r_.mutated;
    if (!fields && !damaged && c.cmd == msg::sim_control_t::CMD_STEP) e.stepping = true;
    // A silent turbine repeats its last readings and, when the silence ends (or is cleared),
    // reports where its nacelle went meanwhile: that turbine's heading rule allows the steps it
    // was silent. Failures outlive resets: so does this mark.
    if (c.cmd == msg::sim_control_t::CMD_FAILURE && c.failure_kind == msg::sim_control_t::FAILURE_SILENT &&
        c.failure_turbine >= 0 && c.failure_turbine < kTurbines) {
      for (int env = 0; env < kEnvs; ++env)  // ENV_ALL: every env
        if (env == c.header.env_id || c.header.env_id == msg::header_t::ENV_ALL) maybe_silent_[env][c.failure_turbine] = true;
    }
    publish(WAKESTEER_CHANNEL_SIM_CTRL, bytes);
  }

  void fuzz_yaw() {
    const int id = static_cast<int>(rng_.below(kEnvs));
    msg::yaw_command_t y = yaw_message(id, kActuatorLimitDeg);
    const bool fields = rng_.chance(0.45);
    if (fields) mutate_yaw(rng_, &y, kEnvs, kTurbines);
    bool damaged = false;
    const std::vector<uint8_t> bytes = maybe_damaged(rng_, y, damage_, &damaged);
    if (fields || damaged) ++r_.mutated;
    publish(WAKESTEER_CHANNEL_YAW_CMD, bytes);
  }

  // ------------------------------------------------------------------ observers (the rules)
  void on_state(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    msg::sim_state_t s{};
    if (!decode(rbuf, &s)) return r_.violation("the simulator published an undecodable sim_state_t");
    if (const int rc = msg::check::sim_state(s))
      return r_.violation("sim_state_t fails its check: %s", wakesteer_check_name(rc));
    if (s.header.run_id != kRunId) r_.violation("sim_state_t of run %lld", static_cast<long long>(s.header.run_id));
    if (s.header.env_id < 0 || s.header.env_id >= kEnvs) return;  // the answer to an unknown env
    EnvView &e = env_[s.header.env_id];
    const bool ok = s.state == msg::sim_state_t::STATE_READY;
    if (s.ack_cmd == msg::sim_control_t::CMD_RESET && ok) {
      e = EnvView{};
      e.ready = true;
      e.episode = s.header.episode;
      e.meas_seq = s.meas_seq;
      e.t_s = s.header.t_s;
      episodes_ = std::max(episodes_, s.header.episode);
    } else if (s.ack_cmd == msg::sim_control_t::CMD_STEP) {
      e.stepping = false;
      e.stalled_inputs = 0;
      if (s.state == msg::sim_state_t::STATE_DONE || s.error == msg::sim_state_t::ERR_SOLVER) e.ready = false;
    } else if (s.ack_cmd == msg::sim_control_t::CMD_SNAPSHOT && s.state == msg::sim_state_t::STATE_DONE) {
      e.ready = false;
    }
  }

  void on_meas(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    msg::farm_measurements_t m{};
    if (!decode(rbuf, &m)) return r_.violation("the simulator published an undecodable farm_measurements_t");
    if (const int rc = msg::check::farm_measurements(m)) {
      for (int i = 0; i < std::clamp(m.n_turbines, 0, kTurbines); ++i)
        r_.violation("farm_measurements_t fails its check: %s (t_s %g, turbine %d: ws %.17g wd %.17g yaw %.17g "
                     "heading %.17g power %.17g)", wakesteer_check_name(rc), m.header.t_s, i, m.ws_mps[i], m.wd_deg[i],
                     m.yaw_offset_deg[i], m.nacelle_heading_deg[i], m.power_w[i]);
      return;
    }
    if (m.n_turbines != kTurbines || m.header.env_id >= kEnvs || m.header.run_id != kRunId)
      return r_.violation("farm_measurements_t of env %d, %d turbines", m.header.env_id, m.n_turbines);
    EnvView &e = env_[m.header.env_id];
    e.meas_seq = m.header.seq;
    e.t_s = m.header.t_s;
    e.stalled_inputs = 0;
    ++e.steps;
    // The actuator's rate limit, seen from outside: consecutive headings of an episode.
    const double max_move_deg = kYawRateDegS * kDtS * (1.0 + 1e-9) + 1e-9;
    const bool consecutive = e.have_heading && e.heading_episode == m.header.episode && e.heading_seq + 1 == m.header.seq;
    for (int i = 0; i < kTurbines; ++i) {
      const double moved = std::fabs(wakesteer::wrap180_deg(m.nacelle_heading_deg[i] - e.heading_deg[i]));
      const int silent_steps = maybe_silent_[m.header.env_id][i] ? e.heading_repeats[i] : 0;
      if (consecutive && !(moved <= max_move_deg * (1 + silent_steps)))
        r_.violation("env %d turbine %d: heading moved %.9g deg in one %.0f s step", m.header.env_id, i, moved, kDtS);
      // Steps since the heading last changed (measurements the rig did not see count too).
      const bool same_episode = e.have_heading && e.heading_episode == m.header.episode && m.header.seq > e.heading_seq;
      // A first heading of a maybe-silent turbine may itself be a repeat (the reset's answer can
      // come after the episode's first measurement and start this view afresh): one step more.
      if (!same_episode) e.heading_repeats[i] = maybe_silent_[m.header.env_id][i] ? 1 : 0;
      else e.heading_repeats[i] = moved == 0.0 ? e.heading_repeats[i] + static_cast<int>(std::min<int64_t>(m.header.seq - e.heading_seq, 1000)) : 0;
      e.heading_deg[i] = m.nacelle_heading_deg[i];
    }
    e.have_heading = true;
    e.heading_episode = m.header.episode;
    e.heading_seq = m.header.seq;
  }

  void on_truth(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    msg::inflow_truth_t t{};
    if (!decode(rbuf, &t)) return r_.violation("the simulator published an undecodable inflow_truth_t");
    if (const int rc = msg::check::inflow_truth(t)) r_.violation("inflow_truth_t fails its check: %s", wakesteer_check_name(rc));
  }

  void on_flow(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    msg::flow_snapshot_t f{};
    if (!decode(rbuf, &f)) return r_.violation("the simulator published an undecodable flow_snapshot_t");
    if (const int rc = msg::check::flow_snapshot(f)) r_.violation("flow_snapshot_t fails its check: %s", wakesteer_check_name(rc));
  }

  static void on_applied(void *user, int env_id, int n, const double *yaw_deg, const int8_t *valid) {
    SimRig &rig = *static_cast<SimRig *>(user);
    Report &r = rig.r_;
    ++r.commands_checked;
    if (env_id < 0 || env_id >= kEnvs || n != kTurbines) return r.violation("applied a command of env %d, %d turbines", env_id, n);
    for (int i = 0; i < n; ++i) {
      if (valid[i] != 0 && valid[i] != 1) r.violation("applied valid[%d] = %d", i, valid[i]);
      if (!valid[i]) continue;
      if (!(std::fabs(yaw_deg[i]) <= kActuatorLimitDeg)) r.violation("applied yaw %.17g deg to turbine %d", yaw_deg[i], i);
      else r.max_abs_yaw_deg = std::max(r.max_abs_yaw_deg, std::fabs(yaw_deg[i]));
      r.max_yaw_over_limit = std::max(r.max_yaw_over_limit, std::fabs(yaw_deg[i]) / kActuatorLimitDeg);
    }
  }
};

}  // namespace

bool is_sim_handler(const std::string &handler) { return handler == "sim_control" || handler == "yaw_command"; }

void fuzz_sim(const std::string &handler, long inputs, uint64_t seed, Report *report) {
  SimRig rig(handler == "sim_control", seed, report);
  rig.run(inputs);
}

}  // namespace fuzz
