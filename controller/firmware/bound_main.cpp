// wakesteer-fw-units: the units of work an MPC decision is made of, each run between the
// instruction counter's markers (tools/firmware/insn_count.c under qemu-aarch64), so that the
// worst case of a decision can be put together from the loop bounds of the code:
//   a solve = for each of the n turbines: begin_turbine (its inputs, reach sets, receiver sums),
//             at most evals_per_turbine + 1 objective evaluations (DIRECT's budget and the hold
//             plan), DIRECT's own bookkeeping for that budget, and the update of the plan's sums;
// the tool measures the largest of each unit over seeded random inputs and prints one line per
// marked measurement, "<unit> <turbine>", in the order the counter writes its lines.
// Options: the controller's (--layout, --turbine, --model, --policy FILE: also the policy's
// inference); --samples N (default 24); --solve-samples N: whole solves too, for comparison (2).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "mpc.hpp"
#include "policy.h"
#include "policy_file.h"
#include "server.hpp"

extern "C" {
// The counter's markers (the same names as controller/firmware/monitor.c's; a program has one set).
__attribute__((noinline, used, visibility("default"))) void wakesteer_monitor_handle_begin(void) {
  __asm__ volatile("" ::: "memory");
}
__attribute__((noinline, used, visibility("default"))) void wakesteer_monitor_handle_end_decision(void) {
  __asm__ volatile("nop" ::: "memory");
}
__attribute__((noinline, used, visibility("default"))) void wakesteer_monitor_handle_end_other(void) {
  __asm__ volatile("nop\n nop" ::: "memory");
}
}

namespace {

// A fixed-seed generator: the same inputs on every machine.
struct Lcg {
  unsigned long long state = 0x2545F4914F6CDD1DULL;
  double uniform(double lo, double hi) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * static_cast<double>(state >> 11) / 9007199254740992.0;
  }
};

constexpr int kTurbinesPerSample = 8;

void label(const char *unit, int turbine) { std::printf("%s %d\n", unit, turbine); }

double direct_test_objective(const double *x, void *data) {
  const double *c = static_cast<const double *>(data);
  return -((x[0] - c[0]) * (x[0] - c[0]) + (x[1] - c[1]) * (x[1] - c[1]));
}

}  // namespace

int main(int argc, char **argv) {
  int samples = 24, solve_samples = 2;
  std::vector<char *> args{argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--samples") == 0 && i + 1 < argc) {
      samples = std::atoi(argv[++i]);
    } else if (std::strcmp(argv[i], "--solve-samples") == 0 && i + 1 < argc) {
      solve_samples = std::atoi(argv[++i]);
    } else {
      args.push_back(argv[i]);
    }
  }
  ctrl::ControllerOptions options;
  std::string error;
  options.mode = "mpc-ideal";
  if (samples < 1 || !ctrl::parse_controller_options(static_cast<int>(args.size()), args.data(), &options, &error)) {
    std::fprintf(stderr, "wakesteer-fw-units: %s\n", samples < 1 ? "--samples must be >= 1" : error.c_str());
    return 2;
  }
  const ctrl::ControlConfig cc = ctrl::control_config(options);
  ctrl::MpcConfig mc = cc.mpc;  // as the control law sets it (control.cpp)
  mc.dt_s = cc.dt_s;
  mc.yaw_limit_deg = cc.yaw_limit_deg;
  mc.yaw_rate_max_deg_s = cc.yaw_rate_max_deg_s;
  mc.turbine = cc.turbine;
  ctrl::Mpc mpc(mc, cc.x_m, cc.y_m);
  const int n = mpc.n_turbines();
  std::printf("turbines %d evals_per_turbine %d steps %d\n", n, mc.evals_per_turbine, mpc.n_steps());
  std::vector<double> yaw0(n), o(2 * static_cast<size_t>(n));
  Lcg rng;
  for (int s = 0; s < samples; ++s) {
    const ctrl::Inflow inflow{rng.uniform(7.0, 13.0), rng.uniform(0.0, 360.0), rng.uniform(0.04, 0.12)};
    for (int i = 0; i < n; ++i) yaw0[i] = rng.uniform(-25.0, 25.0);
    for (int i = 0; i < n; ++i) {
      double lo, hi;
      mpc.o1_bounds(i, &lo, &hi);
      o[2 * i] = rng.uniform(lo, hi);
      o[2 * i + 1] = rng.uniform(0.0, 1.0);
    }
    double j = 0.0;
    label("cost", -1);
    wakesteer_monitor_handle_begin();
    mpc.cost(inflow, yaw0.data(), o.data(), &j);
    wakesteer_monitor_handle_end_decision();
    // a few turbines a sample, in turn: every turbine over the samples (24 x 8 >= 80, Horns Rev 1)
    for (int k = 0; k < std::min(n, kTurbinesPerSample); ++k) {
      const int t = (s * kTurbinesPerSample + k) % n;
      label("begin_turbine", t);
      wakesteer_monitor_handle_begin();
      mpc.begin_turbine(inflow, yaw0.data(), o.data(), t);
      wakesteer_monitor_handle_end_decision();
      double lo, hi;
      mpc.o1_bounds(t, &lo, &hi);
      const double o1 = rng.uniform(lo, hi), o2 = rng.uniform(0.0, 1.0);
      label("objective", t);
      wakesteer_monitor_handle_begin();
      mpc.turbine_objective(t, o1, o2);
      wakesteer_monitor_handle_end_decision();
    }
    if (s >= solve_samples) continue;
    label("solve", -1);
    wakesteer_monitor_handle_begin();
    const ctrl::Mpc::Solve solved = mpc.solve(inflow, yaw0.data());
    wakesteer_monitor_handle_end_decision();
    std::printf("solve_evaluations %d\n", solved.evaluations);
  }
  // DIRECT's bookkeeping for one turbine's budget, on an objective that costs next to nothing.
  ctrl::Direct direct(2, mc.evals_per_turbine);
  const double lb[2] = {0.0, 0.0}, ub[2] = {1.0, 1.0};
  for (int s = 0; s < samples; ++s) {
    double centre[2] = {rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0)};
    double x[2] = {rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0)}, best = 0.0;
    label("direct", -1);
    wakesteer_monitor_handle_begin();
    direct.maximise(direct_test_objective, centre, lb, ub, x, &best);
    wakesteer_monitor_handle_end_decision();
  }
  // The policy of mpc-policy (--policy FILE), evaluated at every solve: fixed layer sizes.
  if (!options.policy_path.empty()) {
    static policy_storage_t storage;
    char err[256];
    if (policy_load_file(options.policy_path.c_str(), &storage, err, sizeof err) != POLICY_OK) {
      std::fprintf(stderr, "wakesteer-fw-units: %s\n", err);
      return 2;
    }
    std::vector<double> obs(storage.policy.obs_dim), action(storage.policy.act_dim);
    for (int s = 0; s < samples; ++s) {
      for (double &v : obs) v = rng.uniform(-1.0, 1.0);
      label("policy", -1);
      wakesteer_monitor_handle_begin();
      policy_act_d(&storage.policy, obs.data(), action.data());
      wakesteer_monitor_handle_end_decision();
    }
  }
  return 0;
}
