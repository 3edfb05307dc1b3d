// The MPC's DIRECT against NLopt's NLOPT_GN_DIRECT (the reference it follows): the same points
// evaluated in the same order, the same best point and value, bit for bit, over objectives with
// many optima, plateaus and ties, budgets from 1 to 200 and boxes of every shape; and no
// allocation in a search.
#include <nlopt.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <stdexcept>
#include <vector>

#include "alloc_counter.h"
#include "direct.hpp"
#include "test_check.h"

namespace {

struct Problem {
  int kind = 0;
  double a = 0, b = 0, c = 0;
  std::vector<double> trace;  // every evaluated point, in order
};

double value(const Problem &p, const double *x) {
  switch (p.kind) {
    case 0: return std::sin(p.a * x[0]) * std::cos(p.b * x[1]) + p.c * x[0];  // many optima
    case 1: return -std::fabs(x[0] - p.a) - std::fabs(x[1] - p.b);            // symmetric: ties
    case 2: return std::floor(p.a * x[0]) + std::floor(p.b * x[1]);           // plateaus
    default: return 1.0;                                                      // flat: all equal
  }
}

double traced(const double *x, void *data) {
  auto *p = static_cast<Problem *>(data);
  p->trace.insert(p->trace.end(), x, x + 2);
  return value(*p, x);
}

double traced_nlopt(unsigned, const double *x, double *, void *data) { return traced(x, data); }

bool same_bits(const double *a, const double *b, size_t n) { return std::memcmp(a, b, n * sizeof(double)) == 0; }

void test_the_same_search_as_nlopt() {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int cases = 0, mismatches = 0;
  for (int budget : {1, 2, 4, 5, 9, 10, 17, 40, 41, 77, 200}) {
    ctrl::Direct direct(2, budget);
    nlopt_opt opt = nlopt_create(NLOPT_GN_DIRECT, 2);
    for (int trial = 0; trial < 40; ++trial) {
      Problem mine{trial % 4, 3 + 20 * u(rng), 3 + 20 * u(rng), u(rng) - 0.5, {}};
      if (mine.kind == 1) mine.a = 0.5, mine.b = trial % 8 < 4 ? 0.5 : u(rng);
      Problem ref = mine;
      const double lb[2] = {-40 * u(rng), trial % 2 ? 0.0 : -1e-3}, ub[2] = {lb[0] + 0.01 + 60 * u(rng), 1.0};
      double x_mine[2] = {lb[0] + u(rng) * (ub[0] - lb[0]), u(rng)}, x_ref[2] = {x_mine[0], x_mine[1]};
      double best_mine = 0, best_ref = 0;
      CHECK(direct.maximise(traced, &mine, lb, ub, x_mine, &best_mine));
      nlopt_set_lower_bounds(opt, lb);
      nlopt_set_upper_bounds(opt, ub);
      nlopt_set_max_objective(opt, traced_nlopt, &ref);
      nlopt_set_maxeval(opt, budget);
      CHECK(nlopt_optimize(opt, x_ref, &best_ref) > 0);
      const bool same = mine.trace.size() == ref.trace.size() &&
                        same_bits(mine.trace.data(), ref.trace.data(), mine.trace.size()) &&
                        same_bits(x_mine, x_ref, 2) && same_bits(&best_mine, &best_ref, 1);
      if (!same && mismatches++ < 3)
        std::printf("budget %d trial %d kind %d: %zu / %zu evaluations, x %.17g %.17g / %.17g %.17g\n", budget, trial,
                    mine.kind, mine.trace.size() / 2, ref.trace.size() / 2, x_mine[0], x_mine[1], x_ref[0], x_ref[1]);
      CHECK(direct.evaluations() == static_cast<int>(mine.trace.size() / 2));
      ++cases;
    }
    nlopt_destroy(opt);
  }
  std::printf("%d searches, %d differ from NLopt's\n", cases, mismatches);
  CHECK(mismatches == 0);
}

void test_no_allocation_and_a_clear_refusal() {
  ctrl::Direct direct(2, 40);
  Problem p{0, 7, 9, 0.1, {}};
  p.trace.reserve(2 * 41);  // the trace's storage, not the search's
  const double lb[2] = {-30, 0}, ub[2] = {30, 1};
  double x[2] = {0, 0.5}, best = 0;
  g_allocations = 0;
  g_counting = 1;
  const bool ok = direct.maximise(traced, &p, lb, ub, x, &best);
  g_counting = 0;
  CHECK(ok && direct.evaluations() == 40 && g_allocations == 0);
  double outside[2] = {31, 0.5}, before[2] = {31, 0.5};
  CHECK(!direct.maximise(traced, &p, lb, ub, outside, &best) && same_bits(outside, before, 2));
  const double flat_lb[2] = {1, 0}, flat_ub[2] = {1, 1}, inf_ub[2] = {INFINITY, 1};
  double one[2] = {1, 0.5};
  CHECK(!direct.maximise(traced, &p, flat_lb, flat_ub, one, &best));
  CHECK(!direct.maximise(traced, &p, lb, inf_ub, x, &best));
  bool threw = false;
  try {
    ctrl::Direct bad(2, 0);
  } catch (const std::invalid_argument &) { threw = true; }
  CHECK(threw);
}

}  // namespace

int main() {
  test_the_same_search_as_nlopt();
  test_no_allocation_and_a_clear_refusal();
  return TEST_RESULT();
}
