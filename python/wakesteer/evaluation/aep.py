#!/usr/bin/env python3
"""aep: a farm's annual energy production over a site's wind rose — greedy, with the steady-optimal yaw
of a look-up table, and without wakes — and the uplift wake steering gives.

--mode steady: libwake's steady model over every bin of the rose, as PyWake
2.6.20's aep() computes it (it equals PyWake's to round-off on Horns Rev 1, tests/data/pywake_aep.json):
AEP = sum over bins of the bin's probability x the farm's power x 8760 h, in GWh. The steady-optimal
AEP yaws every turbine at each bin's (wd, ws) as the controller's lut mode would: a table given by
--lut (interpolated as the controller interpolates it), or, without --lut, one built over the rose's
own wind directions and speeds by `lut build`'s optimiser (--lut-out keeps it). The no-wake AEP is
every turbine in the free stream. Per wd sector (--sectors, centred on 0 deg): the same three and
the uplift. Prints a table and one JSON line (--json OUT writes it too): aep_gwh.greedy,
aep_gwh.steady_optimal, aep_gwh.no_wake, uplift_pct, wake_loss_pct, sectors, the inputs (layout,
turbine, model, rose and table with their sha256) and provenance (command, git revision, CPU model,
date). A bad rose, farm, table or flag is one line naming it, exit 2.

--mode dynamic: each controller in closed loop over a sampling of the rose and turbulence fields,
resumable, with 95 % intervals (aep_dynamic.py; its flags: the group "--mode dynamic"). Runs in an LCM namespace
(tools/wakesteer aep makes one). With --engine ray (or --ray-address) each run is a Ray task, on a
local Ray or a cluster, in a namespace of its own on the node that runs it (aep_ray.py).
"""
from __future__ import annotations

import argparse
import datetime
import json
import pathlib
import sys
import time

import numpy as np

from wakesteer.evaluation import lut as lut_tool  # the table's optimiser, git revision, CPU model

REPO = pathlib.Path(__file__).resolve().parents[3]


def fail(message: str) -> "SystemExit":
    return SystemExit(f"aep: {message}")


