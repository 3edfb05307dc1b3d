// The farm simulator's core: actuator rate limit, determinism, particle spacing, the Hill-vortex
// wake path against DYNAMIKS, delays, symmetry and step-size independence. The row's powers against
// DYNAMIKS are tests/python/test_dynamiks_row3.py's (it reads the fixture).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "farm.hpp"
#include "test_check.h"

namespace {

sim::Scenario constant(double ws, double wd, double ti) {
  sim::Scenario s;
  std::string error;
  sim::parse_scenario("constant", sim::InflowState{ws, wd, ti}, &s, &error);
  return s;
}

// Mean powers over [burn_in, burn_in + duration] with fixed yaw offsets.
std::vector<double> mean_power(sim::FarmConfig cfg, const std::vector<double> &yaw, double wd, uint64_t seed,
                               double burn_in_s, double duration_s, std::vector<double> *ws_out = nullptr) {
  sim::Farm farm(cfg);
  std::string error;
  CHECK(farm.reset(seed, constant(10.0, wd, 0.07), yaw.data(), &error));
  const int n = farm.n_turbines();
  std::vector<double> sum(n, 0.0), ws(n, 0.0);
  std::vector<sim::TurbineTruth> truth(n);
  long samples = 0;
  const long steps = std::lround((burn_in_s + duration_s) / cfg.dt_s);
  for (long k = 0; k < steps; ++k) {
    CHECK(farm.set_yaw_command(yaw.data(), nullptr, &error));
    CHECK(farm.step(&error));
    if (farm.t_s() <= burn_in_s + 1e-9) continue;
    farm.turbine_truth(truth.data());
    for (int i = 0; i < n; ++i) {
      sum[i] += truth[i].power_w;
      ws[i] += truth[i].rotor_ws_mps;
    }
    ++samples;
  }
  for (int i = 0; i < n; ++i) {
    sum[i] /= static_cast<double>(samples);
    ws[i] /= static_cast<double>(samples);
  }
  if (ws_out) *ws_out = ws;
  return sum;
}

void test_actuator_rate_limit() {
  sim::FarmConfig cfg;
  cfg.ambient_turbulence = false;
  cfg.dt_s = 1.0;
  sim::Farm farm(cfg);
  std::string error;
  const double zero[3] = {0, 0, 0}, target[3] = {20, -10, 0};
  CHECK(farm.reset(1, constant(10, 270, 0.07), zero, &error));
  CHECK(farm.set_yaw_command(target, nullptr, &error));
  std::vector<sim::TurbineTruth> t(3);
  double previous = 0.0;
  double reached_at = -1.0;
  for (int k = 0; k < 80; ++k) {
    CHECK(farm.step(&error));
    farm.turbine_truth(t.data());
    CHECK(std::fabs(t[0].yaw_offset_deg - previous) <= 0.5 * 1.0 + 1e-6);  // <= 0.5 deg/s
    previous = t[0].yaw_offset_deg;
    if (reached_at < 0 && std::fabs(t[0].yaw_offset_deg - 20.0) < 0.05) reached_at = farm.t_s();
  }
  // 20 deg at 0.5 deg/s is 40 s, plus the actuator's final exponential approach.
  CHECK(reached_at >= 40.0 && reached_at <= 45.0);
  CHECK(std::fabs(t[1].yaw_offset_deg + 10.0) < 0.05);
  // Bad commands change nothing.
  const double bad[3] = {NAN, 0, 0}, far[3] = {95, 0, 0};
  CHECK(!farm.set_yaw_command(bad, nullptr, &error) && !error.empty());
  CHECK(!farm.set_yaw_command(far, nullptr, &error));
  CHECK(farm.step(&error));
  farm.turbine_truth(t.data());
  CHECK(std::fabs(t[0].yaw_offset_deg - 20.0) < 0.05);
}

void test_determinism() {
  sim::FarmConfig cfg;
  const std::vector<double> yaw = {20, 15, 0};
  auto run = [&](uint64_t seed) {
    sim::Farm farm(cfg);
    std::string error;
    CHECK(farm.reset(seed, constant(10, 270, 0.07), yaw.data(), &error));
    std::vector<double> trace;
    std::vector<sim::TurbineMeasurement> m(3);
    for (int k = 0; k < 60; ++k) {
      CHECK(farm.step(&error));
      farm.measurements(m.data());
      for (const auto &x : m) {
        trace.push_back(x.power_w);
        trace.push_back(x.ws_mps);
        trace.push_back(x.wd_deg);
      }
    }
    return trace;
  };
  const auto a = run(7), b = run(7), c = run(8);
  CHECK(a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
  CHECK(a != c);
  // The same within one farm object: an episode does not depend on the episodes before it.
  sim::Farm farm(cfg);
  auto episode = [&](uint64_t seed, int steps) {
    std::string error;
    CHECK(farm.reset(seed, constant(10, 270, 0.07), yaw.data(), &error));
    std::vector<double> trace;
    std::vector<sim::TurbineMeasurement> m(3);
    for (int k = 0; k < steps; ++k) {
      CHECK(farm.step(&error));
      farm.measurements(m.data());
      for (const auto &x : m) trace.push_back(x.ws_mps);
    }
    return trace;
  };
  const auto first = episode(7, 60);
  episode(9, 200);  // a longer, different episode in between (the particle pool grows)
  const auto again = episode(7, 60);
  CHECK(first.size() == again.size() && std::memcmp(first.data(), again.data(), first.size() * sizeof(double)) == 0);
  std::vector<double> fresh_ws;  // and equal to a fresh farm's (a holds power, ws, wd per turbine)
  for (size_t k = 1; k < a.size(); k += 3) fresh_ws.push_back(a[k]);
  CHECK(first == fresh_ws);
}

// DYNAMIKS 0.0.7 made steady (no fluctuations, TI 0.07 in the eddy viscosity), one DTU 10 MW yawed +20 deg
// at 10 m/s: its wake centre y/D at x/D downstream, tests/data/dynamiks_units.json "hill_vortex_yaw20"
// (the values in full; its 0.5 D station is left out: our path begins at the newest particle, beyond it).
struct HillStation {
  double x_over_d, y_over_d;
};
const HillStation kDynamiksHillPath[] = {
    {1, -0.09462525268622105},  {2, -0.18817382951373388}, {3, -0.27805202695836745},
    {4, -0.36483278780070255},  {5, -0.4504462612632746},  {6, -0.533194607553212},
    {7, -0.6115387629530762},   {8, -0.6848348368889057},  {10, -0.8153333663816146},
    {12, -0.9244505781426198}};
// README: "within 0.0025 D of DYNAMIKS's from 1 to 12 D" (measured 0.0022 D at 12 D, 0.0017 D at 10 D).
constexpr double kHillPathBoundD = 0.0025;

void test_particles_and_hill_path() {
  sim::FarmConfig cfg;
  cfg.x_m = {0.0};
  cfg.y_m = {0.0};
  cfg.ambient_turbulence = false;
  cfg.retire_margin_D = 14.0;
  cfg.dt_s = 1.0;
  sim::Farm farm(cfg);
  std::string error;
  const double yaw[1] = {20.0};
  CHECK(farm.reset(1, constant(10, 270, 0.07), yaw, &error));
  for (int k = 0; k < 400; ++k) CHECK(farm.step(&error));
  std::vector<double> down, cross;
  farm.wake_path(0, &down, &cross);
  CHECK(down.size() > 40);
  const double d = 178.3;
  // Spacing of released particles: 0.2 D of travel.
  for (size_t k = down.size() - 10; k + 1 < down.size(); ++k) CHECK(std::fabs((down[k] - down[k + 1]) - 0.2 * d) < 0.02 * d);
  auto centre_at = [&](double x_D) {
    for (size_t k = 0; k + 1 < down.size(); ++k) {
      const double x0 = down[k + 1] / d, x1 = down[k] / d;  // newer particle is nearer the rotor
      if (x_D >= x0 && x_D <= x1) return (cross[k + 1] + (x_D - x0) / (x1 - x0) * (cross[k] - cross[k + 1])) / d;
    }
    return std::nan("");
  };
  double worst = 0.0;
  for (const HillStation &s : kDynamiksHillPath) {
    const double y = centre_at(s.x_over_d);
    std::printf("hill path: x/D %4.1f  y/D %.5f, DYNAMIKS %.5f (%+.5f)\n", s.x_over_d, y, s.y_over_d, y - s.y_over_d);
    CHECK(std::isfinite(y));
    worst = std::max(worst, std::fabs(y - s.y_over_d));
  }
  std::printf("hill path: worst |y - y_DYNAMIKS| %.5f D (bound %.3f D)\n", worst, kHillPathBoundD);
  CHECK(worst <= kHillPathBoundD);
}

void test_symmetry_and_step_size() {
  sim::FarmConfig cfg;
  const auto plus = mean_power(cfg, {20, 15, 0}, 270, 3, 300, 600);
  const auto minus = mean_power(cfg, {-20, -15, 0}, 270, 3, 300, 600);
  const double farm_plus = plus[0] + plus[1] + plus[2], farm_minus = minus[0] + minus[1] + minus[2];
  std::printf("+yaw farm %.3f MW, -yaw farm %.3f MW\n", farm_plus * 1e-6, farm_minus * 1e-6);
  CHECK(std::fabs(farm_plus / farm_minus - 1.0) < 0.06);  // within turbulence noise (one seed)
  // Same turbulence (same seed), 5 s and 1 s output steps: the means over 1000 s agree within 1 %.
  sim::FarmConfig five;
  const auto p5 = mean_power(five, {20, 15, 0}, 270, 1, 300, 1000);
  sim::FarmConfig one;
  one.dt_s = 1.0;
  const auto p1 = mean_power(one, {20, 15, 0}, 270, 1, 300, 1000);
  for (int i = 0; i < 3; ++i) {
    std::printf("dt 5 s vs 1 s: turbine %d %.4f vs %.4f MW\n", i, p5[i] * 1e-6, p1[i] * 1e-6);
    CHECK(std::fabs(p5[i] / p1[i] - 1.0) < 0.01);
  }
}

void test_delay() {
  // A yaw step on turbine 0 changes turbine 1's inflow only after the advection time of the near wake:
  // README "reaches the next rotor after 122 s (5 D at 10 m/s is 89 s)"; checked to the 1 s step.
  sim::FarmConfig cfg;
  cfg.ambient_turbulence = false;
  cfg.dt_s = 1.0;
  sim::Farm farm(cfg);
  std::string error;
  double yaw[3] = {0, 0, 0};
  CHECK(farm.reset(1, constant(10, 270, 0.07), yaw, &error));
  for (int k = 0; k < 400; ++k) CHECK(farm.step(&error));
  std::vector<sim::TurbineTruth> t(3);
  farm.turbine_truth(t.data());
  const double ws_before = t[1].rotor_ws_mps;
  yaw[0] = 25.0;
  CHECK(farm.set_yaw_command(yaw, nullptr, &error));
  const double t0 = farm.t_s();
  double first_change = -1.0;
  for (int k = 0; k < 300; ++k) {
    CHECK(farm.step(&error));
    farm.turbine_truth(t.data());
    if (first_change < 0 && std::fabs(t[1].rotor_ws_mps - ws_before) > 0.02) first_change = farm.t_s() - t0;
  }
  const double advection_s = 5.0 * 178.3 / 10.0;
  std::printf("yaw step reaches turbine 1 after %.0f s (5 D / U = %.0f s)\n", first_change, advection_s);
  CHECK(std::fabs(first_change - 122.0) <= 1.0);
}

}  // namespace

int main() {
  test_actuator_rate_limit();
  test_determinism();
  test_particles_and_hill_path();
  test_delay();
  test_symmetry_and_step_size();
  return TEST_RESULT();
}
