// Command-line options of wakesteer-sim, shared by its standalone and LCM modes.
#ifndef WAKESTEER_SIM_OPTIONS_HPP
#define WAKESTEER_SIM_OPTIONS_HPP

#include <cstdint>
#include <string>
#include <vector>

#include "farm.hpp"
#include "shared_tables.hpp"

namespace sim {

struct SimOptions {
  bool standalone = false;
  bool help = false;
  FarmConfig farm;
  std::vector<Failure> failures;  // --failure, on every env and episode (failures.hpp)
  // Standalone run.
  std::vector<double> hold_yaw_deg;  // empty: zeros
  double ws_mps = 10.0, wd_deg = 270.0, ti = 0.07;
  std::string scenario = "constant";
  double burn_in_s = 300.0, duration_s = 1000.0;
  uint64_t seed = 1;
  int64_t field = -1;         // standalone: the turbulence field (-1: the seed's own)
  int field_cache = kDefaultIdleBoxes;  // idle turbulence boxes kept (shared_tables.hpp)
  std::string trace_csv;      // per-step trace (t, per-turbine power, ws, yaw)
  std::string flow_csv;       // hub-height flow field at the end (x_m, y_m, ws_mps)
  std::string yaw_step;       // "T:TURBINE:DEG": change one turbine's hold yaw at time T
  // LCM mode.
  int n_envs = 1;
  // --env-ids A-B: a worker that serves the global env ids A..B (n_envs = B - A + 1) of a vector
  // spread over several simulator processes; ids outside the range are another worker's.
  int env_offset = 0;
  bool worker = false;
  int64_t run_id = 0;
  std::string key_path;  // --key FILE (default WAKESTEER_KEY_FILE); "": unsigned
  std::string mode = "lockstep";  // or "paced"
  double pace = 1.0;              // paced: simulated seconds per wall second
  double lockstep_timeout_s = 10.0;
  // --truth replies: lockstep publishes inflow_truth_t only with the measurement a reply names (a
  // reset's, a STEP's last), not with every one; paced runs always send it with every measurement.
  bool truth_every_step = true;
};

// Parse argv; false with a one-line message in *error on a wrong flag or value.
bool parse_sim_options(int argc, char **argv, SimOptions *out, std::string *error);
const char *sim_usage();

}  // namespace sim

#endif
