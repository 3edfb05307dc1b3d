#!/usr/bin/env python3
"""lut build: the yaw look-up table of the controller's lut mode, the steady optimum of the MPC's wake model.

For every wind direction of the axis (and every wind speed of --ws) the yaw offsets of all turbines
that maximise the farm's steady power in libwake (the MPC's model, niayifar-jimenez by default, at
--ti), within +/- --bound deg: a coordinate search over each turbine's offset on a 1 deg grid, back
to front, repeated until no turbine improves, then refined on 0.25 and 0.05 deg grids; started from
greedy and from every turbine at +15 and at -15 deg (the two steering directions are separate
basins), the best kept. A set point that gains less than --min-gain % of the greedy farm power is
set to greedy (yaw travel for nothing), and so is every set point above the turbine's rated speed unless
--above-rated (RATED_FRACTION). Any farm: --layout and --turbine as every process takes
them (row3, grid4x4, hornsrev1, 'x,y;...', a CSV; dtu10mw, v80, PATH:D=<m>:hub=<m>); --wind-rose R
takes the axes from a rose (its wind directions and speeds). A wd range start:stop:step may cross
north (340:20:1, or 350:370:1); such a sector is written with greedy guard points at its ends so
that the controller, which reads the axis as one ascending list, is greedy outside it. Prints the
table's gain over greedy in the steady model (per wind speed: the mean over the wind-direction
axis, the best and at 265 / 270 / 275 deg) and writes the JSON file the controller reads (format
wakesteer-yaw-table, version 1: layout, turbine, model, TI, axes, the table, the optimiser's
settings and its wall time, the gains, the command, the git revision and the date that made it;
controller/core/yaw_table.hpp). A file under models/ (a shipped table) is overwritten only with
--force.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import re
import subprocess
import sys
import time

import numpy as np
from wakesteer.common.jsonreport import cpu_model

REPO = pathlib.Path(__file__).resolve().parents[3]
FORMAT, VERSION = "wakesteer-yaw-table", 1
DEFAULT_WD, DEFAULT_WS = "0:360:0.5", "10"
GRIDS_DEG = (1.0, 0.25, 0.05)  # coordinate-search steps: the whole range, then around the best
# Above rated the rotor sheds thrust by pitch and steering gains little; the tables' ripples there
# (PyWake's DTU 10 MW: 10.00 MW at 14 m/s, 10.04 at 15) would be "optimised" by yawing onto a bump.
# Greedy above the lowest speed whose power is this fraction of the largest (unless --above-rated).
RATED_FRACTION = 0.99
REFINE_HALF_WIDTH = 4          # refinement grids reach this many of the previous step either side
START_YAW_DEG = 15.0           # multi-start: greedy, all +15, all -15
MAX_SWEEPS = 20                # back-to-front sweeps a grid (a bound; 3-4 suffice on the row)


def axis(text: str, flag: str):
    """'0:360:1' (start:stop:step, stop excluded) or a comma list; SystemExit naming the flag."""
    try:
        if ":" in text:
            a, b, step = (float(v) for v in text.split(":"))
            if not (step > 0 and b > a):
                raise ValueError
            return [round(v, 6) for v in np.arange(a, b - 1e-9, step)]
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise SystemExit(f"lut build: {flag} {text!r}: start:stop:step with start < stop and step > 0, or a list") from None


def wd_axis(text: str):
    """The wd axis in [0, 360) ascending, and the greedy guard points of a sector that crosses north.
    A range may cross north as start > stop (340:20:1) or run past 360 (350:370:1)."""
    if ":" in text:
        parts = text.split(":")
        if len(parts) == 3:
            try:
                a, b, step = (float(v) for v in parts)
            except ValueError:
                raise SystemExit(f"lut build: --wd {text!r}: start:stop:step") from None
            if 0 <= b < a < 360:                      # across north: 340:20:1 is 340 .. 379 (19)
                b += 360.0
            if not (step > 0 and b > a and b - a <= 360.0 + 1e-9 and 0 <= a < 360):
                raise SystemExit(f"lut build: --wd {text!r}: a range within one turn, start in [0, 360), step > 0")
            raw = [round(v, 6) for v in np.arange(a, b - 1e-9, step)]
            wrapped = sorted(round(v % 360.0, 6) for v in raw)
            guards = []
            full = b - a >= 360.0 - 1e-9 or (b - a + step >= 360.0 - 1e-9)
            if raw[-1] >= 360.0 and not full:          # a sector across north: greedy beyond its ends
                guards = [round((raw[-1] + step) % 360.0, 6), round((a - step) % 360.0, 6)]
                guards = [g for g in guards if g not in wrapped]
            if len(set(wrapped)) != len(wrapped):
                raise SystemExit(f"lut build: --wd {text!r}: the range covers a direction twice")
            return wrapped, guards
    wds = axis(text, "--wd")
    if not wds or min(wds) < 0 or max(wds) >= 360 or any(b <= c for c, b in zip(wds, wds[1:])):
        raise SystemExit("lut build: --wd ascending within [0, 360)")
    return wds, []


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
    if not greedy > 0.0:  # below cut-in: no power to gain, greedy
        return np.zeros(n), greedy, greedy
    order = order_back_to_front(x_m, y_m, wd)
    best_yaw, best = np.zeros(n), greedy
    for start in (np.zeros(n), np.full(n, START_YAW_DEG), np.full(n, -START_YAW_DEG)):
        yaw, p = coordinate_search(model, ws, wd, ti, order, start, bound)
        if p > best * (1.0 + 1e-12):
            best_yaw, best = yaw, p
    if 100.0 * (best / greedy - 1.0) < min_gain_pct:
        return np.zeros(n), greedy, greedy
    return best_yaw, best, greedy


def slug(spec: str) -> str:
    """A file-name part for a layout or turbine spec (a name, or a file's stem)."""
    stem = pathlib.Path(spec.split(":")[0]).stem if ("/" in spec or spec.endswith(".csv")) else spec
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", stem)[:40] or "farm"


def git_revision() -> str:
    try:
        rev = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def farm(layout_spec: str, turbine_spec: str):
    """(x_m, y_m) of --layout for --turbine, checked as the processes check it; SystemExit naming the flag."""
    from wakesteer import libwake
    try:
        libwake.turbine_table(turbine_spec)
    except libwake.LibwakeError as e:
        raise SystemExit(f"lut build: --turbine: {e}") from None
    try:
        x, y = libwake.layout(layout_spec, turbine=turbine_spec)
    except libwake.LibwakeError as e:
        raise SystemExit(f"lut build: --layout: {e}") from None
    return [float(v) for v in x], [float(v) for v in y]


def rose_axes(spec: str, turbine_spec: str):
    """The wind directions and speeds of a wind rose."""
    from wakesteer import libwake
    from wakesteer.steady.windrose import WindRoseError, load_wind_rose
    try:
        rose = load_wind_rose(spec, turbine_ws_mps=libwake.turbine_table(turbine_spec)["ws_mps"])
    except WindRoseError as e:
        raise SystemExit(f"lut build: --wind-rose: {e}") from None
    return [float(v) for v in rose.wd_axis()], [float(v) for v in rose.ws_axis()]


def rated_ws_mps(turbine_spec: str) -> float:
    """The lowest table speed at which the power reaches RATED_FRACTION of its largest."""
    from wakesteer.libwake import turbine_table
    t = turbine_table(turbine_spec)
    return float(t["ws_mps"][np.argmax(t["power_w"] >= RATED_FRACTION * t["power_w"].max())])


def table_rows(model, x_m, y_m, wds, wss, ti, bound, min_gain, progress=False, greedy_above_mps=None):
    """yaw [ws][wd][turbine], optimum and greedy farm power [ws][wd] over the axes; greedy (not
    optimised) at speeds above greedy_above_mps."""
    table, p_opt, p_greedy = [], [], []
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(wds) * len(wss), desc="lut build", unit="bin", file=sys.stderr)
    for ws in wss:
        rows, po, pg = [], [], []
        for wd in wds:
            if greedy_above_mps is not None and ws > greedy_above_mps:
                g = float(model.evaluate(ws, wd, ti, np.zeros(len(x_m))).power_w.sum())
                yaw, p = np.zeros(len(x_m)), g
            else:
                yaw, p, g = optimise(model, x_m, y_m, ws, wd, ti, bound, min_gain)
            rows.append([round(float(v), 4) + 0.0 for v in yaw])
            po.append(p)
            pg.append(g)
            if bar is not None:
                bar.update(1)
        table.append(rows)
        p_opt.append(po)
        p_greedy.append(pg)
    if bar is not None:
        bar.close()
    return table, np.array(p_opt), np.array(p_greedy)


