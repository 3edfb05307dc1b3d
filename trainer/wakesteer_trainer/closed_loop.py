"""Closed-loop evaluation: a controller mode against the simulator, both as LCM processes, lockstep.

The paper's protocol (§3): one env per case (wind direction), constant inflow, greedy control for
the burn-in, then the controller for `duration_s`; per case the mean farm and turbine power over
the duration, V30 (% of turbine 5 s samples with |yaw| > 30 deg), the largest |yaw| and the
simulator's late commands. With traces: every 5 s sample of the duration (t, yaw and power per
turbine, the true inflow) and the inflow each MPC solve used (truth, the trainer's estimate or the
C policy's, from controller_status_t) — what the figures plot.

`run_cases` is used by `tools/wakesteer eval` (tools/eval.py), by the trainer's periodic evaluation
(farm.py: the exported policy in the controller's C path, mpc-policy / rl-policy, against greedy on
the same seeds) and by the demo. It needs an LCM URL with ttl=0 (a private namespace).
"""
from __future__ import annotations

import os
import time
from typing import Optional, Sequence

from .simbus import SimBus, binary, private_lcm_url

DT_S = 5.0
CONTROLLERS = ("greedy", "fixed", "mpc-ideal", "mpc-policy", "rl-policy")


def run_cases(controller: str, wds_deg: Sequence[float], *, ws_mps: float = 10.0, ti: float = 0.07,
              seed: int = 1, burn_in_s: float = 300.0, duration_s: float = 1000.0,
              model: str = "niayifar-jimenez", policy: Optional[str] = None, yaw: Optional[str] = None,
              traces: bool = False, timeout_s: float = 600.0, url: Optional[str] = None,
              tool: str = "wakesteer eval") -> dict:
    """Evaluate `controller` at each wind direction (one simulator env each, the same seed).
    Raises SystemExit with one line on any failure (a process died, a refused reset, a timeout)."""
    if controller not in CONTROLLERS:
        raise SystemExit(f"{tool}: unknown controller {controller!r} (known: {', '.join(CONTROLLERS)})")
    if controller == "fixed" and not yaw:
        raise SystemExit(f"{tool}: --controller fixed needs --yaw")
    if not (0 < ws_mps <= 50 and 0 <= ti <= 0.5 and burn_in_s >= 0 and duration_s > 0 and wds_deg):
        raise SystemExit(f"{tool}: ws in (0, 50], ti in [0, 0.5], burn-in >= 0, duration > 0, >= 1 wd")
    try:  # our own port (and 4 MB socket buffers) within the caller's private namespace
        url = private_lcm_url(url)
    except RuntimeError:
        raise SystemExit(f"{tool}: no private LCM URL (run it through tools/wakesteer, or set LCM_DEFAULT_URL with ttl=0)") from None
    from wakesteer_msgs import (channels, controller_status_t, farm_measurements_t, inflow_truth_t,
                                sim_control_t, sim_state_t)

    wds = [float(w) for w in wds_deg]
    run_id = int.from_bytes(os.urandom(4), "little")
    n_steps = int(round((burn_in_s + duration_s) / DT_S))
    bus = SimBus(url, run_id, timeout_s, tool)
    meas = {i: [] for i in range(len(wds))}
    truth = {i: {} for i in range(len(wds))}
    status = {i: [] for i in range(len(wds))}

    def mine(h):
        return h.run_id == run_id and h.env_id in meas

    def on_meas(_c, d):
        m = farm_measurements_t.decode(d)
        if mine(m.header):
            meas[m.header.env_id].append(m)

    def on_truth(_c, d):
        m = inflow_truth_t.decode(d)
        if mine(m.header):
            truth[m.header.env_id][round(m.header.t_s, 6)] = (m.ws_mps, m.wd_deg, m.ti)

    def on_status(_c, d):
        m = controller_status_t.decode(d)
        if mine(m.header):
            status[m.header.env_id].append(m)

    bus.subscribe(channels.MEAS, on_meas)
    if traces:
        bus.subscribe(channels.TRUTH, on_truth)
        bus.subscribe(channels.CTRL_STATUS, on_status)
    common = ["--envs", str(len(wds)), "--run-id", str(run_id)]
    ctrl_cmd = [binary("controller", "wakesteer-controller"), *common, "--mode", controller,
                "--start-after", repr(float(burn_in_s)), "--model", model]
    if yaw:
        ctrl_cmd += ["--yaw", yaw]
    if policy:
        ctrl_cmd += ["--policy", str(policy)]
    t_wall = time.time()
    try:
        bus.start(binary("simulator", "wakesteer-sim"), *common)
        bus.start(*ctrl_cmd)
        bus.wait_idle(len(wds))
        resets = [bus.control(e, sim_control_t.CMD_RESET, seed=int(seed), scenario_id=0, ws_mps=float(ws_mps),
                              wd_deg=wd, ti=float(ti), duration_s=burn_in_s + duration_s)
                  for e, wd in enumerate(wds)]
        for r in bus.replies(resets):
            if r.state != sim_state_t.STATE_READY:
                raise SystemExit(f"{tool}: reset refused (error {r.error})")
        done = 0
        final = []
        while done < n_steps:  # all envs step together, 12 steps (one MPC period) a command
            k = min(12, n_steps - done)
            final = bus.replies([bus.control(e, sim_control_t.CMD_STEP, n_steps=k) for e in range(len(wds))])
            bad = [r for r in final if r.state not in (sim_state_t.STATE_READY, sim_state_t.STATE_DONE)]
            if bad:
                raise SystemExit(f"{tool}: step failed (error {bad[0].error})")
            done += k
        t_grace = time.time() + 2.0  # the last statuses may trail the simulator's final reply
        bus.pump(lambda: not traces or time.time() > t_grace or all(
            any(s.header.t_s >= burn_in_s + duration_s - 1e-6 for s in status[e]) for e in range(len(wds))))
        lates = [r.n_late_cmds for r in final]
    finally:
        bus.close()
    cases = []
    for e, wd in enumerate(wds):
        ms = [m for m in meas[e] if m.header.t_s > burn_in_s + 1e-9]
        if not ms:
            raise SystemExit(f"{tool}: no measurements of case {e} arrived")
        n = ms[0].n_turbines
        turbine = [sum(m.power_w[i] for m in ms) / len(ms) for i in range(n)]
        yaws = [abs(m.yaw_offset_deg[i]) for m in ms for i in range(n)]
        case = {"wd_deg": wd, "ws_mps": ws_mps, "ti": ti, "mean_farm_power_w": sum(turbine),
                "mean_turbine_power_w": turbine, "v30_pct": 100.0 * sum(y > 30.0 for y in yaws) / len(yaws),
                "yaw_deg_max_abs": max(yaws), "deadline_misses": int(lates[e]), "samples": len(ms)}
        if traces:
            case["trace"] = {
                "t_s": [m.header.t_s for m in ms],
                "yaw_deg": [list(m.yaw_offset_deg[:n]) for m in ms],
                "power_w": [list(m.power_w[:n]) for m in ms],
                "true_inflow": [truth[e].get(round(m.header.t_s, 6)) for m in ms],  # (ws, wd, TI)
            }
            solves, last = [], None
            for s in status[e]:  # one entry per solve: the inflow the MPC used from then on
                if s.header.t_s > burn_in_s - 1e-9 and s.n_solves != last and s.n_solves > 0:
                    solves.append({"t_s": s.header.t_s, "ws_mps": s.mpc_ws_mps, "wd_deg": s.mpc_wd_deg,
                                   "ti": s.mpc_ti, "true": truth[e].get(round(s.header.t_s, 6))})
                last = s.n_solves
            case["mpc_inflow"] = solves
        cases.append(case)
    return {"controller": controller, "model": model, "seed": int(seed), "burn_in_s": burn_in_s,
            "lcm_retransmits": bus.n_retransmits,
            "duration_s": duration_s, "policy": str(policy) if policy else None,
            "wall_s": round(time.time() - t_wall, 2), "cases": cases}


def gains_over(result: dict, baseline: dict) -> dict:
    """Power gain [%] of `result` over `baseline` (same cases, e.g. greedy): per case and of the
    summed farm power (the paper's mean)."""
    base = {round(c["wd_deg"], 6): c["mean_farm_power_w"] for c in baseline["cases"]}
    per = {}
    for c in result["cases"]:
        b = base.get(round(c["wd_deg"], 6))
        if b is None:
            raise ValueError(f"baseline has no case at wd {c['wd_deg']}")
        per[f"{c['wd_deg']:g}"] = 100.0 * (c["mean_farm_power_w"] / b - 1.0)
    total = sum(c["mean_farm_power_w"] for c in result["cases"])
    total_b = sum(base[round(c["wd_deg"], 6)] for c in result["cases"])
    return {"per_wd_pct": per, "mean_pct": 100.0 * (total / total_b - 1.0)}
