// The MPC allocates nothing in a solve at 80 turbines (Horns Rev 1, V80), DIRECT's search
// included: everything is sized by the constructor.
#include <cstdio>
#include <random>
#include <vector>

#include "alloc_counter.h"
#include "mpc.hpp"
#include "test_check.h"

namespace {

void test_no_allocation_in_a_solve_at_80_turbines() {
  ctrl::MpcConfig cfg;
  CHECK(lw_turbine_by_name("v80", &cfg.turbine) == LW_OK);
  std::vector<double> x(80), y(80);
  int n = 0;
  CHECK(lw_layout_by_name("hornsrev1", cfg.turbine.diameter_m, 80, &n, x.data(), y.data()) == LW_OK && n == 80);
  cfg.evals_per_turbine = 10;  // the allocations, not the plan's quality
  ctrl::Mpc mpc(cfg, x, y);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> wd(0, 360), ws(7, 12), ti(0.05, 0.12), yaw(-25, 25);
  std::vector<double> yaw0(80), history(80);
  long allocations = 0;
  int solves = 0, evaluations = 0;
  for (int s = 0; s < 4; ++s) {
    for (double &v : history) v = yaw(rng);
    CHECK(mpc.push_history(history.data()));  // a history of its own yaws, as in the loop
    for (double &v : yaw0) v = yaw(rng);
    const ctrl::Inflow inflow{ws(rng), wd(rng), ti(rng)};
    g_allocations = 0;
    g_counting = 1;
    const ctrl::Mpc::Solve r = mpc.solve(inflow, yaw0.data());
    g_counting = 0;
    CHECK(r.ok && r.j_opt >= r.j_hold * (1 - 1e-12));
    allocations += g_allocations;
    evaluations += r.evaluations;
    ++solves;
  }
  // The counter is in effect (else the zero below would prove nothing).
  g_allocations = 0;
  g_counting = 1;
  std::vector<double> *probe = new std::vector<double>(8);
  g_counting = 0;
  delete probe;
  CHECK(g_allocations >= 1);
  std::printf("80 turbines: %d solves, %d objective evaluations, %ld allocations\n", solves, evaluations, allocations);
  CHECK(evaluations > 0);
  CHECK(allocations == 0);
}

}  // namespace

int main() {
  test_no_allocation_in_a_solve_at_80_turbines();
  return TEST_RESULT();
}
