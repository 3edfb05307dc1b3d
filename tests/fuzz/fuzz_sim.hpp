// wakesteer-sim's LCM handlers under fuzz: the real server (sim::LcmServer) on an in-process LCM
// (memq://), two envs of three turbines without ambient turbulence (the handlers are under test,
// not the physics; a turbulence box costs seconds to build). A driver plays the other side (resets,
// steps, yaw commands that answer the measurements) so that valid and mutated inputs reach every
// state; observers check everything the simulator publishes and every command its farms accept.
#ifndef WAKESTEER_FUZZ_SIM_HPP
#define WAKESTEER_FUZZ_SIM_HPP

#include <cstdint>
#include <string>

#include "fuzz_report.hpp"

namespace fuzz {

// Handlers: "sim_control" (WAKESTEER_SIM_CTRL) and "yaw_command" (WAKESTEER_YAW_CMD).
bool is_sim_handler(const std::string &handler);
// Runs `inputs` inputs into the handler; the counts and violations land in *report.
void fuzz_sim(const std::string &handler, long inputs, uint64_t seed, Report *report);

}  // namespace fuzz

#endif
