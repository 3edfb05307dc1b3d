// libwake benchmark: prints one JSON line of timings (median of repeated runs, one core).
//
//   eval_3wt_us            one evaluation of the paper's 3-turbine row, random yaw each call, same wd
//                          (the MPC's case: geometry cached per wind direction)
//   eval_3wt_new_wd_us     the same with a new wind direction every call (geometry recomputed)
//   batch1000_3wt_ms       lw_evaluate_batch over 1000 random yaw sets, one inflow
//   grid10x10_ms           100 turbines on a 10 x 10 grid at 5 D, one flow case, zero yaw, from a
//                          fresh layout (geometry included)
//   grid10x10_yawed_ms     the same with random yaw in +/-30 deg
//
//   wakesteer-bench-wake [--model NAME] [--repeats N]
#include <libwake/libwake.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <sys/utsname.h>

namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Median over `repeats` runs of the time of one call of `body` [s] (each run calls it `inner` times).
template <class F>
double time_median_s(int repeats, int inner, F &&body) {
  std::vector<double> samples;
  samples.reserve(static_cast<size_t>(repeats));
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = Clock::now();
    for (int k = 0; k < inner; ++k) body(k);
    const auto t1 = Clock::now();
    samples.push_back(std::chrono::duration<double>(t1 - t0).count() / inner);
  }
  return median(samples);
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const size_t colon = line.find(':');
      std::string name = colon == std::string::npos ? line : line.substr(colon + 2);
      std::string escaped;
      for (char ch : name)
        if (ch != '"' && ch != '\\') escaped += ch;
      return escaped;
    }
  }
  return "unknown";
}

volatile double g_sink = 0.0;  // keeps results alive

}  // namespace

int main(int argc, char **argv) {
  std::string model = "bastankhah-jimenez";
  int repeats = 15;
  for (int a = 1; a < argc; ++a) {
    if (!std::strcmp(argv[a], "--help") || !std::strcmp(argv[a], "-h")) {
      std::printf("usage: wakesteer-bench-wake [--model NAME] [--repeats N]\n"
                  "Prints one JSON line: eval_3wt_us, eval_3wt_new_wd_us, batch1000_3wt_ms, grid10x10_ms,\n"
                  "grid10x10_yawed_ms (medians over N repeats, one core) and the machine.\n");
      return 0;
    } else if (!std::strcmp(argv[a], "--model") && a + 1 < argc) {
      model = argv[++a];
    } else if (!std::strcmp(argv[a], "--repeats") && a + 1 < argc) {
      repeats = std::atoi(argv[++a]);
      if (repeats < 1 || repeats > 10000) {
        std::fprintf(stderr, "wakesteer-bench-wake: --repeats must be in [1, 10000]\n");
        return 2;
      }
    } else {
      std::fprintf(stderr, "wakesteer-bench-wake: unknown argument '%s' (see --help)\n", argv[a]);
      return 2;
    }
  }
  lw_model_config config;
  if (lw_model_config_by_name(model.c_str(), &config) != LW_OK) {
    std::fprintf(stderr, "wakesteer-bench-wake: unknown model '%s'\n", model.c_str());
    return 2;
  }
  lw_turbine turbine;
  lw_turbine_dtu10mw(&turbine);
  const double d = turbine.diameter_m;
  lw_context *c = lw_context_create(100, &turbine, &config, nullptr);
  if (!c) return 1;

  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> yaw_dist(-30.0, 30.0);
  const int kSets = 1000;
  std::vector<double> yaw3(3 * kSets);
  for (auto &v : yaw3) v = yaw_dist(rng);
  for (int k = 0; k < kSets; ++k) yaw3[3 * k + 2] = 0.0;

  // Paper row.
  const double x3[3] = {0.0, 5 * d, 10 * d}, y3[3] = {0.0, 0.0, 0.0};
  lw_set_layout(c, 3, x3, y3);
  double power[100];
  const lw_farm_result result = {nullptr, nullptr, nullptr, power};
  const lw_inflow inflow = {10.0, 270.0, 0.07};
  const int inner_single = 20000;
  const double eval_s = time_median_s(repeats, inner_single, [&](int k) {
    lw_evaluate(c, &inflow, &yaw3[3 * (k % kSets)], &result);
    g_sink = g_sink + power[2];
  });
  const double eval_new_wd_s = time_median_s(repeats, inner_single, [&](int k) {
    const lw_inflow moving = {10.0, 260.0 + 20.0 * (k % kSets) / kSets, 0.07};
    lw_evaluate(c, &moving, &yaw3[3 * (k % kSets)], &result);
    g_sink = g_sink + power[2];
  });
  std::vector<double> batch_power(3 * kSets);
  const double batch_s = time_median_s(repeats, 20, [&](int) {
    lw_evaluate_batch(c, kSets, &inflow, 1, yaw3.data(), nullptr, nullptr, nullptr, batch_power.data());
    g_sink = g_sink + batch_power[5];
  });

  // 10 x 10 grid at 5 D.
  double xg[100], yg[100], yaw_zero[100] = {0}, yaw_rand[100];
  for (int i = 0; i < 100; ++i) {
    xg[i] = (i % 10) * 5 * d;
    yg[i] = (i / 10) * 5 * d;
    yaw_rand[i] = yaw_dist(rng);
  }
  auto grid_case = [&](const double *yaw) {
    return time_median_s(repeats, 20, [&](int) {
      lw_set_layout(c, 100, xg, yg);  // fresh geometry: the whole flow case is timed
      lw_evaluate(c, &inflow, yaw, &result);
      g_sink = g_sink + power[99];
    });
  };
  const double grid_s = grid_case(yaw_zero);
  const double grid_yawed_s = grid_case(yaw_rand);
  lw_context_destroy(c);

  struct utsname u;
  uname(&u);
  std::printf("{\"bench\":\"wake\",\"model\":\"%s\",\"eval_3wt_us\":%.4f,\"eval_3wt_new_wd_us\":%.4f,"
              "\"batch1000_3wt_ms\":%.5f,\"grid10x10_ms\":%.5f,\"grid10x10_yawed_ms\":%.5f,"
              "\"repeats\":%d,\"machine\":{\"cpu\":\"%s\",\"system\":\"%s %s\",\"arch\":\"%s\","
              "\"compiler\":\"%s\",\"threads\":1}}\n",
              model.c_str(), eval_s * 1e6, eval_new_wd_s * 1e6, batch_s * 1e3, grid_s * 1e3,
              grid_yawed_s * 1e3, repeats, cpu_model().c_str(), u.sysname, u.release, u.machine,
#if defined(__clang__)
              "clang " __clang_version__
#elif defined(__GNUC__)
              "gcc " __VERSION__
#else
              "unknown"
#endif
  );
  return 0;
}
