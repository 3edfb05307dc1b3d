// Steady yaw optimisation of a farm with libwake and NLopt's DIRECT: the example of a static
// wake-steering optimum that the paper's MPC approaches dynamically.
//
//   wakesteer-steady-yaw [--model NAME] [--wd 265,270,...] [--ws 10] [--ti 0.07] [--bound 33]
//                        [--evals 3000] [--json]
//
// The layout is the paper's: three DTU 10 MW turbines in a row at 5 D along x. Every turbine but the
// most downstream one is optimised within +/- bound; the most downstream one stays at zero yaw.
#include <libwake/libwake.h>
#include <nlopt.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

struct Options {
  std::string model = "bastankhah-jimenez";
  std::vector<double> wd_deg = {265.0, 270.0, 275.0};
  double ws_mps = 10.0;
  double ti = 0.07;
  double bound_deg = 33.0;
  int max_evals = 3000;
  bool json = false;
};

struct Problem {
  lw_context *context;
  lw_inflow inflow;
  int n_turbines;
  int n_free;  // turbines optimised: all but the last one
  int evaluations;
};

double farm_power_w(const Problem &p, const double *free_yaw_deg) {
  double yaw[3] = {0.0, 0.0, 0.0};
  for (int i = 0; i < p.n_free; ++i) yaw[i] = free_yaw_deg[i];
  double power[3];
  const lw_farm_result r = {nullptr, nullptr, nullptr, power};
  if (lw_evaluate(p.context, &p.inflow, yaw, &r) != LW_OK) return 0.0;
  return power[0] + power[1] + power[2];
}

double objective(unsigned n, const double *x, double *grad, void *data) {
  (void)n;
  (void)grad;  // DIRECT is derivative-free
  Problem *p = static_cast<Problem *>(data);
  ++p->evaluations;
  return farm_power_w(*p, x) * 1e-6;  // MW keeps DIRECT's tolerances meaningful
}

[[noreturn]] void usage_error(const char *message) {
  std::fprintf(stderr, "wakesteer-steady-yaw: %s (see --help)\n", message);
  std::exit(2);
}

bool parse_double(const char *text, double *out) {
  char *end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

Options parse(int argc, char **argv) {
  Options o;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    auto value = [&]() -> const char * {
      if (a + 1 >= argc) usage_error(("missing value after " + arg).c_str());
      return argv[++a];
    };
    if (arg == "--help" || arg == "-h") {
      std::printf(
          "usage: wakesteer-steady-yaw [--model NAME] [--wd LIST] [--ws MPS] [--ti TI] [--bound DEG]\n"
          "                            [--evals N] [--json]\n"
          "Steady yaw optimum of the paper's 3-turbine row (5 D, DTU 10 MW) by NLopt DIRECT over the\n"
          "two upstream yaws (the last turbine at 0), within +/- bound. Prints one row per wind\n"
          "direction: greedy and optimal farm power, gain, yaw angles, evaluations.\n"
          "  --model   libwake configuration (default bastankhah-jimenez)\n"
          "  --wd      comma-separated wind directions [deg] (default 265,270,275)\n"
          "  --ws      wind speed [m/s] (default 10)   --ti  turbulence intensity (default 0.07)\n"
          "  --bound   yaw bound [deg] (default 33)    --evals DIRECT budget (default 3000)\n"
          "  --json    one JSON object per line instead of a table\n");
      std::exit(0);
    } else if (arg == "--model") {
      o.model = value();
    } else if (arg == "--wd") {
      o.wd_deg.clear();
      std::string list = value();
      size_t start = 0;
      while (start <= list.size()) {
        const size_t comma = list.find(',', start);
        const std::string item = list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        double v;
        if (!parse_double(item.c_str(), &v)) usage_error(("bad wind direction '" + item + "'").c_str());
        o.wd_deg.push_back(v);
        if (comma == std::string::npos) break;
        start = comma + 1;
      }
    } else if (arg == "--ws") {
      if (!parse_double(value(), &o.ws_mps) || o.ws_mps <= 0) usage_error("--ws needs a positive number");
    } else if (arg == "--ti") {
      if (!parse_double(value(), &o.ti) || o.ti < 0 || o.ti > 1) usage_error("--ti needs a number in [0, 1]");
    } else if (arg == "--bound") {
      if (!parse_double(value(), &o.bound_deg) || o.bound_deg <= 0 || o.bound_deg > 90)
        usage_error("--bound needs a number in (0, 90]");
    } else if (arg == "--evals") {
      double v;
      if (!parse_double(value(), &v) || v < 10 || v > 1e7) usage_error("--evals needs a count in [10, 1e7]");
      o.max_evals = static_cast<int>(v);
    } else if (arg == "--json") {
      o.json = true;
    } else {
      usage_error(("unknown argument '" + arg + "'").c_str());
    }
  }
  return o;
}

}  // namespace

