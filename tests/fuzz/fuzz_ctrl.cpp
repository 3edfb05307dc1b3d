#include "fuzz_ctrl.hpp"

#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "fuzz_ctrl_msgs.hpp"
#include "fuzz_gen.hpp"
#include "policy.h"
#include "policy_random.h"
#include "server.hpp"
#include "wakesteer_msgs/channels.h"
#include "wakesteer_msgs/check.hpp"
#include "wakesteer_msgs/controller_status_t.hpp"
#include "wakesteer_msgs/yaw_command_t.hpp"

namespace fuzz {
namespace {

namespace msg = wakesteer_msgs;
using namespace ctrl_msgs;  // NOLINT: the rig's message makers and mutators

enum class Handler { kMeas, kTruth, kEstimate, kRates, kSimState };

constexpr long kSessionInputs = 5000;  // then a fresh controller in the rotation's next mode
constexpr int kPendingInputs = 3;      // inputs a waiting decision gets before the rig expires it
const double kYawLimitsDeg[] = {33.0, 10.0, 90.0, 25.0};

std::vector<const char *> modes_of(Handler h) {
  switch (h) {
    case Handler::kMeas:
      return {"greedy", "fixed", "mpc-ideal", "mpc-estimate", "mpc-policy", "rl-direct", "rl-policy", "mpc-measured", "lut",
              "mpc-adaptive", "lut-adaptive"};
    case Handler::kTruth: return {"mpc-ideal"};
    case Handler::kEstimate: return {"mpc-estimate", "mpc-estimate", "mpc-policy", "greedy"};
    case Handler::kRates: return {"rl-direct", "rl-direct", "rl-policy"};
    default: return {"greedy", "mpc-estimate", "rl-direct", "fixed"};
  }
}

class CtrlRig {
 public:
  CtrlRig(Handler handler, uint64_t seed, Report *report)
      : handler_(handler), rng_(seed), r_(*report), policy_(std::make_unique<policy_storage_t>()) {}
  ~CtrlRig() { end_session(); }

  void run(long inputs) {
    for (long k = 0; k < inputs; ++k) {
      if (k % kSessionInputs == 0) new_session();
      ++r_.inputs;
      one_input(static_cast<int>(rng_.below(kEnvs)));
      if (controller_->closing()) {  // the process would exit here
        if (!closing_allowed_) r_.violation("closed on a sim_state_t that is not a valid STATE_CLOSED of its run");
        new_session();
      }
    }
  }

 private:
  Handler handler_;
  Rng rng_;
  Report &r_;
  std::unique_ptr<policy_storage_t> policy_;
  ctrl::YawTable table_;  // lut: read once a session, before its controller
  ctrl::ControllerOptions options_;
  ctrl::ControlConfig config_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<ctrl::LcmController> controller_;
  Plant plant_[kEnvs];
  int64_t seq_ = 0;  // of the rig's truth, estimates, rates and states
  bool waits_for_input_ = false;  // mpc-estimate / rl-direct: decisions wait for the trainer
  bool closing_allowed_ = false;  // a valid STATE_CLOSED of this run was published
  Damage damage_;

  // ------------------------------------------------------------------ sessions
  void end_session() {
    if (!controller_) return;
    for (int id = 0; id < kEnvs; ++id) {
      close_window(id);
      r_.mpc_solves += plant_[id].mpc_solves;
    }
    r_.rejected += controller_->n_rejected();
    controller_.reset();  // before its LCM
    lcm_.reset();
  }

  void new_session() {
    end_session();
    const std::vector<const char *> modes = modes_of(handler_);
    const long s = r_.sessions++;
    options_ = ctrl::ControllerOptions{};
    options_.mode = modes[static_cast<size_t>(s) % modes.size()];
    options_.n_envs = kEnvs;
    options_.run_id = kRunId;
    options_.dt_s = kDtS;
    options_.yaw_limit_deg = kYawLimitsDeg[static_cast<size_t>(s / static_cast<long>(modes.size())) % 4];
    options_.yaw_limit_given = true;
    options_.start_after_s = s % 3 == 2 ? 60.0 : 0.0;
    options_.fixed_yaw_deg.clear();
    for (int i = 0; i < kTurbines; ++i)
      options_.fixed_yaw_deg.push_back(rng_.uniform(-options_.yaw_limit_deg, options_.yaw_limit_deg));
    config_ = ctrl::control_config(options_);
    if (config_.mode == ctrl::Mode::kMpcPolicy || config_.mode == ctrl::Mode::kRlPolicy) make_policy();
    if (config_.mode == ctrl::Mode::kLut) {  // the shipped table (the controller's default)
      std::string why;
      if (!ctrl::load_yaw_table(options_.lut_path, &table_, &why)) r_.violation("%s", why.c_str());
      config_.yaw_table = &table_;
    }
    waits_for_input_ = config_.mode == ctrl::Mode::kMpcEstimate || config_.mode == ctrl::Mode::kRlDirect;
    closing_allowed_ = false;
    for (Plant &p : plant_) p = Plant{};
    lcm_ = std::make_unique<lcm::LCM>("memq://");
    lcm_->subscribe(WAKESTEER_CHANNEL_YAW_CMD, &CtrlRig::on_command, this)->setQueueCapacity(4096);
    lcm_->subscribe(WAKESTEER_CHANNEL_CTRL_STATUS, &CtrlRig::on_status, this)->setQueueCapacity(4096);
    controller_ = std::make_unique<ctrl::LcmController>(options_, config_, *lcm_);
    r_.yaw_limit_deg = std::max(r_.yaw_limit_deg, options_.yaw_limit_deg);
  }

