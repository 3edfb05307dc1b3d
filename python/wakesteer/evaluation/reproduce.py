#!/usr/bin/env python3
"""reproduce: the paper's experiment end to end — train, evaluate, compare, draw.

Trains SAC-MPC and SAC-RL (python/wakesteer/rl/configs/<algo>.toml) with each seed for --steps transitions
(the paper: 500 k), evaluates greedy, the idealised MPC and every trained policy per the paper's
protocol (wd 265/270/275, 10 m/s, TI 7 %, 300 s burn-in, 1000 s, the controller's C path), and
on held-out conditions (wind directions and simulator seeds the evaluation during training never
used), and writes results/<run>/:
  results.json           every number below, with the command, machine and wall time
  power_comp.png         mean farm power vs training steps (mean and band over seeds; greedy and
                         idealised-MPC lines) — the paper's Fig. "power_comp"
  yaw_270.png            yaw trajectories at 270 deg, first 500 s: SAC-MPC, SAC-RL, idealised MPC
  estimates.png          the SAC-MPC inflow estimates (wd, ws, TI) against the true values
  flow.png               hub-height flow under the final yaw of the idealised MPC and SAC-MPC
  v30.png                V30 (rolling 1000 env steps) vs training steps
  runs/<algo>-s<seed>/   each training (config, log.jsonl, checkpoints/, eval/)
  final/<algo>-s<seed>/  its exported policy (TorchScript, WSPOLICY, C source) and evaluations
Resumable: run it again with the same --run and it continues every training from its newest
checkpoint and skips what is done (a larger --steps extends the trainings).
--ship copies each algorithm's best seed (paper cases) into models/<algo>/; --ship sac-rl only that one.
--publish docs: results.json, the figures and the results block into docs/ (results_doc.py).
--select-seeds 501,502,503: per run, the policy evaluated (and shipped) is the one of its kept
evaluations from the second half of training that gains most on those validation seeds
(selection.py), not the final checkpoint; results.json records the choice and every candidate.
--layout L / --turbine T: the whole reproduction on another farm (default the paper's row of 3
DTU 10 MW): the trainings get --set farm.layout=L --set farm.turbine=T, and every evaluation
(greedy, idealised MPC, the trained policies) and the flow picture run on that farm; results.json
records it (layout, turbine). A results folder holds one farm: a --run trained on another is refused.
Runs inside an LCM namespace (tools/wakesteer reproduce makes one).
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import shutil
import subprocess
import sys
import time

from wakesteer.common import paths
from wakesteer.bus import procstat
from wakesteer.rl.config import CONFIG_DIR
from wakesteer.rl.loop import read_log, run_wall_s
from wakesteer.bus.simbus import die_with_parent

from wakesteer.evaluation import results_doc
from wakesteer.evaluation import selection
from wakesteer.bus import signing

REPO = pathlib.Path(__file__).resolve().parents[3]

HELD_OUT_WDS = "262,268,272,278"
HELD_OUT_SEEDS = (2, 3)
ALGOS = ("sac-mpc", "sac-rl")


def log(msg: str) -> None:
    print(f"[reproduce {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def _run_overrides(algo: str, seed: int, steps: int, root: pathlib.Path, overrides: list) -> list:
    return [f"run.runs_dir={root / 'runs'}", f"run.name={algo}-s{seed}", f"sac.seed={seed}",
            f"run.total_steps={steps}", *overrides]


def _trained(algo: str, seed: int, steps: int, root: pathlib.Path) -> bool:
    run_dir = root / "runs" / f"{algo}-s{seed}"
    if any(r.get("type") == "end" and r.get("env_steps", 0) >= steps for r in read_log(run_dir / "log.jsonl")):
        log(f"{algo}-s{seed}: trained ({steps} steps) — skipped")
        return True
    return False


def train_one(algo: str, seed: int, steps: int, root: pathlib.Path, overrides: list, progress: bool) -> pathlib.Path:
    from wakesteer.rl import farm, training
    name = f"{algo}-s{seed}"
    run_dir = root / "runs" / name
    if _trained(algo, seed, steps, root):
        return run_dir
    cfg = farm.load_config(CONFIG_DIR / f"{algo}.toml",
                           _run_overrides(algo, seed, steps, root, overrides))
    log(f"{name}: training to {steps} steps (resumes from its checkpoints)")
    s = training.run_training(cfg, farm.make_vec_env, progress=progress, make_evaluate=farm.make_evaluate,
                         step_hook=farm.RollingV30(cfg["run"]["v30_window"]), postfix="gain%",
                         wall_hook=procstat.wall_record)  # the "wall" lines carry the peak RSS
    log(f"{name}: {s['env_steps']} steps in {s['wall_s']:.0f} s, last evaluation {s['last_eval']:+.2f} %")
    return run_dir


def train_parallel(jobs: list, steps: int, root: pathlib.Path, overrides: list, n_parallel: int) -> None:
    """The (algo, seed) trainings, n_parallel at a time, each its own `python -m wakesteer.rl.farm`
    (its own simulator and controller on its own LCM port; output in runs/<name>.out). On 2 cores two
    at once made 246 transitions/s together against 190 for one alone (docs/journal.md). A training
    that fails stops the reproduction once the others have ended (run it again: it resumes)."""
    pending = [(a, s) for a, s in jobs if not _trained(a, s, steps, root)]
    running, failed = [], []
    (root / "runs").mkdir(parents=True, exist_ok=True)
    while pending or running:
        while pending and len(running) < n_parallel and not failed:
            algo, seed = pending.pop(0)
            name = f"{algo}-s{seed}"
            argv = [sys.executable, "-m", "wakesteer.rl.farm", "--no-progress",
                    "--config", str(CONFIG_DIR / f"{algo}.toml"),
                    *[x for o in _run_overrides(algo, seed, steps, root, overrides) for x in ("--set", o)]]
            out = open(root / "runs" / f"{name}.out", "ab")
            log(f"{name}: training to {steps} steps in its own process (resumes from its checkpoints)")
            # die_with_parent: a killed reproduction leaves no training behind to race its rerun
            running.append((name, subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT,
                                                   preexec_fn=die_with_parent), out))
        for job in list(running):
            name, proc, out = job
            if proc.poll() is None:
                continue
            running.remove(job)
            out.close()
            if proc.returncode != 0:
                failed.append(name)
                log(f"{name}: training failed (exit {proc.returncode}; runs/{name}.out)")
            else:
                log(f"{name}: trained")
        if not pending or len(running) >= n_parallel or failed:
            time.sleep(1.0)
        if failed and not running:
            raise SystemExit(f"reproduce: training failed: {', '.join(failed)} (run it again to resume)")


def final_eval(algo: str, seed: int, root: pathlib.Path, overrides: list, select_seeds: list | None = None) -> dict:
    """Export the run's final actor and evaluate it: the paper's cases (traces) and held-out ones.
    With select_seeds, the actor is the kept evaluated policy of the training's second half that
    gains most on those validation seeds (selection.py) instead of the final one."""
    import numpy as np
    import torch

    from wakesteer.rl import checkpoint, farm, sac
    from wakesteer.envs import closed_loop
    name = f"{algo}-s{seed}"
    out = root / "final" / name
    res_path = out / "evaluation.json"
    run_dir = root / "runs" / name
    path, ck = checkpoint.load_latest(run_dir / "checkpoints")
    if ck is None:
        raise SystemExit(f"reproduce: {name}: no checkpoint in {run_dir / 'checkpoints'}")
    steps = int(ck["train"]["env_steps"])
    wanted = list(select_seeds) if select_seeds else None
    if res_path.is_file():
        cached = json.loads(res_path.read_text())
        if cached.get("env_steps") == steps and (cached.get("selected") or {}).get("validation_seeds") == wanted:
            return cached
    cfg = farm.load_config(run_dir / "config.toml", overrides)
    obs_dim, act_dim = ck["agent"]["dims"]
    actor = sac.Actor(obs_dim, act_dim, -np.ones(act_dim), np.ones(act_dim), hidden=ck["agent"]["actor"]["fc1.weight"].shape[0])
    weights, policy_steps, selected = ck["agent"]["actor"], steps, None
    if wanted:
        selected = selection.select(algo, run_dir, out / "selection.json", cfg, wanted, from_steps=steps // 2,
                                    greedy_of=lambda s: baseline(root, "greedy", cfg["eval"]["wds_deg"], s, cfg))
        if selected is None:
            log(f"{name}: no kept evaluated policy from {steps // 2} steps on: the final one is evaluated")
        else:
            weights, policy_steps = torch.load(selected["actor"], weights_only=True), selected["env_steps"]
            selected["validation_seeds"] = wanted
            log(f"{name}: selected the policy of step {policy_steps} ({selected['validation_gain_pct']:+.2f} % on "
                f"validation seeds {','.join(map(str, wanted))})")
    actor.load_state_dict(weights)
    rev = json.loads((run_dir / "run.json").read_text()).get("git_revision", "unknown")
    info = farm.export_trained(actor, cfg, out / "policy", label=f"{name} {rev[:10]} step {policy_steps}")
    e = cfg["eval"]
    ctrl = farm.POLICY_CONTROLLER[algo]
    paper = closed_loop.run_cases(ctrl, farm.eval_wds(cfg), ws_mps=e["ws_mps"], ti=e["ti"], seed=e["seed"],
                                  burn_in_s=e["burn_in_s"], duration_s=e["duration_s"], model=cfg["farm"]["model"],
                                  policy=info["policy_bin"], traces=True, tool="wakesteer reproduce", **farm.farm_kwargs(cfg))
    greedy = baseline(root, "greedy", cfg["eval"]["wds_deg"], e["seed"], cfg)
    result = {"algo": algo, "seed": seed, "env_steps": steps, "checkpoint": path.name, "policy": info,
              "policy_env_steps": policy_steps, "selected": selected,
              "paper_cases": {**farm._summary(paper, greedy), "estimate_abs_error": farm._estimate_errors(paper)},
              "held_out": {}}
    for s in HELD_OUT_SEEDS:
        wds = [float(w) for w in HELD_OUT_WDS.split(",")]
        r = closed_loop.run_cases(ctrl, wds, ws_mps=e["ws_mps"], ti=e["ti"], seed=s, burn_in_s=e["burn_in_s"],
                                  duration_s=e["duration_s"], model=cfg["farm"]["model"], policy=info["policy_bin"],
                                  tool="wakesteer reproduce", **farm.farm_kwargs(cfg))
        result["held_out"][f"seed{s}"] = farm._summary(r, baseline(root, "greedy", HELD_OUT_WDS, s, cfg))
    out.mkdir(parents=True, exist_ok=True)
    (out / "paper_cases_traces.json").write_text(json.dumps(paper) + "\n")
    res_path.write_text(json.dumps(result, indent=1) + "\n")
    return result


def baseline(root: pathlib.Path, controller: str, wds: str, seed: int, cfg: dict, traces: bool = False) -> dict:
    from wakesteer.envs import closed_loop
    from wakesteer.rl import farm
    e = cfg["eval"]
    path = root / "baselines" / f"{controller}_wd{wds.replace(',', '-')}_seed{seed}.json"
    if path.is_file():
        r = json.loads(path.read_text())
        same_farm = (r.get("layout", "row3"), r.get("turbine", "dtu10mw")) == (cfg["farm"]["layout"], cfg["farm"]["turbine"])
        if same_farm and (not traces or "trace" in r["cases"][0]):
            return r
    r = closed_loop.run_cases(controller, [float(w) for w in wds.split(",")], ws_mps=e["ws_mps"], ti=e["ti"], seed=seed,
                              burn_in_s=e["burn_in_s"], duration_s=e["duration_s"], model=cfg["farm"]["model"],
                              traces=traces, tool="wakesteer reproduce", **farm.farm_kwargs(cfg))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(r) + "\n")
    return r


def curves(run_dir: pathlib.Path) -> dict:
    """Evaluation and V30 curves of one training from its log."""
    recs = read_log(run_dir / "log.jsonl")
    ev = [r for r in recs if r.get("type") == "eval_detail"]
    tr = [r for r in recs if r.get("type") == "train" and "v30_rolling_pct" in r and r.get("v30_window_steps", 0) >= 1000]
    ev_by = {}
    for r in ev:  # a resumed run may repeat an evaluation: keep the latest
        ev_by[r["env_steps"]] = r
    ev = [ev_by[k] for k in sorted(ev_by)]
    return {"steps": [r["env_steps"] for r in ev],
            "farm_power_mw": [sum(r["farm_power_w"].values()) / len(r["farm_power_w"]) / 1e6 for r in ev],
            "gain_pct": [r["gain_mean_pct"] for r in ev],
            "v30_steps": [r["env_steps"] for r in tr], "v30_pct": [r["v30_rolling_pct"] for r in tr],
            "wall_s": run_wall_s(recs)}


def record_invocation(root: pathlib.Path, argv: list, wall_s: float) -> float:
    """Appends this invocation to root/invocations.jsonl; returns the wall time of all of them."""
    path = root / "invocations.jsonl"
    with path.open("a") as f:
        f.write(json.dumps({"t": round(time.time(), 1), "argv": argv, "wall_s": round(wall_s, 1)}) + "\n")
    total = 0.0
    for line in path.read_text().splitlines():
        try:
            total += float(json.loads(line)["wall_s"])
        except (ValueError, KeyError):
            pass
    return total


def stats(values):
    import numpy as np
    v = np.asarray(values, float)
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0, "n": int(len(v)),
            "values": [float(x) for x in v]}


def v30_early_late(c: dict, steps: int) -> tuple:
    import numpy as np
    if not c["v30_steps"]:
        return None, None
    s = np.asarray(c["v30_steps"])
    v = np.asarray(c["v30_pct"])
    early = v[np.searchsorted(s, 0.1 * steps) if np.searchsorted(s, 0.1 * steps) < len(v) else 0]
    return float(early), float(v[-1])


def figures(root: pathlib.Path, summary: dict, cfg: dict) -> list:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from wakesteer.envs import closed_loop
    from wakesteer.rl import farm

    made = []
    colours = {"sac-mpc": "tab:blue", "sac-rl": "tab:orange", "mpc-ideal": "tab:green", "greedy": "k"}
    greedy_mw = summary["baselines"]["greedy"]["farm_power_mean_mw"]
    ideal_mw = summary["baselines"]["mpc-ideal"]["farm_power_mean_mw"]

    # 1. power vs training steps
    fig, ax = plt.subplots(figsize=(7, 4))
    for algo, a in summary["algos"].items():
        cs = [curves(root / "runs" / f"{algo}-s{s}") for s in a["seeds"]]
        cs = [c for c in cs if c["steps"]]
        if not cs:
            continue
        n = min(len(c["steps"]) for c in cs)
        x = np.asarray(cs[0]["steps"][:n])
        y = np.array([c["farm_power_mw"][:n] for c in cs])
        ax.plot(x, y.mean(0), color=colours[algo], label=f"{algo.upper()} (mean of {len(cs)} seeds)")
        if len(cs) > 1:
            ax.fill_between(x, y.min(0), y.max(0), color=colours[algo], alpha=0.2)
    ax.axhline(greedy_mw, color="k", ls="--", label="greedy")
    ax.axhline(ideal_mw, color=colours["mpc-ideal"], ls=":", label="idealised MPC")
    ax.set(xlabel="training steps (transitions over all envs)", ylabel="mean farm power [MW]",
           title="evaluation at wd 265/270/275, 1000 s")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(root / "power_comp.png", dpi=120)
    plt.close(fig)
    made.append("power_comp.png")

    # 2. yaw trajectories at 270 deg, first 500 s; 3. estimates vs truth
    def case270(trace_file):
        r = json.loads(pathlib.Path(trace_file).read_text())
        return next((c for c in r["cases"] if abs(c["wd_deg"] - 270.0) < 1e-6), None)
    series = {}
    for algo, a in summary["algos"].items():
        if a.get("best_seed") is not None:
            series[algo] = case270(root / "final" / f"{algo}-s{a['best_seed']}" / "paper_cases_traces.json")
    ideal_file = root / "baselines" / f"mpc-ideal_wd{cfg['eval']['wds_deg'].replace(',', '-')}_seed{cfg['eval']['seed']}.json"
    series["mpc-ideal"] = case270(ideal_file)
    burn = cfg["eval"]["burn_in_s"]
    n_shown = min(3, closed_loop.farm_turbines(**farm.farm_kwargs(cfg)))  # the first turbines in layout order
    fig, axes = plt.subplots(1, n_shown, figsize=(4 * n_shown, 3.4), sharey=True, squeeze=False)
    for i, ax in enumerate(axes[0]):
        for name, c in series.items():
            if c is None:
                continue
            t = np.asarray(c["trace"]["t_s"]) - burn
            yaw = np.asarray(c["trace"]["yaw_deg"])[:, i]
            k = t <= 500
            ax.plot(t[k], yaw[k], color=colours[name], label=name)
        ax.set(title=f"turbine {i}", xlabel="time after burn-in [s]")
    axes[0, 0].set_ylabel("yaw offset [deg]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("yaw trajectories at wd 270 deg (best seed of each algorithm)")
    fig.tight_layout()
    fig.savefig(root / "yaw_270.png", dpi=120)
    plt.close(fig)
    made.append("yaw_270.png")

    if "sac-mpc" in summary["algos"] and summary["algos"]["sac-mpc"].get("best_seed") is not None:
        r = json.loads((root / "final" / f"sac-mpc-s{summary['algos']['sac-mpc']['best_seed']}" /
                        "paper_cases_traces.json").read_text())
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
        for c in r["cases"]:
            s = [x for x in c["mpc_inflow"] if x["true"]]
            t = np.asarray([x["t_s"] for x in s]) - burn
            for j, (key, k, lab) in enumerate((("wd_deg", 1, "wind direction [deg]"), ("ws_mps", 0, "wind speed [m/s]"),
                                               ("ti", 2, "turbulence intensity [-]"))):
                line, = axes[j].plot(t, [x[key] for x in s], "o-", ms=3, label=f"estimate, wd {c['wd_deg']:g}")
                axes[j].plot(t, [x["true"][k] for x in s], "--", color=line.get_color(), label=f"true, wd {c['wd_deg']:g}")
                axes[j].set(xlabel="time after burn-in [s]", ylabel=lab)
        axes[0].legend(fontsize=7)
        fig.suptitle("SAC-MPC: the agent's inflow estimate (what the MPC used) against the true inflow")
        fig.tight_layout()
        fig.savefig(root / "estimates.png", dpi=120)
        plt.close(fig)
        made.append("estimates.png")

        # 4. flow fields under the final yaw (held for 400 s in the simulator, wd 270)
        sim = paths.binary("wakesteer-sim")
        finals = {n: [round(v, 2) for v in series[n]["trace"]["yaw_deg"][-1]] for n in ("mpc-ideal", "sac-mpc")
                  if series.get(n)}
        fig, axes = plt.subplots(len(finals), 1, figsize=(10, 3.2 * len(finals)), squeeze=False)
        diameter_m = turbine_diameter_m(cfg)
        for ax, (name, yaws) in zip(axes[:, 0], finals.items()):
            csv_path = root / f"flow_{name}.csv"
            p = subprocess.run([str(sim), "--standalone", "--hold-yaw", ",".join(map(str, yaws)), "--wd", "270",
                                "--burn-in", "300", "--duration", "100", "--seed", str(cfg["eval"]["seed"]),
                                "--wake-margin", "6", "--flow", str(csv_path), *sim_farm_args(cfg)],
                               capture_output=True, text=True)
            if p.returncode != 0:
                raise SystemExit(f"reproduce: wakesteer-sim: {p.stderr.strip()}")
            import csv
            with open(csv_path) as f:
                rows = list(csv.DictReader(f))
            xs = np.unique([float(r["x_m"]) for r in rows])
            ys = np.unique([float(r["y_m"]) for r in rows])
            ws = np.array([float(r["ws_mps"]) for r in rows]).reshape(len(xs), len(ys)).T
            im = ax.pcolormesh(xs / diameter_m, ys / diameter_m, ws, shading="auto", cmap="viridis", vmin=3, vmax=12)
            ax.set(aspect="equal", ylabel="y / D", title=f"{name}: final yaw {yaws} deg, wd 270 (t = 400 s)")
            fig.colorbar(im, ax=ax, label="m/s")
            csv_path.unlink()
        axes[-1, 0].set_xlabel("x / D")
        fig.tight_layout()
        fig.savefig(root / "flow.png", dpi=120)
        plt.close(fig)
        made.append("flow.png")

    # 5. V30 vs training steps
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for algo, a in summary["algos"].items():
        for s in a["seeds"]:
            c = curves(root / "runs" / f"{algo}-s{s}")
            if c["v30_steps"]:
                ax.plot(c["v30_steps"], c["v30_pct"], color=colours[algo], alpha=0.8,
                        label=algo.upper() if s == a["seeds"][0] else None)
    ax.set(xlabel="training steps", ylabel="V30 [%] (last 1000 env steps)", title="share of turbine 5 s samples with |yaw| > 30 deg")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(root / "v30.png", dpi=120)
    plt.close(fig)
    made.append("v30.png")
    return made


def sim_farm_args(cfg: dict) -> list:
    """The simulator's --layout / --turbine for the config's farm (none for the paper's row)."""
    from wakesteer.rl import farm
    return [x for k, v in farm.farm_kwargs(cfg).items() if v for x in (f"--{k}", v)]


def turbine_diameter_m(cfg: dict) -> float:
    from wakesteer.libwake import turbine_table
    return float(turbine_table(cfg["farm"]["turbine"])["diameter_m"])


def farm_overrides(layout: str, turbine: str) -> list:
    """--layout / --turbine as the trainings' config overrides (none when not given)."""
    return [*([f"farm.layout={layout}"] if layout else []), *([f"farm.turbine={turbine}"] if turbine else [])]


def check_run_farm(root: pathlib.Path, cfg: dict) -> None:
    """A results folder holds one farm: refuse one whose trainings (runs/*/config.toml) had another."""
    from wakesteer.rl import config as config_mod
    from wakesteer.rl import farm
    want = (cfg["farm"]["layout"], cfg["farm"]["turbine"])
    for path in sorted((root / "runs").glob("*/config.toml")):
        try:
            f = farm.load_config(path)["farm"]
        except config_mod.ConfigError as e:
            raise SystemExit(f"wakesteer reproduce: {path}: {e}") from None
        if (f["layout"], f["turbine"]) != want:
            raise SystemExit(f"wakesteer reproduce: {path.parent} was trained on --layout {f['layout']} --turbine "
                             f"{f['turbine']}, not {want[0]} / {want[1]}: give another --run")


def ship(root: pathlib.Path, summary: dict, argv: list, algos: list) -> list:
    shipped = []
    for algo, a in summary["algos"].items():
        if algo not in algos or a.get("best_seed") is None:
            continue
        seed = a["best_seed"]
        src = root / "final" / f"{algo}-s{seed}"
        dst = REPO / "models" / algo
        dst.mkdir(parents=True, exist_ok=True)
        for f in ("actor.pt", "policy.bin"):
            shutil.copy2(src / "policy" / f, dst / f)
        meta = json.loads((src / "policy" / "export.json").read_text())
        for k in ("torchscript", "policy_bin", "c_source"):  # names inside models/<algo>/, not this machine's paths
            meta.pop(k, None)
        meta.update({"torchscript": "actor.pt", "policy_bin": "policy.bin"})
        (dst / "export.json").write_text(json.dumps(meta, indent=1) + "\n")
        shutil.copy2(root / "runs" / f"{algo}-s{seed}" / "config.toml", dst / "config.toml")
        ev = json.loads((src / "evaluation.json").read_text())
        ev["policy"] = {k: v for k, v in ev["policy"].items() if k in ("crc32", "obs_dim", "act_dim", "action_tag",
                                                                         "obs_input", "label")}
        (dst / "evaluation.json").write_text(json.dumps(ev, indent=1) + "\n")
        run = json.loads((root / "runs" / f"{algo}-s{seed}" / "run.json").read_text())
        (dst / "MODEL.md").write_text(
            f"# {algo.upper()} policy (seed {seed}, {ev['env_steps']} training steps)\n\n"
            + (f"The policy of step {ev['selected']['env_steps']}, selected among the run's evaluated policies of its "
               f"second half on validation seeds {', '.join(map(str, ev['selected']['validation_seeds']))} "
               f"({ev['selected']['validation_gain_pct']:+.2f} % over greedy there; python/wakesteer/evaluation/selection.py).\n\n"
               if ev.get("selected") else "") +
            f"Trained by `tools/wakesteer reproduce --run {root.name} --steps {summary['steps']} --seeds "
            f"{','.join(map(str, summary['algos'][algo]['seeds']))}` (the best of its seeds "
            f"{'on the validation seeds' if ev.get('selected') else 'on the paper cases'}; "
            f"shipped by `tools/wakesteer {' '.join(argv)}`; run folder results/{root.name}/runs/{algo}-s{seed}, "
            f"git {run.get('git_revision', 'unknown')[:10]}), config in config.toml.\n\n"
            f"- actor.pt: TorchScript, raw observation (ws, wd, yaw per turbine) -> action in [-1, 1]\n"
            f"- policy.bin: the controller's WSPOLICY v1 file (CRC {ev['policy']['crc32']}); "
            f"`tools/wakesteer eval --controller {'mpc-policy' if algo == 'sac-mpc' else 'rl-policy'}` uses it by default\n"
            f"- evaluation.json: the paper's cases (wd 265/270/275, seed 1) and held-out ones "
            f"(wd {HELD_OUT_WDS}, seeds {', '.join(map(str, HELD_OUT_SEEDS))}), gains over greedy\n\n"
            f"Paper cases: mean gain {ev['paper_cases']['gain_mean_pct']:+.2f} % over greedy "
            f"({', '.join(f'{k}: {v:+.1f} %' for k, v in ev['paper_cases']['gain_pct'].items())}), "
            f"V30 {ev['paper_cases']['v30_pct']:.1f} %.\n")
        shipped.append(str(dst.relative_to(REPO)))
    return shipped


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(prog="wakesteer reproduce", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", default="paper", help="results/<run>/ (default paper)")
    ap.add_argument("--results-dir", default=str(REPO / "results"), help="where runs, evaluations and figures go (default results/)")
    ap.add_argument("--steps", type=int, default=500_000, help="training transitions per run (paper: 500 000)")
    ap.add_argument("--seeds", default="1,2,3", help="training seeds, comma-separated (paper: 1,2,3)")
    ap.add_argument("--algos", default="sac-mpc,sac-rl", help="comma-separated: sac-mpc, sac-rl (default both)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="config override for every training")
    ap.add_argument("--skip-train", action="store_true", help="only evaluate and draw what is trained")
    ap.add_argument("--ship", nargs="?", const="*", default="", metavar="ALGOS",  # bare: every one of --algos
                    help="copy each algorithm's best seed into models/<algo>/ (--ship sac-rl: only the algorithms named)")
    ap.add_argument("--publish", metavar="DOCS", default="",
                    help="copy results.json, the figures and the results block into the docs folder DOCS "
                         "(DOCS/results/reproduction/results.json, DOCS/figures/results/, the generated block of "
                         "DOCS/results/reproduction.md)")
    ap.add_argument("--select-seeds", metavar="SEEDS", default="",
                    help="evaluate, per run, the kept policy of its second half that gains most on the paper's "
                         "directions with these simulator seeds (validation fields; e.g. 501,502,503) instead of the final "
                         "one (selection.py); default: the final one")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    ap.add_argument("--parallel", type=int, default=1, metavar="N",
                    help="trainings at once, each in its own process (default 1: one after the other, in this one)")
    from wakesteer.envs import closed_loop
    closed_loop.add_farm_arguments(ap, solve_budget=False)
    signing.add_key_argument(ap)
    a = ap.parse_args(argv)
    signing.use_key_argument(ap, a)
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        ap.error("no private LCM URL: run it as `tools/wakesteer reproduce`")
    try:
        seeds = [int(s) for s in a.seeds.split(",") if s.strip()]
    except ValueError:
        ap.error(f"--seeds {a.seeds!r}: comma-separated integers")
    try:
        select_seeds = [int(s) for s in a.select_seeds.split(",") if s.strip()]
    except ValueError:
        ap.error(f"--select-seeds {a.select_seeds!r}: comma-separated integers")
    if set(select_seeds) & {1, *HELD_OUT_SEEDS}:
        ap.error(f"--select-seeds: the protocol's seed 1 and the held-out seeds {HELD_OUT_SEEDS} measure the selected "
                 "policy; validation needs others")
    from wakesteer.envs import fields as fieldsmod
    try:  # a seed is its own turbulence field: selecting on a test field would measure on what chose
        fieldsmod.check_selection(select_seeds, "--select-seeds")
    except ValueError as e:
        ap.error(str(e))
    algos = [x.strip() for x in a.algos.split(",") if x.strip()]
    ship_algos = algos if a.ship == "*" else [x.strip() for x in a.ship.split(",") if x.strip()]
    if [x for x in ship_algos if x not in algos]:
        ap.error(f"--ship {a.ship}: algorithms of --algos {a.algos} only")
    bad = [x for x in algos if x not in ALGOS]
    if bad or not seeds or a.steps < 1 or not 1 <= a.parallel <= 8:
        ap.error(f"--algos from {ALGOS}, >= 1 seed, --steps >= 1, --parallel 1 .. 8")
    closed_loop.farm_arguments_or_exit(ap, a)
    if a.publish:
        try:
            results_doc.check_docs(pathlib.Path(a.publish))
        except (OSError, ValueError) as e:
            ap.error(f"--publish: {e}")
    from wakesteer.rl import config as config_mod
    from wakesteer.rl import farm
    overrides = [*a.set, *farm_overrides(a.layout, a.turbine)]  # --layout / --turbine over any --set farm.*
    try:
        cfg0 = farm.load_config(CONFIG_DIR / "sac-mpc.toml", overrides)
    except config_mod.ConfigError as e:
        ap.error(str(e))
    root = pathlib.Path(a.results_dir) / a.run
    check_run_farm(root, cfg0)
    root.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    if not a.skip_train and a.parallel > 1:
        train_parallel([(algo, s) for algo in algos for s in seeds], a.steps, root, overrides, a.parallel)
    elif not a.skip_train:
        for algo in algos:
            for s in seeds:
                train_one(algo, s, a.steps, root, overrides, not a.no_progress)
    e = cfg0["eval"]
    greedy = baseline(root, "greedy", e["wds_deg"], e["seed"], cfg0, traces=True)
    ideal = baseline(root, "mpc-ideal", e["wds_deg"], e["seed"], cfg0, traces=True)
    mw = lambda r: sum(c["mean_farm_power_w"] for c in r["cases"]) / len(r["cases"]) / 1e6  # noqa: E731
    summary = {"what": "the paper's reproduction: SAC-MPC and SAC-RL trained and evaluated against greedy and the "
                       "idealised MPC on the paper's cases and held-out seeds",
               "command": "tools/wakesteer reproduce " + " ".join(argv), "machine": {
        "cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(), "python": platform.python_version()},
        "steps": a.steps, "seeds": seeds, "layout": cfg0["farm"]["layout"], "turbine": cfg0["farm"]["turbine"],
        "protocol": {"wds_deg": e["wds_deg"], "ws_mps": e["ws_mps"], "ti": e["ti"], "burn_in_s": e["burn_in_s"],
                     "duration_s": e["duration_s"], "eval_seed": e["seed"], "held_out_wds_deg": HELD_OUT_WDS,
                     "held_out_seeds": list(HELD_OUT_SEEDS)},
        "baselines": {"greedy": {"farm_power_mean_mw": mw(greedy)},
                      "mpc-ideal": {"farm_power_mean_mw": mw(ideal), **farm._summary(ideal, greedy)}},
        "paper": {"sac-mpc_gain_pct": 23.0, "mpc-ideal_gain_pct": 22.2, "sac-rl_gain_pct": 22.0},
        "algos": {}}
    for s in HELD_OUT_SEEDS:
        g = baseline(root, "greedy", HELD_OUT_WDS, s, cfg0)
        i = baseline(root, "mpc-ideal", HELD_OUT_WDS, s, cfg0)
        summary["baselines"]["mpc-ideal"][f"held_out_seed{s}"] = farm._summary(i, g)
    for algo in algos:
        per, trained = {}, []
        for s in seeds:
            if not (root / "runs" / f"{algo}-s{s}" / "checkpoints").is_dir():
                continue
            ev = final_eval(algo, s, root, [], select_seeds)
            c = curves(root / "runs" / f"{algo}-s{s}")
            early, late = v30_early_late(c, ev["env_steps"])
            per[str(s)] = {**ev, "v30_early_pct": early, "v30_late_pct": late, "train_wall_s": c["wall_s"],
                           "curve": {k: c[k] for k in ("steps", "gain_pct", "farm_power_mw")}}
            trained.append(s)
        if not trained:
            continue
        wds = list(per[str(trained[0])]["paper_cases"]["gain_pct"])
        # The seed shipped: the one that gains most on the validation seeds where the policies were
        # selected there (the protocol's cases then stay a measurement), else on the protocol's cases.
        validated = all(per[str(s)].get("selected") for s in trained)
        best = max(trained, key=lambda s: per[str(s)]["selected"]["validation_gain_pct"] if validated
                   else per[str(s)]["paper_cases"]["gain_mean_pct"])
        summary["algos"][algo] = {
            "seeds": trained, "best_seed": best,
            "gain_mean_pct": stats([per[str(s)]["paper_cases"]["gain_mean_pct"] for s in trained]),
            "gain_pct_per_wd": {w: stats([per[str(s)]["paper_cases"]["gain_pct"][w] for s in trained]) for w in wds},
            "held_out_gain_mean_pct": stats([per[str(s)]["held_out"][k]["gain_mean_pct"] for s in trained
                                             for k in per[str(s)]["held_out"]]),
            "v30_early_pct": stats([per[str(s)]["v30_early_pct"] for s in trained if per[str(s)]["v30_early_pct"] is not None] or [0]),
            "v30_late_pct": stats([per[str(s)]["v30_late_pct"] for s in trained if per[str(s)]["v30_late_pct"] is not None] or [0]),
            "v30_eval_pct": stats([per[str(s)]["paper_cases"]["v30_pct"] for s in trained]),
            "per_seed": per}
    summary["figures"] = figures(root, summary, cfg0)
    if a.ship:
        summary["shipped"] = ship(root, summary, ["reproduce", *argv], ship_algos)
    summary["wall_s"] = round(time.time() - t0, 1)  # this invocation
    summary["wall_s_all_invocations"] = round(record_invocation(root, ["reproduce", *argv], summary["wall_s"]), 1)
    summary["invocations"] = len((root / "invocations.jsonl").read_text().splitlines())
    summary["train_wall_s_total"] = round(sum(p["train_wall_s"] for al in summary["algos"].values()
                                              for p in al["per_seed"].values()), 1)
    (root / "results.json").write_text(json.dumps(summary, indent=1) + "\n")
    block = results_doc.results_markdown(summary)
    (root / "results.md").write_text(block + "\n")
    if a.ship and results_doc.splice_markdown(REPO / "docs" / "results" / "reproduction.md", block):
        print("docs/results/reproduction.md: its generated block is this reproduction's")
    if a.publish:
        try:
            wrote = results_doc.publish(root, pathlib.Path(a.publish))
        except (OSError, ValueError) as e:
            raise SystemExit(f"wakesteer reproduce: --publish {a.publish}: {e}")
        print(f"published: {', '.join(wrote)}")
    print(f"{'':<14}{'mean gain':>12}{'± seeds':>9}" + "".join(f"{'wd ' + w:>10}" for w in
                                                             summary["baselines"]["mpc-ideal"]["gain_pct"]) + f"{'held-out':>10}{'V30 late':>10}")
    bi = summary["baselines"]["mpc-ideal"]
    print(f"{'idealised MPC':<14}{bi['gain_mean_pct']:>+11.1f}%{'':>9}" + "".join(f"{v:>+9.1f}%" for v in bi["gain_pct"].values()))
    for algo, s in summary["algos"].items():
        print(f"{algo.upper():<14}{s['gain_mean_pct']['mean']:>+11.1f}%{s['gain_mean_pct']['std']:>8.1f}%" +
              "".join(f"{v['mean']:>+9.1f}%" for v in s["gain_pct_per_wd"].values()) +
              f"{s['held_out_gain_mean_pct']['mean']:>+9.1f}%{s['v30_late_pct']['mean']:>9.1f}%")
    print(f"results: {root / 'results.json'} and {', '.join(summary['figures'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
