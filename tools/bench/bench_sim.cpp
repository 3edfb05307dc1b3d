// Simulator benchmark: prints one JSON line.
//   rtf_3wt                simulated s per wall s, the paper's row (3 x DTU 10 MW, 5 D), dt 5 s,
//                          one thread, after the one-time set-up (deficit tables, turbulence box)
//   rtf_3wt_dt1            the same at dt 1 s
//   rtf_16wt               a 4 x 4 farm at 5 D x 4 D, dt 5 s
//   env_steps_per_s_30env  30 farms in one process, stepped in turn (the trainer's vector env)
//   setup_s                the one-time set-up of the first farm (tables and box, cached after)
//   peak_rss_mb            peak resident memory of the whole run (30 farms included)
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "farm.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

sim::Scenario constant() {
  sim::Scenario s;
  std::string error;
  sim::parse_scenario("constant", sim::InflowState{10.0, 270.0, 0.07}, &s, &error);
  return s;
}

// Simulated seconds per wall second over `sim_s` after a 300 s burn-in.
double rtf(const sim::FarmConfig &cfg, double sim_s) {
  sim::Farm farm(cfg);
  std::string error;
  std::vector<double> yaw(cfg.x_m.size(), 0.0);
  yaw[0] = 20.0;
  farm.reset(1, constant(), yaw.data(), &error);
  for (double t = 0; t < 300.0; t += cfg.dt_s) farm.step(&error);
  const auto t0 = Clock::now();
  long steps = 0;
  for (double t = 0; t < sim_s; t += cfg.dt_s, ++steps) farm.step(&error);
  return static_cast<double>(steps) * cfg.dt_s / seconds_since(t0);
}

}  // namespace

int main(int argc, char **argv) {
  double sim_s = 3000.0;
  for (int a = 1; a < argc; ++a) {
    if (!std::strcmp(argv[a], "--help") || !std::strcmp(argv[a], "-h")) {
      std::printf("usage: wakesteer-bench-sim [--sim-seconds S]\n"
                  "Prints one JSON line: rtf_3wt, rtf_3wt_dt1, rtf_16wt, env_steps_per_s_30env, setup_s, peak_rss_mb.\n");
      return 0;
    } else if (!std::strcmp(argv[a], "--sim-seconds") && a + 1 < argc) {
      sim_s = std::atof(argv[++a]);
      if (!(sim_s >= 10.0 && sim_s <= 1e7)) {
        std::fprintf(stderr, "wakesteer-bench-sim: --sim-seconds must be in [10, 1e7]\n");
        return 2;
      }
    } else {
      std::fprintf(stderr, "wakesteer-bench-sim: unknown argument '%s' (see --help)\n", argv[a]);
      return 2;
    }
  }
  sim::FarmConfig row;
  const auto t_setup = Clock::now();
  {
    sim::Farm first(row);
    std::string error;
    first.reset(1, constant(), nullptr, &error);
  }
  const double setup_s = seconds_since(t_setup);
  const double rtf_3 = rtf(row, sim_s);
  sim::FarmConfig row1 = row;
  row1.dt_s = 1.0;
  const double rtf_3_dt1 = rtf(row1, sim_s / 2);
  sim::FarmConfig grid;
  grid.x_m.clear();
  grid.y_m.clear();
  for (int i = 0; i < 16; ++i) {
    grid.x_m.push_back((i % 4) * 5 * 178.3);
    grid.y_m.push_back((i / 4) * 4 * 178.3);
  }
  const double rtf_16 = rtf(grid, sim_s / 5);

  // 30 envs in one process, stepped in turn as the simulator process does, drawing their fields
  // from a training set of 16 (the trainer's default farm.training_fields, 1000-1015).
  std::vector<std::unique_ptr<sim::Farm>> farms;
  std::string error;
  constexpr int kTrainingFields = 16;
  for (int e = 0; e < 30; ++e) {
    farms.push_back(std::make_unique<sim::Farm>(row));
    farms.back()->reset(static_cast<uint64_t>(e + 1), static_cast<uint64_t>(1000 + e % kTrainingFields), constant(),
                        nullptr, &error);
  }
  for (int k = 0; k < 60; ++k)
    for (auto &f : farms) f->step(&error);
  const auto t0 = Clock::now();
  long env_steps = 0;
  for (int k = 0; k < 100; ++k)
    for (auto &f : farms) {
      f->step(&error);
      ++env_steps;
    }
  const double env_steps_per_s = static_cast<double>(env_steps) / seconds_since(t0);
  struct rusage usage;
  getrusage(RUSAGE_SELF, &usage);
  std::printf("{\"bench\":\"sim\",\"rtf_3wt\":%.0f,\"rtf_3wt_dt1\":%.0f,\"rtf_16wt\":%.0f,"
              "\"env_steps_per_s_30env\":%.0f,\"setup_s\":%.3f,\"peak_rss_mb\":%.1f,\"threads\":1,"
              "\"case\":\"3 x DTU10MW at 5 D, 10 m/s, TI 0.07, wd 270, yaw 20/0/0, dt 5 s\"}\n",
              rtf_3, rtf_3_dt1, rtf_16, env_steps_per_s, setup_s, static_cast<double>(usage.ru_maxrss) / 1024.0);
  return 0;
}
