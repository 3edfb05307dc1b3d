#include "options.hpp"

#include <cmath>

#include "wakesteer/cli_parse.hpp"
#include "wakesteer/farm_spec.hpp"
#include "wakesteer/signed_lcm.hpp"

namespace sim {
using wakesteer::cli::to_double;
using wakesteer::cli::to_list;

const char *sim_usage() {
  return "usage: wakesteer-sim [--standalone] [options]\n"
         "A dynamic-wake-meandering farm. Without --standalone it serves N farms\n"
         "over LCM (lockstep or paced); with it, runs one farm and prints statistics as JSON.\n"
         "Farm:\n"
         "  --turbine T       dtu10mw (default) | v80 | a CSV table (ws_mps,power_w,ct) with its rotor\n"
         "                    diameter and hub height [m]: PATH:D=<m>:hub=<m>\n"
         "  --layout L        row3 (default: the paper's 3 at 5 D) | grid4x4 (5 D x 4 D) | hornsrev1 (80\n"
         "                    V80 positions) | 'x,y;x,y;...' [m] | a CSV file (x_m,y_m); 1..128 turbines,\n"
         "                    none closer than 1 D; row3 and grid4x4 in the turbine's diameters\n"
         "  --dt S            output step [s] (default 5)\n"
         "  --power-lag S     first-order power lag [s] (default 0: none)\n"
         "  --no-added-turbulence      leave out the wake-added small-scale turbulence\n"
         "  --no-turbulence   no ambient fluctuations (no meandering); TI still drives wake recovery\n"
         "  --wake-margin D   keep wakes this far beyond the last turbine downstream (default 1; pictures: 6)\n"
         "  --ws-noise STD --wd-noise STD --ws-bias B --wd-bias B   sensor noise and bias\n"
         "Standalone:\n"
         "  --ws MPS --wd DEG --ti TI  base inflow (default 10, 270, 0.07)\n"
         "  --scenario SPEC   constant | wd-step:FROM:TO:T | wd-ramp:FROM:TO:T0:T1 | wd-wander:LO:HI |\n"
         "                    the same for ws- and ti-, joined by ',' | csv:PATH\n"
         "  --hold-yaw LIST   fixed yaw offsets [deg], one per turbine (default 0)\n"
         "  --yaw-step T:I:DEG   at time T set turbine I's held yaw to DEG\n"
         "  --failure KIND:TURBINE:T_START[:DURATION[:MAGNITUDE]]   inject a failure from T_START [s] of\n"
         "                    every episode (repeatable); KIND: anemometer-stuck, anemometer-noisy (std,\n"
         "                    3 m/s), anemometer-garbage (upper bound, 40 m/s), vane-bias (10 deg), yaw-stuck,\n"
         "                    yaw-slow (rate factor, 0.2), trip, silent; DURATION 0: to the end\n"
         "  --burn-in S --duration S   statistics over [burn-in, burn-in + duration] (300, 1000)\n"
         "  --seed N          seed of the random inputs but the turbulence field (default 1)\n"
         "  --field N         standalone: the turbulence field id (default: the seed's own, field = seed)\n"
         "  --field-cache N   turbulence fields kept in memory while no farm uses them (default 16; 48 MiB\n"
         "                    each at the default box size; the fields in use are kept in any case)\n"
         "  --trace FILE      per-step CSV trace   --flow FILE  final hub-height flow field CSV\n"
         "LCM:\n"
         "  --envs N          farms served (default 1)   --run-id ID   run id of the messages (0)\n"
         "  --key FILE        sign every message and take only those signed with this key (32 random\n"
         "                    bytes, mode 0600; tools/wakesteer keygen FILE); default WAKESTEER_KEY_FILE,\n"
         "                    unset: unsigned\n"
         "  --env-ids A-B     serve only the env ids A..B (one worker of several; others' ids are ignored)\n"
         "  --mode lockstep|paced   --pace K   paced: K simulated seconds per wall second\n"
         "  --lockstep-timeout S   lockstep: wall time a step waits for its yaw command (10); then the\n"
         "                    STEP is refused (ERR_TIMEOUT), the farm holds its last valid command\n"
         "  --truth every|replies   inflow_truth_t with every measurement (default), or lockstep only\n"
         "                    with a reset's and each STEP's last one (a trainer that reads it at its\n"
         "                    decisions; a third of the messages of a training step)\n"
         "The last line of a standalone run is one JSON object: mean_turbine_power_w, mean_farm_power_w,\n"
         "mean_turbine_ws_mps, sim_s, wall_s, ...\n";
}

bool parse_sim_options(int argc, char **argv, SimOptions *o, std::string *error) {
  wakesteer::cli::ArgReader args(argc, argv, error);
  int envs_given = 0;  // --envs N, applied after the loop: --env-ids sets the count too
  std::string turbine_spec, layout_spec;  // resolved after the loop: the layout needs the turbine's D
  o->key_path = wakesteer::default_key_path();
  while (args.next()) {
    const std::string &arg = args.arg();
    auto value = [&](std::string *v) { return args.value(v); };
    auto number = [&](double *v, double low, double high) { return args.number(v, low, high); };
    std::string text;
    int64_t whole = 0;
    if (arg == "--help" || arg == "-h") {
      o->help = true;
    } else if (arg == "--standalone") {
      o->standalone = true;
    } else if (arg == "--layout") {
      if (!value(&layout_spec)) return false;
    } else if (arg == "--turbine") {
      if (!value(&turbine_spec)) return false;
    } else if (arg == "--dt") {
      if (!number(&o->farm.dt_s, 0.05, 60.0)) return false;
    } else if (arg == "--power-lag") {
      if (!number(&o->farm.power_lag_s, 0.0, 600.0)) return false;
    } else if (arg == "--no-added-turbulence") {
      o->farm.added_turbulence = false;
    } else if (arg == "--wake-margin") {
      if (!number(&o->farm.retire_margin_D, 0.0, 100.0)) return false;
    } else if (arg == "--no-turbulence") {
      o->farm.ambient_turbulence = false;
      o->farm.added_turbulence = false;
    } else if (arg == "--ws-noise") {
      if (!number(&o->farm.ws_noise_std_mps, 0.0, 10.0)) return false;
    } else if (arg == "--wd-noise") {
      if (!number(&o->farm.wd_noise_std_deg, 0.0, 45.0)) return false;
    } else if (arg == "--ws-bias") {
      if (!number(&o->farm.ws_bias_mps, -10.0, 10.0)) return false;
    } else if (arg == "--wd-bias") {
      if (!number(&o->farm.wd_bias_deg, -45.0, 45.0)) return false;
    } else if (arg == "--ws") {
      if (!number(&o->ws_mps, 0.0, 50.0)) return false;
    } else if (arg == "--wd") {
      if (!number(&o->wd_deg, -360.0, 720.0)) return false;
    } else if (arg == "--ti") {
      if (!number(&o->ti, 0.0, 0.5)) return false;
    } else if (arg == "--scenario") {
      if (!value(&o->scenario)) return false;
    } else if (arg == "--hold-yaw") {
      if (!value(&text)) return false;
      if (!to_list(text, &o->hold_yaw_deg)) {
        *error = "--hold-yaw: '" + text + "' is not a comma-separated list of numbers";
        return false;
      }
    } else if (arg == "--failure") {
      std::string spec, why;
      Failure f;
      if (!value(&spec)) return false;
      if (!parse_failure(spec, &f, &why)) {
        *error = "--failure: " + why;
        return false;
      }
      if (o->failures.size() >= static_cast<size_t>(kMaxFailures)) {
        *error = "--failure: at most " + std::to_string(kMaxFailures) + " failures";
        return false;
      }
      o->failures.push_back(f);
    } else if (arg == "--yaw-step") {
      if (!value(&o->yaw_step)) return false;
    } else if (arg == "--burn-in") {
      if (!number(&o->burn_in_s, 0.0, 1e7)) return false;
    } else if (arg == "--duration") {
      if (!number(&o->duration_s, 0.0, 1e8)) return false;
    } else if (arg == "--seed") {
      if (!args.integer(&whole, 0, 9000000000000000)) return false;
      o->seed = static_cast<uint64_t>(whole);
    } else if (arg == "--field") {
      if (!args.integer(&whole, 0, 9000000000000000)) return false;
      o->field = whole;
    } else if (arg == "--field-cache") {
      if (!args.integer(&whole, 0, 4096)) return false;
      o->field_cache = static_cast<int>(whole);
    } else if (arg == "--trace") {
      if (!value(&o->trace_csv)) return false;
    } else if (arg == "--flow") {
      if (!value(&o->flow_csv)) return false;
    } else if (arg == "--envs") {
      if (!args.integer(&whole, 1, 256)) return false;
      envs_given = static_cast<int>(whole);
    } else if (arg == "--env-ids") {
      if (!value(&text)) return false;
      const size_t dash = text.find('-', 1);
      double lo = -1, hi = -1;
      if (dash == std::string::npos || !to_double(text.substr(0, dash), &lo) || !to_double(text.substr(dash + 1), &hi) ||
          lo != std::floor(lo) || hi != std::floor(hi) || lo < 0 || hi < lo || hi > 255) {
        *error = "--env-ids: '" + text + "' is not A-B with whole numbers 0 <= A <= B <= 255";
        return false;
      }
      o->worker = true;
      o->env_offset = static_cast<int>(lo);
      o->n_envs = static_cast<int>(hi - lo) + 1;
    } else if (arg == "--key") {
      if (!value(&o->key_path)) return false;
    } else if (arg == "--run-id") {
      if (!args.integer(&o->run_id, -9000000000000000, 9000000000000000)) return false;
    } else if (arg == "--mode") {
      if (!value(&o->mode)) return false;
      if (o->mode != "lockstep" && o->mode != "paced") {
        *error = "--mode: '" + o->mode + "' is neither lockstep nor paced";
        return false;
      }
    } else if (arg == "--pace") {
      if (!number(&o->pace, 0.01, 1e6)) return false;
    } else if (arg == "--lockstep-timeout") {
      if (!number(&o->lockstep_timeout_s, 0.05, 3600)) return false;
    } else if (arg == "--truth") {
      if (!value(&text)) return false;
      if (text != "every" && text != "replies") {
        *error = "--truth: '" + text + "' is neither every nor replies";
        return false;
      }
      o->truth_every_step = text == "every";
    } else {
      *error = "unknown argument '" + arg + "'";
      return false;
    }
  }
  if (!wakesteer::cli::resolve_farm(turbine_spec, layout_spec, &o->farm.turbine, &o->farm.x_m, &o->farm.y_m, error))
    return false;
  if (envs_given && o->worker && envs_given != o->n_envs) {
    *error = "--envs " + std::to_string(envs_given) + " disagrees with --env-ids (" + std::to_string(o->n_envs) +
             " envs)";
    return false;
  }
  if (envs_given) o->n_envs = envs_given;
  if (!o->hold_yaw_deg.empty() && o->hold_yaw_deg.size() != o->farm.x_m.size()) {
    *error = "--hold-yaw has " + std::to_string(o->hold_yaw_deg.size()) + " values for " +
             std::to_string(o->farm.x_m.size()) + " turbines";
    return false;
  }
  for (const Failure &f : o->failures) {  // against the layout, which may come after the flag
    std::string why;
    if (!validate_failure(f, static_cast<int>(o->farm.x_m.size()), &why)) {
      *error = "--failure: " + why;
      return false;
    }
  }
  for (double yaw : o->hold_yaw_deg) {
    if (std::fabs(yaw) > 90.0) {
      *error = "--hold-yaw: offsets must lie within +/-90 deg";
      return false;
    }
  }
  return true;
}

}  // namespace sim
