#!/usr/bin/env python3
"""bench aep-ray: the dynamic AEP campaign on Ray, measured here and projected to a cluster.

Measured: one small campaign (the paper's row by default, --sectors x --speeds x --seeds x
--controllers) run serially (in a private namespace, as `aep --mode dynamic`), on a local Ray of 1
worker and of 2 workers; the wall time of each, the speed-up and the Ray start-up, and that the
three give the same runs bit for bit. Then two Horns Rev 1 runs (80 V80, greedy, 1 and
--hr1-sectors envs, the same burn-in and duration) give a task's fixed cost and each env's.

Projected: Horns Rev 1's campaign, 360 sectors x the rose's speeds from cut-in to rated
(--project-speeds) x --project-fields fields x --project-controllers, on 1, 8 and 64 nodes of
--cpus-per-node CPUs each, with the parallel efficiency measured here (2-worker speed-up / 2) and
the Horns Rev 1 costs: waves of tasks, ceil(tasks / CPUs) x (fixed + sectors x per env) /
efficiency, for a run as one task of 360 sectors and split by --sectors-per-task; and for
dedicated nodes from the CPU time of a task (its driver, simulator and controller) instead.
Prints one JSON line (--json OUT writes it too) with provenance and each command.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import shlex
import subprocess
import sys
import tempfile
import time

AEP_MODULE = "wakesteer.evaluation.aep"  # the campaign, as `wakesteer aep` runs it


def parse(argv):
    ap = argparse.ArgumentParser(prog="wakesteer bench aep-ray", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--layout", default="row3", help="the measured campaign's farm (row3)")
    ap.add_argument("--sectors", type=int, default=12, help="its sectors (12)")
    ap.add_argument("--speeds", default="8,10", help="its speeds [m/s] (8,10)")
    ap.add_argument("--seeds", default="4,5", help="its fields (4,5)")
    ap.add_argument("--controllers", default="greedy,lut", help="its controllers (greedy,lut)")
    ap.add_argument("--burn-in", type=float, default=300.0, help="[s] (300, the campaign's)")
    ap.add_argument("--duration", type=float, default=1000.0, help="[s] (1000, the campaign's)")
    ap.add_argument("--hr1-sectors", type=int, default=4,
                    help="envs of the larger Horns Rev 1 cost run (4; with a run of 1: the per-env cost; 0: none)")
    ap.add_argument("--project-speeds", default="4,5,6,7,8,9,10,11,12,13,14",
                    help="Horns Rev 1's speeds of the projection: the V80's cut-in to rated, 1 m/s bins")
    ap.add_argument("--project-fields", type=int, default=3, help="fields of the projection (3)")
    ap.add_argument("--project-controllers", type=int, default=2,
                    help="controllers of the projection (2: greedy and lut; an 80-turbine MPC costs more)")
    ap.add_argument("--project-nodes", default="1,8,64", help="cluster sizes (1,8,64)")
    ap.add_argument("--cpus-per-node", type=int, default=2, help="CPUs a node, Ray tasks at once (2: this machine)")
    ap.add_argument("--sectors-per-task", type=int, default=10, help="the split projection's task size (10)")
    ap.add_argument("--json", help="write the JSON line to this file too")
    return ap.parse_args(argv)


def campaign_args(a, layout, turbine, sectors, speeds, seeds, controllers, out) -> list:
    return ["--mode", "dynamic", "--layout", layout, "--turbine", turbine, "--sectors", str(sectors),
            "--speeds", speeds, "--seeds", seeds, "--controllers", controllers, "--burn-in", repr(a.burn_in),
            "--duration", repr(a.duration), "--no-progress", "--out", str(out)]


def _children_cpu_s() -> float:
    """CPU seconds of the waited-for descendants: a serial campaign's driver, simulators and
    controllers (not a Ray campaign's workers, which its raylet starts)."""
    import resource
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed(argv, name) -> dict:
    """Runs a campaign; its wall time, its result and its runs."""
    from wakesteer.evaluation.isolated import in_private_namespace
    serial = "--engine" not in argv
    cmd = [sys.executable, "-m", AEP_MODULE, *argv]
    from wakesteer.bus.simbus import die_with_parent  # a killed bench leaves no campaign behind
    t0, cpu0 = time.perf_counter(), _children_cpu_s()
    proc = subprocess.run(in_private_namespace(cmd) if serial else cmd, capture_output=True, text=True,
                          env=dict(os.environ, RAY_USAGE_STATS_ENABLED="0"), preexec_fn=die_with_parent)
    wall, cpu = time.perf_counter() - t0, _children_cpu_s() - cpu0
    if proc.returncode != 0:
        raise SystemExit(f"bench aep-ray: {name} failed: {proc.stderr.strip().splitlines()[-1:]}")
    out = pathlib.Path(argv[argv.index("--out") + 1])
    result = json.loads((out / "result.json").read_text())
    runs = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()[1:]]
    return {"name": name, "command": "tools/wakesteer aep " + shlex.join(argv), "wall_s": round(wall, 2),
            "cpu_s": round(cpu, 2) if serial else None,
            "engine": result["engine"], "runs": len(runs), "run_wall_s_total": result["run_wall_s_total"],
            "_runs": {(r["controller"], r["ws_mps"], r["seed"]): r["farm_power_w"] for r in runs},
            "_controllers": result["controllers"]}


