// MPC benchmark: per-solve time over many solves at random inflows and yaw states; prints one JSON
// line. Heap allocations are counted by interposing the allocator: NLopt's DIRECT allocates its
// work arrays inside nlopt_optimize (reported per solve, freed before it returns); the controller's
// loop outside the solves allocates nothing (loop_heap_allocs over 12 x N3 control steps of the
// idealised MPC, with its RSS growth after warm-up).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "control.hpp"
#include "mpc.hpp"

extern "C" void *__libc_malloc(size_t);
extern "C" void *__libc_calloc(size_t, size_t);
extern "C" void *__libc_realloc(void *, size_t);
static bool g_counting = false;
static long g_allocs = 0;
extern "C" void *malloc(size_t n) {
  if (g_counting) ++g_allocs;
  return __libc_malloc(n);
}
extern "C" void *calloc(size_t a, size_t b) {
  if (g_counting) ++g_allocs;
  return __libc_calloc(a, b);
}
extern "C" void *realloc(void *p, size_t n) {
  if (g_counting) ++g_allocs;
  return __libc_realloc(p, n);
}

namespace {

struct Stats {
  double median_ms, p99_ms, max_ms, evals, allocs_per_solve;
};

Stats run(const std::vector<double> &x, const std::vector<double> &y, int solves, uint64_t seed) {
  ctrl::Mpc mpc(ctrl::MpcConfig{}, x, y);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> wd(260, 280), ws(7, 12), ti(0.05, 0.12), yaw(-25, 25);
  std::vector<double> times, yaw0(x.size());
  long evals = 0;
  g_allocs = 0;
  for (int s = 0; s < solves; ++s) {
    const ctrl::Inflow in{ws(rng), wd(rng), ti(rng)};
    for (double &v : yaw0) v = yaw(rng);
    g_counting = true;
    const auto t0 = std::chrono::steady_clock::now();
    const ctrl::Mpc::Solve r = mpc.solve(in, yaw0.data());
    const auto t1 = std::chrono::steady_clock::now();
    g_counting = false;
    times.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    evals += r.evaluations;
  }
  std::sort(times.begin(), times.end());
  const size_t n = times.size();
  return {times[n / 2], times[std::min(n - 1, static_cast<size_t>(0.99 * static_cast<double>(n)))], times.back(),
          static_cast<double>(evals) / static_cast<double>(n), static_cast<double>(g_allocs) / static_cast<double>(n)};
}

long rss_kb() {
  long pages = 0, resident = 0;
  FILE *f = std::fopen("/proc/self/statm", "r");
  if (f) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return resident * 4;
}

// The controller's loop (ControlCore, idealised MPC): allocations outside the solves, RSS growth.
void loop_run(int steps, long *loop_allocs, long *rss_growth_kb) {
  ctrl::ControlConfig c;
  c.mode = ctrl::Mode::kMpcIdeal;
  ctrl::ControlCore core(c);
  double ws[3] = {10, 7, 6}, wd[3] = {270, 270, 270}, yaw[3] = {0, 0, 0};
  core.reset(yaw);
  *loop_allocs = 0;
  long rss0 = 0;
  for (int k = 0; k < steps; ++k) {
    ctrl::ControlInput in;
    in.t_s = 5.0 * k;
    in.ws_mps = ws;
    in.wd_deg = wd;
    in.yaw_deg = yaw;
    in.inflow_valid = true;
    in.inflow = {10.0, 262.0 + static_cast<double>((k / 12) % 16), 0.07};
    const bool due = core.solve_due(in.t_s);
    g_allocs = 0;
    g_counting = true;
    const double *cmd = core.step(in, nullptr);
    g_counting = false;
    if (!due) *loop_allocs += g_allocs;
    for (int i = 0; i < 3; ++i) yaw[i] += std::max(-2.5, std::min(2.5, cmd[i] - yaw[i]));
    if (k == steps / 10) rss0 = rss_kb();  // after warm-up
  }
  *rss_growth_kb = rss_kb() - rss0;
}

}  // namespace

int main(int argc, char **argv) {
  int solves3 = 1000, solves16 = 100;
  for (int a = 1; a < argc; ++a) {
    if (!std::strcmp(argv[a], "--help") || !std::strcmp(argv[a], "-h")) {
      std::printf("usage: wakesteer-bench-mpc [--solves N3 N16]\nPrints one JSON line of MPC solve times.\n");
      return 0;
    } else if (!std::strcmp(argv[a], "--solves") && a + 2 < argc) {
      solves3 = std::atoi(argv[++a]);
      solves16 = std::atoi(argv[++a]);
      if (solves3 < 1 || solves16 < 1) {
        std::fprintf(stderr, "wakesteer-bench-mpc: --solves needs two positive counts\n");
        return 2;
      }
    } else {
      std::fprintf(stderr, "wakesteer-bench-mpc: unknown argument '%s' (see --help)\n", argv[a]);
      return 2;
    }
  }
  const Stats s3 = run({0.0, 891.5, 1783.0}, {0.0, 0.0, 0.0}, solves3, 1);
  std::vector<double> x16, y16;
  for (int i = 0; i < 16; ++i) {
    x16.push_back((i % 4) * 5 * 178.3);
    y16.push_back((i / 4) * 4 * 178.3);
  }
  const Stats s16 = run(x16, y16, solves16, 2);
  long loop_allocs = 0, rss_growth_kb = 0;
  const int loop_steps = 12 * std::max(100, solves3);
  loop_run(loop_steps, &loop_allocs, &rss_growth_kb);
  std::printf("{\"bench\":\"mpc\",\"solves_3wt\":%d,\"solve_ms_median_3wt\":%.3f,\"solve_ms_p99_3wt\":%.3f,"
              "\"solve_ms_max_3wt\":%.3f,\"evals_per_solve_3wt\":%.1f,\"solves_16wt\":%d,\"solve_ms_median_16wt\":%.2f,"
              "\"solve_ms_p99_16wt\":%.2f,\"solve_ms_max_16wt\":%.2f,\"evals_per_solve_16wt\":%.1f,"
              "\"nlopt_heap_allocs_per_solve_3wt\":%.1f,\"nlopt_heap_allocs_per_solve_16wt\":%.1f,"
              "\"loop_steps\":%d,\"loop_heap_allocs\":%ld,\"loop_rss_growth_kb\":%ld,"
              "\"dt_s\":5,\"horizon_s\":500,\"evals_per_turbine\":%d}\n",
              solves3, s3.median_ms, s3.p99_ms, s3.max_ms, s3.evals, solves16, s16.median_ms, s16.p99_ms, s16.max_ms,
              s16.evals, s3.allocs_per_solve, s16.allocs_per_solve, loop_steps, loop_allocs, rss_growth_kb,
              ctrl::MpcConfig{}.evals_per_turbine);
  return 0;
}
