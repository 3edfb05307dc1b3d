// MPC benchmark: per-solve time over many solves at random inflows and yaw states; prints one JSON
// line. Without --layout: the paper's row (3 turbines, wd 260-280) and the 4 x 4 grid; with
// --layout L [--turbine T]: that farm, at inflows spread over the whole wind rose. Times are wall
// clock (solve_ms_*) and the solving thread's CPU time (cpu_ms_*: what a loaded machine does not
// inflate). Heap allocations are counted by interposing the allocator: a solve allocates nothing,
// DIRECT's search included (heap_allocs_per_solve); the controller's loop outside the solves
// allocates nothing (loop_heap_allocs over 12 x N3 control steps of the
// idealised MPC, with its RSS growth after warm-up).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "control.hpp"
#include "mpc.hpp"
#include "wakesteer/cli_parse.hpp"
#include "wakesteer/farm_spec.hpp"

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
  double cpu_median_ms, cpu_p99_ms, cpu_max_ms;
  // --budget-check: J / J(10x budget) - 1 over the solves (negative: the 10x solve found more).
  double j_gap_median = 0.0, j_gap_worst = 0.0;
};

constexpr int kBudgetFactor = 10;  // the reference solve's DIRECT budget, in multiples

double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

// Median, p99 and max of a sample (sorted in place).
void quantiles(std::vector<double> *v, double *median, double *p99, double *max) {
  std::sort(v->begin(), v->end());
  const size_t n = v->size();
  *median = (*v)[n / 2];
  *p99 = (*v)[std::min(n - 1, static_cast<size_t>(0.99 * static_cast<double>(n)))];
  *max = v->back();
}

// Inflows: wd uniform in [wd_lo, wd_hi); wind_rose: solve s of n in the s-th of n equal sectors of
// 360 deg (spread over the rose, whatever n). ws 7-12 m/s (below rated: where steering pays), TI
// 5-12 %, starting yaws within +/-25 deg.
// budget_check: each solve is repeated by an MPC with kBudgetFactor x the evaluations a turbine
// (untimed), and J compared.
Stats run(const ctrl::MpcConfig &config, const std::vector<double> &x, const std::vector<double> &y, int solves,
          uint64_t seed, bool wind_rose, bool budget_check = false) {
  ctrl::Mpc mpc(config, x, y);
  ctrl::MpcConfig big_config = config;
  big_config.evals_per_turbine = kBudgetFactor * config.evals_per_turbine;
  ctrl::Mpc big(big_config, x, y);
  std::vector<double> gaps;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> wd(260, 280), unit(0, 1), ws(7, 12), ti(0.05, 0.12), yaw(-25, 25);
  std::vector<double> times, cpu_times, yaw0(x.size());
  long evals = 0;
  g_allocs = 0;
  for (int s = 0; s < solves; ++s) {
    const double wd_deg = wind_rose ? 360.0 * (s + unit(rng)) / solves : wd(rng);
    const ctrl::Inflow in{ws(rng), wd_deg, ti(rng)};
    for (double &v : yaw0) v = yaw(rng);
    g_counting = true;
    const double c0 = thread_cpu_ms();
    const auto t0 = std::chrono::steady_clock::now();
    const ctrl::Mpc::Solve r = mpc.solve(in, yaw0.data());
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = thread_cpu_ms();
    g_counting = false;
    times.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    cpu_times.push_back(c1 - c0);
    evals += r.evaluations;
    if (budget_check) {
      const ctrl::Mpc::Solve reference = big.solve(in, yaw0.data());
      gaps.push_back(r.j_opt / reference.j_opt - 1.0);
    }
  }
  Stats st{};
  quantiles(&times, &st.median_ms, &st.p99_ms, &st.max_ms);
  quantiles(&cpu_times, &st.cpu_median_ms, &st.cpu_p99_ms, &st.cpu_max_ms);
  const double n = static_cast<double>(solves);
  st.evals = static_cast<double>(evals) / n;
  st.allocs_per_solve = static_cast<double>(g_allocs) / n;
  if (budget_check) {
    std::sort(gaps.begin(), gaps.end());
    st.j_gap_median = gaps[gaps.size() / 2];
    st.j_gap_worst = gaps.front();
  }
  return st;
}

