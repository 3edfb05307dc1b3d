#!/usr/bin/env python3
"""sim-figures: pictures of the simulator, made by running wakesteer-sim --standalone.

  flow_25_20_0.png   hub-height wind speed of the paper's 3-turbine row with yaw 25/20/0 deg
                     (10 m/s, TI 0.07, wd 270, after 400 s), one instant of the meandering wakes
  yaw_step_delay.png turbine 0 yaws 0 -> 25 deg at t = 600 s (no ambient turbulence, so the
                     response stands out): rotor wind speeds of turbines 1 and 2 against the
                     advection times 5 D / U and 10 D / U
  summary.json       the numbers behind them
With --layout L (a name such as grid4x4 or hornsrev1, 'x,y;...' or a CSV; --turbine T beside it) it
draws that farm's hub-height flow instead, flow_<layout>_wd<wd>.png, at --wd with --yaw (one offset
per turbine in layout order, or one for all; default 0: greedy). --yaw-from RESULT takes the yaw
instead from a closed-loop run (`tools/wakesteer eval --traces --json RESULT`, same layout): the
offsets its controller held at the end of the case at --wd, drawn as flow_<layout>_wd<wd>_<controller>.png.
"""
from __future__ import annotations

import argparse
import csv
import json
import pathlib
import subprocess
import sys
import tempfile

D_M = 178.3


