// wakesteer-sim over LCM: N farms (a vector of envs) in one process, lockstep or paced.
//
// Protocol (lcm_types/msg/sim_control_t.lcm and friends): RESET starts an episode and publishes
// the t = 0 truth and measurements; STEP n advances n steps, each taking the yaw command that
// answers the env's latest measurement (lockstep: waits for it, up to a timeout; paced: whatever
// arrived by the wall-clock deadline, a missing one is a late command), publishing truth and
// measurements after each; SNAPSHOT publishes the hub-height flow (flow_snapshot_t) of the present
// state; every control message gets one sim_state_t reply.
// Invalid input (undecodable bytes, failed checks, another run, an old episode, an unknown env, a
// stale or out-of-range command, an impossible scenario) is rejected, counted and logged; nothing of
// it is applied and the process keeps running.
//
// Scenario ids (sim_control_t.scenario_id), using the message's ws_mps, wd_deg, ti as nominal values:
//   0 constant   1 wd wander within wd +/- 10 deg (260-280 for wd 270, the paper's training)
//   2 wd step +10 deg at 300 s   3 wd ramp from wd - 10 to wd + 10 over 0-600 s
#ifndef WAKESTEER_SIM_LCM_SERVER_HPP
#define WAKESTEER_SIM_LCM_SERVER_HPP

#include <cstdint>
#include <memory>
#include <string>

#include "options.hpp"

namespace lcm {
class LCM;
}

namespace sim {

// Scenario spec (scenario.hpp syntax) of a scenario id, or empty when the id is unknown.
std::string scenario_spec_for_id(int scenario_id, double wd_deg);

// The server of run_lcm_server() on a caller's LCM: the process passes LCM_DEFAULT_URL's, a test
// "memq://" (in-process), so that the handlers can be driven without a network
// (tests/fuzz/). Single-threaded: every handler runs inside lcm.handle*().
class LcmServer {
 public:
  // Told every yaw command a farm accepted (a test's view of what the actuators were given).
  using AppliedFn = void (*)(void *user, int env_id, int n_turbines, const double *yaw_offset_deg,
                             const int8_t *valid);
  LcmServer(const SimOptions &options, lcm::LCM &lcm);
  ~LcmServer();
  LcmServer(const LcmServer &) = delete;
  LcmServer &operator=(const LcmServer &) = delete;

  int run();             // announce(), then serve until CLOSE (0) or an LCM error (1)
  void announce();       // every env's STATE_IDLE (run() starts with it)
  void service_clock();  // paced deadlines and lockstep timeouts (run() calls it after every wait)
  bool closing() const;  // a CLOSE was taken
  long n_rejected() const;  // inputs rejected (and logged) so far, all envs and channels
  void set_applied_observer(AppliedFn fn, void *user);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Serves until CLOSE (exit code 0) or a fatal LCM error (1).
int run_lcm_server(const SimOptions &options);

}  // namespace sim

#endif
