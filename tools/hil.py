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
import json
import os
import pathlib
import statistics
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "trainer"))


def one_run(pace: float, steps: int, controller: str, wd: float, url: str) -> dict:
    from wakesteer_trainer.simbus import SimBus
    from wakesteer_msgs import channels, farm_measurements_t, sim_control_t, sim_state_t, yaw_command_t

    run_id = int.from_bytes(os.urandom(4), "little")
    bus = SimBus(url, run_id, 60 + steps * 5.0 / pace * 3, "wakesteer hil")
    meas_time, latency = {}, []

    def on_meas(c, d):
        m = farm_measurements_t.decode(d)
        if m.header.run_id == run_id:
            meas_time[m.header.seq] = time.perf_counter()

    def on_cmd(c, d):
        y = yaw_command_t.decode(d)
        if y.header.run_id == run_id and y.meas_seq in meas_time:
            latency.append(1e3 * (time.perf_counter() - meas_time[y.meas_seq]))

    bus.subscribe(channels.MEAS, on_meas)
    bus.subscribe(channels.YAW_CMD, on_cmd)
    try:
        bus.start_processes(1, sim_args=["--mode", "paced", "--pace", str(pace)], ctrl_args=["--mode", controller])
        time.sleep(0.3)  # the controller subscribes
        seq = bus.control(0, sim_control_t.CMD_RESET, seed=1, ws_mps=10.0, wd_deg=wd, ti=0.07)
        if bus.replies([seq])[0].state != sim_state_t.STATE_READY:
            raise SystemExit("wakesteer hil: reset refused")
        t0 = time.time()
        final = bus.replies([bus.control(0, sim_control_t.CMD_STEP, n_steps=steps)])[0]
        wall = time.time() - t0
    finally:
        bus.close()
    lat = sorted(latency)
    return {"pace": pace, "steps": steps, "controller": controller, "wall_s": round(wall, 3),
            "deadline_misses": int(final.n_late_cmds), "commands_seen": len(lat),
            "latency_ms_median": statistics.median(lat) if lat else None,
            "latency_ms_p99": lat[min(len(lat) - 1, int(0.99 * len(lat)))] if lat else None,
            "latency_ms_max": lat[-1] if lat else None}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer hil", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pace", type=float, default=60.0, help="simulated seconds per wall second (default 60)")
    ap.add_argument("--steps", type=int, default=1000, help="5 s steps (default 1000)")
    ap.add_argument("--controller", default="mpc-ideal", choices=["greedy", "mpc-ideal"])
    ap.add_argument("--wd", type=float, default=270.0)
    ap.add_argument("--find-max", action="store_true", help="double the pace until a deadline is missed")
    ap.add_argument("--json", help="write the report here (it is printed as well)")
    args = ap.parse_args(argv)
    if not (0.1 <= args.pace <= 1e5 and 1 <= args.steps <= 10 ** 6):
        ap.error("--pace in [0.1, 1e5], --steps in [1, 1e6]")
    url = os.environ.get("LCM_DEFAULT_URL", "")
    if "ttl=0" not in url:
        ap.error("no private LCM URL: run it as `tools/wakesteer hil`")
    runs = [one_run(args.pace, args.steps, args.controller, args.wd, url)]
    if args.find_max:
        while runs[-1]["deadline_misses"] == 0 and runs[-1]["pace"] < 1e5:
            runs.append(one_run(runs[-1]["pace"] * 2, args.steps, args.controller, args.wd, url))
    clean = [r["pace"] for r in runs if r["deadline_misses"] == 0]
    report = {"runs": runs, "highest_pace_without_miss": max(clean) if clean else None}
    text = json.dumps(report)
    if args.json:
        pathlib.Path(args.json).write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
