// wakesteer-sim: the farm simulator process (standalone, or N farms over LCM).
#include <cstdio>
#include <exception>

#include "lcm_server.hpp"
#include "options.hpp"
#include "shared_tables.hpp"
#include "standalone.hpp"

int main(int argc, char **argv) {
  sim::SimOptions options;
  std::string error;
  if (!sim::parse_sim_options(argc, argv, &options, &error)) {
    std::fprintf(stderr, "wakesteer-sim: %s (see --help)\n", error.c_str());
    return 2;
  }
  if (options.help) {
    std::fputs(sim::sim_usage(), stdout);
    return 0;
  }
  sim::set_idle_turbulence_box_limit(options.field_cache);
  try {
    if (options.standalone) return sim::run_standalone(options);
    return sim::run_lcm_server(options);
  } catch (const std::exception &e) {
    std::fprintf(stderr, "wakesteer-sim: %s\n", e.what());
    return 1;
  }
}
