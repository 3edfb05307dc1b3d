#!/usr/bin/env python3
"""lut build: the yaw look-up table of the controller's lut mode, the steady optimum of the MPC's wake model.

For every wind direction of the axis (and every wind speed of --ws) the yaw offsets of all turbines
that maximise the farm's steady power in libwake (the MPC's model, niayifar-jimenez by default, at
--ti), within +/- --bound deg: a coordinate search over each turbine's offset on a 1 deg grid, back
to front, repeated until no turbine improves, then refined on 0.25 and 0.05 deg grids; started from
greedy and from every turbine at +15 and at -15 deg (the two steering directions are separate
basins), the best kept. A set point that gains less than --min-gain % of the greedy farm power is
set to greedy (yaw travel for nothing). Prints the table's gain over greedy in the steady model
(per wind speed: the mean over the wind-direction axis, the best and at 265 / 270 / 275 deg) and
writes the JSON file the controller reads (format wakesteer-yaw-table, version 1: layout, turbine,
model, TI, axes, the table, the optimiser's settings, the gains, the command and the git revision
that made it; controller/core/yaw_table.hpp).
"""
from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[2]
FORMAT, VERSION = "wakesteer-yaw-table", 1
PAPER_ROW = ([0.0, 891.5, 1783.0], [0.0, 0.0, 0.0])  # 3 x DTU 10 MW at 5 D
GRIDS_DEG = (1.0, 0.25, 0.05)  # coordinate-search steps: the whole range, then around the best
REFINE_HALF_WIDTH = 4          # refinement grids reach this many of the previous step either side
START_YAW_DEG = 15.0           # multi-start: greedy, all +15, all -15
MAX_SWEEPS = 20                # back-to-front sweeps a grid (a bound; 3-4 suffice on the row)


def parse_layout(text: str):
    pts = [p.split(",") for p in text.split(";") if p.strip()]
    if not pts or any(len(p) != 2 for p in pts):
        raise ValueError("--layout: 'x,y;x,y;...' [m]")
    return [float(p[0]) for p in pts], [float(p[1]) for p in pts]


def axis(text: str):
    """'0:360:1' (start:stop:step, stop excluded) or a comma list."""
    if ":" in text:
        a, b, s = (float(v) for v in text.split(":"))
        if s <= 0 or b <= a:
            raise ValueError(f"axis {text!r}: start < stop, step > 0")
        return [round(v, 6) for v in np.arange(a, b - 1e-9, s)]
    return [float(v) for v in text.split(",") if v.strip()]


def order_back_to_front(x_m, y_m, wd_deg: float):
    """Turbine indices, the most downstream first."""
    th = np.radians(wd_deg)
    along = -np.asarray(x_m) * np.sin(th) - np.asarray(y_m) * np.cos(th)
    return list(np.argsort(-along, kind="stable"))


def coordinate_search(model, ws, wd, ti, order, start, bound):
    """Each turbine in order over a grid, others held, until no turbine improves; then finer grids."""
    yaw = np.array(start, float)
    best = float(model.evaluate(ws, wd, ti, yaw).power_w.sum())
    for g, step in enumerate(GRIDS_DEG):
        for _ in range(MAX_SWEEPS):
            improved = False
            for i in order:
                if g == 0:
                    cand = np.arange(-bound, bound + 1e-9, step)
                else:
                    cand = yaw[i] + step * np.arange(-REFINE_HALF_WIDTH * GRIDS_DEG[g - 1] / step,
                                                     REFINE_HALF_WIDTH * GRIDS_DEG[g - 1] / step + 1e-9)
                    cand = cand[np.abs(cand) <= bound + 1e-9]
                cases = np.repeat(yaw[None, :], cand.size, axis=0)
                cases[:, i] = cand
                p = model.evaluate_batch(cases, ws, wd, ti).power_w.sum(axis=1)
                k = int(np.argmax(p))
                if p[k] > best * (1.0 + 1e-12):
                    best, yaw[i], improved = float(p[k]), float(cand[k]), True
            if not improved:
                break
    return yaw, best


