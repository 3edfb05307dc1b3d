// The MPC core: basis function and penalty, the hold cost, the paper's case optimum, solution
// quality against a dense grid search of the same sequential problem; for large farms
// the incremental sub-problem cost against the full cost and the reach sets against the full
// evaluation (the solve's allocations: test_mpc_alloc.cpp).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "mpc.hpp"
#include "test_check.h"

namespace {

const std::vector<double> kRowX = {0.0, 891.5, 1783.0}, kRowY = {0.0, 0.0, 0.0};

void test_basis_and_penalty() {
  ctrl::Mpc mpc(ctrl::MpcConfig{}, kRowX, kRowY);
  CHECK_NEAR(mpc.psi_deg(0.5, 0.3, 250.0), 0.0, 0.0);      // o1 = 1/2: hold
  CHECK_NEAR(mpc.psi_deg(1.0, 0.0, 0.0), 0.0, 1e-12);      // full ramp starts at once...
  CHECK_NEAR(mpc.psi_deg(1.0, 0.0, 50.0), 25.0, 1e-12);    // ... at 0.5 deg/s
  CHECK_NEAR(mpc.psi_deg(1.0, 0.0, 400.0), 50.0, 1e-12);   // and ends at r_max t_ah = 50 deg
  CHECK_NEAR(mpc.psi_deg(0.0, 0.0, 400.0), -50.0, 1e-12);
  // o1 = 0.7: a 40 s ramp to +20 deg starting at t_sn t_ah = o2 (1 - 0.4) 100 s = 30 s for o2 = 0.5.
  CHECK_NEAR(mpc.psi_deg(0.7, 0.5, 30.0), 0.0, 1e-12);
  CHECK_NEAR(mpc.psi_deg(0.7, 0.5, 50.0), 10.0, 1e-12);
  CHECK_NEAR(mpc.psi_deg(0.7, 0.5, 70.0), 20.0, 1e-12);
  CHECK_NEAR(mpc.psi_deg(0.7, 0.5, 300.0), 20.0, 1e-12);
  CHECK_NEAR(mpc.omega(0.0), 1.0, 1e-12);
  CHECK_NEAR(mpc.omega(33.0), 0.5, 1e-12);                 // at the limit: sigma(0) = 1/2
  CHECK(mpc.omega(40.0) < 1e-5 && mpc.omega(-40.0) < 1e-5);
  CHECK(mpc.omega(25.0) > 0.999);
}

void test_hold_cost_and_paper_optimum() {
  ctrl::MpcConfig cfg;
  cfg.model = "bastankhah-jimenez";
  ctrl::Mpc mpc(cfg, kRowX, kRowY);
  const double zero[3] = {0, 0, 0}, hold[6] = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
  double j = 0;
  CHECK(mpc.cost({10, 265, 0.07}, zero, hold, &j));
  CHECK_NEAR(j, 13578579.66 * 500.0, 1e3);  // the steady farm power (PyWake) over 500 s: 6.789 GJ
  // The paper's stack rebuilt here: optimum 7.98 GJ (+17.5 %), yaw settling near -13/-17/0 deg.
  const ctrl::Mpc::Solve s = mpc.solve({10, 265, 0.07}, zero);
  CHECK(s.ok);
  std::printf("wd 265: J hold %.4f GJ, J opt %.4f GJ (%+.2f %%), yaw %.1f / %.1f / %.1f deg, %d evaluations\n",
              s.j_hold * 1e-9, s.j_opt * 1e-9, 100 * (s.j_opt / s.j_hold - 1), mpc.planned_yaw_deg(0, 500),
              mpc.planned_yaw_deg(1, 500), mpc.planned_yaw_deg(2, 500), s.evaluations);
  CHECK(s.j_opt / s.j_hold - 1.0 > 0.165);
  CHECK(std::fabs(mpc.planned_yaw_deg(0, 500) + 13.0) < 3.0);
  CHECK(std::fabs(mpc.planned_yaw_deg(1, 500) + 17.0) < 3.0);
  CHECK(std::fabs(mpc.planned_yaw_deg(2, 500)) < 3.0);
  // Invalid input: no cost.
  const double bad_yaw[3] = {NAN, 0, 0}, bad_o[6] = {1.2, 0.5, 0.5, 0.5, 0.5, 0.5};
  CHECK(!mpc.cost({10, 265, 0.07}, bad_yaw, hold, &j));
  CHECK(!mpc.cost({10, 265, 0.07}, zero, bad_o, &j));
  CHECK(!mpc.cost({-1, 265, 0.07}, zero, hold, &j));
}

// For each turbine's sub-problem of the back-to-front pass, DIRECT's best value is within 0.13 % of
// the best point of a dense 61 x 21 grid over the same bounds, the others at the plan they had at
// that moment (README: "each sub-problem within 0.13 % of a 61 x 21 grid"; measured 0.121 %).
void test_quality_against_grid() {
  constexpr double kMaxGapToGrid = 0.0013;
  ctrl::Mpc mpc(ctrl::MpcConfig{}, kRowX, kRowY);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> wd(260, 280), yaw(-20, 20), ws(8, 12), ti(0.05, 0.1);
  double worst = 0.0;
  int n_subproblems = 0;
  for (int trial = 0; trial < 6; ++trial) {
    const ctrl::Inflow in{ws(rng), wd(rng), ti(rng)};
    const double yaw0[3] = {yaw(rng), yaw(rng), 0.0};
    const ctrl::Mpc::Solve s = mpc.solve(in, yaw0);
    CHECK(s.ok && s.j_opt >= s.j_hold * (1 - 1e-12));
    const std::vector<double> plan = mpc.plan();
    // At wd 260-280 the downwind order is 0, 1, 2: turbine 2 is optimised first, 0 last. When turbine
    // j's sub-problem ran, the turbines downstream of it had their final plan, those upstream still
    // held (0.5, 0.5).
    for (int j = 2; j >= 0; --j) {
      std::vector<double> plan_then = plan;
      for (int k = 0; k < j; ++k) plan_then[2 * k] = plan_then[2 * k + 1] = 0.5;
      CHECK(mpc.begin_turbine(in, yaw0, plan_then.data(), j));
      const double found = mpc.turbine_objective(j, plan[2 * j], plan[2 * j + 1]);
      double lo, hi, best = 0.0;
      mpc.o1_bounds(j, &lo, &hi);
      for (int a = 0; a <= 60; ++a)
        for (int b = 0; b <= 20; ++b)
          best = std::max(best, mpc.turbine_objective(j, lo + (hi - lo) * a / 60.0, b / 20.0));
      const double gap = (best - found) / best;
      worst = std::max(worst, gap);
      CHECK(gap < kMaxGapToGrid);
      ++n_subproblems;
    }
  }
  std::printf("worst DIRECT gap to a 61 x 21 grid over %d sub-problems: %.3f %%\n", n_subproblems, 100 * worst);
}

// A tripped turbine out of service: the cost counts no power of it and no wake from it, so turbine 1
// makes what a free-stream turbine does; a frozen turbine keeps its hold plan; both clear again.
void test_out_of_service_and_frozen() {
  ctrl::Mpc mpc(ctrl::MpcConfig{}, kRowX, kRowY);
  const double zero[3] = {0, 0, 0}, hold[6] = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
  double j_all = 0, j_out = 0, j_back = 0;
  CHECK(mpc.cost({10, 265, 0.07}, zero, hold, &j_all));
  const unsigned char out0[3] = {1, 0, 0};
  mpc.set_out_of_service(out0);
  mpc.set_frozen(out0);
  CHECK(mpc.cost({10, 265, 0.07}, zero, hold, &j_out));
  std::printf("hold cost: all in service %.4f GJ, turbine 0 out %.4f GJ\n", j_all * 1e-9, j_out * 1e-9);
  CHECK(j_out < j_all - 1e9 && j_out > 0.5 * j_all);  // T0's ~10 MW x 500 s gone, T1 gains some back
  const ctrl::Mpc::Solve s = mpc.solve({10, 265, 0.07}, zero);
  CHECK(s.ok && s.j_opt >= s.j_hold);
  CHECK(mpc.plan()[0] == 0.5 && mpc.plan()[1] == 0.5);  // frozen: held
  CHECK(mpc.planned_yaw_deg(1, 500) < -5.0);             // turbine 1 steers for turbine 2
  mpc.set_out_of_service(nullptr);
  mpc.set_frozen(nullptr);
  CHECK(mpc.cost({10, 265, 0.07}, zero, hold, &j_back));
  CHECK(j_back == j_all);
}

// The MPC's model is the farm's turbine type (--turbine): the hold cost of the V80 row is the V80's
// steady farm power over the horizon (omega(0) = 1 to 1e-15), not the DTU 10 MW's.
void test_turbine_type() {
  ctrl::MpcConfig cfg;
  CHECK(lw_turbine_by_name("v80", &cfg.turbine) == LW_OK);
  const std::vector<double> x = {0.0, 400.0, 800.0}, y = {0.0, 0.0, 0.0};
  ctrl::Mpc v80(cfg, x, y);
  const double zero[3] = {0, 0, 0}, hold[6] = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
  double j = 0;
  CHECK(v80.cost({10, 270, 0.07}, zero, hold, &j));
  lw_model_config model;
  CHECK(lw_model_config_by_name(cfg.model.c_str(), &model) == LW_OK);
  lw_context *ctx = lw_context_create(3, &cfg.turbine, &model, nullptr);
  CHECK(ctx && lw_set_layout(ctx, 3, x.data(), y.data()) == LW_OK);
  double power_w[3] = {0, 0, 0};
  const lw_inflow inflow{10, 270, 0.07};
  const lw_farm_result result{nullptr, nullptr, nullptr, power_w};
  CHECK(lw_evaluate(ctx, &inflow, zero, &result) == LW_OK);
  lw_context_destroy(ctx);
  CHECK_NEAR(power_w[0], 1341000.0, 1e-6);  // the V80's table at 10 m/s
  const double j_steady = cfg.horizon_s * (power_w[0] + power_w[1] + power_w[2]);
  std::printf("V80 row hold cost %.6f GJ, its steady power over the horizon %.6f GJ\n", j * 1e-9, j_steady * 1e-9);
  CHECK(std::fabs(j / j_steady - 1.0) < 1e-12);
  ctrl::Mpc dtu(ctrl::MpcConfig{}, x, y);  // diameter 0: the DTU 10 MW, whose power is another
  double j_dtu = 0;
  CHECK(dtu.cost({10, 270, 0.07}, zero, hold, &j_dtu) && j_dtu > 3.0 * j);
}

// A random farm of rows x cols turbines: a grid 4-8 D apart, each turbine moved by up to 1 D.
void random_farm(std::mt19937_64 &rng, int rows, int cols, double diameter_m, std::vector<double> *x,
                 std::vector<double> *y) {
  std::uniform_real_distribution<double> spacing(4.0, 8.0), jitter(-1.0, 1.0);
  const double dx = spacing(rng) * diameter_m, dy = spacing(rng) * diameter_m;
  x->clear();
  y->clear();
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      x->push_back(c * dx + jitter(rng) * diameter_m);
      y->push_back(r * dy + jitter(rng) * diameter_m);
    }
}

