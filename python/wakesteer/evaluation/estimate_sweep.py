#!/usr/bin/env python3
"""estimate-sweep: how much the MPC gains from a *wrong* inflow estimate — the room SAC-MPC has.

The MPC (controller mode mpc-estimate, the SAC-MPC path) is fed a constant estimate
(true wd + dwd, true ws + dws, TI) instead of the agent's, at each wind direction, and the farm
power over the evaluation is compared with the unbiased estimate (which is the idealised MPC) and
with greedy. A grid of biases runs as vector envs of at most 240 farms (one farm per case), each one simulator
and one controller process. The default grid (dwd -4 .. 4 deg, dws -2 .. +4 m/s, TI 0.03 .. 0.14:
525 cases, a few minutes) is wide enough to find the room: at 270 deg a wind-speed bias of
+1.5 .. +3 m/s gains over the unbiased estimate, which a grid of +/-1 m/s and TI 7 % missed. The
sweep's estimates are not limited by SAC-MPC's action ranges (obs.INFLOW_RANGES): it feeds them
through ranges of its own (SWEEP_RANGES). The paper's stack showed the same pattern.
--layout L / --turbine T sweep another farm (default the paper's row of 3 DTU 10 MW), with
--solve-budget-ms for a large one (Horns Rev 1: 10000).
Prints one JSON line; runs inside an LCM namespace (tools/wakesteer estimate-sweep makes one).
"""
from __future__ import annotations

import argparse
import itertools
import os
import pathlib
import sys

from wakesteer.common.jsonreport import emit

REPO = pathlib.Path(__file__).resolve().parents[3]


SWEEP_RANGES = {"wd_deg": (240.0, 300.0), "ws_mps": (2.0, 20.0), "ti": (0.01, 0.30)}
MAX_FARMS = 240  # farms a vector env (a process pair) of the sweep