// --layout L [--turbine T]: one farm over the wind rose.
int run_farm(const std::string &layout, const std::string &turbine_spec, int solves, bool budget_check) {
  ctrl::MpcConfig config;
  std::vector<double> x, y;
  std::string error;
  if (!wakesteer::cli::resolve_farm(turbine_spec, layout, &config.turbine, &x, &y, &error)) {
    std::fprintf(stderr, "wakesteer-bench-mpc: %s\n", error.c_str());
    return 2;
  }
  const Stats s = run(config, x, y, solves, 3, true, budget_check);
  char check[160] = "";
  if (budget_check)
    std::snprintf(check, sizeof check, ",\"budget_check_factor\":%d,\"j_gap_pct_median\":%.4f,\"j_gap_pct_worst\":%.4f",
                  kBudgetFactor, 100.0 * s.j_gap_median, 100.0 * s.j_gap_worst);
  std::printf("{\"bench\":\"mpc\",\"layout\":\"%s\",\"turbine\":\"%s\",\"n_turbines\":%zu,\"solves\":%d,"
              "\"solve_ms_median\":%.3f,\"solve_ms_p99\":%.3f,\"solve_ms_max\":%.3f,"
              "\"cpu_ms_median\":%.3f,\"cpu_ms_p99\":%.3f,\"cpu_ms_max\":%.3f,\"evals_per_solve\":%.1f,"
              "\"heap_allocs_per_solve\":%.1f,\"wd_deg\":\"0-360\",\"ws_mps\":\"7-12\",\"dt_s\":5,"
              "\"horizon_s\":500,\"evals_per_turbine\":%d%s}\n",
              layout.c_str(), turbine_spec.empty() ? wakesteer::cli::kDefaultTurbine : turbine_spec.c_str(), x.size(),
              solves, s.median_ms, s.p99_ms, s.max_ms, s.cpu_median_ms, s.cpu_p99_ms, s.cpu_max_ms, s.evals,
              s.allocs_per_solve, config.evals_per_turbine, check);
  return 0;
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

const char *kUsage =
    "usage: wakesteer-bench-mpc [--solves N3 N16]\n"
    "       wakesteer-bench-mpc --layout L [--turbine T] [--solves N] [--budget-check]\n"
    "Prints one JSON line of MPC solve times: the paper's row (N3 solves, default 1000) and the 4 x 4\n"
    "grid (N16, default 100); or, with --layout, that farm (N solves, default 100) at inflows spread\n"
    "over the wind rose. L and T as the processes take them: row3 | grid4x4 | hornsrev1 | 'x,y;...' |\n"
    "a CSV; dtu10mw | v80 | PATH:D=<m>:hub=<m>. --budget-check repeats each solve with 10x the DIRECT\n"
    "evaluations a turbine (untimed) and adds J / J(10x) - 1 in %: its median and worst.\n";

int main(int argc, char **argv) {
  int solves3 = 1000, solves16 = 100, solves_farm = 100;
  int solves_given = 0;  // 1: --solves N, 2: --solves N3 N16
  std::string layout, turbine;
  bool budget_check = false;
  for (int a = 1; a < argc; ++a) {
    const auto count = [&](int *out) {  // a positive whole number
      double v = 0;
      if (!wakesteer::cli::to_double(argv[a], &v) || v < 1 || v > 1e7 || v != static_cast<int>(v)) return false;
      *out = static_cast<int>(v);
      return true;
    };
    if (!std::strcmp(argv[a], "--help") || !std::strcmp(argv[a], "-h")) {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (!std::strcmp(argv[a], "--solves") && a + 1 < argc) {
      ++a;
      if (!count(&solves_farm)) {
        std::fprintf(stderr, "wakesteer-bench-mpc: --solves needs positive whole counts\n");
        return 2;
      }
      solves3 = solves_farm;
      solves_given = 1;
      if (a + 1 < argc && argv[a + 1][0] != '-') {
        ++a;
        if (!count(&solves16)) {
          std::fprintf(stderr, "wakesteer-bench-mpc: --solves needs positive whole counts\n");
          return 2;
        }
        solves_given = 2;
      }
    } else if (!std::strcmp(argv[a], "--budget-check")) {
      budget_check = true;
    } else if (!std::strcmp(argv[a], "--layout") && a + 1 < argc) {
      layout = argv[++a];
    } else if (!std::strcmp(argv[a], "--turbine") && a + 1 < argc) {
      turbine = argv[++a];
    } else {
      std::fprintf(stderr, "wakesteer-bench-mpc: unknown or incomplete argument '%s' (see --help)\n", argv[a]);
      return 2;
    }
  }
  if (!turbine.empty() && layout.empty()) layout = wakesteer::cli::kDefaultLayout;
  if (!layout.empty()) {
    if (solves_given == 2) {
      std::fprintf(stderr, "wakesteer-bench-mpc: with --layout, --solves takes one count\n");
      return 2;
    }
    return run_farm(layout, turbine, solves_farm, budget_check);
  }
  if (budget_check) {
    std::fprintf(stderr, "wakesteer-bench-mpc: --budget-check needs --layout\n");
    return 2;
  }
  if (solves_given == 1) {
    std::fprintf(stderr, "wakesteer-bench-mpc: without --layout, --solves takes two counts (N3 N16)\n");
    return 2;
  }
  std::vector<double> x3, y3, x16, y16;
  std::string error;
  lw_turbine dtu;
  if (!wakesteer::cli::resolve_farm("", "row3", &dtu, &x3, &y3, &error) ||
      !wakesteer::cli::resolve_farm("", "grid4x4", &dtu, &x16, &y16, &error)) {
    std::fprintf(stderr, "wakesteer-bench-mpc: %s\n", error.c_str());
    return 2;
  }
  const Stats s3 = run(ctrl::MpcConfig{}, x3, y3, solves3, 1, false);
  const Stats s16 = run(ctrl::MpcConfig{}, x16, y16, solves16, 2, false);
  long loop_allocs = 0, rss_growth_kb = 0;
  const int loop_steps = 12 * std::max(100, solves3);
  loop_run(loop_steps, &loop_allocs, &rss_growth_kb);
  std::printf("{\"bench\":\"mpc\",\"solves_3wt\":%d,\"solve_ms_median_3wt\":%.3f,\"solve_ms_p99_3wt\":%.3f,"
              "\"solve_ms_max_3wt\":%.3f,\"evals_per_solve_3wt\":%.1f,\"solves_16wt\":%d,\"solve_ms_median_16wt\":%.2f,"
              "\"solve_ms_p99_16wt\":%.2f,\"solve_ms_max_16wt\":%.2f,\"evals_per_solve_16wt\":%.1f,"
              "\"heap_allocs_per_solve_3wt\":%.1f,\"heap_allocs_per_solve_16wt\":%.1f,"
              "\"loop_steps\":%d,\"loop_heap_allocs\":%ld,\"loop_rss_growth_kb\":%ld,"
              "\"dt_s\":5,\"horizon_s\":500,\"evals_per_turbine\":%d}\n",
              solves3, s3.median_ms, s3.p99_ms, s3.max_ms, s3.evals, solves16, s16.median_ms, s16.p99_ms, s16.max_ms,
              s16.evals, s3.allocs_per_solve, s16.allocs_per_solve, loop_steps, loop_allocs, rss_growth_kb,
              ctrl::MpcConfig{}.evals_per_turbine);
  return 0;
}