// A random case: inflow anywhere on the rose, starting yaws, and a plan within each turbine's bounds.
struct RandomCase {
  ctrl::Inflow inflow;
  std::vector<double> yaw0, o;
};
RandomCase random_case(std::mt19937_64 &rng, ctrl::Mpc &mpc) {
  const int n = mpc.n_turbines();
  std::uniform_real_distribution<double> wd(0, 360), ws(6, 12), ti(0.04, 0.15), yaw(-20, 20), unit(0, 1);
  RandomCase c{{ws(rng), wd(rng), ti(rng)}, std::vector<double>(n), std::vector<double>(2 * n, 0.5)};
  for (double &v : c.yaw0) v = yaw(rng);
  double j = 0;
  CHECK(mpc.cost(c.inflow, c.yaw0.data(), c.o.data(), &j));  // sets yaw0 for o1_bounds()
  for (int i = 0; i < n; ++i) {
    double lo, hi;
    mpc.o1_bounds(i, &lo, &hi);
    c.o[2 * i] = lo + (hi - lo) * unit(rng);
    c.o[2 * i + 1] = unit(rng);
  }
  return c;
}

// Turbine j's sub-problem cost (the receivers of R(j) re-evaluated from saved states, the others'
// sums kept) against the full cost of the same plan, and a solve's J against the full cost of its
// plan, on random 16- and 80-turbine farms: bitwise equal (README, docs/results/farms.md), the wakes the
// reach tolerance (1e-12 of ws) leaves out being below the sums' round-off.
void test_incremental_cost_equals_full_cost() {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> unit(0, 1);
  double worst = 0.0;
  int compared = 0;
  for (const int rows : {4, 8}) {
    std::vector<double> x, y;
    random_farm(rng, rows, rows == 4 ? 4 : 10, 178.3, &x, &y);
    ctrl::MpcConfig cfg;
    cfg.evals_per_turbine = 8;  // the solve's J bookkeeping, not its quality
    ctrl::Mpc mpc(cfg, x, y);
    const int n = mpc.n_turbines();
    for (int trial = 0; trial < (n > 20 ? 1 : 4); ++trial) {
      const RandomCase c = random_case(rng, mpc);
      for (int pick = 0; pick < 3; ++pick) {
        const int j = static_cast<int>(unit(rng) * n) % n;
        CHECK(mpc.begin_turbine(c.inflow, c.yaw0.data(), c.o.data(), j));
        double lo, hi, o1[3], o2[3], sub[3];
        mpc.o1_bounds(j, &lo, &hi);
        for (int t = 0; t < 3; ++t) {
          o1[t] = lo + (hi - lo) * unit(rng);
          o2[t] = unit(rng);
          sub[t] = mpc.turbine_objective(j, o1[t], o2[t]);
        }
        for (int t = 0; t < 3; ++t) {
          std::vector<double> o = c.o;
          o[2 * j] = o1[t];
          o[2 * j + 1] = o2[t];
          double full = 0;
          CHECK(mpc.cost(c.inflow, c.yaw0.data(), o.data(), &full));
          worst = std::max(worst, std::fabs(sub[t] - full) / full);
          ++compared;
        }
      }
      const ctrl::Mpc::Solve s = mpc.solve(c.inflow, c.yaw0.data());
      const std::vector<double> hold(2 * n, 0.5);
      double full_opt = 0, full_hold = 0;
      CHECK(s.ok && mpc.cost(c.inflow, c.yaw0.data(), mpc.plan().data(), &full_opt));
      CHECK(mpc.cost(c.inflow, c.yaw0.data(), hold.data(), &full_hold));
      worst = std::max({worst, std::fabs(s.j_opt - full_opt) / full_opt, std::fabs(s.j_hold - full_hold) / full_hold});
      compared += 2;
    }
  }
  std::printf("incremental vs full cost, %d comparisons on 16 and 80 turbines: worst %.2e relative\n", compared, worst);
  CHECK(worst == 0.0);
}

