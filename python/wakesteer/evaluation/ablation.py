#!/usr/bin/env python3
"""ablation: the closing evaluations of a set of training runs, grouped by variant.

Each run folder (RUNS_DIR/<variant>-s<seed>/, as `tools/wakesteer train --set run.name=...`
makes them) holds its log.jsonl; a run's result is its last "eval_detail" line at or before
--steps (default: the latest): the gain over greedy per wind direction and their mean, and the mean
|estimate - truth| of the MPC's inflow per component (SAC-MPC). A variant's row is the mean and
standard deviation over its seeds, beside the idealised MPC's gain (the runs' "baseline" line).
Prints a markdown table and writes JSON with every number (--json). With --sweep SWEEP.json (an
`estimate-sweep --json` result) and --figure OUT.png: the estimates figure — per wind direction the
mean bias of each run's estimate (estimate - truth over the MPC's solves of its last evaluation) in
wd, ws and the TI it chose, against the sweep's best bias there (what a perfect estimator would
learn: the room).
"""
from __future__ import annotations

import argparse
import json
import pathlib
import re
import statistics
import sys

from wakesteer.rl.loop import read_log, run_wall_s



def run_result(run_dir: pathlib.Path, steps: int | None) -> dict | None:
    recs = read_log(run_dir / "log.jsonl")
    ev = [r for r in recs if r.get("type") == "eval_detail" and (steps is None or r["env_steps"] <= steps)]
    if not ev:
        return None
    last = max(ev, key=lambda r: r["env_steps"])
    ideal = next((r for r in recs if r.get("type") == "baseline" and r.get("controller") == "mpc-ideal"), None)
    return {"env_steps": last["env_steps"], "gain_mean_pct": last["gain_mean_pct"], "gain_pct": last["gain_pct"],
            "estimate_abs_error": last.get("estimate_abs_error"), "v30_pct": last.get("v30_pct"),
            "ideal_gain_mean_pct": ideal["gain_mean_pct"] if ideal else None,
            "ideal_gain_pct": ideal["gain_pct"] if ideal else None, "wall_s": run_wall_s(recs) or None,
            "curve": [(r["env_steps"], r["gain_mean_pct"]) for r in sorted(ev, key=lambda r: r["env_steps"])]}


def estimate_bias(run_dir: pathlib.Path, env_steps: int) -> dict:
    """wd -> mean (wd, ws) bias and mean TI of the MPC's inflow over the solves of an evaluation."""
    path = run_dir / "eval" / f"eval_{env_steps:09d}.json"
    if not path.is_file():
        return {}
    out = {}
    for c in json.loads(path.read_text())["result"]["cases"]:
        solves = [x for x in c.get("mpc_inflow", []) if x.get("true")]
        if solves:
            out[f"{c['wd_deg']:g}"] = {"dwd_deg": statistics.fmean(x["wd_deg"] - x["true"][1] for x in solves),
                                       "dws_mps": statistics.fmean(x["ws_mps"] - x["true"][0] for x in solves),
                                       "ti": statistics.fmean(x["ti"] for x in solves)}
    return out