  // A seeded random network on the raw observation (ws, wd, yaw) x 3 turbines.
  void make_policy() {
    const uint32_t hidden[2] = {32, 32};
    const uint32_t act = config_.mode == ctrl::Mode::kMpcPolicy ? 3u : static_cast<uint32_t>(kTurbines);
    char err[256];
    if (policy_init_random(policy_.get(), 3 * kTurbines, 2, hidden, act, rng_.next(), err, sizeof err) != POLICY_OK)
      r_.violation("random policy: %s", err);
    policy_->policy.obs_input = POLICY_OBS_RAW;
    config_.policy = &policy_->policy;
  }

  // Every waiting decision goes ahead without its input (as after --input-timeout), answered now.
  void expire() {
    controller_->expire_pending(true);
    drain(*lcm_, &r_);
  }

  void publish(const char *channel, const std::vector<uint8_t> &bytes) {
    lcm_->publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
    drain(*lcm_, &r_);
  }

  template <class M, class Mutate>
  void publish_fuzzed(const char *channel, M m, Mutate mutate) {
    const bool fields = rng_.chance(0.45);
    if (fields) mutate(rng_, &m);
    bool damaged = false;
    const std::vector<uint8_t> bytes = maybe_damaged(rng_, m, damage_, &damaged);
    if (fields || damaged) ++r_.mutated;
    note_published(channel, bytes);
    publish(channel, bytes);
  }

  // What the controller will make of bytes the rig publishes: the episode it moves to, and whether
  // a STATE_CLOSED may close it.
  void note_published(const char *channel, const std::vector<uint8_t> &bytes) {
    const int size = static_cast<int>(bytes.size());
    if (channel == std::string(WAKESTEER_CHANNEL_MEAS)) {
      msg::farm_measurements_t m{};
      if (m.decode(bytes.data(), 0, size) < 0 || m.header.run_id != kRunId || m.header.env_id < 0 ||
          m.header.env_id >= kEnvs || msg::check::header(m.header))
        return;
      Plant &p = plant_[m.header.env_id];
      if (!fresh_for_controller(p, m.header)) return;  // dropped unanswered
      if (!msg::check::farm_measurements(m) && m.n_turbines == kTurbines) {
        p.controller_episode = std::max(p.controller_episode, m.header.episode);
        p.controller_meas_seq = m.header.seq;
      } else if (m.header.episode >= p.controller_episode && m.n_turbines >= 1 && m.n_turbines <= 128) {
        p.controller_meas_seq = std::max(p.controller_meas_seq, m.header.seq);  // answered with a hold
      }
    } else if (channel == std::string(WAKESTEER_CHANNEL_SIM_STATE)) {
      msg::sim_state_t s{};
      if (s.decode(bytes.data(), 0, size) >= 0 && s.header.run_id == kRunId && !msg::check::sim_state(s) &&
          s.state == msg::sim_state_t::STATE_CLOSED)
        closing_allowed_ = true;
    }
  }

