"""aep --mode dynamic --engine ray: the campaign's runs as Ray tasks (wakesteer.evaluation.cluster), each in a
network namespace of its own on the node that takes it. The runs and their arguments are the
serial engine's (aep_dynamic.run_kwargs, passed in: this module imports no
aep_dynamic, which imports it), so runs.jsonl, the resume and the result are the same
bit for bit; only the order in which runs finish differs, and the summary does not depend on it.
"""
from __future__ import annotations

import time


def chunks(n_sectors: int, per_task) -> list:
    """The sector index ranges [first, last) of a run's tasks (one task: all of them)."""
    size = per_task or n_sectors
    return [(k, min(k + size, n_sectors)) for k in range(0, n_sectors, size)]


class Stopped(Exception):
    """--stop-after's count of runs is reached."""


def task_name(task_key) -> str:
    (controller, ws, seed), first = task_key
    return f"{controller} at {ws:g} m/s, seed {seed}" + (f", sectors from {first}" if first else "")


def run(a, todo, wds, ti, record, run_kwargs, run_record) -> dict:
    """Runs every (controller, ws, seed) of `todo` on Ray, record(key, line) as each finishes
    (run_kwargs and run_record: aep_dynamic's, a run's arguments and its line);
    the engine's description for the result. A run of --sectors-per-task K is ceil(sectors / K)
    tasks, each its own simulator and controller over its sectors, joined in sector order once
    all are in (a farm's envs are independent: the same powers as one process of all sectors).
    SystemExit with one line on a cluster error."""
    from wakesteer.evaluation import cluster
    from wakesteer.evaluation.isolated import bundle_files
    t0 = time.perf_counter()
    parts = chunks(len(wds), a.sectors_per_task)
    try:
        info = cluster.start(a.ray_address, a.ray_cpus, tool="aep")
        t_started = time.perf_counter()
        tasks = []
        for key in todo:
            for first, last in parts:
                kwargs = run_kwargs(a, *key, wds[first:last], ti)
                tasks.append(((key, first), kwargs, bundle_files(kwargs)))
        nodes, pieces = {}, {}

        def done(task_key, r):
            key, first = task_key
            nodes[r["ray_node_id"]] = nodes.get(r["ray_node_id"], 0) + 1
            pieces.setdefault(key, {})[first] = r
            if len(pieces[key]) == len(parts):
                got = pieces.pop(key)
                joined = {"cases": [c for f, _ in parts for c in got[f]["cases"]],
                          "wall_s": round(sum(g["wall_s"] for g in got.values()), 2)}
                record(key, run_record(*key, joined))
                recorded.append(key)
                if a.stop_after is not None and len(recorded) >= a.stop_after:
                    raise Stopped  # run_all cancels the rest
        recorded = []
        try:
            cluster.run_all(tasks, done, retries=a.ray_retries, name_of=task_name)
        except Stopped:
            pass
    except cluster.ClusterError as e:
        raise SystemExit(f"aep: {e}") from None
    finally:
        cluster.shutdown()
    return {"engine": "ray", **info, "retries": a.ray_retries, "tasks": len(tasks),
            "sectors_per_task": parts[0][1] - parts[0][0], "start_s": round(t_started - t0, 2),
            "tasks_per_node": sorted(nodes.values(), reverse=True)}
