#!/usr/bin/env python3
"""aep --mode dynamic: the AEP of each controller in closed loop — the simulator and the controller as
LCM processes, lockstep — over a sampling of a wind rose's bins, with a 95 % interval over
turbulence fields (simulator seeds).

Sampling (stated in the result): --sectors S directions (sector k centred on k * 360 / S deg) x the
speeds of --speeds. Each rose bin goes to its sector and to the speed cell of the nearest sampled
speed (cells split half-way between them); a cell's probability is the sum of its bins'. The
controller's AEP over a field is sum over cells of probability x mean farm power x 8760 h. What the
sampling costs is measured in the steady model (libwake, the same farm, model and TI) as the
relative error of the sampled greedy AEP against the full rose's, and with a table the sampled
steady uplift of its yaw against the full rose's (`sampling.sampling_error`).
Each (controller, speed, seed) is one closed-loop run with one simulator env a sector, written to
DIR/runs.jsonl as it completes: a killed campaign started again with the same arguments resumes
from what it finished (a different set of arguments is refused). A progress bar with ETA on stderr.
Results: DIR/result.json (per controller: AEP and uplift over greedy, mean and 95 % t-interval over
the seeds, per sector), DIR/uplift_polar.png (the uplift by direction).
"""
from __future__ import annotations

import datetime
import json
import math
import pathlib
import sys
import time

import numpy as np

from wakesteer.evaluation import lut as lut_tool  # git revision, CPU model

T_975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262}


def interval95(values) -> dict:
    """Mean and the half-width of a 95 % Student-t interval over the fields (None for one field)."""
    v = np.asarray(values, float)
    if v.size < 2:
        return {"mean": float(v.mean()), "ci95": None, "n": int(v.size)}
    t = T_975.get(v.size - 1, 1.96)
    return {"mean": float(v.mean()), "ci95": float(t * v.std(ddof=1) / math.sqrt(v.size)), "n": int(v.size)}


def cells(rose, n_sectors: int, speeds):
    """[sector][speed] probability of the sampled cells."""
    from wakesteer.steady.aep import sector_of
    sp = np.asarray(speeds, float)
    s = sector_of(rose.wd_deg, n_sectors)
    v = np.argmin(np.abs(rose.ws_mps[:, None] - sp[None, :]), axis=1)
    prob = np.zeros((n_sectors, sp.size))
    np.add.at(prob, (s, v), rose.freq)
    return prob


def sampling_errors(a, rose, prob, wds, speeds) -> dict:
    """What the sampling costs, in the steady model (libwake, the same farm, model and TI): the
    sampled greedy AEP against the full rose's (%), and with --lut the sampled steady uplift of the
    table's yaw against the full rose's (points)."""
    from wakesteer.steady.aep import aep_gwh, farm_power_over_rose, load_yaw_table
    from wakesteer.libwake import WakeModel, layout
    x, y = layout(a.layout, turbine=a.turbine)
    model = WakeModel(a.model, max_turbines=x.size, turbine=a.turbine)
    model.set_layout(x, y)
    ti = float(np.median(rose.ti))
    table = load_yaw_table(a.lut, x, y) if a.lut else None

    def sampled(yawed: bool) -> float:
        total = 0.0
        for k, ws in enumerate(speeds):
            yaw = table.lookup(np.asarray(wds), np.full(len(wds), ws)) if yawed else np.zeros((len(wds), x.size))
            total += float(np.sum(prob[:, k] * model.evaluate_batch(yaw, ws, np.asarray(wds), ti).power_w.sum(axis=1)))
        return total * 8760.0 * 1e-9

    full_greedy = aep_gwh(rose.freq, farm_power_over_rose(model, rose))
    out = {"greedy_aep_error_pct": 100.0 * (sampled(False) / full_greedy - 1.0)}
    if table is not None:
        full_opt = aep_gwh(rose.freq, farm_power_over_rose(model, rose, table.lookup(rose.wd_deg, rose.ws_mps)))
        full_up, sampled_up = 100.0 * (full_opt / full_greedy - 1.0), 100.0 * (sampled(True) / sampled(False) - 1.0)
        out.update({"lut_steady_uplift_full_pct": full_up, "lut_steady_uplift_sampled_pct": sampled_up,
                    "lut_uplift_error_points": sampled_up - full_up})
    return out


def campaign_key(a, wds, speeds) -> dict:
    return {"layout": a.layout, "turbine": a.turbine, "wind_rose": a.wind_rose, "model": a.model,
            "controllers": a.controllers, "wd_deg": wds, "speeds_mps": speeds, "seeds": a.seeds,
            "burn_in_s": a.burn_in, "duration_s": a.duration, "lut": a.lut}


