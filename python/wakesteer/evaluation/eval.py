#!/usr/bin/env python3
"""eval: a controller mode against the simulator, both as LCM processes, in lockstep.

Starts wakesteer-sim (one env per wind direction) and wakesteer-controller, resets every env to
its constant inflow, lets the controller act after the burn-in (greedy before), steps through
burn-in + duration and writes per case: mean farm and turbine power over the duration, V30 (% of
turbine 5 s steps with |yaw| > 30 deg), the largest |yaw| and the simulator's deadline misses;
with --traces also every 5 s sample (yaw, power, true inflow) and the inflow of every MPC solve;
the MPC modes also the mean |inflow used - truth| (estimate_abs_error). mpc-measured: the MPC fed the
controller's own estimate from the turbines' measurements; lut: the steady yaw table (--lut FILE).
Must run inside an LCM namespace (tools/wakesteer eval makes one) or with LCM_DEFAULT_URL set.
--lcm-log FILE records every message of the run (lcm-logger) for `tools/wakesteer replay FILE`.
--attach RUN_ID starts no process: it drives a simulator and a controller started with
--run-id RUN_ID (and the same --envs, --start-after) that listen on LCM_DEFAULT_URL as it is,
e.g. on other hosts (ttl=1), and closes them at the end.
The evaluation itself is wakesteer.envs.closed_loop (also used by training and the demo).
"""
from __future__ import annotations

import argparse
import pathlib
import sys

from wakesteer.common.jsonreport import emit
from wakesteer.bus import signing

REPO = pathlib.Path(__file__).resolve().parents[3]
SHIPPED = {"mpc-policy": "sac-mpc", "rl-policy": "sac-rl"}


def wd_list(text: str) -> list:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number or a comma list of numbers: {text!r}") from None


def main(argv=None) -> int:
    from wakesteer.envs import closed_loop, fields
    ap = argparse.ArgumentParser(prog="wakesteer eval", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controller", required=True, choices=list(closed_loop.CONTROLLERS))
    ap.add_argument("--policy", help="policy file for mpc-policy / rl-policy (default: the shipped one, "
                                     "models/sac-mpc|sac-rl/policy.bin; 'builtin': the controller's compiled-in one)")
    ap.add_argument("--yaw", help="fixed offsets, e.g. 25,20,0 (--controller fixed)")
    ap.add_argument("--lut", help="yaw table for --controller lut (default: the shipped models/lut/row3.json; "
                                  "tools/wakesteer lut build makes one)")
    ap.add_argument("--wd", type=wd_list, action="append",
                    help="wind direction [deg], or a comma list (265,270,275); repeat for more cases")
    ap.add_argument("--ws", type=float, default=10.0)
    ap.add_argument("--ti", type=float, default=0.07)
    ap.add_argument("--burn-in", type=float, default=300.0)
    ap.add_argument("--duration", type=float, default=1000.0)
    ap.add_argument("--seed", type=int, default=1,
                    help="the simulator's seed: the turbulence box's entry point, the sensor noise, a wander's path, "
                         "and the turbulence field unless --field is given")
    ap.add_argument("--field", type=int, metavar="N",
                    help="the turbulence field id, 0 .. 2^31-1 (default: the seed's own, N = seed); 0-499 are test "
                         "fields, 500-999 validation, 1000 and up training (wakesteer.envs.fields)")
    ap.add_argument("--fields", metavar="IDS",
                    help="one case per field and wd, each with seed = its field id, e.g. 1-20 or 500,501 (instead "
                         "of --seed / --field)")
    closed_loop.add_farm_arguments(ap)
    closed_loop.add_estimator_arguments(ap)
    ap.add_argument("--scenario", default="", metavar="SPEC",
                    help="time-varying inflow in wakesteer-sim's --scenario syntax, e.g. wd-ramp:260:280:300:1300, "
                         "wd-wander:260:280, ws-step:8:11:800, ti-step:0.05:0.1:800, joined with ','; the clock "
                         "starts at the burn-in's start; --wd, --ws, --ti are its base (default: constant inflow)")
    ap.add_argument("--model", default="niayifar-jimenez", help="the MPC's wake model")
    ap.add_argument("--traces", action="store_true", help="add the 5 s traces and the MPC's inflow per solve")
    ap.add_argument("--json", help="write the result here (it is printed as well)")
    ap.add_argument("--timeout", type=float, default=600.0, help="give up after this many wall seconds")
    ap.add_argument("--lcm-log", help="record the run's LCM traffic into this file (lcm-logger)")
    ap.add_argument("--share-url", action="store_true",
                    help="use LCM_DEFAULT_URL's port as it is (other experiments may share it)")
    ap.add_argument("--attach", type=int, metavar="RUN_ID",
                    help="drive the simulator and controller of this run id instead of starting them")
    signing.add_key_argument(ap)
    args = ap.parse_args(argv)
    signing.use_key_argument(ap, args)
    if args.controller == "fixed" and not args.yaw:
        ap.error("--controller fixed needs --yaw")
    if not (0 < args.ws <= 50 and 0 <= args.ti <= 0.5 and args.burn_in >= 0 and args.duration > 0):
        ap.error("ws in (0, 50], ti in [0, 0.5], burn-in >= 0, duration > 0")
    if args.controller in SHIPPED and args.policy is None:  # the shipped policy (models/), when there is one
        shipped = REPO / "models" / SHIPPED[args.controller] / "policy.bin"
        if shipped.is_file():
            args.policy = str(shipped)
    if args.policy == "builtin":  # the controller's compiled-in policy (-DWAKESTEER_POLICY_C)
        args.policy = None
    elif args.policy and not pathlib.Path(args.policy).is_file():
        ap.error(f"--policy {args.policy}: no such file")
    if args.lut and not pathlib.Path(args.lut).is_file():
        ap.error(f"--lut {args.lut}: no such file")
    if args.solve_budget_ms is not None and args.attach is not None:
        ap.error("--solve-budget-ms with --attach: give it to the controller that was started")
    closed_loop.farm_arguments_or_exit(ap, args)
    settings_args = closed_loop.controller_settings_args(args, ap)
    if args.field is not None and not 0 <= args.field <= fields.FIELD_MAX:
        ap.error(f"--field {args.field}: not in 0 .. {fields.FIELD_MAX}")
    field_set = None
    if args.fields:
        if args.field is not None:
            ap.error("--fields or --field, not both")
        try:
            field_set = fields.parse(args.fields)
        except ValueError as e:
            ap.error(f"--fields: {e}")
    wds = [w for group in args.wd for w in group] if args.wd else [270.0]
    result = closed_loop.run_cases(args.controller, wds, ws_mps=args.ws, ti=args.ti, seed=args.seed,
                                   burn_in_s=args.burn_in, duration_s=args.duration, model=args.model,
                                   policy=args.policy, yaw=args.yaw, traces=args.traces, timeout_s=args.timeout,
                                   share_url=args.share_url, attach=args.attach, lcm_log=args.lcm_log,
                                   scenario=args.scenario, lut=args.lut,
                                   layout=args.layout, turbine=args.turbine, field=args.field, fields=field_set,
                                   controller_args=[*closed_loop.solve_budget_args(args.solve_budget_ms), *settings_args])
    if args.solve_budget_ms is not None:
        result["solve_budget_ms"] = args.solve_budget_ms
    emit(result, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
