#!/usr/bin/env python3
"""hil: hardware-in-the-loop-style timing. The simulator runs paced on the wall clock (k x real time:
at 60x a 5 s step every 83 ms) and applies whatever command has arrived; the controller runs as a
separate process. Measures the response latency (measurement published -> its yaw command seen on
the bus) median / p99 / max, and the simulator's deadline misses (steps without a fresh command),
MPC solves included. Writes a JSON report. With --find-max it doubles the pace from --pace until a
run has a miss and reports the highest pace with none.

Must run inside an LCM namespace (tools/wakesteer hil makes one) or with LCM_DEFAULT_URL set.
"""
from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import sys
import time

from wakesteer.common.jsonreport import emit
from wakesteer.bus import signing



DT_S = 5.0  # the simulator's step


def paced_run(pace: float, steps: int, controller: str, wd: float, url: str, tool: str = "wakesteer hil",
              while_stepping=None) -> dict:
    """One paced run of `steps` steps, raw: "meas" {seq: (arrival perf_counter, t_s)} of every
    measurement (seq 0 is the reset's, before the steps), "latency_ms" {meas seq: ms from its arrival
    to its command's}, "final" (the step's sim_state_t reply), "wall_s" of the steps.
    while_stepping(processes), if given, is a context manager entered for the steps (soak samples
    the processes' memory in it)."""
    from wakesteer.bus.simbus import SimBus
    from wakesteer_msgs import channels, farm_measurements_t, sim_control_t, sim_state_t, yaw_command_t

    run_id = int.from_bytes(os.urandom(4), "little")
    paced_s = steps * DT_S / pace
    bus = SimBus(url, run_id, 60 + paced_s * 3, tool)
    meas, latency = {}, {}

    def on_meas(m):  # the bus passes this run's well-formed messages only
        meas[m.header.seq] = (time.perf_counter(), m.header.t_s)

    def on_cmd(y):
        if y.meas_seq in meas and y.meas_seq not in latency:
            latency[y.meas_seq] = 1e3 * (time.perf_counter() - meas[y.meas_seq][0])

    bus.subscribe(channels.MEAS, farm_measurements_t, on_meas)
    bus.subscribe(channels.YAW_CMD, yaw_command_t, on_cmd)
    try:
        bus.start_processes(1, sim_args=["--mode", "paced", "--pace", repr(pace)], ctrl_args=["--mode", controller])
        time.sleep(0.3)  # the controller subscribes
        seq = bus.control(0, sim_control_t.CMD_RESET, seed=1, ws_mps=10.0, wd_deg=wd, ti=0.07)
        if bus.replies([seq])[0].state != sim_state_t.STATE_READY:
            raise SystemExit(f"{tool}: reset refused")
        with while_stepping(bus.processes) if while_stepping else contextlib.nullcontext():
            t0 = time.perf_counter()
            # answered only at the end: not sent again while it runs (a repeat would be refused)
            final = bus.replies([bus.control(0, sim_control_t.CMD_STEP, n_steps=steps)],
                                retransmit_s=paced_s + 5.0)[0]
            wall = time.perf_counter() - t0
        bus.pump(lambda: steps in latency, wait_s=2.0)  # the last measurement's command follows the final reply
    finally:
        bus.close()
    return {"meas": meas, "latency_ms": latency, "final": final, "wall_s": wall}


def one_run(pace: float, steps: int, controller: str, wd: float, url: str) -> dict:
    r = paced_run(pace, steps, controller, wd, url)
    lat = sorted(r["latency_ms"].values())
    return {"pace": pace, "steps": steps, "controller": controller, "wall_s": round(r["wall_s"], 3),
            "deadline_misses": int(r["final"].n_late_cmds), "commands_seen": len(lat),
            "latency_ms_median": statistics.median(lat) if lat else None,
            "latency_ms_p99": lat[min(len(lat) - 1, int(0.99 * len(lat)))] if lat else None,
            "latency_ms_max": lat[-1] if lat else None}


def find_max(pace: float, run_at, refine: int = 0) -> list:
    """Runs run_at(pace) -> one_run's dict, doubling the pace from `pace` until a run misses a
    deadline (or 1e5x), then `refine` bisections between the highest clean pace and the lowest
    missing one. Returns every run; highest_clean(runs) is the answer."""
    runs = [run_at(pace)]
    while runs[-1]["deadline_misses"] == 0 and runs[-1]["pace"] < 1e5:
        runs.append(run_at(runs[-1]["pace"] * 2))
    for _ in range(refine):
        lo, hi = highest_clean(runs), min((r["pace"] for r in runs if r["deadline_misses"]), default=None)
        if lo is None or hi is None:
            break
        runs.append(run_at((lo + hi) / 2))
    return runs


def highest_clean(runs: list):
    """The highest pace of the runs below every pace that missed a deadline (None: none was clean)."""
    missed = min((r["pace"] for r in runs if r["deadline_misses"]), default=float("inf"))
    clean = [r["pace"] for r in runs if r["deadline_misses"] == 0 and r["pace"] < missed]
    return max(clean) if clean else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer hil", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pace", type=float, default=60.0, help="simulated seconds per wall second (default 60)")
    ap.add_argument("--steps", type=int, default=1000, help="5 s steps (default 1000)")
    ap.add_argument("--controller", default="mpc-ideal", choices=["greedy", "mpc-ideal"], help="the controller mode (default mpc-ideal)")
    ap.add_argument("--wd", type=float, default=270.0, help="wind direction [deg] (default 270)")
    ap.add_argument("--find-max", action="store_true", help="double the pace until a deadline is missed")
    ap.add_argument("--json", help="write the report here (it is printed as well)")
    signing.add_key_argument(ap)
    args = ap.parse_args(argv)
    signing.use_key_argument(ap, args)
    if not (0.1 <= args.pace <= 1e5 and 1 <= args.steps <= 10 ** 6):
        ap.error("--pace in [0.1, 1e5], --steps in [1, 1e6]")
    url = os.environ.get("LCM_DEFAULT_URL", "")
    if "ttl=0" not in url:
        ap.error("no private LCM URL: run it as `tools/wakesteer hil`")
    run_at = lambda pace: one_run(pace, args.steps, args.controller, args.wd, url)  # noqa: E731
    runs = find_max(args.pace, run_at) if args.find_max else [run_at(args.pace)]
    report = {"runs": runs, "highest_pace_without_miss": highest_clean(runs)}
    emit(report, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