def load_done(path: pathlib.Path, key: dict) -> dict:
    """{(controller, ws, seed): run} finished so far; SystemExit if the folder is another campaign's."""
    done = {}
    if not path.exists():
        return done
    lines = path.read_text().splitlines()
    if not lines or json.loads(lines[0]).get("campaign") != key:
        raise SystemExit(f"aep: {path} belongs to another campaign (other arguments); give another --out")
    for line in lines[1:]:
        try:
            r = json.loads(line)
        except ValueError:  # a line cut by a kill: run again
            continue
        done[(r["controller"], r["ws_mps"], r["seed"])] = r
    return done


SHIPPED_POLICIES = {"mpc-policy": "sac-mpc", "rl-policy": "sac-rl"}
DYNAMIC_CONTROLLERS = ("greedy", "lut", "mpc-ideal", "mpc-measured", "mpc-policy", "rl-policy")


def policy_of(controller: str):
    """The shipped policy file of a policy controller (trained on the paper's row), else None."""
    if controller not in SHIPPED_POLICIES:
        return None
    return str(lut_tool.REPO / "models" / SHIPPED_POLICIES[controller] / "policy.bin")


def run_kwargs(a, controller, ws, seed, wds, ti) -> dict:
    """run_cases' arguments of one run: the same whichever engine runs it."""
    return {"controller": controller, "wds_deg": list(wds), "ws_mps": ws, "ti": ti, "seed": seed,
            "burn_in_s": a.burn_in, "duration_s": a.duration, "model": a.model, "layout": a.layout,
            "turbine": a.turbine, "lut": a.lut if controller == "lut" else None, "policy": policy_of(controller),
            "tool": "wakesteer aep"}


def run_record(controller, ws, seed, r) -> dict:
    """A line of runs.jsonl from run_cases' result."""
    return {"controller": controller, "ws_mps": ws, "seed": seed,
            "farm_power_w": [c["mean_farm_power_w"] for c in r["cases"]], "wall_s": r["wall_s"]}


def run_one(a, controller, ws, seed, wds, ti):
    from wakesteer.envs import closed_loop
    return run_record(controller, ws, seed, closed_loop.run_cases(**run_kwargs(a, controller, ws, seed, wds, ti)))


def summarise(a, done, prob, wds, speeds):
    out = {}
    greedy = {s: np.array([done[("greedy", ws, s)]["farm_power_w"] for ws in speeds]).T for s in a.seeds}
    for c in a.controllers:
        per_seed_aep, per_seed_up, per_sector = [], [], []
        for s in a.seeds:
            p = np.array([done[(c, ws, s)]["farm_power_w"] for ws in speeds]).T  # [sector][speed]
            aep = float(np.sum(prob * p) * 8760.0 * 1e-9)
            g = float(np.sum(prob * greedy[s]) * 8760.0 * 1e-9)
            per_seed_aep.append(aep)
            per_seed_up.append(100.0 * (aep / g - 1.0))
            per_sector.append(100.0 * (np.sum(prob * p, axis=1) / np.maximum(np.sum(prob * greedy[s], axis=1), 1e-300) - 1.0))
        sec = np.array(per_sector)
        out[c] = {"aep_gwh": interval95(per_seed_aep), "uplift_pct": interval95(per_seed_up),
                  "aep_gwh_per_seed": per_seed_aep, "uplift_pct_per_seed": per_seed_up,
                  "sector_uplift_pct": [interval95(sec[:, k]) for k in range(len(wds))]}
    return out