def gains_of(wds, wss, p_opt, p_greedy) -> dict:
    gains = {}
    for j, ws in enumerate(wss):
        produces = p_greedy[j] > 0.0  # below cut-in nothing is produced, nothing gained
        per = np.where(produces, 100.0 * (p_opt[j] / np.where(produces, p_greedy[j], 1.0) - 1.0), 0.0)
        at = {f"{w:g}": round(float(per[wds.index(w)]), 4) for w in (265.0, 270.0, 275.0) if w in wds}
        total = p_greedy[j].sum()
        gains[f"{ws:g}"] = {"mean_over_wd_pct": round(100.0 * (p_opt[j].sum() / total - 1.0), 4) if total > 0 else 0.0,
                            "max_pct": round(float(per.max()), 4), "at_wd_pct": at}
    return gains


def make_table(x_m, y_m, turbine_spec, model_name, ti, wds, wss, bound, min_gain, guards=(), progress=False,
               command="", above_rated=False) -> dict:
    """above_rated: optimise above the turbine's rated speed too (default: greedy there, see RATED_FRACTION)."""
    """The table file's content (format wakesteer-yaw-table v1) for a farm and axes."""
    from wakesteer.libwake import WakeModel
    if not (0 < bound <= 90 and 0 < ti <= 0.5):
        raise SystemExit("lut build: --bound in (0, 90], --ti in (0, 0.5]")
    if not wss or min(wss) <= 0 or any(b <= c for c, b in zip(wss, wss[1:])):
        raise SystemExit("lut build: --ws ascending, positive")
    model = WakeModel(model_name, max_turbines=max(len(x_m), 1), turbine=turbine_spec)
    model.set_layout(x_m, y_m)
    t0 = time.perf_counter()
    greedy_above = None if above_rated else rated_ws_mps(turbine_spec)
    table, p_opt, p_greedy = table_rows(model, x_m, y_m, wds, wss, ti, bound, min_gain, progress, greedy_above)
    wall_s = time.perf_counter() - t0
    gains = gains_of(wds, wss, p_opt, p_greedy)
    axis_wd = sorted(set(wds) | set(guards))
    if guards:  # greedy guard points: the controller is greedy outside a sector across north
        at = {w: k for k, w in enumerate(wds)}
        n = len(x_m)
        table = [[rows[at[w]] if w in at else [0.0] * n for w in axis_wd] for rows in table]
    return {"format": FORMAT, "version": VERSION, "layout": {"x_m": list(map(float, x_m)), "y_m": list(map(float, y_m))},
            "turbine": turbine_spec, "model": model_name, "ti": ti, "wd_deg": axis_wd, "ws_mps": list(wss),
            "yaw_deg": table,
            "optimiser": {"method": "multi-start back-to-front coordinate search", "grids_deg": list(GRIDS_DEG),
                          "starts_deg": [0.0, START_YAW_DEG, -START_YAW_DEG], "bound_deg": bound,
                          "min_gain_pct": min_gain, "greedy_above_ws_mps": greedy_above, "greedy_guard_wd_deg": list(guards), "wall_s": round(wall_s, 3),
                          "bins": len(wds) * len(wss), "cpu": cpu_model()},
            "gain": {"steady_model_vs_greedy": gains},
            "command": command, "git_revision": git_revision(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}




def build(a) -> dict:
    x_m, y_m = farm(a.layout, a.turbine)
    guards = []
    if a.wind_rose:
        wds, wss = rose_axes(a.wind_rose, a.turbine)
        if a.wd is not None:
            wds, guards = wd_axis(a.wd)
        if a.ws is not None:
            wss = axis(a.ws, "--ws")
    else:
        wds, guards = wd_axis(a.wd if a.wd is not None else DEFAULT_WD)
        wss = axis(a.ws if a.ws is not None else DEFAULT_WS, "--ws")
    return make_table(x_m, y_m, a.turbine, a.model, a.ti, wds, wss, a.bound, a.min_gain, guards,
                      progress=a.progress, command="tools/wakesteer lut build " + " ".join(a.argv),
                      above_rated=a.above_rated)


def default_out(layout_spec: str, turbine_spec: str) -> pathlib.Path:
    if (layout_spec, turbine_spec) == ("row3", "dtu10mw"):
        return REPO / "models" / "lut" / "row3.json"
    return REPO / "results" / "lut" / f"{slug(layout_spec)}_{slug(turbine_spec)}.json"


def check_out(path: pathlib.Path, force: bool) -> None:
    """A shipped table (a file under models/) is overwritten only with --force."""
    shipped = REPO / "models"
    try:
        inside = path.resolve().is_relative_to(shipped.resolve())
    except OSError:
        inside = False
    if path.exists() and inside and not force:
        raise SystemExit(f"lut build: --out {path} is a shipped model; give --force to overwrite it")


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(prog="wakesteer lut", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="compute a table and write it (JSON)")
    b.add_argument("--layout", default="row3",
                   help="the farm: row3 (default, the paper's 3 turbines at 5 D), grid4x4, hornsrev1, 'x,y;x,y;...' [m] "
                        "or a CSV file (x_m,y_m)")
    b.add_argument("--turbine", default="dtu10mw", help="dtu10mw (default), v80 or PATH:D=<m>:hub=<m>")
    b.add_argument("--wind-rose", help="take the wd and ws axes from this rose (a name: hornsrev1, or a CSV "
                                       "wd_deg,ws_mps,freq[,ti]); --wd / --ws override either")
    b.add_argument("--wd", default=None, help=f"wind-direction axis [deg]: start:stop:step (stop excluded; may cross "
                                              f"north: 340:20:1) or an ascending list in [0, 360) (default {DEFAULT_WD})")
    b.add_argument("--ws", default=None, help=f"wind-speed axis [m/s]: a list or start:stop:step (default {DEFAULT_WS})")
    b.add_argument("--ti", type=float, default=0.07, help="the model's TI (default 0.07)")
    b.add_argument("--model", default="niayifar-jimenez", help="libwake model (the MPC's default)")
    b.add_argument("--bound", type=float, default=33.0, help="|yaw| bound [deg] (the yaw limit, 33)")
    b.add_argument("--min-gain", type=float, default=0.05, help="set points gaining less than this %% are greedy")
    b.add_argument("--out", default=None, help="the file written (default: the shipped models/lut/row3.json for the "
                                               "paper's row, results/lut/<layout>_<turbine>.json for another farm); "
                                               "an existing file under models/ only with --force")
    b.add_argument("--force", action="store_true", help="overwrite a shipped table under models/")
    b.add_argument("--above-rated", action="store_true",
                   help="optimise above the turbine's rated speed too (default: greedy there; the first speed at "
                        f"{RATED_FRACTION:g} of the largest power)")
    b.add_argument("--progress", action="store_true", help="a progress bar with ETA on stderr")
    a = ap.parse_args(argv)
    a.argv = argv[1:]
    out = pathlib.Path(a.out) if a.out else default_out(a.layout, a.turbine)
    check_out(out, a.force)
    t = build(a)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(t, separators=(",", ":")) + "\n")
    print(json.dumps({"out": str(out), "gain": t["gain"], "wd_points": len(t["wd_deg"]), "ws_points": len(t["ws_mps"]),
                      "wall_s": t["optimiser"]["wall_s"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