// The reach sets are conservative: a turbine outside R(j) gets no change of its power at any step
// when j's plan changes (the full evaluation, every wake counted), not by a bit: the wakes left out
// (below 1e-12 of ws) are below the sums' round-off (README); the sets are not the whole farm (the
// check has turbines to check), and turbines inside do change.
void test_reach_sets_are_conservative() {
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> unit(0, 1);
  double worst_outside_w = 0.0, largest_inside_w = 0.0;
  long outside = 0;
  for (const int rows : {4, 8}) {
    std::vector<double> x, y;
    random_farm(rng, rows, rows == 4 ? 4 : 10, 178.3, &x, &y);
    ctrl::Mpc mpc(ctrl::MpcConfig{}, x, y);
    const int n = mpc.n_turbines(), steps = mpc.n_steps();
    for (int trial = 0; trial < (n > 20 ? 2 : 4); ++trial) {
      const RandomCase c = random_case(rng, mpc);
      ctrl::CostDetail before, after;
      double j_cost = 0;
      for (int pick = 0; pick < 3; ++pick) {
        const int j = static_cast<int>(unit(rng) * n) % n;
        CHECK(mpc.begin_turbine(c.inflow, c.yaw0.data(), c.o.data(), j));
        std::vector<unsigned char> in_reach(n);
        for (int i = 0; i < n; ++i) in_reach[i] = mpc.reach().reaches(j, i);
        double lo, hi;
        mpc.o1_bounds(j, &lo, &hi);
        std::vector<double> o = c.o;
        o[2 * j] = unit(rng) < 0.5 ? lo : hi;  // the largest change of yaw the bounds allow
        o[2 * j + 1] = 0.0;
        CHECK(mpc.cost(c.inflow, c.yaw0.data(), c.o.data(), &j_cost, &before));
        CHECK(mpc.cost(c.inflow, c.yaw0.data(), o.data(), &j_cost, &after));
        for (int i = 0; i < n; ++i) {
          double change = 0.0;
          for (int k = 0; k < steps; ++k) {
            const size_t e = static_cast<size_t>(i) * steps + k;
            change = std::max(change, std::fabs(after.power_w[e] - before.power_w[e]));
          }
          if (in_reach[i] && i != j) largest_inside_w = std::max(largest_inside_w, change);
          if (!in_reach[i]) worst_outside_w = std::max(worst_outside_w, change), ++outside;
        }
      }
    }
  }
  std::printf("reach sets: %ld turbines outside, their largest power change %.2e W; inside up to %.3g kW\n", outside,
              worst_outside_w, largest_inside_w * 1e-3);
  CHECK(outside > 100);
  CHECK(worst_outside_w == 0.0);
  CHECK(largest_inside_w > 1e4);
}

}  // namespace

int main() {
  test_turbine_type();
  test_out_of_service_and_frozen();
  test_basis_and_penalty();
  test_hold_cost_and_paper_optimum();
  test_quality_against_grid();
  test_incremental_cost_equals_full_cost();
  test_reach_sets_are_conservative();
  return TEST_RESULT();
}