def optimise(model, x_m, y_m, ws, wd, ti, bound, min_gain_pct):
    n = len(x_m)
    greedy = float(model.evaluate(ws, wd, ti, np.zeros(n)).power_w.sum())
    order = order_back_to_front(x_m, y_m, wd)
    best_yaw, best = np.zeros(n), greedy
    for start in (np.zeros(n), np.full(n, START_YAW_DEG), np.full(n, -START_YAW_DEG)):
        yaw, p = coordinate_search(model, ws, wd, ti, order, start, bound)
        if p > best * (1.0 + 1e-12):
            best_yaw, best = yaw, p
    if 100.0 * (best / greedy - 1.0) < min_gain_pct:
        return np.zeros(n), greedy, greedy
    return best_yaw, best, greedy


def git_revision() -> str:
    try:
        rev = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def build(a) -> dict:
    from wakesteer.libwake import WakeModel
    x_m, y_m = parse_layout(a.layout) if a.layout else PAPER_ROW
    wds, wss = axis(a.wd), axis(a.ws)
    if not wds or min(wds) < 0 or max(wds) >= 360 or any(b <= c for c, b in zip(wds, wds[1:])):
        raise SystemExit("lut build: --wd ascending within [0, 360)")
    if not wss or min(wss) <= 0 or any(b <= c for c, b in zip(wss, wss[1:])):
        raise SystemExit("lut build: --ws ascending, positive")
    if not (0 < a.bound <= 90 and 0 < a.ti <= 0.5):
        raise SystemExit("lut build: --bound in (0, 90], --ti in (0, 0.5]")
    model = WakeModel(a.model, max_turbines=max(len(x_m), 1))
    model.set_layout(x_m, y_m)
    table, gains = [], {}
    for ws in wss:
        rows, p_opt, p_greedy = [], [], []
        for wd in wds:
            yaw, p, g = optimise(model, x_m, y_m, ws, wd, a.ti, a.bound, a.min_gain)
            rows.append([round(float(v), 4) for v in yaw])
            p_opt.append(p)
            p_greedy.append(g)
        table.append(rows)
        per = 100.0 * (np.array(p_opt) / np.array(p_greedy) - 1.0)
        at = {f"{w:g}": round(float(per[wds.index(w)]), 4) for w in (265.0, 270.0, 275.0) if w in wds}
        gains[f"{ws:g}"] = {"mean_over_wd_pct": round(100.0 * (sum(p_opt) / sum(p_greedy) - 1.0), 4),
                            "max_pct": round(float(per.max()), 4), "at_wd_pct": at}
    return {"format": FORMAT, "version": VERSION, "layout": {"x_m": list(map(float, x_m)), "y_m": list(map(float, y_m))},
            "turbine": "DTU 10 MW", "model": a.model, "ti": a.ti, "wd_deg": wds, "ws_mps": wss, "yaw_deg": table,
            "optimiser": {"method": "multi-start back-to-front coordinate search", "grids_deg": list(GRIDS_DEG),
                          "starts_deg": [0.0, START_YAW_DEG, -START_YAW_DEG], "bound_deg": a.bound,
                          "min_gain_pct": a.min_gain},
            "gain": {"steady_model_vs_greedy": gains},
            "command": "tools/wakesteer lut build " + " ".join(a.argv), "git_revision": git_revision()}


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(prog="wakesteer lut", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="compute a table and write it (JSON)")
    b.add_argument("--layout", help="'x,y;x,y;...' [m] (default: the paper's row, 3 x DTU 10 MW at 5 D)")
    b.add_argument("--wd", default="0:360:0.5", help="wind-direction axis [deg]: start:stop:step (stop excluded) or a list")
    b.add_argument("--ws", default="10", help="wind-speed axis [m/s]: a list or start:stop:step (default 10)")
    b.add_argument("--ti", type=float, default=0.07, help="the model's TI (default 0.07)")
    b.add_argument("--model", default="niayifar-jimenez", help="libwake model (the MPC's default)")
    b.add_argument("--bound", type=float, default=33.0, help="|yaw| bound [deg] (the yaw limit, 33)")
    b.add_argument("--min-gain", type=float, default=0.05, help="set points gaining less than this %% are greedy")
    b.add_argument("--out", default=str(REPO / "models" / "lut" / "row3.json"), help="the file written")
    a = ap.parse_args(argv)
    a.argv = argv[1:]
    t = build(a)
    out = pathlib.Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(t, separators=(",", ":")) + "\n")
    print(json.dumps({"out": str(out), "gain": t["gain"], "wd_points": len(t["wd_deg"]), "ws_points": len(t["ws_mps"])}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