def floats(s: str) -> list:
    return [float(v) for v in s.split(",") if v.strip()]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer estimate-sweep", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--wd", default="265,270,275", help="true wind directions [deg]")
    ap.add_argument("--dwd", default="-4,-2,0,2,4", help="wind-direction biases of the estimate [deg]")
    ap.add_argument("--dws", default="-2,-1,0,1,1.5,2,3,4", help="wind-speed biases [m/s]")
    ap.add_argument("--ti", default="0.03,0.05,0.07,0.10,0.14", help="TI values of the estimate (the truth is 0.07)")
    ap.add_argument("--duration", type=float, default=1020.0, help="agent-control seconds (multiple of 60)")
    ap.add_argument("--seed", type=int, default=1, help="the simulator's seed (turbulence; default 1)")
    ap.add_argument("--measured", action="store_true",
                    help="also run estimates from the measurements: at each decision wd = the mean of the turbines' "
                         "measured wd (ws 10, TI 0.07) — a policy that passes the measured wind direction through")
    ap.add_argument("--obs-window", type=float, default=60.0,
                    help="--measured: the observation's rolling-mean window [s] the measured wd is read from (60)")
    ap.add_argument("--json", help="also write the result here")
    from wakesteer.envs import closed_loop
    closed_loop.add_farm_arguments(ap)
    a = ap.parse_args(argv)
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        ap.error("no private LCM URL: run it as `tools/wakesteer estimate-sweep`")
    closed_loop.farm_arguments_or_exit(ap, a)
    import numpy as np

    from wakesteer.envs import obs as obsmod
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    wds, dwds, dwss, tis = floats(a.wd), floats(a.dwd), floats(a.dws), floats(a.ti)
    cases = [(wd, dwd, dws, ti) for wd in wds for dwd, dws, ti in itertools.product(dwds, dwss, tis)]
    if not 1 <= len(cases) <= 4096:
        ap.error(f"{len(cases)} cases: 1 .. 4096")
    if not all(SWEEP_RANGES["ti"][0] <= t <= SWEEP_RANGES["ti"][1] for t in tis):
        ap.error(f"--ti within {SWEEP_RANGES['ti']}")
    r = SWEEP_RANGES

    def normalised(v, lohi):
        lo, hi = lohi
        return float(np.clip(2.0 * (v - lo) / (hi - lo) - 1.0, -1.0, 1.0))
    actions = np.array([[normalised(wd + dwd, r["wd_deg"]), normalised(10.0 + dws, r["ws_mps"]), normalised(ti, r["ti"])]
                        for wd, dwd, dws, ti in cases], np.float32)
    steps = int(round(a.duration / 60.0))
    n_meas = len(wds) if a.measured else 0
    # The measured-wd estimates first (their own farms), then the grid, in chunks of MAX_FARMS farms.
    farm_wds = wds[:n_meas] + [c[0] for c in cases]
    farm_act = [None] * n_meas + list(actions)
    power = np.zeros(len(farm_wds))
    est_err = [[] for _ in range(n_meas)]
    lo, hi = obsmod.OBS_RANGES["wd_deg"]
    for first in range(0, len(farm_wds), MAX_FARMS):
        ids = list(range(first, min(first + MAX_FARMS, len(farm_wds))))
        env = WakeFarmVecEnv(len(ids), "sac-mpc", episode_s=60.0 * steps, autoreset=False, inflow_ranges=r,
                             obs_window_s=a.obs_window, burn_in_s=max(300.0, a.obs_window), layout=a.layout,
                             turbine=a.turbine, extra_controller_args=tuple(closed_loop.solve_budget_args(a.solve_budget_ms)))
        try:
            obs, _ = env.reset(seed=0, options={"wd_deg": [farm_wds[i] for i in ids], "sim_seed": a.seed})
            for _ in range(steps):
                act = np.zeros((len(ids), 3), np.float32)
                for j, i in enumerate(ids):
                    if i >= n_meas:
                        act[j] = farm_act[i]
                        continue
                    # the observation's wd inputs (the turbines' 60 s means) back to degrees
                    wd_meas = float(np.mean(obs[j, 1:3 * env.n_turbines:3])) * (hi - lo) / 2.0 + (hi + lo) / 2.0
                    est_err[i].append(abs(wd_meas - wds[i]))
                    act[j] = [normalised(wd_meas, r["wd_deg"]), normalised(10.0, r["ws_mps"]), normalised(0.07, r["ti"])]
                obs, _, _, _, info = env.step(act)
                power[ids] += info["farm_power_w"] / steps
        finally:
            env.close()
    meas_power = power[:n_meas]
    power = power[n_meas:]
    out = {"benchmark": "estimate-sweep", "layout": a.layout or "row3", "turbine": a.turbine or "dtu10mw",
           "seed": a.seed, "duration_s": 60.0 * steps, "obs_window_s": a.obs_window, "cases": []}
    for (wd, dwd, dws, ti), p in zip(cases, power):
        ref = next(pp for (w2, d2, s2, t2), pp in zip(cases, power) if w2 == wd and d2 == 0 and s2 == 0 and abs(t2 - 0.07) < 1e-9) \
            if any(c[0] == wd and c[1] == 0 and c[2] == 0 and abs(c[3] - 0.07) < 1e-9 for c in cases) else None
        out["cases"].append({"wd_deg": wd, "dwd_deg": dwd, "dws_mps": dws, "ti": ti, "farm_power_w": float(p),
                             "vs_unbiased_pct": None if ref is None else 100.0 * (p / ref - 1.0)})
    best = {}
    for c in out["cases"]:
        if c["vs_unbiased_pct"] is not None and (c["wd_deg"] not in best or c["vs_unbiased_pct"] > best[c["wd_deg"]]["vs_unbiased_pct"]):
            best[c["wd_deg"]] = c
    out["best_per_wd"] = {f"{k:g}": v for k, v in best.items()}
    const = {}
    for c in out["cases"]:  # one bias for every wd: the mean over wds
        if c["vs_unbiased_pct"] is not None:
            const.setdefault((c["dwd_deg"], c["dws_mps"], c["ti"]), []).append(c["farm_power_w"])
    refs = [next(c["farm_power_w"] for c in out["cases"] if c["wd_deg"] == wd and c["dwd_deg"] == 0 and c["dws_mps"] == 0
                 and abs(c["ti"] - 0.07) < 1e-9) for wd in wds] if all(wd in best for wd in wds) else None
    if refs:
        k, v = max(const.items(), key=lambda kv: sum(kv[1]))
        out["best_constant_bias"] = {"dwd_deg": k[0], "dws_mps": k[1], "ti": k[2],
                                     "vs_unbiased_pct": 100.0 * (sum(v) / sum(refs) - 1.0)}
        out["best_wd_dependent_vs_unbiased_pct"] = 100.0 * (sum(b["farm_power_w"] for b in best.values()) / sum(refs) - 1.0)
    if n_meas:
        out["measured_wd"] = []
        for k, wd in enumerate(wds):
            ref = next((c["farm_power_w"] for c in out["cases"] if c["wd_deg"] == wd and c["dwd_deg"] == 0
                        and c["dws_mps"] == 0 and abs(c["ti"] - 0.07) < 1e-9), None)
            out["measured_wd"].append({"wd_deg": wd, "farm_power_w": float(meas_power[k]),
                                       "mean_abs_wd_error_deg": float(np.mean(est_err[k])),
                                       "vs_unbiased_pct": None if ref is None else 100.0 * (meas_power[k] / ref - 1.0)})
    emit(out, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
