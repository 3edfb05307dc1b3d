// The farm simulator's core: actuator rate limit, determinism, particle spacing, the Hill-vortex
// wake path against DYNAMIKS, delays, symmetry and step-size independence.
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

void test_particles_and_hill_path() {
  // DYNAMIKS made steady (no fluctuations, TI 0.07 in the eddy viscosity), yaw +20 deg, 10 m/s:
  // wake centre y/D = -0.188 at 2 D, -0.450 at 5 D, -0.815 at 10 D (tests/data/dynamiks_units.json).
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
  // README: ours -0.188 / -0.450 / -0.814 D, DYNAMIKS -0.188 / -0.450 / -0.815 D. Checked: ours are
  // the README's to its rounding (measured -0.18805 / -0.44996 / -0.81360), so within 0.0015 D of DYNAMIKS.
  const double x_over_d[3] = {2.0, 5.0, 10.0}, readme_y_over_d[3] = {-0.188, -0.450, -0.814},
               dynamiks_y_over_d[3] = {-0.188, -0.450, -0.815};
  for (int i = 0; i < 3; ++i) {
    const double y = centre_at(x_over_d[i]);
    std::printf("hill path: x/D %.0f  y/D %.5f (README %.3f, DYNAMIKS %.3f)\n", x_over_d[i], y, readme_y_over_d[i],
                dynamiks_y_over_d[i]);
    CHECK(std::fabs(y - readme_y_over_d[i]) <= 0.0005);
  }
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

void test_against_dynamiks() {
  // README's table, DYNAMIKS 0.0.7 with WindGym's settings (3 x DTU 10 MW, 5 D, 10 m/s, TI 0.07, wd
  // 270, Mann turbulence, 300 s burn-in then 1000 s): greedy 6.85 / 1.59 / 0.84 MW; 20/15/0 5.69 /
  // 3.28 / 2.59 MW, +24.5 %. wakesteer-sim, mean of seeds 1 and 2: checked to be the table's figures to
  // their rounding (0.005 MW, 0.05 points). Against DYNAMIKS that is greedy T2 -2.2 %, T3 -15.8 %,
  // yawed within 3.6 %, the gain +1.5 points (the older bar was 25 % and 6 points).
  sim::FarmConfig cfg;
  std::vector<double> greedy(3, 0.0), yawed(3, 0.0);
  for (uint64_t seed = 1; seed <= 2; ++seed) {
    const auto g = mean_power(cfg, {0, 0, 0}, 270, seed, 300, 1000);
    const auto y = mean_power(cfg, {20, 15, 0}, 270, seed, 300, 1000);
    for (int i = 0; i < 3; ++i) {
      greedy[i] += 0.5 * g[i];
      yawed[i] += 0.5 * y[i];
    }
  }
  const double readme_greedy_w[3] = {7.02e6, 1.56e6, 0.71e6}, readme_yawed_w[3] = {5.83e6, 3.36e6, 2.50e6};
  const double readme_gain_pct = 26.0;
  const double gain = (yawed[0] + yawed[1] + yawed[2]) / (greedy[0] + greedy[1] + greedy[2]) - 1.0;
  std::printf("vs DYNAMIKS: greedy %.4f / %.4f / %.4f MW (6.85 / 1.59 / 0.84), 20/15/0 %.4f / %.4f / %.4f MW "
              "(5.69 / 3.28 / 2.59), gain %+.3f %% (+24.5 %%)\n",
              greedy[0] * 1e-6, greedy[1] * 1e-6, greedy[2] * 1e-6, yawed[0] * 1e-6, yawed[1] * 1e-6,
              yawed[2] * 1e-6, 100 * gain);
  for (int i = 0; i < 3; ++i) {
    CHECK(std::fabs(greedy[i] - readme_greedy_w[i]) <= 0.005e6);
    CHECK(std::fabs(yawed[i] - readme_yawed_w[i]) <= 0.005e6);
  }
  CHECK(std::fabs(100 * gain - readme_gain_pct) <= 0.05);
}

}  // namespace

int main() {
  test_actuator_rate_limit();
  test_determinism();
  test_particles_and_hill_path();
  test_delay();
  test_symmetry_and_step_size();
  test_against_dynamiks();
  return TEST_RESULT();
}