def measure(a, tmp) -> dict:
    base = campaign_args(a, a.layout, "dtu10mw", a.sectors, a.speeds, a.seeds, a.controllers, None)[:-1]
    serial = timed([*base, str(tmp / "serial")], "serial")
    one = timed([*base, str(tmp / "ray1"), "--engine", "ray", "--ray-cpus", "1"], "ray, 1 worker")
    two = timed([*base, str(tmp / "ray2"), "--engine", "ray", "--ray-cpus", "2"], "ray, 2 workers")
    same = all(r["_runs"] == serial["_runs"] and r["_controllers"] == serial["_controllers"] for r in (one, two))
    n = serial["runs"]
    for r in (serial, one, two):
        r["per_run_s"] = round(r["wall_s"] / n, 3)
        r.pop("_runs")
        r.pop("_controllers")
    speedup = (one["wall_s"] - one["engine"]["start_s"]) / (two["wall_s"] - two["engine"]["start_s"])
    return {"campaign": {"layout": a.layout, "sectors": a.sectors, "speeds_mps": a.speeds, "seeds": a.seeds,
                         "controllers": a.controllers, "burn_in_s": a.burn_in, "duration_s": a.duration, "runs": n},
            "serial": serial, "ray_1_worker": one, "ray_2_workers": two, "identical_bit_for_bit": same,
            "speedup_2_vs_1_workers": round(speedup, 3), "parallel_efficiency": round(speedup / 2, 3),
            "ray_overhead_per_run_s": round((one["wall_s"] - one["engine"]["start_s"] - serial["wall_s"]) / n, 3)}


def hr1_cost(a, tmp) -> dict:
    """Horns Rev 1 greedy runs of 1 and --hr1-sectors envs: a task's fixed cost (the processes'
    start, the handshake) and what each env of burn-in + duration adds, in wall and CPU seconds."""
    walls = {}
    for envs in (1, a.hr1_sectors):
        argv = campaign_args(a, "hornsrev1", "v80", envs, "8", "4", "greedy", tmp / f"hr1-{envs}")
        r = timed(argv, f"hornsrev1, {envs} envs")
        walls[envs] = {"command": r["command"], "run_wall_s": r["run_wall_s_total"], "cpu_s": r["cpu_s"]}
    extra = a.hr1_sectors - 1
    per_env = (walls[a.hr1_sectors]["run_wall_s"] - walls[1]["run_wall_s"]) / extra
    per_env_cpu = (walls[a.hr1_sectors]["cpu_s"] - walls[1]["cpu_s"]) / extra
    return {"runs": walls, "per_env_s": round(per_env, 3), "fixed_s": round(walls[1]["run_wall_s"] - per_env, 3),
            "per_env_cpu_s": round(per_env_cpu, 3), "fixed_cpu_s": round(walls[1]["cpu_s"] - per_env_cpu, 3)}


def project(a, cost, efficiency) -> dict:
    """Hours of Horns Rev 1's campaign on each cluster size: waves of tasks, each task the fixed
    cost plus its sectors' envs, slowed by the parallel efficiency measured here."""
    speeds = [v for v in a.project_speeds.split(",") if v]
    runs = len(speeds) * a.project_fields * a.project_controllers
    out = {"sectors": 360, "speeds_mps": speeds, "fields": a.project_fields, "controllers": a.project_controllers,
           "runs": runs, "env_runs": runs * 360, "per_env_s": cost["per_env_s"], "fixed_s_a_task": cost["fixed_s"],
           "per_env_cpu_s": cost["per_env_cpu_s"], "fixed_cpu_s_a_task": cost["fixed_cpu_s"],
           "parallel_efficiency": efficiency, "cpus_per_node": a.cpus_per_node,
           "worker_h_wall": round(runs * (cost["fixed_s"] + 360 * cost["per_env_s"]) / 3600, 2),
           "cpu_h": round(runs * (cost["fixed_cpu_s"] + 360 * cost["per_env_cpu_s"]) / 3600, 2), "hours": {}}
    for label, per_task in (("one_task_a_run", 360), (f"{a.sectors_per_task}_sectors_a_task", a.sectors_per_task)):
        tasks = runs * math.ceil(360 / per_task)
        task_s = cost["fixed_s"] + per_task * cost["per_env_s"]
        task_cpu_s = cost["fixed_cpu_s"] + per_task * cost["per_env_cpu_s"]
        out["hours"][label] = {"tasks": tasks, "task_s": round(task_s, 1), "task_cpu_s": round(task_cpu_s, 1)}
        # as measured on this shared machine (wall, its efficiency), and on nodes whose CPUs are
        # the campaign's alone (a task's CPU time on a CPU of its own: a lower bound)
        for key, t_s, eff in (("by_nodes", task_s, efficiency), ("by_nodes_dedicated", task_cpu_s, 1.0)):
            out["hours"][label][key] = {n: round(math.ceil(tasks / (int(n) * a.cpus_per_node)) * t_s / eff / 3600, 3)
                                        for n in a.project_nodes.split(",")}
    return out


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    a = parse(argv)
    from wakesteer.common.jsonreport import emit, provenance
    prov = provenance("tools/wakesteer bench aep-ray " + shlex.join(argv))  # the revision before the run
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="bench-aep-ray-") as tmp:
        scaling = measure(a, pathlib.Path(tmp))
        hr1 = hr1_cost(a, pathlib.Path(tmp)) if a.hr1_sectors > 1 else None
    report = {"bench": "aep-ray", "scaling": scaling, "hornsrev1_run": hr1,
              "projection_hornsrev1": project(a, hr1, scaling["parallel_efficiency"]) if hr1 else None,
              "load_average_before_after": [round(load_before[0], 2), round(os.getloadavg()[0], 2)],
              "cpus": os.cpu_count(), "provenance": prov}
    emit(report, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