def polar_figure(path, wds, summary) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)  # compass: clockwise from north
    th = np.radians(list(wds) + [wds[0]])
    for c, r in summary.items():
        if c == "greedy":
            continue
        up = [s["mean"] for s in r["sector_uplift_pct"]]
        ax.plot(th, up + [up[0]], marker="o", label=c)
    ax.set_title("dynamic AEP uplift over greedy by wind direction [%]")
    ax.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.12), ncol=3, fontsize=8)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def check_controllers(a) -> None:
    """Greedy first; the controllers known; the shipped policies on their farm only; the lut
    controller's table (the shipped one on the paper's row) fits the farm. SystemExit naming it."""
    if "greedy" not in a.controllers:
        a.controllers = ["greedy"] + a.controllers
    unknown = [c for c in a.controllers if c not in DYNAMIC_CONTROLLERS]
    if unknown:
        raise SystemExit(f"aep: --controllers {unknown[0]!r}: unknown (known: {', '.join(DYNAMIC_CONTROLLERS)})")
    if any(policy_of(c) for c in a.controllers) and (a.layout, a.turbine) != ("row3", "dtu10mw"):
        raise SystemExit("aep: the shipped policies were trained on the paper's row (row3, dtu10mw): "
                         "leave mpc-policy / rl-policy out on another farm")
    if "lut" in a.controllers and not a.lut:
        if (a.layout, a.turbine) != ("row3", "dtu10mw"):
            raise SystemExit("aep: --controllers lut on another farm needs --lut FILE (lut build makes one)")
        a.lut = str(lut_tool.REPO / "models" / "lut" / "row3.json")
    if a.lut:
        from wakesteer.steady.aep import YawTableError, load_yaw_table
        from wakesteer.libwake import layout
        try:
            load_yaw_table(a.lut, *layout(a.layout, turbine=a.turbine))
        except YawTableError as e:
            raise SystemExit(f"aep: --lut: {e}") from None


def run(a) -> dict:
    from tqdm import tqdm
    from wakesteer import libwake
    from wakesteer.steady.windrose import WindRoseError, load_wind_rose
    check_controllers(a)
    try:
        rose = load_wind_rose(a.wind_rose, default_ti=a.ti, turbine_ws_mps=libwake.turbine_table(a.turbine)["ws_mps"])
    except (WindRoseError, libwake.LibwakeError) as e:
        raise SystemExit(f"aep: {e}") from None
    wds = [round(k * 360.0 / a.sectors, 6) for k in range(a.sectors)]
    speeds = sorted(a.speeds)
    prob = cells(rose, a.sectors, speeds)
    ti = float(np.median(rose.ti))
    out_dir = pathlib.Path(a.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    runs_path = out_dir / "runs.jsonl"
    key = campaign_key(a, wds, speeds)
    done = load_done(runs_path, key)
    if not runs_path.exists():
        runs_path.write_text(json.dumps({"campaign": key}) + "\n")
    todo = [(c, ws, s) for s in a.seeds for ws in speeds for c in a.controllers if (c, ws, s) not in done]
    t0 = time.perf_counter()
    with tqdm(total=len(todo), desc="aep dynamic", unit="run", file=sys.stderr, disable=a.no_progress) as bar:
        def record(key, r):  # appended as it finishes: what a resume starts from
            with runs_path.open("a") as f:
                f.write(json.dumps(r) + "\n")
            done[key] = r
            bar.update(1)
        if a.engine == "ray":
            from wakesteer.evaluation import aep_ray
            engine = aep_ray.run(a, todo, wds, ti, record, run_kwargs, run_record)
        else:
            engine = {"engine": "serial"}
            for n, (c, ws, s) in enumerate(todo):
                if a.stop_after is not None and n >= a.stop_after:
                    break
                record((c, ws, s), run_one(a, c, ws, s, wds, ti))
        if a.stop_after is not None and len(todo) > a.stop_after:
            raise SystemExit(f"aep: stopped after {a.stop_after} runs (--stop-after); run again to resume")
    summary = summarise(a, done, prob, wds, speeds)
    polar_figure(out_dir / "uplift_polar.png", wds, summary)
    result = {
        "mode": "dynamic", "layout": a.layout, "turbine": a.turbine, "model": a.model, "wind_rose": a.wind_rose,
        "sampling": {"wd_deg": wds, "speeds_mps": speeds, "cell_probability": prob.tolist(),
                     "probability_covered": float(prob.sum()),
                     "sampling_error": sampling_errors(a, rose, prob, wds, speeds),
                     "sampling_error_note": "in the steady model (libwake): the sampled cells against the full rose"},
        "ti": ti, "seeds": a.seeds, "burn_in_s": a.burn_in, "duration_s": a.duration, "lut": a.lut,
        "controllers": summary, "runs": len(done), "wall_s_this_invocation": round(time.perf_counter() - t0, 1),
        "engine": engine,
        "run_wall_s_total": round(sum(r["wall_s"] for r in done.values()), 1),
        "provenance": {"command": "tools/wakesteer aep " + " ".join(a.argv), "git_revision": a.git_revision,
                       "cpu_model": lut_tool.cpu_model(),
                       "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")},
    }
    from wakesteer.steady.aep import sha256_file
    if a.lut:
        result["lut_sha256"] = sha256_file(a.lut)
    result["policy_sha256"] = {c: sha256_file(policy_of(c)) for c in a.controllers if policy_of(c)}
    (out_dir / "result.json").write_text(json.dumps(result, indent=1) + "\n")
    return result