def bias_figure(summary: dict, sweep: dict, out_png: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    best = sweep.get("best_per_wd", {})
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    keys = (("dwd_deg", "wd bias [deg]"), ("dws_mps", "ws bias [m/s]"), ("ti", "TI of the estimate"))
    for k, (key, label) in enumerate(keys):
        ax = axes[k]
        for i, (name, v) in enumerate(summary["variants"].items()):
            for seed, r in v["per_seed"].items():
                b = r.get("bias", {})
                ws = sorted(b, key=float)
                ax.plot([float(w) + 0.3 * (i - 1) for w in ws], [b[w][key] for w in ws], "o", ms=4, color=f"C{i}",
                        label=name if seed == v["seeds"][0] else None)
        ws = sorted(best, key=float)
        ax.plot([float(w) for w in ws], [best[w][key] for w in ws],
                "k*", ms=12, label="sweep's best")
        if key == "ti":
            ax.axhline(0.07, color="grey", ls=":", lw=1)
        else:
            ax.axhline(0.0, color="grey", ls=":", lw=1)
        ax.set(xlabel="true wind direction [deg]", ylabel=label)
    axes[0].legend(fontsize=7)
    fig.suptitle("the agent's estimate bias against the estimate-sweep's best (the room)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)


def mean_std(values: list) -> dict:
    v = [x for x in values if x is not None]
    if not v:
        return {"mean": None, "std": None, "n": 0}
    return {"mean": statistics.fmean(v), "std": statistics.stdev(v) if len(v) > 1 else 0.0, "n": len(v)}


def summarise(runs_dir: pathlib.Path, steps: int | None) -> dict:
    variants: dict = {}
    for d in sorted(p for p in runs_dir.iterdir() if (p / "log.jsonl").is_file()):
        m = re.fullmatch(r"(.+)-s(\d+)", d.name)
        if not m:
            continue
        r = run_result(d, steps)
        if r is not None:
            r["bias"] = estimate_bias(d, r["env_steps"])
            variants.setdefault(m.group(1), {})[m.group(2)] = r
    out = {"runs_dir": str(runs_dir), "steps": steps, "variants": {}}
    for name, seeds in variants.items():
        rs = list(seeds.values())
        wds = sorted(rs[0]["gain_pct"], key=float)
        err = {k: mean_std([(r["estimate_abs_error"] or {}).get(k) for r in rs]) for k in ("wd_deg", "ws_mps", "ti")}
        out["variants"][name] = {
            "seeds": sorted(seeds, key=int), "env_steps": sorted({r["env_steps"] for r in rs}),
            "gain_mean_pct": mean_std([r["gain_mean_pct"] for r in rs]),
            "gain_pct": {w: mean_std([r["gain_pct"][w] for r in rs]) for w in wds},
            "vs_ideal_pt": mean_std([r["gain_mean_pct"] - r["ideal_gain_mean_pct"] for r in rs
                                     if r["ideal_gain_mean_pct"] is not None]),
            "estimate_abs_error": err, "wall_s": mean_std([r["wall_s"] for r in rs]), "per_seed": seeds}
    return out


def markdown(s: dict) -> str:
    if not s["variants"]:
        return "(no runs)"
    wds = list(next(iter(s["variants"].values()))["gain_pct"])
    f = lambda m: "–" if m["mean"] is None else f"{m['mean']:+.1f} ± {m['std']:.1f}"  # noqa: E731
    g = lambda m, d=2: "–" if m["mean"] is None else f"{m['mean']:.{d}f}"  # noqa: E731
    head = ("| variant | seeds | steps | mean gain % | " + " | ".join(f"wd {w} %" for w in wds) +
            " | vs idealised (pt) | \\|Δwd\\| deg | \\|Δws\\| m/s | \\|ΔTI\\| | wall s |")
    rows = [head, "|" + "---|" * (9 + len(wds))]
    for name, v in s["variants"].items():
        e = v["estimate_abs_error"]
        rows.append(f"| {name} | {','.join(v['seeds'])} | {'/'.join(str(x) for x in v['env_steps'])} | "
                    f"{f(v['gain_mean_pct'])} | " + " | ".join(f(v["gain_pct"][w]) for w in wds) +
                    f" | {f(v['vs_ideal_pt'])} | {g(e['wd_deg'])} | {g(e['ws_mps'])} | {g(e['ti'], 3)} | "
                    f"{g(v['wall_s'], 0)} |")
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer ablation", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs_dir", help="folder of run folders <variant>-s<seed>")
    ap.add_argument("--steps", type=int, help="take each run's evaluation at or before this many transitions")
    ap.add_argument("--json", help="also write the summary here")
    ap.add_argument("--sweep", help="an estimate-sweep --json result, for --figure")
    ap.add_argument("--figure", help="the estimates figure (PNG): each run's bias against the sweep's best")
    a = ap.parse_args(argv)
    d = pathlib.Path(a.runs_dir)
    if not d.is_dir():
        ap.error(f"{d}: not a folder")
    s = summarise(d, a.steps)
    print(markdown(s))
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(s, indent=1) + "\n")
    if a.figure:
        if not a.sweep:
            ap.error("--figure needs --sweep")
        bias_figure(s, json.loads(pathlib.Path(a.sweep).read_text()), a.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