def parse(argv):
    ap = argparse.ArgumentParser(prog="wakesteer aep", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mode", choices=["steady", "dynamic"], default="steady",
                    help="steady: libwake's steady model over every bin; dynamic: each controller in closed loop "
                         "(simulator + controller over LCM) over a sampling of the bins (aep_dynamic.py)")
    ap.add_argument("--layout", default="row3", help="the farm: row3 (default), grid4x4, hornsrev1, 'x,y;x,y;...' [m] "
                                                     "or a CSV file (x_m,y_m)")
    ap.add_argument("--turbine", default="dtu10mw", help="dtu10mw (default), v80 or PATH:D=<m>:hub=<m>")
    ap.add_argument("--wind-rose", default="hornsrev1",
                    help="a named rose (hornsrev1: PyWake 2.6.20's Horns Rev 1 site, 1 deg x 1 m/s) or a CSV file "
                         "wd_deg,ws_mps,freq[,ti] ('#' comments; freq: each bin's probability)")
    ap.add_argument("--model", default="niayifar-jimenez",
                    help="libwake model: bastankhah-jimenez, niayifar-jimenez (default, the MPC's), "
                         "niayifar-jimenez-crespo, bastankhah-hill")
    ap.add_argument("--ti", type=float, default=0.07, help="TI of every bin when the rose has no ti column (0.07)")
    ap.add_argument("--lut", help="the yaw table of the steady-optimal AEP (lut build's JSON, made for this farm); "
                                  "default: one built over the rose's wd and ws axes")
    ap.add_argument("--lut-out", help="write the table built (without --lut) to this file")
    ap.add_argument("--no-optimal", action="store_true",
                    help="greedy and no-wake AEP only (no table: for a large farm whose table would take hours)")
    ap.add_argument("--bound", type=float, default=33.0, help="the built table's |yaw| bound [deg] (33)")
    ap.add_argument("--min-gain", type=float, default=0.05,
                    help="the built table's set points gaining less than this %% are greedy (0.05)")
    ap.add_argument("--above-rated", action="store_true",
                    help="the built table optimises above the turbine's rated speed too (default: greedy there, "
                         "where yawing would only exploit the power table's ripples)")
    ap.add_argument("--sectors", type=int, default=12, help="wd sectors of the per-sector figures (12: 30 deg)")
    ap.add_argument("--workers", type=int, default=None,
                    help="threads evaluating the bins (default: the CPUs this process may use, at most 16); "
                         "the result is the same for any number")
    ap.add_argument("--progress", action="store_true", help="a progress bar with ETA while the table is built")
    ap.add_argument("--json", help="write the JSON line to this file too")
    d = ap.add_argument_group("--mode dynamic")
    d.add_argument("--controllers", default="greedy,lut,mpc-ideal,mpc-measured",
                   help="comma list of greedy, lut, mpc-ideal, mpc-measured, mpc-policy, rl-policy (the shipped "
                        "policies: the paper's row only); greedy is always run (default greedy,lut,mpc-ideal,mpc-measured)")
    d.add_argument("--speeds", default="6,8,10", help="the sampled wind speeds [m/s] (default 6,8,10)")
    d.add_argument("--seeds", default="4,5,6", help="the turbulence fields (simulator seeds; default 4,5,6, the "
                                                     "evaluation's test seeds)")
    d.add_argument("--burn-in", type=float, default=300.0, help="greedy before the controller acts [s] (300)")
    d.add_argument("--duration", type=float, default=1000.0, help="the averaged span after it [s] (1000)")
    d.add_argument("--out", default=str(REPO / "results" / "aep-dynamic"),
                   help="the campaign's folder: runs.jsonl (resumed from), result.json, uplift_polar.png")
    d.add_argument("--stop-after", type=int, default=None, help="stop after this many new runs (a resume test)")
    d.add_argument("--no-progress", action="store_true", help="no progress bar")
    r = ap.add_argument_group("--mode dynamic on Ray (pip install '.[cluster]')")
    r.add_argument("--engine", choices=["serial", "ray"], default=None,
                   help="serial (default): the runs one after another in this process; ray: each run a Ray task "
                        "with its own simulator and controller in a network namespace of its own, on whichever "
                        "node takes it; the result is the same bit for bit (aep_ray.py)")
    r.add_argument("--ray-address", metavar="ADDR",
                   help="join the Ray cluster whose head is at ADDR (HOST:PORT of `ray start --head --port=PORT`, "
                        "ray://HOST:PORT, or auto); implies --engine ray; default: a local Ray of --ray-cpus CPUs")
    r.add_argument("--ray-cpus", type=int, metavar="N",
                   help="the CPUs of the local Ray (runs at once; default: the CPUs this process may use); "
                        "not with --ray-address, whose nodes say their own (ray start --num-cpus)")
    r.add_argument("--sectors-per-task", type=int, metavar="K",
                   help="split each run into tasks of K sectors, each its own simulator and controller (more "
                        "tasks than runs for a large cluster; the same result); default: a run is one task")
    r.add_argument("--ray-retries", type=int, default=3, metavar="N",
                   help="a run whose worker died (killed, node lost) is run again up to N times (3); a run "
                        "that fails by itself (a refused farm, a timeout) is not")
    a = ap.parse_args(argv)
    if a.mode == "dynamic":
        try:
            a.controllers = [c for c in a.controllers.split(",") if c]
            a.speeds = [float(v) for v in a.speeds.split(",") if v]
            a.seeds = [int(v) for v in a.seeds.split(",") if v]
        except ValueError:
            ap.error("--speeds: numbers, --seeds: integers, comma separated")
        if not (a.controllers and a.speeds and a.seeds and all(v > 0 for v in a.speeds) and a.duration > 0
                and a.burn_in >= 0 and len(set(a.seeds)) == len(a.seeds)):
            ap.error("--mode dynamic: controllers, positive --speeds, distinct --seeds, --duration > 0, --burn-in >= 0")
    check_engine(ap, a)
    if a.workers is not None and not 1 <= a.workers <= 64:
        ap.error("--workers must be in [1, 64]")
    if not 1 <= a.sectors <= 360:
        ap.error("--sectors must be in [1, 360]")
    if not (np.isfinite(a.ti) and 0 < a.ti < 1):
        ap.error("--ti must be in (0, 1)")
    if a.no_optimal and (a.lut or a.lut_out):
        ap.error("--no-optimal takes no --lut / --lut-out")
    if a.lut and a.lut_out:
        ap.error("--lut-out writes the table built without --lut; give one of them")
    return a


