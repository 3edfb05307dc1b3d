// The simulated farm: dynamic wake meandering (Larsen et al. 2007/2008) over N turbines.
//
// Continuous states, integrated with SUNDIALS CVODE (Adams–Moulton, fixed-point iteration: nothing
// here is stiff, so no Jacobian and no linear solver is needed):
//   per turbine  nacelle heading [deg] (yaw actuator at its rate limit towards the target, stopped
//                there by a CVODE root), electrical power [W] (optional first-order lag)
//   per particle position [m] (x, y, z) and the low-pass filtered ambient wind it follows [m/s]
// Discrete events at step boundaries: particle release (one per 0.2 D of travel, placed at its
// exact spacing), retirement of particles beyond the farm, yaw commands, scenario changes.
// No LCM here: the process layer (simulator/process) talks to the outside.
#ifndef WAKESTEER_SIM_FARM_HPP
#define WAKESTEER_SIM_FARM_HPP

#include <libwake/libwake.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ainslie.hpp"
#include "failures.hpp"
#include "scenario.hpp"
#include "turbulence.hpp"

namespace sim {

struct FarmConfig {
  std::vector<double> x_m{0.0, 891.5, 1783.0};  // layout (the paper's row at 5 D)
  std::vector<double> y_m{0.0, 0.0, 0.0};
  lw_turbine turbine{};                          // filled with DTU 10 MW when diameter_m == 0
  double dt_s = 5.0;                             // output step
  double yaw_rate_max_deg_s = 0.5;               // actuator rate limit
  double power_lag_s = 0.0;                      // first-order power lag; 0 = none
  double particle_spacing_D = 0.2;               // release a particle per 0.2 D of travel
  double release_interval_s = 15.0;              // release events (particles placed at their exact
                                                 // spacing, carrying the rotor state of their
                                                 // nominal release time); CVODE restarts only there
  double meander_cutoff_D = 4.0;                 // low-pass cut-off U / (4 D) (WindGym's setting)
  double hill_coefficient = 0.4;                 // Hill-vortex self-induced velocity 0.4 dU sin(yaw)
  double wake_length_D = 25.0;                   // deficit tabulated (and particles kept) this far
  double retire_margin_D = 1.0;                  // particles retire this far beyond the last turbine
                                                 // downstream of their emitter (pictures: more)
  bool ambient_turbulence = true;                // false: no fluctuations, no meandering (TI still
                                                 // feeds the eddy viscosity, as DYNAMIKS' UniformSite)
  bool added_turbulence = true;                  // wake-added small-scale turbulence at the rotors
  TurbulenceConfig turbulence;                   // ambient box (its seed is the episode's field id)
  // Sensors (seeded): measured = true + bias + N(0, std).
  double ws_noise_std_mps = 0.0, ws_bias_mps = 0.0;
  double wd_noise_std_deg = 0.0, wd_bias_deg = 0.0;
  // CVODE tolerances. The lateral and vertical wander velocities are near zero, so their absolute
  // tolerance sets the step: 0.02 m/s is 2 % of a typical 1 m/s meander, far below what moves a
  // 178 m wake measurably over a step.
  double rtol = 1e-3;
  double atol_m = 0.1;
  double atol_mps = 0.02;
};

struct TurbineMeasurement {
  double ws_mps;               // rotor-effective wind speed (7-point CGI average over the disc)
  double wd_deg;               // wind direction at the rotor (vane: ambient + local fluctuation)
  double yaw_offset_deg;       // ambient wd - nacelle heading, in [-180, 180)
  double nacelle_heading_deg;  // [0, 360)
  double power_w;
};

// Result of a step, for statistics and tests (noise-free).
struct TurbineTruth {
  double rotor_ws_mps;    // rotor-averaged effective wind speed
  double yaw_offset_deg;  // true offset
  double power_w;
  double ct;
};

class Farm {
 public:
  explicit Farm(const FarmConfig &config);
  ~Farm();
  Farm(const Farm &) = delete;
  Farm &operator=(const Farm &) = delete;

  // Start an episode at t = 0 (nacelles aligned with wd - initial offset; no wake until particles
  // have been released: use a burn-in). False and a reason if the scenario is impossible.
  // `seed` draws the box's entry point, the sensor noise, the failures' draws and a wander's path;
  // `field` alone makes the turbulence box: distinct ids give distinct fields, and an evaluation
  // can hold its field fixed while the seed varies (or the other way round).
  bool reset(uint64_t seed, uint64_t field, const Scenario &scenario, const double *initial_yaw_offset_deg,
             std::string *error);
  // The same with the seed's own field (field = seed).
  bool reset(uint64_t seed, const Scenario &scenario, const double *initial_yaw_offset_deg, std::string *error) {
    return reset(seed, seed, scenario, initial_yaw_offset_deg, error);
  }
  // Yaw offset setpoints relative to the ambient wd now (heading target = wd - offset); valid[i] == 0
  // keeps turbine i's previous target. Rejects NaN/Inf and |offset| > 90 deg without changing anything.
  bool set_yaw_command(const double *yaw_offset_deg, const int8_t *valid, std::string *error);
  // Advance one output step dt_s.
  bool step(std::string *error);
  // Failures (failures.hpp), timed in episode time; they stay over resets until cleared. False and a
  // reason when invalid or when kMaxFailures are set already.
  bool add_failure(const Failure &failure, std::string *error);
  void clear_failures();
  int n_failures() const;

  double t_s() const { return t_s_; }
  int n_turbines() const { return n_; }
  const FarmConfig &config() const { return config_; }
  InflowState truth() const;
  void measurements(TurbineMeasurement *out) const;  // with the configured sensor noise
  void turbine_truth(TurbineTruth *out) const;
  int n_particles() const;

  // Hub-height (z = hub) wind speed along the ambient flow at the points, from the current state.
  void flow_field(int n_points, const double *x_m, const double *y_m, double *ws_out) const;
  // Wake-centre path of turbine i: (downstream distance, crosswind position) of its particles, for
  // tests and pictures. Crosswind is positive to the left looking downstream.
  void wake_path(int turbine, std::vector<double> *downstream_m, std::vector<double> *crosswind_m) const;

  struct Impl;

 private:
  FarmConfig config_;
  int n_ = 0;
  double t_s_ = 0.0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sim

#endif
