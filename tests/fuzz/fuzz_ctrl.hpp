// wakesteer-controller's LCM handlers under fuzz: the real LCM layer (ctrl::LcmController) on an
// in-process LCM (memq://), two envs of three turbines, a fresh controller every few thousand
// inputs with the next mode of the handler's rotation (and yaw limits of 33, 10, 90 and 25 deg).
// A plant plays the simulator (measurements that follow the commands, the truth, the trainer's
// estimates and rates) so that valid and mutated inputs meet every state; observers check every
// command and status the controller publishes.
#ifndef WAKESTEER_FUZZ_CTRL_HPP
#define WAKESTEER_FUZZ_CTRL_HPP

#include <cstdint>
#include <string>

#include "fuzz_report.hpp"

namespace fuzz {

// Handlers: "farm_measurements", "inflow_truth", "inflow_estimate", "yaw_rate_action", "sim_state".
bool is_ctrl_handler(const std::string &handler);
// Runs `inputs` inputs into the handler; the counts and violations land in *report.
void fuzz_ctrl(const std::string &handler, long inputs, uint64_t seed, Report *report);

}  // namespace fuzz

#endif
