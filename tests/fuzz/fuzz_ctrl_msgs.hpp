// The controller rig's plant (one env's farm as the rig plays it) and its messages: valid ones as
// the simulator and the trainer send them, and the field mutations of each type.
#ifndef WAKESTEER_FUZZ_CTRL_MSGS_HPP
#define WAKESTEER_FUZZ_CTRL_MSGS_HPP

#include <cstdint>
#include <limits>

#include "fuzz_gen.hpp"
#include "wakesteer_msgs/farm_measurements_t.hpp"
#include "wakesteer_msgs/inflow_estimate_t.hpp"
#include "wakesteer_msgs/inflow_truth_t.hpp"
#include "wakesteer_msgs/sim_state_t.hpp"
#include "wakesteer_msgs/yaw_rate_action_t.hpp"

namespace fuzz {
namespace ctrl_msgs {

constexpr int64_t kRunId = 77;
constexpr int kEnvs = 2;
constexpr int kTurbines = 3;
constexpr double kDtS = 5.0;
constexpr int64_t kEpisodeCeiling = std::numeric_limits<int64_t>::max() / 2;

struct Plant {
  int64_t episode = 0, seq = -1;    // of its newest measurement
  int64_t controller_episode = -1;  // the newest episode the controller was given (it may jump)
  int64_t controller_meas_seq = -1; // the newest measurement seq it took: it drops any not newer
                                    // in (episode, seq) order, e.g. after a fuzzed seq far ahead
  double t_s = 0.0;
  int steps = 0;  // in the episode
  double ws_mps = 9.0, wd_deg = 270.0, ti = 0.07;
  double yaw_deg[kTurbines] = {};  // the turbines follow the commands
  // The newest valid command, for the rate rule.
  bool have_command = false;
  int64_t command_episode = -1;
  double command_deg[kTurbines] = {};
  // A valid measurement awaiting its one answer (window_seq -1: none).
  int64_t window_seq = -1;
  int window_answers = 0, window_inputs = 0;
  int64_t mpc_solves = 0;  // the controller's count for this env (controller_status_t)
};

// The plant's next measurement (a new episode now and then, or when the controller moved on);
// some turbines flagged faulty with garbage in the flagged fields, which the protocol allows.
wakesteer_msgs::farm_measurements_t measurement(Rng &rng, Plant *p, int env, double yaw_limit_deg);
wakesteer_msgs::inflow_truth_t truth(const Plant &p, int env, int64_t seq, double t_s);
wakesteer_msgs::inflow_estimate_t estimate(Rng &rng, const Plant &p, int env, int64_t seq);
wakesteer_msgs::yaw_rate_action_t rates(Rng &rng, const Plant &p, int env, int64_t seq);
wakesteer_msgs::sim_state_t sim_state(Rng &rng, const Plant &p, int env, int64_t seq);

// One to three fields made wrong, odd or contradictory.
void mutate_measurement(Rng &rng, wakesteer_msgs::farm_measurements_t *m);
void mutate_truth(Rng &rng, wakesteer_msgs::inflow_truth_t *t);
void mutate_estimate(Rng &rng, wakesteer_msgs::inflow_estimate_t *e);
void mutate_rates(Rng &rng, wakesteer_msgs::yaw_rate_action_t *a);
void mutate_sim_state(Rng &rng, wakesteer_msgs::sim_state_t *s);

}  // namespace ctrl_msgs
}  // namespace fuzz

#endif
