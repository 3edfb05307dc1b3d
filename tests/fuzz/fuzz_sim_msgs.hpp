// The simulator rig's field mutations: one to three fields of a sim_control_t or yaw_command_t made
// wrong, odd or contradictory (values the checks let through but a farm may refuse, and worse).
#ifndef WAKESTEER_FUZZ_SIM_MSGS_HPP
#define WAKESTEER_FUZZ_SIM_MSGS_HPP

#include "fuzz_gen.hpp"
#include "wakesteer_msgs/sim_control_t.hpp"
#include "wakesteer_msgs/yaw_command_t.hpp"

namespace fuzz {

void mutate_control(Rng &rng, wakesteer_msgs::sim_control_t *c, int n_envs, int n_turbines);
void mutate_yaw(Rng &rng, wakesteer_msgs::yaw_command_t *y, int n_envs, int n_turbines);

}  // namespace fuzz

#endif
