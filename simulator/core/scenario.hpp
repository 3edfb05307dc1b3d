// Inflow scenarios: the large-scale (ambient) wind speed, direction and TI as functions of time.
// Each quantity follows its own schedule: constant, step, ramp, a seeded bounded random wander, or a
// CSV time series (linear interpolation). Deterministic for a seed, bit for bit across machines.
//
// Conventions (docs/design.md): wd is meteorological, degrees, where the wind comes FROM, clockwise from
// north; ws in m/s; TI a fraction (0.07 = 7 %); time in seconds of simulation time, the clock starts
// at t = 0.
//
// Semantics of one Schedule, evaluated at time t (v0 = value, v1 = value_after):
//   Constant  v0 for all t.
//   Step      v0 for t < t_start_s, v1 for t >= t_start_s.
//   Ramp      v0 for t <= t_start_s, v1 for t >= t_end_s, linear in between (t_end_s == t_start_s
//             is allowed and is a step at t_start_s).
//   Wander    Ornstein-Uhlenbeck process towards the centre c = (low + high)/2,
//                 dx = -(x - c)/tau dt + sigma dW,
//             started at x(0) = value, advanced with the exact OU transition at a fixed internal
//             step of kWanderDt_s = 1 s (x_k at t = k s), each new x_k folded (reflected) back into
//             [low, high]. Between internal steps the value is interpolated linearly (x(t) for
//             k <= t < k+1 is x_k + (x_{k+1} - x_k)(t - k)), so the result depends on the seed only,
//             never on how the caller steps advance_to(). tau = wander_tau_s, sigma =
//             wander_sigma_per_sqrt_s (units of the quantity per sqrt(s)).
//   Series    piecewise-linear through (series_t_s[i], series_value[i]), times strictly ascending,
//             held at the first value before the first time and at the last value after the last.
//
// Wind direction is circular. Ramps and series interpolation of wd go the short way round (from 350
// to 10 passes through 0, not through 180; a difference of exactly 180 deg turns clockwise, i.e.
// increasing wd); every wd the clock returns is wrapped to [0, 360). wd values in a schedule may be
// given outside [0, 360) (they are wrapped on output). A wd Wander runs on the unwrapped axis, so its
// bounds may straddle north (e.g. low 350, high 370 wanders between 350 and 10 deg); high - low must be
// at most 360 for wd.
//
// Default wander (kDefaultWanderTau_s, default_wander_sigma()): tau = 600 s and
//     sigma = (high - low) / sqrt(tau),
// i.e. the free (un-reverted) rms displacement over one tau equals the whole width of the range. For
// the paper's wd range 260-280 deg this is 20/sqrt(600) = 0.816 deg/sqrt(s): measured over 3e6 s, a
// 600 s window covers on average 18 of the 20 deg, starting at 270 both ends (within 1 deg) are
// reached after ~12 min on average, and the long-run distribution is nearly uniform over the range
// (std 5.6 deg; a uniform one has 5.8). A smaller sigma (0.5) needs ~30 min to visit both ends.
//
// Random streams: ScenarioClock(seed) gives each of ws, wd, TI its own std::mt19937_64, seeded with
// splitmix64(seed + (k + 1) * 0x9E3779B97F4A7C15) for k = 0 (ws), 1 (wd), 2 (TI); a quantity's stream
// does not depend on the other quantities' schedules. Normal deviates come from Marsaglia's polar
// method over 53-bit uniforms, and the only transcendental functions on the random path (the log in
// the polar method, the exp in the OU decay) are computed here with plain IEEE arithmetic, not libm
// (sqrt, fmod, floor, frexp and ldexp are exact or correctly rounded by IEEE-754), so wanders are bit-identical on any IEEE-754 machine as long as the compiler does not contract
// a*b+c into FMAs (GCC: -ffp-contract=off; it is the default for -std=c++17 but not for gnu++17 on
// targets with FMA such as aarch64 or -march=haswell).
#ifndef WAKESTEER_SIM_SCENARIO_HPP
#define WAKESTEER_SIM_SCENARIO_HPP

#include <cstddef>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace sim {

struct InflowState {
  double ws_mps;
  double wd_deg;  // meteorological, [0, 360)
  double ti;
};

// Internal step of a Wander and the defaults used by "*-wander" specs.
constexpr double kWanderDt_s = 1.0;
constexpr double kDefaultWanderTau_s = 600.0;
constexpr double kDefaultWdWanderLow_deg = 260.0;   // bare "wd-wander": the paper's range
constexpr double kDefaultWdWanderHigh_deg = 280.0;
// Physical limits validate_scenario() enforces.
constexpr double kMaxWindSpeed_mps = 100.0;

// The schedule of one quantity.
struct Schedule {
  enum class Kind { Constant, Step, Ramp, Wander, Series };
  Kind kind = Kind::Constant;
  double value = 0.0;        // Constant: the value; Step/Ramp: the value before; Wander: x(0)
  double value_after = 0.0;  // Step/Ramp: the value after
  double t_start_s = 0.0;    // Step: when; Ramp: start
  double t_end_s = 0.0;      // Ramp: end
  // Wander: Ornstein-Uhlenbeck random walk towards (low + high)/2, reflected into [low, high], seeded.
  double low = 0.0, high = 0.0, wander_sigma_per_sqrt_s = 0.0, wander_tau_s = 0.0;
  // Series: times (strictly ascending) and values, same length, non-empty; held outside.
  std::vector<double> series_t_s, series_value;
};