  // ------------------------------------------------------------------ one input
  void one_input(int id) {
    Plant &p = plant_[id];
    switch (handler_) {
      case Handler::kMeas: {
        // Every window closes first: a fuzzed measurement retargeted to the other env may carry
        // the seq that env's window waits for, and its answer is not the driven one's.
        for (int env = 0; env < kEnvs; ++env) close_window(env);
        const msg::farm_measurements_t m = measurement(rng_, &p, id, options_.yaw_limit_deg);
        if (rng_.chance(0.5)) {
          drive(id, m);
          break;
        }
        if (config_.mode == ctrl::Mode::kMpcIdeal && rng_.chance(0.9)) publish_truth_for(id, m.header.t_s);
        publish_fuzzed(WAKESTEER_CHANNEL_MEAS, m, mutate_measurement);
        if (rng_.chance(0.1)) expire();
        break;
      }
      case Handler::kTruth:  // for the next measurement (the simulator sends the truth first)
        publish_fuzzed(WAKESTEER_CHANNEL_TRUTH, truth(p, id, ++seq_, p.t_s + kDtS), mutate_truth);
        if (rng_.chance(0.5)) drive_next(id);
        break;
      case Handler::kEstimate:
        publish_fuzzed(WAKESTEER_CHANNEL_INFLOW_EST, estimate(rng_, p, id, ++seq_), mutate_estimate);
        wait_or_drive(id);
        break;
      case Handler::kRates:
        publish_fuzzed(WAKESTEER_CHANNEL_YAW_RATE, rates(rng_, p, id, ++seq_), mutate_rates);
        wait_or_drive(id);
        break;
      case Handler::kSimState:
        publish_fuzzed(WAKESTEER_CHANNEL_SIM_STATE, sim_state(rng_, p, id, ++seq_), mutate_sim_state);
        if (rng_.chance(0.5)) drive_next(id);
        break;
    }
  }

  // The trainer-input runs: a waiting decision gets a few fuzzed inputs, then it is expired.
  void wait_or_drive(int id) {
    Plant &p = plant_[id];
    if (p.window_seq >= 0 && p.window_answers == 0 && ++p.window_inputs > kPendingInputs) expire();
    if (p.window_seq < 0 || p.window_answers > 0) drive_next(id);
  }

  void drive_next(int id) {
    close_window(id);
    drive(id, measurement(rng_, &plant_[id], id, options_.yaw_limit_deg));
  }

  // The controller's rule: messages are ordered by (episode, seq).
  static bool fresh_for_controller(const Plant &p, const msg::header_t &h) {
    return h.episode > p.controller_episode || (h.episode == p.controller_episode && h.seq > p.controller_meas_seq);
  }

  // A valid measurement as the simulator sends it: answered exactly once, at once or (a waiting
  // decision) after the trainer's input or its timeout. A fuzzed measurement taken with a seq far
  // ahead makes the controller drop the plant's next ones as stale (by design): the plant then
  // numbers on from there, or, when no number is left, sends it expecting no answer.
  void drive(int id, msg::farm_measurements_t m) {
    Plant &p = plant_[id];
    if (!fresh_for_controller(p, m.header)) {
      if (p.controller_meas_seq >= std::numeric_limits<int64_t>::max() - 1) {
        const std::vector<uint8_t> bytes = encode(m);
        publish(WAKESTEER_CHANNEL_MEAS, bytes);
        return;
      }
      p.seq = p.controller_meas_seq + 1;
      m.header.seq = p.seq;
    }
    if (config_.mode == ctrl::Mode::kMpcIdeal && handler_ != Handler::kTruth) publish_truth_for(id, m.header.t_s);
    p.window_seq = m.header.seq;
    p.window_answers = 0;
    p.window_inputs = 0;
    const std::vector<uint8_t> bytes = encode(m);
    note_published(WAKESTEER_CHANNEL_MEAS, bytes);
    publish(WAKESTEER_CHANNEL_MEAS, bytes);
    if (p.window_answers > 0 || !waits_for_input_ || handler_ == Handler::kEstimate || handler_ == Handler::kRates) return;
    // The measurement run plays the trainer itself: the input most of the time, else the timeout.
    const bool give_input = rng_.chance(0.8);
    if (give_input && config_.mode == ctrl::Mode::kMpcEstimate)
      publish(WAKESTEER_CHANNEL_INFLOW_EST, encode(estimate(rng_, p, id, ++seq_)));
    else if (give_input)
      publish(WAKESTEER_CHANNEL_YAW_RATE, encode(rates(rng_, p, id, ++seq_)));
    if (p.window_answers == 0) expire();
  }

  void close_window(int id) {
    Plant &p = plant_[id];
    if (p.window_seq < 0) return;
    if (p.window_answers == 0) expire();  // its last chance
    if (p.window_answers != 1)
      r_.violation("env %d: measurement %lld (episode %lld, t_s %g, mode %s) answered %d times (once expected)", id,
                   static_cast<long long>(p.window_seq), static_cast<long long>(p.episode), p.t_s,
                   options_.mode.c_str(), p.window_answers);
    p.window_seq = -1;
  }

  void publish_truth_for(int id, double t_s) { publish(WAKESTEER_CHANNEL_TRUTH, encode(truth(plant_[id], id, ++seq_, t_s))); }

