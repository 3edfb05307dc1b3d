#!/usr/bin/env python3
"""benchmark: the controllers an operator could deploy, in constant and in changing wind.

Every controller (greedy, the steady look-up table, the idealised MPC, the MPC on a classical
estimate, SAC-MPC, SAC-RL) runs every scenario with every simulator seed, on the paper's farm (3 x DTU
10 MW at 5 D), 300 s of greedy burn-in then 1000 s evaluated; the scenario clock starts with the
burn-in. Per run: the gain of the summed farm power over greedy in the same scenario and seed, V30
(% of turbine samples with |yaw| > 30 deg), the nacelles' yaw travel [deg/h] (the actuator-duty
proxy) and, for the controllers that estimate the inflow, the mean |estimate - truth| over their
MPC solves. Writes the JSON (every run and the mean +- std over seeds) and, with --markdown, the
table; with --figure a bar chart. Runs inside an LCM namespace (tools/wakesteer benchmark makes one).
  tools/wakesteer benchmark --json docs/benchmark.json --markdown docs/benchmark.md \\
      --figure docs/figures/benchmark.png
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import time

from wakesteer.jsonreport import emit

REPO = pathlib.Path(__file__).resolve().parents[2]
BURN_IN_S, DURATION_S = 300.0, 1000.0
T_MID_S = BURN_IN_S + DURATION_S / 2
# name -> (spec, the cases' base wind directions). The constant cases are the paper's; in the
# time-varying ones the spec sets what it names and the base the rest.
SCENARIOS = {
    "constant": ("", (265.0, 270.0, 275.0)),
    "wd-ramp": (f"wd-ramp:260:280:{BURN_IN_S:g}:{BURN_IN_S + DURATION_S:g}", (270.0,)),
    "wd-wander": ("wd-wander:260:280", (270.0,)),
    "ws-step": (f"ws-step:8:11:{T_MID_S:g}", (265.0, 270.0, 275.0)),
    "ti-step": (f"ti-step:0.05:0.10:{T_MID_S:g}", (265.0, 270.0, 275.0)),
}
# controller -> the shipped policy it runs (models/<name>/policy.bin)
POLICIES = {"mpc-policy": "sac-mpc", "rl-policy": "sac-rl"}
CONTROLLERS = ("greedy", "lut", "mpc-ideal", "mpc-measured", "mpc-policy", "rl-policy")
LABELS = {"greedy": "greedy", "lut": "look-up table", "mpc-ideal": "MPC, true inflow (idealised)",
          "mpc-measured": "MPC, measured inflow", "mpc-policy": "SAC-MPC", "rl-policy": "SAC-RL"}
ESTIMATORS = ("mpc-measured", "mpc-policy")


def _names(text: str, known, what: str) -> list:
    out = [t.strip() for t in text.split(",") if t.strip()]
    bad = [t for t in out if t not in known]
    if bad or not out:
        raise SystemExit(f"wakesteer benchmark: --{what}: {', '.join(bad) or 'none'} (known: {', '.join(known)})")
    return out


def estimate_error(result: dict) -> dict | None:
    """Mean |estimate - truth| of every MPC solve after the burn-in (traces), or None."""
    errs = {"wd_deg": [], "ws_mps": [], "ti": []}
    for case in result["cases"]:
        for s in case.get("mpc_inflow", []):
            if s.get("true"):
                ws, wd, ti = s["true"]
                errs["ws_mps"].append(abs(s["ws_mps"] - ws))
                errs["wd_deg"].append(abs((s["wd_deg"] - wd + 180.0) % 360.0 - 180.0))
                errs["ti"].append(abs(s["ti"] - ti))
    return {k: statistics.fmean(v) for k, v in errs.items()} if errs["wd_deg"] else None


def policy_files(sac_mpc: str | None = None, sac_rl: str | None = None) -> dict:
    """controller -> the policy file it runs: the given ones, else the shipped models/<name>/policy.bin;
    SystemExit naming a missing file."""
    given = {"mpc-policy": sac_mpc, "rl-policy": sac_rl}
    out = {}
    for controller, model in POLICIES.items():
        path = pathlib.Path(given[controller]) if given[controller] else REPO / "models" / model / "policy.bin"
        out[controller] = path.resolve()
    return out


def _shown(path: pathlib.Path) -> str:
    """A policy file as the report names it: relative to the repository when inside it."""
    return str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path)


def run_one(closed_loop, controller: str, scenario: str, seed: int, timeout_s: float, policies: dict) -> dict:
    spec, wds = SCENARIOS[scenario]
    policy = None
    if controller in POLICIES:
        policy = policies[controller]  # main() checked that it is there
    return closed_loop.run_cases(controller, list(wds), seed=seed, burn_in_s=BURN_IN_S, duration_s=DURATION_S,
                                 policy=str(policy) if policy else None, scenario=spec,
                                 traces=controller in ESTIMATORS, timeout_s=timeout_s, tool="wakesteer benchmark")


def summarise(runs: list, controllers: list, scenarios: list) -> dict:
    """controller -> scenario -> mean / std / n of each metric over the seeds."""
    out: dict = {}
    for c in controllers:
        for sc in scenarios:
            rows = [r for r in runs if r["controller"] == c and r["scenario"] == sc]
            cell = {}
            for key in ("gain_pct", "v30_pct", "yaw_travel_deg_per_h"):
                v = [r[key] for r in rows]
                cell[key] = {"mean": statistics.fmean(v), "std": statistics.stdev(v) if len(v) > 1 else 0.0, "n": len(v)}
            errs = [r["estimate_abs_error"] for r in rows if r.get("estimate_abs_error")]
            if errs:
                cell["estimate_abs_error"] = {k: statistics.fmean(e[k] for e in errs) for k in errs[0]}
            out.setdefault(c, {})[sc] = cell
    return out


def markdown(report: dict) -> str:
    s, cs, scs = report["summary"], report["controllers"], report["scenarios"]
    lines = ["# The operator's benchmark (issue 16)", "",
             "Generated by `tools/wakesteer benchmark` (tools/experiments/benchmark.py); do not edit by hand.",
             "The paper's farm (3 × DTU 10 MW at 5 D), 300 s of greedy burn-in, then 1000 s evaluated; the "
             "scenario clock starts with the burn-in. Controllers: greedy; `lut`, the steady look-up table on the "
             "filtered measured wd (models/lut/row3.json); the idealised MPC, handed the true inflow; `mpc-measured`, "
             "the same MPC on a classical estimate from the turbines' own measurements; SAC-MPC and SAC-RL, the "
             "shipped policies (models/). None of the time-varying scenarios is one SAC-MPC was trained on.", "",
             f"Gain of the summed farm power over greedy [%], mean ± std over simulator seeds "
             f"{', '.join(map(str, report['seeds']))}; V30 [%] and yaw travel [deg/h] below.", "",
             "| controller | " + " | ".join(scs) + " |", "|---|" + "---:|" * len(scs)]
    for c in cs:
        lines.append(f"| {LABELS[c]} | " + " | ".join(
            f"{s[c][sc]['gain_pct']['mean']:+.2f} ± {s[c][sc]['gain_pct']['std']:.2f}" for sc in scs) + " |")
    lines += ["", "| controller | V30 [%] | yaw travel [deg/h] | mean abs(estimate − truth): wd [deg], ws [m/s], TI |",
              "|---|---:|---:|---|"]
    for c in cs:
        v30 = statistics.fmean(s[c][sc]["v30_pct"]["mean"] for sc in scs)
        travel = ", ".join(f"{s[c][sc]['yaw_travel_deg_per_h']['mean']:.0f}" for sc in scs)
        errs = [s[c][sc].get("estimate_abs_error") for sc in scs]
        err = "; ".join(f"{e['wd_deg']:.2f}, {e['ws_mps']:.2f}, {e['ti']:.3f}" for e in errs if e) or "—"
        lines.append(f"| {LABELS[c]} | {v30:.2f} | {travel} | {err} |")
    lines += ["", f"Yaw travel per scenario in the order of the first table. Scenarios: " +
              "; ".join(f"{k}: `{SCENARIOS[k][0] or 'constant'}` at wd {', '.join(f'{w:g}' for w in SCENARIOS[k][1])}"
                        for k in scs) + ".", "", f"Command: `{report['command']}` ({report['wall_s'] / 60:.0f} min, "
              f"{report['machine']}, git {report['git_revision'][:10]})."]
    return "\n".join(lines) + "\n"


def figure(report: dict, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    s, cs, scs = report["summary"], [c for c in report["controllers"] if c != "greedy"], report["scenarios"]
    fig, ax = plt.subplots(figsize=(9, 4))
    width = 0.8 / max(len(cs), 1)
    for k, c in enumerate(cs):
        x = [i + (k - (len(cs) - 1) / 2) * width for i in range(len(scs))]
        ax.bar(x, [s[c][sc]["gain_pct"]["mean"] for sc in scs], width,
               yerr=[s[c][sc]["gain_pct"]["std"] for sc in scs], label=LABELS[c], capsize=2)
    ax.set_xticks(range(len(scs)), scs)
    ax.set_ylabel("farm power over greedy [%]")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.legend(fontsize=7, ncol=3)
    ax.set_title(f"3 x DTU 10 MW at 5 D, {len(report['seeds'])} seeds, 1000 s after 300 s burn-in")
    fig.tight_layout()
    pathlib.Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def git_revision() -> str:
    r = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True)
    return r.stdout.strip() or "unknown"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer benchmark", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controllers", default=",".join(CONTROLLERS))
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--sac-mpc-policy", metavar="FILE", help="the SAC-MPC policy (default: models/sac-mpc/policy.bin)")
    ap.add_argument("--sac-rl-policy", metavar="FILE", help="the SAC-RL policy (default: models/sac-rl/policy.bin)")
    ap.add_argument("--json", help="write the report here (it is printed as well)")
    ap.add_argument("--markdown", help="write the tables here")
    ap.add_argument("--figure", help="write the bar chart here (PNG)")
    ap.add_argument("--timeout", type=float, default=600.0, help="wall seconds a run may take")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        ap.error("no private LCM URL: run it as `tools/wakesteer benchmark`")
    from wakesteer.trainer import closed_loop
    controllers = _names(a.controllers, [c for c in CONTROLLERS if c in closed_loop.CONTROLLERS], "controllers")
    if controllers[0] != "greedy":
        controllers = ["greedy"] + [c for c in controllers if c != "greedy"]  # the reference runs first
    scenarios = _names(a.scenarios, list(SCENARIOS), "scenarios")
    try:
        seeds = [int(v) for v in a.seeds.split(",") if v.strip()]
    except ValueError:
        ap.error(f"--seeds {a.seeds!r}: comma-separated integers")
    policies = policy_files(a.sac_mpc_policy, a.sac_rl_policy)
    for c in controllers:
        if c in policies and not policies[c].is_file():
            ap.error(f"{c} needs {policies[c]} (ship a model, give it, or leave it out)")
    jobs = [(c, sc, seed) for c in controllers for sc in scenarios for seed in seeds]
    bar = None
    if not a.no_progress:
        from tqdm import tqdm
        bar = tqdm(total=len(jobs), desc="benchmark", unit="run", file=sys.stderr)
    t0, runs, greedy = time.time(), [], {}
    for c, sc, seed in jobs:
        if bar:
            bar.set_postfix_str(f"{c} {sc} seed {seed}")
        res = run_one(closed_loop, c, sc, seed, a.timeout, policies)
        if c == "greedy":
            greedy[(sc, seed)] = res
        gain = closed_loop.gains_over(res, greedy[(sc, seed)])
        cases = res["cases"]
        runs.append({"controller": c, "scenario": sc, "seed": seed, "spec": res["scenario"],
                     "gain_pct": gain["mean_pct"], "gain_per_wd_pct": gain["per_wd_pct"],
                     "farm_power_w": sum(x["mean_farm_power_w"] for x in cases),
                     "v30_pct": statistics.fmean(x["v30_pct"] for x in cases),
                     "yaw_travel_deg_per_h": statistics.fmean(x["yaw_travel_deg_per_h"] for x in cases),
                     "deadline_misses": sum(x["deadline_misses"] for x in cases),
                     "estimate_abs_error": estimate_error(res), "wall_s": res["wall_s"]})
        if bar:
            bar.update(1)
    if bar:
        bar.close()
    report = {"type": "benchmark", "command": "tools/wakesteer benchmark " + " ".join(argv if argv is not None else sys.argv[1:]),
              "controllers": controllers, "scenarios": scenarios, "seeds": seeds,
              "policies": {c: _shown(p) for c, p in policies.items() if c in controllers},
              "scenario_specs": {k: SCENARIOS[k][0] or "constant" for k in scenarios},
              "scenario_wds_deg": {k: list(SCENARIOS[k][1]) for k in scenarios},
              "burn_in_s": BURN_IN_S, "duration_s": DURATION_S, "machine": f"{platform.node()}, {os.cpu_count()} cores",
              "git_revision": git_revision(), "wall_s": round(time.time() - t0, 1),
              "summary": summarise(runs, controllers, scenarios), "runs": runs}
    if a.markdown:
        pathlib.Path(a.markdown).write_text(markdown(report))
    if a.figure:
        figure(report, a.figure)
    emit(report, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