int main(int argc, char **argv) {
  const Options o = parse(argc, argv);
  lw_model_config config;
  if (lw_model_config_by_name(o.model.c_str(), &config) != LW_OK)
    usage_error(("unknown model '" + o.model + "'").c_str());
  lw_turbine turbine;
  lw_turbine_dtu10mw(&turbine);
  lw_status status;
  lw_context *context = lw_context_create(3, &turbine, &config, &status);
  if (!context) {
    std::fprintf(stderr, "wakesteer-steady-yaw: %s\n", lw_status_message(status));
    return 1;
  }
  const double d = turbine.diameter_m;
  const double x[3] = {0.0, 5.0 * d, 10.0 * d}, y[3] = {0.0, 0.0, 0.0};
  lw_set_layout(context, 3, x, y);

  if (!o.json)
    std::printf("%-8s %12s %12s %8s %9s %9s %9s %7s\n", "wd_deg", "greedy_MW", "optimal_MW", "gain_%",
                "yaw1_deg", "yaw2_deg", "yaw3_deg", "evals");
  for (double wd : o.wd_deg) {
    Problem p{context, {o.ws_mps, wd, o.ti}, 3, 2, 0};
    const double zero[2] = {0.0, 0.0};
    const double greedy_w = farm_power_w(p, zero);

    // DIRECT (Jones 1993, NLopt's unscaled-free GN_DIRECT) over the box, then a local polish by
    // BOBYQA from its best point: DIRECT finds the basin, BOBYQA the bottom, within the bounds.
    std::vector<double> lb(2, -o.bound_deg), ub(2, o.bound_deg), best(2, 0.0);
    double best_mw = 0.0;
    nlopt_opt global = nlopt_create(NLOPT_GN_DIRECT, 2);
    nlopt_set_lower_bounds(global, lb.data());
    nlopt_set_upper_bounds(global, ub.data());
    nlopt_set_max_objective(global, objective, &p);
    nlopt_set_maxeval(global, o.max_evals);
    nlopt_optimize(global, best.data(), &best_mw);
    nlopt_destroy(global);
    nlopt_opt local = nlopt_create(NLOPT_LN_BOBYQA, 2);
    nlopt_set_lower_bounds(local, lb.data());
    nlopt_set_upper_bounds(local, ub.data());
    nlopt_set_max_objective(local, objective, &p);
    nlopt_set_xtol_abs1(local, 1e-4);
    nlopt_set_maxeval(local, 500);
    std::vector<double> polished = best;
    double polished_mw = best_mw;
    if (nlopt_optimize(local, polished.data(), &polished_mw) > 0 && polished_mw > best_mw) {
      best = polished;
      best_mw = polished_mw;
    }
    nlopt_destroy(local);

    const double optimal_w = farm_power_w(p, best.data());
    const double gain_pct = 100.0 * (optimal_w / greedy_w - 1.0);
    if (o.json)
      std::printf("{\"model\":\"%s\",\"wd_deg\":%.6g,\"ws_mps\":%.6g,\"ti\":%.6g,\"greedy_w\":%.3f,"
                  "\"optimal_w\":%.3f,\"gain_pct\":%.4f,\"yaw_deg\":[%.4f,%.4f,0],\"evaluations\":%d}\n",
                  o.model.c_str(), wd, o.ws_mps, o.ti, greedy_w, optimal_w, gain_pct, best[0], best[1],
                  p.evaluations);
    else
      std::printf("%-8.2f %12.4f %12.4f %8.2f %9.2f %9.2f %9.2f %7d\n", wd, greedy_w * 1e-6,
                  optimal_w * 1e-6, gain_pct, best[0], best[1], 0.0, p.evaluations);
  }
  lw_context_destroy(context);
  return 0;
}