def run_sim(binary: str, args: list) -> dict:
    proc = subprocess.run([binary, "--standalone", *args], capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"wakesteer-sim failed: {proc.stderr.strip()}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def read_csv(path: pathlib.Path) -> dict:
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


def yaw_from_result(path: str, wd_deg: float, n_turbines: int):
    """(offsets, controller): the last 5 s sample's yaw of the case at wd_deg in an eval --traces
    JSON; ValueError saying what is missing."""
    try:
        res = json.loads(pathlib.Path(path).read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"--yaw-from {path}: {e}") from None
    res = res.get("result", res)
    cases = [c for c in res.get("cases", []) if abs(float(c.get("wd_deg", -1.0)) - wd_deg) < 1e-9]
    if not cases:
        raise ValueError(f"--yaw-from {path}: no case at wd {wd_deg:g}")
    trace = cases[0].get("trace") or {}
    if not trace.get("yaw_deg"):
        raise ValueError(f"--yaw-from {path}: the case has no trace (run eval with --traces)")
    yaw = [float(v) for v in trace["yaw_deg"][-1]]
    if len(yaw) != n_turbines:
        raise ValueError(f"--yaw-from {path}: {len(yaw)} turbines, the layout has {n_turbines}")
    return yaw, str(res.get("controller", "run"))


def farm_flow(args) -> int:
    """One instant (400 s) of a farm's hub-height flow under fixed yaw offsets."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from wakesteer.libwake import LibwakeError, layout, turbine_table
    try:
        x_m, y_m = layout(args.layout, turbine=args.turbine)
        diameter_m = turbine_table(args.turbine)["diameter_m"]
        yaw = [float(v) for v in args.yaw.split(",")]
    except (ValueError, LibwakeError) as e:  # a bad --yaw; a farm libwake refuses
        raise SystemExit(f"wakesteer sim-figures: {e}") from None
    n = len(x_m)
    suffix = ""
    if args.yaw_from:
        try:
            yaw, controller = yaw_from_result(args.yaw_from, args.wd, n)
        except ValueError as e:
            raise SystemExit(f"wakesteer sim-figures: {e}") from None
        suffix = f"_{controller}"
    if len(yaw) not in (1, n):
        raise SystemExit(f"wakesteer sim-figures: --yaw has {len(yaw)} values for {n} turbines")
    yaw = yaw * n if len(yaw) == 1 else yaw
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        flow_csv = pathlib.Path(tmp) / "flow.csv"
        stats = run_sim(args.binary, ["--layout", args.layout, "--turbine", args.turbine, "--wd", repr(args.wd),
                                      "--hold-yaw", ",".join(map(repr, yaw)), "--burn-in", "300", "--duration", "100",
                                      "--seed", str(args.seed), "--wake-margin", "6", "--flow", str(flow_csv)])
        f = read_csv(flow_csv)
    xs, ys = np.unique(f["x_m"]), np.unique(f["y_m"])
    ws = np.array(f["ws_mps"]).reshape(len(xs), len(ys)).T
    span = max(xs.max() - xs.min(), ys.max() - ys.min()) / diameter_m
    fig, ax = plt.subplots(figsize=(10, 10 * (ys.max() - ys.min()) / max(xs.max() - xs.min(), 1.0) + 1.2))
    im = ax.pcolormesh(xs / diameter_m, ys / diameter_m, ws, shading="auto", cmap="viridis", vmin=3, vmax=12)
    flow_rad = np.arctan2(-np.cos(np.radians(args.wd)), -np.sin(np.radians(args.wd)))  # where the wind goes
    for xi, yi, g in zip(x_m, y_m, yaw):
        a = flow_rad + np.radians(g)  # the rotor's normal (offsets counter-clockwise positive)
        dx, dy = -0.5 * np.sin(a), 0.5 * np.cos(a)
        ax.plot([xi / diameter_m - dx, xi / diameter_m + dx], [yi / diameter_m - dy, yi / diameter_m + dy], "w-",
                lw=max(0.8, 3.0 * 20.0 / max(span, 20.0)))
    fig.colorbar(im, ax=ax, label="hub-height wind speed [m/s]", shrink=0.8)
    ax.set(xlabel="x / D", ylabel="y / D", aspect="equal",
           title=f"wakesteer-sim: {args.layout}, {n} x {args.turbine}, 10 m/s, TI 7 %, wd {args.wd:g} (t = 400 s)"
                 + (f"\nheld at the final yaw of {suffix[1:]} in {pathlib.Path(args.yaw_from).name}" if suffix else ""))
    fig.tight_layout()
    name = f"flow_{pathlib.Path(args.layout).stem if '/' in args.layout else args.layout}_wd{args.wd:g}{suffix}.png"
    fig.savefig(out / name, dpi=90)
    plt.close(fig)
    print(json.dumps({"figures": [str(out / name)], "n_turbines": n, "mean_farm_power_w": stats["mean_farm_power_w"],
                      "wall_s": stats.get("wall_s")}))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer sim-figures", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", required=True, help="path of wakesteer-sim")
    ap.add_argument("--out", default="results/sim", help="output folder (default results/sim)")
    ap.add_argument("--seed", type=int, default=1, help="the simulator's seed (turbulence; default 1)")
    ap.add_argument("--layout", help="draw this farm's flow (row3, grid4x4, hornsrev1, 'x,y;...' or a CSV)")
    ap.add_argument("--turbine", default="dtu10mw", help="with --layout: dtu10mw, v80 or PATH:D=<m>:hub=<m>")
    ap.add_argument("--wd", type=float, default=270.0, help="with --layout: the wind direction [deg]")
    ap.add_argument("--yaw", default="0", help="with --layout: yaw offsets [deg], one per turbine or one for all")
    ap.add_argument("--yaw-from", metavar="RESULT", help="with --layout: the final yaw of the case at --wd in an "
                    "`eval --traces --json` result")
    args = ap.parse_args(argv)
    if args.layout:
        return farm_flow(args)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        flow_csv = pathlib.Path(tmp) / "flow.csv"
        flow_stats = run_sim(args.binary, ["--hold-yaw", "25,20,0", "--burn-in", "300", "--duration", "100",
                                           "--seed", str(args.seed), "--wake-margin", "6", "--flow", str(flow_csv)])
        f = read_csv(flow_csv)
        trace_csv = pathlib.Path(tmp) / "trace.csv"
        step_stats = run_sim(args.binary, ["--no-turbulence", "--dt", "1", "--burn-in", "0", "--duration", "1000",
                                           "--yaw-step", "600:0:25", "--trace", str(trace_csv)])
        tr = read_csv(trace_csv)

    xs, ys = np.unique(f["x_m"]), np.unique(f["y_m"])
    ws = np.array(f["ws_mps"]).reshape(len(xs), len(ys)).T
    fig, ax = plt.subplots(figsize=(10, 3.6))
    im = ax.pcolormesh(xs / D_M, ys / D_M, ws, shading="auto", cmap="viridis", vmin=3, vmax=12)
    for i, (x, yaw) in enumerate(zip([0, 5, 10], [25, 20, 0])):
        t = np.radians(yaw)
        ax.plot([x + 0.5 * np.sin(t), x - 0.5 * np.sin(t)], [-0.5 * np.cos(t), 0.5 * np.cos(t)], "w-", lw=3)
        ax.text(x, 0.75, f"T{i} {yaw}°", color="w", ha="center")
    fig.colorbar(im, ax=ax, label="hub-height wind speed [m/s]")
    ax.set(xlabel="x / D", ylabel="y / D", aspect="equal",
           title="wakesteer-sim: 3 x DTU 10 MW, 10 m/s, TI 7 %, wd 270, yaw 25/20/0 (t = 400 s)")
    fig.tight_layout()
    fig.savefig(out / "flow_25_20_0.png", dpi=120)
    plt.close(fig)

    t = np.array(tr["t_s"])
    fig, ax = plt.subplots(figsize=(8, 4))
    for i in (1, 2):
        ax.plot(t, tr[f"ws_mps_{i}"], label=f"turbine {i} rotor wind speed")
    ax2 = ax.twinx()
    ax2.plot(t, tr["yaw_deg_0"], "k--", lw=1, label="turbine 0 yaw")
    ax2.set_ylabel("turbine 0 yaw [deg]")
    for k, c in ((5, "C0"), (10, "C1")):
        ax.axvline(600 + k * D_M / 10.0, color=c, ls=":", lw=1)
        ax.text(600 + k * D_M / 10.0, ax.get_ylim()[0], f" {k} D / U", color=c, va="bottom")
    ax.set(xlim=(500, 1000), xlabel="t [s]", ylabel="rotor wind speed [m/s]",
           title="yaw step on turbine 0 at t = 600 s reaches the downstream rotors")
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(out / "yaw_step_delay.png", dpi=120)
    plt.close(fig)

    def first_change(i):
        base = tr[f"ws_mps_{i}"][int(np.searchsorted(t, 599))]
        for tk, w in zip(t, tr[f"ws_mps_{i}"]):
            if tk > 600 and abs(w - base) > 0.02:
                return tk - 600
        return None

    summary = {"flow_case": flow_stats, "yaw_step": {"turbine1_response_s": first_change(1),
                                                      "turbine2_response_s": first_change(2),
                                                      "advection_5D_s": 5 * D_M / 10, "advection_10D_s": 10 * D_M / 10,
                                                      "run": step_stats}}
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps({"figures": [str(out / "flow_25_20_0.png"), str(out / "yaw_step_delay.png")],
                      **summary["yaw_step"], "run": None}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