def check_engine(ap, a) -> None:
    """--engine and the --ray-* flags: Ray for the dynamic campaign only, its flags consistent."""
    if a.engine is None:
        a.engine = "ray" if a.ray_address else "serial"
    if a.engine == "ray" and a.mode != "dynamic":
        ap.error("--engine ray / --ray-address: --mode dynamic only (the steady AEP takes seconds: --workers)")
    if a.engine == "serial" and (a.ray_address or a.ray_cpus is not None):
        ap.error("--ray-address / --ray-cpus need --engine ray")
    if a.ray_address is not None:
        from wakesteer.evaluation.cluster import ClusterError, parse_address
        try:
            parse_address(a.ray_address)
        except ClusterError as e:
            ap.error(str(e))
    if a.ray_address is not None and a.ray_cpus is not None:
        ap.error("--ray-cpus sizes a local Ray; a cluster's nodes give their own (ray start --num-cpus)")
    if a.sectors_per_task is not None and (a.engine != "ray" or not 1 <= a.sectors_per_task <= a.sectors):
        ap.error("--sectors-per-task: --engine ray only, in [1, --sectors]")
    if a.ray_cpus is not None and not 1 <= a.ray_cpus <= 1024:
        ap.error("--ray-cpus must be in [1, 1024]")
    if not 0 <= a.ray_retries <= 100:
        ap.error("--ray-retries must be in [0, 100]")


def load_inputs(a):
    """(WakeModel with the layout, x, y, rose) or SystemExit naming the flag."""
    from wakesteer import libwake
    from wakesteer.steady.windrose import WindRoseError, load_wind_rose
    if a.model not in libwake.model_names():
        raise fail(f"--model {a.model!r}: unknown (known: {', '.join(libwake.model_names())})")
    try:
        table = libwake.turbine_table(a.turbine)
    except libwake.LibwakeError as e:
        raise fail(f"--turbine: {e}") from None
    try:
        x, y = libwake.layout(a.layout, turbine=a.turbine)
    except libwake.LibwakeError as e:
        raise fail(f"--layout: {e}") from None
    try:
        rose = load_wind_rose(a.wind_rose, default_ti=a.ti, turbine_ws_mps=table["ws_mps"])
    except WindRoseError as e:
        raise fail(f"--wind-rose: {e}") from None
    from wakesteer.steady.aep import default_workers
    models = []
    for _ in range(a.workers or default_workers()):
        models.append(libwake.WakeModel(a.model, max_turbines=x.size, turbine=a.turbine))
        models[-1].set_layout(x, y)
    return models, x, y, rose


def yaw_for_bins(a, model, x, y, rose):
    """([bin][turbine] yaw, a description of the table) for the steady-optimal AEP."""
    from wakesteer.steady.aep import YawTableError, load_yaw_table, sha256_file, yaw_table_from_dict
    if a.lut:
        try:
            table = load_yaw_table(a.lut, x, y)
        except YawTableError as e:
            raise fail(f"--lut: {e}") from None
        import json
        meta = json.loads(pathlib.Path(a.lut).read_text())
        return table.lookup(rose.wd_deg, rose.ws_mps), {
            "source": a.lut, "sha256": sha256_file(a.lut), "model": meta.get("model"), "ti": meta.get("ti"),
            "built_here": False}
    tis = np.unique(rose.ti)
    ti = float(tis[0]) if tis.size == 1 else float(np.median(rose.ti))
    wds, wss = [float(v) for v in rose.wd_axis()], [float(v) for v in rose.ws_axis()]
    t = lut_tool.make_table(list(x), list(y), a.turbine, a.model, ti, wds, wss, a.bound, a.min_gain,
                            progress=a.progress, command="tools/wakesteer aep " + " ".join(a.argv),
                            above_rated=a.above_rated)
    if a.lut_out:
        out = pathlib.Path(a.lut_out)
        lut_tool.check_out(out, force=False)
        out.parent.mkdir(parents=True, exist_ok=True)
        import json
        out.write_text(json.dumps(t, separators=(",", ":")) + "\n")
    table = yaw_table_from_dict(t, "the built table")
    return table.lookup(rose.wd_deg, rose.ws_mps), {
        "source": a.lut_out or "built in this run", "sha256": sha256_file(a.lut_out) if a.lut_out else None,
        "model": a.model, "ti": ti, "built_here": True, "wall_s": t["optimiser"]["wall_s"],
        "greedy_above_ws_mps": t["optimiser"]["greedy_above_ws_mps"],
        "ti_note": None if tis.size == 1 else "the rose's TI varies: the table was built at its median TI"}


