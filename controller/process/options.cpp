// wakesteer-controller's command line: the options, their checks (one line each, before any LCM
// is opened) and the control law they ask for.
#include <cmath>
#include <cstdlib>
#include <string>

#include "server.hpp"
#include "wakesteer/cli_parse.hpp"
#include "wakesteer/farm_spec.hpp"
#include "wakesteer/signed_lcm.hpp"

namespace ctrl {

using wakesteer::cli::to_list;

namespace {
constexpr double kLutAdaptivePeriod_s = 20.0;  // lut-adaptive's table decisions (see below)
}  // namespace

const char *controller_usage() {
  return "usage: wakesteer-controller [options]\n"
         "The supervisory controller: answers every farm_measurements_t of its run with a yaw_command_t.\n"
         "  --mode M          greedy | fixed | mpc-ideal | mpc-estimate | mpc-policy | rl-direct | rl-policy |\n"
         "                    mpc-measured (the MPC fed an estimate from the turbines' own measurements) |\n"
         "                    lut (a steady yaw table on the filtered measured wd, with hysteresis) |\n"
         "                    mpc-adaptive (mpc-measured on the adaptive estimate: --estimate-filter\n"
         "                    adaptive, and --estimate-wd all unless given) | lut-adaptive (lut on the\n"
         "                    adaptive estimate: every vane and a table decision every 20 s unless given)\n"
         "  --yaw LIST        fixed offsets [deg] for --mode fixed\n"
         "  --lut FILE        yaw table for --mode lut (tools/wakesteer lut build; default: the shipped\n"
         "                    models/lut/row3.json of the source tree it was built from)\n"
         "  --lut-hysteresis DEG  the table's wd input moves only when the filtered wd leaves this band (1)\n"
         "  --estimate-window S, --estimate-ti-window S, --estimate-ema W, --estimate-wd free-stream|all\n"
         "                    mpc-measured / lut's estimate: ws and wd means over S (60), TI over S (600),\n"
         "                    EMA weight a decision (0.3), the vanes the wd is read from (free-stream)\n"
         "  --estimate-filter ema|adaptive  ema (default): window means, then the EMA; adaptive: the\n"
         "                    farm means since the last detected change (segment_tracker.hpp), wd with\n"
         "                    its trend; --estimate-segment S (600) the longest segment,\n"
         "                    --estimate-fast-window S (40) the change test's window, --estimate-wd-change\n"
         "                    DEG (3.5) and --estimate-ws-change MPS (0.5) its thresholds, --estimate-wd-lead\n"
         "                    S (60) how far ahead a trending wd is read\n"
         "  --estimate-correction  mpc-estimate: the trainer's inflow_estimate_t (SOURCE_CORRECTION) is a\n"
         "                    correction (dws, dwd, dti) to that classical estimate, not the estimate\n"
         "  --key FILE        sign every message and take only those signed with this key (32 random\n"
         "                    bytes, mode 0600; tools/wakesteer keygen FILE); default WAKESTEER_KEY_FILE,\n"
         "                    unset: unsigned\n"
         "  --policy FILE     policy file (WSPOLICY) for mpc-policy / rl-policy; default: the compiled-in one\n"
         "  --envs N          envs served (default 1)      --run-id ID   run id (default 0)\n"
         "  --turbine T       dtu10mw (default) | v80 | PATH:D=<m>:hub=<m> (a CSV ws_mps,power_w,ct): the\n"
         "                    MPC's model and the plausibility checks (must match the simulator's)\n"
         "  --layout L        row3 (default) | grid4x4 | hornsrev1 | 'x,y;x,y;...' [m] | a CSV (x_m,y_m):\n"
         "                    as the simulator's --layout (must match it)\n"
         "  --model NAME      the MPC's libwake model (default niayifar-jimenez)\n"
         "  --dt S            step of the simulator and the MPC (default 5)\n"
         "  --period S        MPC re-solve period (default 60)   --rl-period S  SAC-RL decisions (10)\n"
         "  --start-after S   greedy until this time of an episode (burn-in; default 0)\n"
         "  --no-plausibility do not check the measurements (anemometer, vane, actuator, trip, silence)\n"
         "  --yaw-limit DEG   |yaw| limit of the MPC and the safety layer (default 33; rl-policy: the\n"
         "                    policy's own unless given)\n"
         "  --input-timeout S wall time a decision waits for the trainer's estimate or rates (default 5);\n"
         "                    after one timeout decisions do not wait until the trainer sends again\n"
         "  --meas-timeout S  wall time without a measurement after which the simulator counts as dead or\n"
         "                    silent (default 10): logged, a MODE_HOLD status; on resuming, hold then greedy\n"
         "  --solve-budget-ms MS  an MPC solve longer than this is a counted deadline miss (default 1000)\n"
         "  --status every|events  controller_status_t for every measurement (default), or only for an\n"
         "                    episode's first, a solve, a hold, a change of command mode or of fallback flags\n"
         "                    (a trainer that reads none of the others; a quarter of a training step's\n"
         "                    messages)\n";
}

bool parse_controller_options(int argc, char **argv, ControllerOptions *o, std::string *error) {
  wakesteer::cli::ArgReader args(argc, argv, error);
  std::string turbine_spec, layout_spec;  // resolved after the loop: the layout needs the turbine's D
  bool estimate_wd_given = false;         // the adaptive modes read every vane unless told otherwise
  bool period_given = false;              // lut-adaptive decides every 20 s unless told otherwise
  o->key_path = wakesteer::default_key_path();
  while (args.next()) {
    const std::string &arg = args.arg();
    auto value = [&](std::string *v) { return args.value(v); };
    auto number = [&](double *v, double low, double high) { return args.number(v, low, high); };
    std::string text;
    int64_t whole = 0;
    if (arg == "--help" || arg == "-h") {
      o->help = true;
    } else if (arg == "--mode") {
      if (!value(&o->mode)) return false;
      Mode m;
      if (!parse_mode(o->mode, &m)) {
        *error = "--mode: '" + o->mode + "' is not a mode";
        return false;
      }
    } else if (arg == "--key") {
      if (!value(&o->key_path)) return false;
    } else if (arg == "--policy") {
      if (!value(&o->policy_path)) return false;
    } else if (arg == "--lut") {
      if (!value(&o->lut_path)) return false;
    } else if (arg == "--lut-hysteresis") {
      if (!number(&o->lut_hysteresis_deg, 0, 30)) return false;
    } else if (arg == "--estimate-window") {
      if (!number(&o->estimator.window_s, 1, 3600)) return false;
    } else if (arg == "--estimate-ti-window") {
      if (!number(&o->estimator.ti_window_s, 1, 3600)) return false;
    } else if (arg == "--estimate-ema") {
      if (!number(&o->estimator.ema_weight, 0.01, 1)) return false;
    } else if (arg == "--estimate-wd") {
      if (!value(&text)) return false;
      if (text != "free-stream" && text != "all") {
        *error = "--estimate-wd: '" + text + "' is neither free-stream nor all";
        return false;
      }
      o->estimator.wd_from_all_vanes = text == "all";
      estimate_wd_given = true;
    } else if (arg == "--estimate-filter") {
      if (!value(&text)) return false;
      if (text != "ema" && text != "adaptive") {
        *error = "--estimate-filter: '" + text + "' is neither ema nor adaptive";
        return false;
      }
      o->estimator.filter = text == "adaptive" ? InflowEstimatorConfig::Filter::kAdaptive : InflowEstimatorConfig::Filter::kEma;
    } else if (arg == "--estimate-segment") {
      if (!number(&o->estimator.segment_max_s, 10, 3600)) return false;
    } else if (arg == "--estimate-fast-window") {
      if (!number(&o->estimator.fast_window_s, 5, 1800)) return false;
    } else if (arg == "--estimate-wd-change") {
      if (!number(&o->estimator.wd_change_deg, 0.01, 90)) return false;
    } else if (arg == "--estimate-ws-change") {
      if (!number(&o->estimator.ws_change_mps, 0.01, 30)) return false;
    } else if (arg == "--estimate-wd-lead") {
      if (!number(&o->estimator.wd_lead_s, 0, 3600)) return false;
    } else if (arg == "--estimate-correction") {
      o->estimate_correction = true;
    } else if (arg == "--rl-period") {
      if (!number(&o->rl_period_s, 1, 3600)) return false;
    } else if (arg == "--solve-budget-ms") {
      if (!number(&o->solve_budget_ms, 0.01, 1e7)) return false;
    } else if (arg == "--input-timeout") {
      if (!number(&o->input_timeout_s, 0.01, 3600)) return false;
    } else if (arg == "--meas-timeout") {
      if (!number(&o->meas_timeout_s, 0.05, 3600)) return false;
    } else if (arg == "--status") {
      if (!value(&text)) return false;
      if (text != "every" && text != "events") {
        *error = "--status: '" + text + "' is neither every nor events";
        return false;
      }
      o->status_every_step = text == "every";
    } else if (arg == "--yaw") {
      if (!value(&text) || !to_list(text, &o->fixed_yaw_deg)) {
        *error = "--yaw: a comma-separated list of numbers";
        return false;
      }
    } else if (arg == "--layout") {
      if (!value(&layout_spec)) return false;
    } else if (arg == "--turbine") {
      if (!value(&turbine_spec)) return false;
    } else if (arg == "--model") {
      if (!value(&o->model)) return false;
      lw_model_config c;
      if (lw_model_config_by_name(o->model.c_str(), &c) != LW_OK) {
        *error = "--model: unknown wake model '" + o->model + "'";
        return false;
      }
    } else if (arg == "--envs") {
      if (!args.integer(&whole, 1, 256)) return false;
      o->n_envs = static_cast<int>(whole);
    } else if (arg == "--run-id") {
      if (!args.integer(&o->run_id, -9000000000000000, 9000000000000000)) return false;
    } else if (arg == "--dt") {
      if (!number(&o->dt_s, 0.5, 60)) return false;
    } else if (arg == "--period") {
      if (!number(&o->period_s, 1, 3600)) return false;
      period_given = true;
    } else if (arg == "--no-plausibility") {
      o->plausibility = false;
    } else if (arg == "--start-after") {
      if (!number(&o->start_after_s, 0, 1e8)) return false;
    } else if (arg == "--yaw-limit") {
      if (!number(&o->yaw_limit_deg, 1, 90)) return false;
      o->yaw_limit_given = true;
    } else {
      *error = "unknown argument '" + arg + "'";
      return false;
    }
  }
  if (o->help) return true;
  const bool adaptive_mode = o->mode == "mpc-adaptive" || o->mode == "lut-adaptive";
  if (adaptive_mode && !estimate_wd_given) o->estimator.wd_from_all_vanes = true;
  // A table decision costs a lookup: the adaptive estimate is read every 20 s (measured on
  // validation fields: +0.8 point on the wd ramp, +0.3 on the wander, nothing lost in steady wind).
  if (o->mode == "lut-adaptive" && !period_given) o->period_s = kLutAdaptivePeriod_s;
  if (o->estimate_correction && o->mode != "mpc-estimate") {
    *error = "--estimate-correction is for --mode mpc-estimate (a correction policy file says so itself)";
    return false;
  }
  if (!wakesteer::cli::resolve_farm(turbine_spec, layout_spec, &o->turbine, &o->x_m, &o->y_m, error)) return false;
  if (o->mode == "fixed" && o->fixed_yaw_deg.size() != o->x_m.size()) {
    *error = "--mode fixed needs --yaw with one offset per turbine";
    return false;
  }
  for (double y : o->fixed_yaw_deg)
    if (std::fabs(y) > o->yaw_limit_deg) {
      *error = "--yaw: offsets must lie within the yaw limit";
      return false;
    }
  return true;
}

ControlConfig control_config(const ControllerOptions &options) {
  ControlConfig cc;
  parse_mode(options.mode, &cc.mode);
  cc.fixed_yaw_deg = options.fixed_yaw_deg;
  cc.x_m = options.x_m;
  cc.y_m = options.y_m;
  cc.turbine = options.turbine;
  cc.mpc.model = options.model;
  cc.dt_s = options.dt_s;
  cc.mpc_period_s = options.period_s;
  cc.rl_period_s = options.rl_period_s;
  cc.start_after_s = options.start_after_s;
  cc.plausibility = options.plausibility;
  cc.yaw_limit_deg = options.yaw_limit_deg;
  cc.estimator = options.estimator;
  cc.estimate_correction = options.estimate_correction;
  cc.lut_hysteresis_deg = options.lut_hysteresis_deg;
  return cc;
}

}  // namespace ctrl
