// wakesteer-fuzz-handlers: seeded fuzzing of every LCM message handler of wakesteer-sim and
// wakesteer-controller, in-process (LCM memq://, no network). Prints one JSON line per run:
//   {"handler": ..., "inputs": N, "mutated": M, "rejected": R, "commands_checked": C,
//    "max_abs_yaw_deg": Y, "yaw_limit_deg": L, "violations": 0, "wall_s": ..., "inputs_per_s": ...}
// Exit 0: no rule broken; 1: a violation (printed to stderr); 2: a wrong argument. Crashes and
// undefined behaviour abort the process under the sanitizer build (tools/wakesteer fuzz).
#include <chrono>
#include <cstdio>
#include <string>

#include "fuzz_ctrl.hpp"
#include "fuzz_sim.hpp"
#include "wakesteer/cli_parse.hpp"

namespace {

const char *kUsage =
    "usage: wakesteer-fuzz-handlers --handler NAME [--inputs N] [--seed S]\n"
    "  --handler NAME  sim_control | yaw_command (wakesteer-sim);\n"
    "                  farm_measurements | inflow_truth | inflow_estimate | yaw_rate_action | sim_state\n"
    "                  (wakesteer-controller)\n"
    "  --inputs N      fuzz inputs (default 2000)   --seed S  generator seed (default 1)\n";

struct Args {
  std::string handler;
  long inputs = 2000;
  uint64_t seed = 1;
  bool help = false;
};

bool parse(int argc, char **argv, Args *a, std::string *error) {
  wakesteer::cli::ArgReader args(argc, argv, error);
  int64_t v = 0;
  while (args.next()) {
    const std::string &arg = args.arg();
    if (arg == "--help" || arg == "-h") {
      a->help = true;
    } else if (arg == "--handler") {
      if (!args.value(&a->handler)) return false;
      if (!fuzz::is_sim_handler(a->handler) && !fuzz::is_ctrl_handler(a->handler)) {
        *error = "--handler: '" + a->handler + "' is not a handler";
        return false;
      }
    } else if (arg == "--inputs") {
      if (!args.integer(&v, 1, 999999999)) return false;
      a->inputs = static_cast<long>(v);
    } else if (arg == "--seed") {
      if (!args.integer(&v, 0, 9000000000000000)) return false;
      a->seed = static_cast<uint64_t>(v);
    } else {
      *error = "unknown argument '" + arg + "'";
      return false;
    }
  }
  if (!a->help && a->handler.empty()) {
    *error = "--handler is required";
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char **argv) {
  Args a;
  std::string error;
  if (!parse(argc, argv, &a, &error)) {
    std::fprintf(stderr, "wakesteer-fuzz-handlers: %s (see --help)\n", error.c_str());
    return 2;
  }
  if (a.help) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  fuzz::Report r;
  r.handler = a.handler;
  r.seed = a.seed;
  const auto t0 = std::chrono::steady_clock::now();
  if (fuzz::is_sim_handler(a.handler))
    fuzz::fuzz_sim(a.handler, a.inputs, a.seed, &r);
  else
    fuzz::fuzz_ctrl(a.handler, a.inputs, a.seed, &r);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "{\"handler\": \"%s\", \"seed\": %llu, \"inputs\": %ld, \"mutated\": %ld, \"rejected\": %ld, "
      "\"commands_checked\": %ld, \"max_abs_yaw_deg\": %.6f, \"yaw_limit_deg\": %.1f, "
      "\"max_yaw_over_limit\": %.9f, \"sessions\": %ld, "
      "\"mpc_solves\": %ld, "
      "\"violations\": %ld, \"wall_s\": %.3f, \"inputs_per_s\": %.1f}\n",
      r.handler.c_str(), static_cast<unsigned long long>(r.seed), r.inputs, r.mutated, r.rejected, r.commands_checked,
      r.max_abs_yaw_deg, r.yaw_limit_deg, r.max_yaw_over_limit, r.sessions, r.mpc_solves, r.violations, wall_s,
      wall_s > 0.0 ? static_cast<double>(r.inputs) / wall_s : 0.0);
  return r.violations == 0 ? 0 : 1;
}