def report(a, rose, powers, x, table_info, wall):
    from wakesteer.steady.aep import aep_gwh, sector_of, sha256_file
    from wakesteer.steady.windrose import rose_path
    keys = ("greedy", "steady_optimal", "no_wake")
    totals = {k: (aep_gwh(rose.freq, powers[k]) if k in powers else None) for k in keys}
    uplift = 100.0 * (totals["steady_optimal"] / totals["greedy"] - 1.0) if totals["steady_optimal"] else None
    sector = sector_of(rose.wd_deg, a.sectors)
    sectors = []
    for s in range(a.sectors):
        m = sector == s
        if not m.any():
            continue
        per = {k: (aep_gwh(rose.freq[m], powers[k][m]) if k in powers else None) for k in keys}
        up = 100.0 * (per["steady_optimal"] / per["greedy"] - 1.0) if per["steady_optimal"] and per["greedy"] else None
        sectors.append({"wd_center_deg": round(s * 360.0 / a.sectors, 6), "freq": float(rose.freq[m].sum()),
                        "aep_gwh": per, "uplift_pct": up})
    return {
        "mode": a.mode, "layout": a.layout, "turbine": a.turbine, "n_turbines": int(x.size), "model": a.model,
        "wind_rose": {"source": a.wind_rose, "path_sha256": sha256_file(rose_path(a.wind_rose)), "n_bins": rose.n_bins,
                      "freq_sum": float(rose.freq.sum())},
        "lut": table_info, "aep_gwh": totals, "uplift_pct": uplift,
        "wake_loss_pct": 100.0 * (1.0 - totals["greedy"] / totals["no_wake"]) if totals["no_wake"] else None,
        "sectors": sectors, "wall_s": wall,
        "provenance": {"command": "tools/wakesteer aep " + " ".join(a.argv), "git_revision": a.git_revision,
                       "cpu_model": lut_tool.cpu_model(),
                       "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")},
    }


def print_table(r) -> None:
    def f(v):
        return f"{'–':>10}" if v is None else f"{v:10.3f}"
    print(f"AEP over {r['wind_rose']['source']} ({r['wind_rose']['n_bins']} bins), {r['layout']} x {r['turbine']}, "
          f"{r['model']}  [GWh]", file=sys.stderr)
    print(f"{'sector':>8} {'freq':>7} {'greedy':>10} {'optimal':>10} {'no wake':>10} {'uplift':>8}", file=sys.stderr)
    for s in r["sectors"]:
        g = s["aep_gwh"]
        up = "–" if s["uplift_pct"] is None else f"{s['uplift_pct']:+7.2f}%"
        print(f"{s['wd_center_deg']:8g} {s['freq']:7.4f} {f(g['greedy'])} {f(g['steady_optimal'])} {f(g['no_wake'])} "
              f"{up:>8}", file=sys.stderr)
    g = r["aep_gwh"]
    up = "–" if r["uplift_pct"] is None else f"{r['uplift_pct']:+7.3f}%"
    print(f"{'total':>8} {r['wind_rose']['freq_sum']:7.4f} {f(g['greedy'])} {f(g['steady_optimal'])} "
          f"{f(g['no_wake'])} {up:>8}", file=sys.stderr)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    a = parse(argv)
    a.argv = argv
    a.git_revision = lut_tool.git_revision()  # the code that runs: taken before, not after
    try:
        return run(a)
    except SystemExit as e:  # a bad input: its one line, exit 2 (as argparse's errors)
        if isinstance(e.code, str):
            print(e.code, file=sys.stderr)
            return 2
        raise


def run(a) -> int:
    if a.mode == "dynamic":
        from wakesteer.evaluation import aep_dynamic
        from wakesteer.common.jsonreport import emit
        r = aep_dynamic.run(a)
        print(json.dumps({c: {"uplift_pct": v["uplift_pct"], "aep_gwh": v["aep_gwh"]} for c, v in r["controllers"].items()},
                         indent=1), file=sys.stderr)
        emit({k: v for k, v in r.items() if k != "sampling"} | {"sampling_error": r["sampling"]["sampling_error"]},
             a.json)
        return 0
    from wakesteer.steady.aep import steady_aep
    from wakesteer.common.jsonreport import emit
    t0 = time.perf_counter()
    models, x, y, rose = load_inputs(a)
    yaw, table_info = (None, None) if a.no_optimal else yaw_for_bins(a, models[0], x, y, rose)
    t1 = time.perf_counter()
    powers = steady_aep(models, rose, yaw)
    wall = {"inputs_and_table_s": round(t1 - t0, 3), "aep_s": round(time.perf_counter() - t1, 3),
            "workers": len(models)}
    r = report(a, rose, powers, x, table_info, wall)
    print_table(r)
    emit(r, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