struct Scenario {
  Schedule ws, wd, ti;
};

// Parse a scenario spec. base gives every quantity the spec does not mention (a constant), and the
// start of a wander (if base lies in [low, high]; otherwise the wander starts at the centre).
//   "constant"                           all three constant at base
//   "wd-step:FROM:TO:T"                  Step FROM -> TO at T s
//   "wd-ramp:FROM:TO:T0:T1"              Ramp FROM -> TO over [T0, T1] s
//   "wd-wander:LOW:HIGH[:TAU[:SIGMA]]"   Wander in [LOW, HIGH], TAU default 600 s, SIGMA default
//                                        default_wander_sigma(LOW, HIGH, TAU); bare "wd-wander" is
//                                        260:280 (only for wd)
//   "ws-..." and "ti-..."                the same for wind speed (m/s) and TI (fraction)
//   items joined with ',', each quantity at most once, e.g. "wd-wander:260:280,ws-step:10:8:500"
//                                        ("constant" may appear among them and changes nothing)
//   "csv:PATH"                           the whole spec: a CSV file with the header t_s,ws_mps,wd_deg,ti
//                                        (columns in any order), one row per time, '#' comment and
//                                        blank lines skipped; all three quantities become Series. The
//                                        path is everything after "csv:" (it may contain ',').
// Whitespace around items and fields is ignored; numbers are read in the C locale. Returns false and
// a one-line reason in *error (if non-null) when the spec or its values are impossible; *out is then
// left unchanged. On success the result has passed validate_scenario().
bool parse_scenario(const std::string &spec, const InflowState &base, Scenario *out, std::string *error);

// Checks a scenario (also one built by hand): every number finite; ws in [0, 100] m/s and TI in
// [0, 1] for every value a schedule can produce (Step/Ramp ends, Wander bounds, Series values); Ramp
// t_end_s >= t_start_s; Wander low <= high (and high - low <= 360 for wd), value in [low, high],
// tau > 0, sigma >= 0; Series non-empty, equal lengths, times strictly ascending. False and a one-line
// reason on the first problem.
bool validate_scenario(const Scenario &scenario, std::string *error);

// Parses a CSV time series file (the "csv:" format above) into three Series schedules; false and a
// one-line reason (with file and line) on a missing file or bad content. Used by parse_scenario.
bool load_scenario_csv(const std::string &path, Scenario *out, std::string *error);

// One-line JSON describing a scenario, for logs, e.g.
// {"ws":{"kind":"constant","value":10},"wd":{"kind":"wander","low":260,"high":280,"start":270,
//  "tau_s":600,"sigma_per_sqrt_s":0.816496580927726},"ti":{"kind":"constant","value":0.07}}
// Series give their point count, time span and value range, not the points.
std::string describe_scenario(const Scenario &scenario);

// The default wander noise: (high - low) / sqrt(tau_s) (see the header comment for why).
double default_wander_sigma(double low, double high, double tau_s);

// Evaluates a scenario over time. Random wanders advance only through advance_to(), so a run is
// deterministic for a seed whatever the query pattern. The clock starts at t = 0 (current() is the
// state at 0 right after construction). Construction copies the scenario (allocates); advance_to()
// and current() do not allocate. The scenario should have passed validate_scenario().
class ScenarioClock {
 public:
  ScenarioClock(const Scenario &scenario, uint64_t seed);
  // Moves the clock to t_s. t must not decrease and must be finite: otherwise returns false and
  // leaves the clock where it was. Wanders step at the fixed internal dt (cost ~ elapsed time / 1 s).
  bool advance_to(double t_s);
  InflowState current() const;     // the state at the last advance_to time
  double time_s() const { return t_s_; }
  const Scenario &scenario() const { return scenario_; }

 private:
  // Per-quantity evaluation state: the wander's RNG and its two bracketing internal steps, or the
  // series cursor.
  struct Track {
    std::mt19937_64 rng;
    double decay = 0.0;        // exp(-dt/tau)
    double noise = 0.0;        // sigma * sqrt(tau/2 * (1 - decay^2))
    int64_t step = 0;          // x_prev is x at t = step * dt, x_next at (step + 1) * dt
    double x_prev = 0.0, x_next = 0.0;
    std::size_t cursor = 0;    // Series: index i with t[i] <= t < t[i+1] (monotone search)
    double spare_normal = 0.0; // polar method makes normals in pairs
    bool has_spare = false;
  };
  void init_track(const Schedule &s, uint64_t stream_seed, Track *tr);
  double wander_next(const Schedule &s, double x_now, Track *tr);  // x one internal step on
  double normal(Track *tr);
  double evaluate(const Schedule &s, Track *tr, bool circular);

  Scenario scenario_;
  Track ws_, wd_, ti_;
  double t_s_ = 0.0;
  InflowState state_{};
};

}  // namespace sim

#endif