  // ------------------------------------------------------------------ observers (the rules)
  void on_command(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    msg::yaw_command_t c{};
    if (c.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0)
      return r_.violation("the controller published an undecodable yaw_command_t");
    ++r_.commands_checked;
    if (const int rc = msg::check::yaw_command(c))
      return r_.violation("yaw_command_t fails its check: %s (env %d, t_s %g, episode %lld, seq %lld, n %d)",
                          wakesteer_check_name(rc), c.header.env_id, c.header.t_s,
                          static_cast<long long>(c.header.episode), static_cast<long long>(c.header.seq), c.n_turbines);
    if (c.header.run_id != kRunId || c.header.env_id < 0 || c.header.env_id >= kEnvs)
      return r_.violation("yaw_command_t of run %lld env %d", static_cast<long long>(c.header.run_id), c.header.env_id);
    const bool hold = c.mode == msg::yaw_command_t::MODE_HOLD;
    if (!hold && c.n_turbines != kTurbines) r_.violation("a %d-turbine command for a 3-turbine farm", c.n_turbines);
    for (int i = 0; i < c.n_turbines; ++i) {
      const double y = c.yaw_offset_deg[i];
      if (!std::isfinite(y) || std::fabs(y) > options_.yaw_limit_deg)
        r_.violation("yaw %.17g deg beyond the limit %g (mode %d)", y, options_.yaw_limit_deg, c.mode);
      else
        r_.max_abs_yaw_deg = std::max(r_.max_abs_yaw_deg, std::fabs(y));
      r_.max_yaw_over_limit = std::max(r_.max_yaw_over_limit, std::fabs(y) / options_.yaw_limit_deg);
      if (c.valid[i] != (hold ? 0 : 1)) r_.violation("mode %d with valid[%d] = %d", c.mode, i, c.valid[i]);
    }
    Plant &p = plant_[c.header.env_id];
    if (c.meas_seq == p.window_seq) ++p.window_answers;
    if (hold || c.n_turbines != kTurbines) return;
    // The safety layer's rate limit, between successive commands of an episode.
    const double max_step_deg = 0.5 * kDtS * (1.0 + 1e-9) + 1e-12;
    if (p.have_command && p.command_episode == c.header.episode)
      for (int i = 0; i < kTurbines; ++i)
        if (!(std::fabs(c.yaw_offset_deg[i] - p.command_deg[i]) <= max_step_deg))
          r_.violation("turbine %d moved %.9g deg in one command", i, c.yaw_offset_deg[i] - p.command_deg[i]);
    p.have_command = true;
    p.command_episode = c.header.episode;
    for (int i = 0; i < kTurbines; ++i) {
      p.command_deg[i] = c.yaw_offset_deg[i];
      if (c.header.episode == p.episode) p.yaw_deg[i] = c.yaw_offset_deg[i];  // the turbines follow
    }
  }

  void on_status(const lcm::ReceiveBuffer *rbuf, const std::string &) {
    msg::controller_status_t s{};
    if (s.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0)
      return r_.violation("the controller published an undecodable controller_status_t");
    if (const int rc = msg::check::controller_status(s))
      return r_.violation("controller_status_t fails its check: %s (t_s %g, episode %lld)", wakesteer_check_name(rc),
                          s.header.t_s, static_cast<long long>(s.header.episode));
    if (s.header.env_id >= 0 && s.header.env_id < kEnvs) {
      Plant &p = plant_[s.header.env_id];
      p.mpc_solves = std::max(p.mpc_solves, s.n_solves);
      // A hold for stale measurements (e.g. after a jump of the sim time): the controller starts
      // again from the yaw it measured, so its next command is rate-limited from there, not from
      // its last one (the check of |yaw| against the limit stays).
      if (s.mode == msg::yaw_command_t::MODE_HOLD && (s.fallback_flags & msg::controller_status_t::FALLBACK_MEAS_STALE))
        p.have_command = false;
    }
  }
};

Handler handler_of(const std::string &name) {
  if (name == "inflow_truth") return Handler::kTruth;
  if (name == "inflow_estimate") return Handler::kEstimate;
  if (name == "yaw_rate_action") return Handler::kRates;
  if (name == "sim_state") return Handler::kSimState;
  return Handler::kMeas;
}

}  // namespace

bool is_ctrl_handler(const std::string &h) {
  return h == "farm_measurements" || h == "inflow_truth" || h == "inflow_estimate" || h == "yaw_rate_action" ||
         h == "sim_state";
}

void fuzz_ctrl(const std::string &handler, long inputs, uint64_t seed, Report *report) {
  CtrlRig rig(handler_of(handler), seed, report);
  rig.run(inputs);
}

}  // namespace fuzz
