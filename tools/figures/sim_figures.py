#!/usr/bin/env python3
"""sim-figures: pictures of the simulator, made by running wakesteer-sim --standalone.

  flow_25_20_0.png   hub-height wind speed of the paper's 3-turbine row with yaw 25/20/0 deg
                     (10 m/s, TI 0.07, wd 270, after 400 s), one instant of the meandering wakes
  yaw_step_delay.png turbine 0 yaws 0 -> 25 deg at t = 600 s (no ambient turbulence, so the
                     response stands out): rotor wind speeds of turbines 1 and 2 against the
                     advection times 5 D / U and 10 D / U
  summary.json       the numbers behind them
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer sim-figures", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", required=True, help="path of wakesteer-sim")
    ap.add_argument("--out", default="results/sim", help="output folder (default results/sim)")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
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
