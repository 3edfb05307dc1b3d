// The MPC allocates nothing in a solve at 80 turbines (Horns Rev 1, V80): everything is
// sized by the constructor. NLopt's DIRECT allocates its work arrays inside nlopt_optimize (counted
// apart); the linker's --wrap routes the core's calls to NLopt through the wrappers below, which stop
// the count inside NLopt but count again inside the objective, the MPC's own code.
#include <nlopt.h>

#include <cstdio>
#include <random>
#include <vector>

#include "alloc_counter.h"
#include "mpc.hpp"
#include "test_check.h"

extern "C" {
nlopt_result __real_nlopt_optimize(nlopt_opt opt, double *x, double *opt_f);
nlopt_result __real_nlopt_set_max_objective(nlopt_opt opt, nlopt_func f, void *f_data);

static nlopt_func g_objective = nullptr;
static void *g_objective_data = nullptr;

static double counted_objective(unsigned n, const double *x, double *grad, void *) {
  const int outside = g_counting;
  g_counting = 1;  // the MPC's objective: counted
  const double value = g_objective(n, x, grad, g_objective_data);
  g_counting = outside;
  return value;
}

nlopt_result __wrap_nlopt_set_max_objective(nlopt_opt opt, nlopt_func f, void *f_data) {
  g_objective = f;
  g_objective_data = f_data;
  return __real_nlopt_set_max_objective(opt, counted_objective, nullptr);
}

nlopt_result __wrap_nlopt_optimize(nlopt_opt opt, double *x, double *opt_f) {
  const int outside = g_counting;
  g_counting = 0;  // NLopt's own work arrays (the objective inside counts again)
  const nlopt_result rc = __real_nlopt_optimize(opt, x, opt_f);
  g_counting = outside;
  return rc;
}
}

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
  // The counter and the wrappers are in effect (else the zero below would prove nothing).
  g_allocations = 0;
  g_counting = 1;
  std::vector<double> *probe = new std::vector<double>(8);
  g_counting = 0;
  delete probe;
  CHECK(g_allocations >= 1 && g_objective != nullptr);
  std::printf("80 turbines: %d solves, %d objective evaluations, %ld allocations by the MPC (NLopt's apart)\n", solves,
              evaluations, allocations);
  CHECK(evaluations > 0);
  CHECK(allocations == 0);
}

}  // namespace

int main() {
  test_no_allocation_in_a_solve_at_80_turbines();
  return TEST_RESULT();
}
