#!/usr/bin/env python3
"""failures: the simulator's failure injection against the controller's plausibility checks.

For each failure (one turbine's anemometer stuck, noisy or returning garbage, a vane bias, a yaw
actuator stuck or slowed, a trip, a turbine gone silent) it runs the closed loop (simulator and
controller as LCM processes, lockstep, the paper's case at each --wd) three ways: without the
failure, with it, and with it but the controller's checks off (--no-plausibility). It reports when
the checks flagged what on which turbine, how the controller reacted (its fallback flags), the
largest |yaw| commanded into the farm, and the farm power against the no-failure run with and
without the checks. JSON to stdout (and --json FILE), a markdown table to stderr.
Must run inside an LCM namespace (tools/wakesteer failures makes one) or with LCM_DEFAULT_URL set.
"""
from __future__ import annotations

import argparse
import pathlib
import sys

from wakesteer.common.jsonreport import emit

REPO = pathlib.Path(__file__).resolve().parents[3]
SHIPPED = {"mpc-policy": "sac-mpc", "rl-policy": "sac-rl"}

# The default table: the onset 300 s into the controller's time (burn-in 300 s) for sensors and
# trips; actuators fail as the controller starts to steer, when it asks them to move.
DEFAULT_FAILURES = [
    {"kind": "anemometer-stuck", "turbine": 1, "t_start_s": 600.0},
    {"kind": "anemometer-noisy", "turbine": 1, "t_start_s": 600.0},
    {"kind": "anemometer-garbage", "turbine": 1, "t_start_s": 600.0},
    {"kind": "vane-bias", "turbine": 1, "t_start_s": 600.0},
    {"kind": "yaw-stuck", "turbine": 0, "t_start_s": 300.0},
    {"kind": "yaw-slow", "turbine": 0, "t_start_s": 300.0},
    {"kind": "trip", "turbine": 0, "t_start_s": 600.0},
    {"kind": "silent", "turbine": 1, "t_start_s": 600.0},
]


def summarise(failure: dict, base: dict, checked: dict, unchecked: dict) -> dict:
    """One failure's row: detection per case, power against the no-failure run."""
    cases = []
    for b, c, u in zip(base["cases"], checked["cases"], unchecked["cases"]):
        flagged = {k: t for k, t in c["turbine_faults"].items()}
        own = {k: t for k, t in flagged.items() if k.startswith(f"{failure['turbine']}:")}
        first = min(own.values()) if own else None
        cases.append({
            "wd_deg": c["wd_deg"],
            "flagged": flagged,
            "detected_after_s": None if first is None else round(first - failure["t_start_s"], 3),
            "fallbacks": c["fallbacks"],
            "yaw_deg_max_abs": c["yaw_deg_max_abs"],
            "power_vs_no_failure_pct": 100.0 * (c["mean_farm_power_w"] / b["mean_farm_power_w"] - 1.0),
            "power_vs_no_failure_unchecked_pct": 100.0 * (u["mean_farm_power_w"] / b["mean_farm_power_w"] - 1.0),
        })
    total = lambda r: sum(c["mean_farm_power_w"] for c in r["cases"])  # noqa: E731
    return {"failure": failure, "cases": cases,
            "power_vs_no_failure_pct": 100.0 * (total(checked) / total(base) - 1.0),
            "power_vs_no_failure_unchecked_pct": 100.0 * (total(unchecked) / total(base) - 1.0)}


def main(argv=None) -> int:
    from wakesteer.envs import closed_loop
    ap = argparse.ArgumentParser(prog="wakesteer failures", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controller", default="mpc-ideal", choices=["greedy", "mpc-ideal", "mpc-measured", "mpc-policy", "rl-policy", "lut"],
                    help="the controller mode the failures meet (default mpc-ideal)")
    ap.add_argument("--policy", help="policy file (mpc-policy / rl-policy; default the shipped one)")
    ap.add_argument("--wd", type=float, action="append", help="wind direction [deg] (repeat; default 265, 275)")
    ap.add_argument("--seed", type=int, default=1, help="the simulator's seed (turbulence; default 1)")
    ap.add_argument("--duration", type=float, default=1000.0, help="controller time after the 300 s burn-in")
    ap.add_argument("--failure", action="append", metavar="KIND:TURBINE:T_START[:DURATION[:MAGNITUDE]]",
                    help="instead of the default table (repeat)")
    ap.add_argument("--json", help="write the report here (it is printed as well)")
    args = ap.parse_args(argv)
    failures = DEFAULT_FAILURES
    if args.failure:
        failures = []
        for spec in args.failure:
            parts = spec.split(":")
            try:
                if not 3 <= len(parts) <= 5 or parts[0] not in closed_loop.FAILURE_KINDS:
                    raise ValueError
                f = {"kind": parts[0], "turbine": int(parts[1]), "t_start_s": float(parts[2])}
                if len(parts) > 3:
                    f["duration_s"] = float(parts[3])
                if len(parts) > 4:
                    f["magnitude"] = float(parts[4])
            except ValueError:
                ap.error(f"--failure {spec!r}: KIND:TURBINE:T_START[:DURATION[:MAGNITUDE]], KIND one of "
                         + ", ".join(closed_loop.FAILURE_KINDS))
            failures.append(f)
    if not 0 < args.duration <= 1e5:
        ap.error("--duration in (0, 1e5]")
    policy = args.policy
    if args.controller in SHIPPED and policy is None:
        policy = str(REPO / "models" / SHIPPED[args.controller] / "policy.bin")
    wds = args.wd or [265.0, 275.0]
    run = lambda **kw: closed_loop.run_cases(args.controller, wds, seed=args.seed, duration_s=args.duration,  # noqa: E731
                                             policy=policy, tool="wakesteer failures", **kw)
    base = run()
    rows = [summarise(f, base, run(failures=[f]), run(failures=[f], controller_args=["--no-plausibility"]))
            for f in failures]
    report = {"controller": args.controller, "policy": policy, "wd_deg": wds, "seed": args.seed,
              "burn_in_s": 300.0, "duration_s": args.duration,
              "no_failure_flagged": [c["turbine_faults"] for c in base["cases"]], "failures": rows}
    print("| failure | turbine | onset [s] | flagged (after [s]) | reaction | max abs yaw [deg] | power vs no failure"
          " | without the checks |", file=sys.stderr)
    print("|---|---|---|---|---|---|---|---|", file=sys.stderr)
    for r in rows:
        f = r["failure"]
        flags = sorted({k.split(":", 1)[1] for c in r["cases"] for k in c["flagged"] if k.startswith(f"{f['turbine']}:")})
        after = [c["detected_after_s"] for c in r["cases"]]
        after_txt = "/".join("–" if a is None else f"{a:g}" for a in after)
        react = sorted({k for c in r["cases"] for k in c["fallbacks"] if k not in ("rate_clipped",)})
        print(f"| {f['kind']} | {f['turbine']} | {f['t_start_s']:g} | {', '.join(flags) or 'none'} ({after_txt}) | "
              f"{', '.join(react) or '–'} | {max(c['yaw_deg_max_abs'] for c in r['cases']):.1f} | "
              f"{r['power_vs_no_failure_pct']:+.2f} % | {r['power_vs_no_failure_unchecked_pct']:+.2f} % |", file=sys.stderr)
    emit(report, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
