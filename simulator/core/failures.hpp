// Failures the simulator injects on request (as PX4's simulator `failure` command does for
// drones): a turbine's sensors or actuator misbehave from t_start_s for duration_s of an episode.
// The farm applies them (farm.cpp); the process layer takes them from a CLI flag or sim_control_t's
// CMD_FAILURE. Seeded: the random ones draw from the farm's failure stream, so every other value of
// the episode stays what it is without the failure until the physics itself diverges.
#ifndef WAKESTEER_SIM_FAILURES_HPP
#define WAKESTEER_SIM_FAILURES_HPP

#include <cstdint>
#include <string>

namespace sim {

// Values as sim_control_t.FAILURE_* (the core does not include LCM).
enum class FailureKind : int8_t {
  kAnemometerStuck = 1,    // ws frozen at its value at the onset
  kAnemometerNoisy = 2,    // ws + N(0, magnitude) [m/s] (default 3)
  kAnemometerGarbage = 3,  // ws uniform in [0, magnitude] [m/s] (default 40), a new value each step
  kVaneBias = 4,           // wd + magnitude [deg] (default 10)
  kYawStuck = 5,           // the actuator does not move
  kYawSlow = 6,            // the actuator turns at magnitude x its rate (default 0.2)
  kTrip = 7,               // the turbine stops: zero power and no wake (Ct 0), not reported
  kSilent = 8,             // its measurements repeat the last ones sent before the onset
};
constexpr int kMaxFailures = 16;  // per env

struct Failure {
  FailureKind kind = FailureKind::kAnemometerStuck;
  int turbine = 0;
  double t_start_s = 0.0;   // episode time of the onset
  double duration_s = 0.0;  // 0: to the end of the episode
  double magnitude = 0.0;   // 0: the kind's default
  bool active(double t_s) const { return t_s >= t_start_s && (duration_s <= 0.0 || t_s < t_start_s + duration_s); }
};

const char *failure_kind_name(FailureKind kind);
bool parse_failure_kind(const std::string &name, FailureKind *out);
double failure_default_magnitude(FailureKind kind);
// The magnitude in effect (the default for 0).
double failure_magnitude(const Failure &f);
// One line for logs: "trip on turbine 0 from t = 600 s to the end", "vane-bias on turbine 1 from
// t = 400 s for 120 s (magnitude 8)".
std::string describe_failure(const Failure &f);
// Turbine in range, finite non-negative times, a magnitude within the kind's range.
bool validate_failure(const Failure &f, int n_turbines, std::string *why);
// "KIND:TURBINE:T_START[:DURATION[:MAGNITUDE]]", e.g. "yaw-stuck:1:600" or "vane-bias:0:400:0:8".
bool parse_failure(const std::string &spec, Failure *out, std::string *why);
// The kinds, comma-separated (for help texts and errors).
const char *failure_kind_list();

}  // namespace sim

#endif
