// The plausibility checks (controller/core/plausibility.hpp) on synthetic frames of a three-turbine
// row: turbulent wind speeds, the power the DTU 10 MW makes in them, vanes around one direction,
// nacelles that follow the commands. Nominal: nothing flagged in 2000 steps. Each failure: the right
// turbine, the right fault, within its bound, and no other turbine; the reported status bits; reset.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <stdexcept>

#include "plausibility.hpp"
#include "test_check.h"

namespace {

constexpr int kN = 3;
constexpr double kDt = 5.0;

// A deterministic turbulent row (no RNG state shared with anything else).
struct SyntheticRow {
  lw_turbine turbine{};
  double ws[kN]{}, wd[kN]{}, yaw[kN]{}, heading[kN]{}, power[kN]{};
  int32_t status[kN]{};
  double command[kN]{};
  uint32_t lcg = 12345;
  SyntheticRow() { lw_turbine_dtu10mw(&turbine); }
  double noise() {  // uniform in [-1, 1)
    lcg = lcg * 1664525u + 1013904223u;
    return (lcg >> 8) / 8388608.0 - 1.0;
  }
  // Step k: the flow, then the nacelles turn towards the last command at up to rate * dt.
  void make(int k, const double *rate_factor = nullptr) {
    const double mean_ws[kN] = {10.0, 7.5, 7.0};
    for (int i = 0; i < kN; ++i) {
      ws[i] = mean_ws[i] + 0.6 * std::sin(0.07 * k + 1.3 * i) + 0.3 * noise();
      wd[i] = 270.0 + 2.0 * std::sin(0.01 * k) + 1.0 * noise();
      const double step = 0.5 * kDt * (rate_factor ? rate_factor[i] : 1.0);
      yaw[i] += std::fmax(-step, std::fmin(step, command[i] - yaw[i]));
      heading[i] = 270.0 + yaw[i];
      double ct = 0.0;
      lw_turbine_power_ct(&turbine, ws[i], yaw[i], &power[i], &ct);
      status[i] = 0;
    }
  }
  ctrl::MeasurementFrame frame(int k) const {
    ctrl::MeasurementFrame f;
    f.t_s = kDt * k;
    f.ws_mps = ws;
    f.wd_deg = wd;
    f.yaw_deg = yaw;
    f.heading_deg = heading;
    f.power_w = power;
    f.status = status;
    return f;
  }
};

ctrl::PlausibilityConfig config() {
  ctrl::PlausibilityConfig c;
  c.dt_s = kDt;
  return c;
}

// Runs `steps` steps; before each frame is handed over, `corrupt(k, row)` may change it. Commands
// sweep the turbines between -20 and 20 deg so the actuator check always has something to judge.
struct Result {
  uint32_t fault[kN];
  double first_t_s[kN];
};
Result run(int steps, const std::function<void(int, SyntheticRow &)> &corrupt,
           const double *rate_factor = nullptr, ctrl::PlausibilityMonitor *reuse = nullptr) {
  SyntheticRow row;
  ctrl::PlausibilityMonitor own(config(), row.turbine, kN);
  ctrl::PlausibilityMonitor &m = reuse ? *reuse : own;
  for (int k = 0; k < steps; ++k) {
    row.make(k, rate_factor);
    corrupt(k, row);
    m.update(row.frame(k), k > 0 ? row.command : nullptr);
    for (int i = 0; i < kN; ++i) row.command[i] = (k / 40) % 2 ? 20.0 - 5.0 * i : -20.0 + 5.0 * i;
  }
  Result r{};
  for (int i = 0; i < kN; ++i) {
    r.fault[i] = m.fault(i);
    r.first_t_s[i] = m.fault_t_s(i);
  }
  return r;
}

// Exactly turbine `who` flagged with `bits` (among possibly others), within `bound_s` of onset.
void expect_only(const char *name, const Result &r, int who, uint32_t bits, double onset_s, double bound_s) {
  std::printf("%-20s faults %u %u %u, turbine %d flagged after %.0f s\n", name, r.fault[0], r.fault[1], r.fault[2], who,
              r.first_t_s[who] - onset_s);
  for (int i = 0; i < kN; ++i) {
    if (i == who) {
      CHECK((r.fault[i] & bits) == bits);
      CHECK(r.first_t_s[i] >= onset_s && r.first_t_s[i] <= onset_s + bound_s);
    } else {
      CHECK(r.fault[i] == 0);
    }
  }
}

void test_nominal_no_false_alarm() {
  const Result r = run(2000, [](int, SyntheticRow &) {});
  for (int i = 0; i < kN; ++i) CHECK(r.fault[i] == 0 && std::isnan(r.first_t_s[i]));
}

// Turbine 0 in a steady free stream (no turbulence: the same wind, vane and power every step) while
// the wakes behind it move: not stuck, not silent.
void test_steady_free_stream_is_not_silent() {
  const Result r = run(400, [](int, SyntheticRow &row) {
    row.ws[0] = 10.0;
    row.wd[0] = 270.0;
    row.power[0] = 7.0e6;
  });
  for (int i = 0; i < kN; ++i) CHECK(r.fault[i] == 0);
}

void test_ws_power_inversion() {
  SyntheticRow row;
  ctrl::PlausibilityMonitor m(config(), row.turbine, kN);
  for (double ws : {5.0, 7.0, 9.5}) {
    for (double yaw : {0.0, 20.0}) {
      double p = 0.0, ct = 0.0;
      lw_turbine_power_ct(&row.turbine, ws, yaw, &p, &ct);
      CHECK_NEAR(m.ws_from_power(p, yaw), ws, 0.02);
    }
  }
  CHECK(std::isnan(m.ws_from_power(0.0, 0.0)));    // stopped: says nothing
  CHECK(std::isnan(m.ws_from_power(10.6e6, 0.0)));  // rated: any wind above
}

void test_sensor_failures() {
  const int onset = 200;
  const double t_on = kDt * onset;
  expect_only("anemometer stuck", run(400, [&](int k, SyntheticRow &r) {
                static double held = 0.0;
                if (k == onset) held = r.ws[1];
                if (k >= onset) r.ws[1] = held;
              }),
              1, ctrl::kFaultWsStuck, t_on, 30.0);
  SyntheticRow garbage_rng;
  expect_only("anemometer garbage", run(400, [&](int k, SyntheticRow &r) {
                if (k >= onset) r.ws[1] = 20.0 + 20.0 * garbage_rng.noise();
              }),
              1, ctrl::kFaultWsImplausible, t_on, 60.0);
  expect_only("anemometer noisy", run(400, [&](int k, SyntheticRow &r) {
                if (k >= onset) r.ws[1] += 3.0 * 1.7 * garbage_rng.noise();  // about 3 m/s std
              }),
              1, ctrl::kFaultWsImplausible, t_on, 120.0);
  expect_only("vane bias", run(400, [&](int k, SyntheticRow &r) {
                if (k >= onset) r.wd[1] += 10.0;
              }),
              1, ctrl::kFaultWdBias, t_on, 200.0);
  // A bias below the threshold is not a fault.
  const Result small = run(400, [&](int k, SyntheticRow &r) {
    if (k >= onset) r.wd[1] += 3.0;
  });
  for (int i = 0; i < kN; ++i) CHECK(small.fault[i] == 0);
}

void test_silent_and_trip() {
  const int onset = 200;
  const double t_on = kDt * onset;
  expect_only("silent", run(400, [&](int k, SyntheticRow &r) {
                static SyntheticRow frozen;
                if (k == onset) frozen = r;
                if (k >= onset) {
                  r.ws[2] = frozen.ws[2];
                  r.wd[2] = frozen.wd[2];
                  r.power[2] = frozen.power[2];
                  r.yaw[2] = frozen.yaw[2];
                  r.heading[2] = frozen.heading[2];
                }
              }),
              2, ctrl::kFaultSilent, t_on, 20.0);
  const Result trip = run(400, [&](int k, SyntheticRow &r) {
    if (k >= onset) r.power[0] = 0.0;
  });
  expect_only("trip", trip, 0, ctrl::kFaultTripped, t_on, 10.0);
  CHECK(!(trip.fault[0] & ctrl::kFaultWsBad));  // a stopped rotor's anemometer is not blamed
}

void test_actuators() {
  const int onset = 100;
  const double t_on = kDt * onset;
  // Stuck: the nacelle of turbine 0 stops turning at the onset.
  {
    SyntheticRow row;
    ctrl::PlausibilityMonitor m(config(), row.turbine, kN);
    double rate[kN] = {1, 1, 1};
    const Result r = run(onset, [](int, SyntheticRow &) {}, rate, &m);
    CHECK(r.fault[0] == 0);
    rate[0] = 0.0;
    // run() restarts the synthetic row; the monitor goes on (the same episode).
    const Result stuck = run(200, [](int, SyntheticRow &) {}, rate, &m);
    std::printf("yaw stuck            faults %u %u %u, follow ratio %.2f\n", stuck.fault[0], stuck.fault[1],
                stuck.fault[2], m.yaw_follow_ratio(0));
    CHECK(stuck.fault[0] == ctrl::kFaultYawActuator && stuck.fault[1] == 0 && stuck.fault[2] == 0);
    CHECK(m.yaw_stuck(0));
  }
  // Slow: it turns at a fifth of the rate: flagged, but not stuck.
  {
    const double rate[kN] = {0.2, 1, 1};
    SyntheticRow row;
    ctrl::PlausibilityMonitor m(config(), row.turbine, kN);
    // 190 steps: mid-way through a 40 deg turn (near its end a short step is followed in full).
    const Result slow = run(190, [](int, SyntheticRow &) {}, rate, &m);
    std::printf("yaw slow             faults %u %u %u, follow ratio %.2f, first %.0f s\n", slow.fault[0],
                slow.fault[1], slow.fault[2], m.yaw_follow_ratio(0), slow.first_t_s[0]);
    CHECK(slow.fault[0] == ctrl::kFaultYawActuator && slow.fault[1] == 0 && slow.fault[2] == 0);
    CHECK(slow.first_t_s[0] <= 4 * kDt);  // the first command asks for 20 deg: 3 short steps
    CHECK(!m.yaw_stuck(0));
    CHECK(m.yaw_follow_ratio(0) > 0.15 && m.yaw_follow_ratio(0) < 0.25);
  }
  (void)t_on;
}

void test_reported_status_and_reset() {
  SyntheticRow row;
  ctrl::PlausibilityMonitor m(config(), row.turbine, kN);
  row.make(0);
  row.status[1] = ctrl::kReportedTripped;
  row.status[2] = ctrl::kReportedWdFault;
  CHECK(m.update(row.frame(0), nullptr) != 0);
  CHECK(m.fault(0) == 0);
  CHECK(m.fault(1) == (ctrl::kFaultReported | ctrl::kFaultTripped));
  CHECK(m.fault(2) == (ctrl::kFaultReported | ctrl::kFaultWdBias));
  CHECK(m.fault_t_s(1) == 0.0);
  row.make(1);
  m.update(row.frame(1), row.command);  // latched: a healthy frame does not clear it
  CHECK(m.fault(1) & ctrl::kFaultTripped);
  m.reset();  // a new episode
  for (int i = 0; i < kN; ++i) CHECK(m.fault(i) == 0 && std::isnan(m.fault_t_s(i)));
}

void test_bad_config() {
  SyntheticRow row;
  ctrl::PlausibilityConfig c = config();
  c.ws_misses_needed = c.ws_window_steps + 1;
  bool threw = false;
  try {
    ctrl::PlausibilityMonitor m(c, row.turbine, kN);
  } catch (const std::invalid_argument &) {
    threw = true;
  }
  CHECK(threw);
}

}  // namespace

int main() {
  test_nominal_no_false_alarm();
  test_steady_free_stream_is_not_silent();
  test_ws_power_inversion();
  test_sensor_failures();
  test_silent_and_trip();
  test_actuators();
  test_reported_status_and_reset();
  test_bad_config();
  return TEST_RESULT();
}
