#!/usr/bin/env python3
"""plot-run: the learning curve of one farm training run (its log.jsonl) as a PNG.

Top: the evaluation's gain over greedy (mean of the cases and per wind direction) against training
steps, with the idealised MPC's line when the run logged it. Bottom: V30 over the last 1000 env
steps and the entropy coefficient alpha. Writes RUN_DIR/curve.png (or --out).
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer plot-run", description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", help="a training run's folder (it holds log.jsonl)")
    ap.add_argument("--out", help="the picture (default RUN_DIR/curve.png)")
    a = ap.parse_args(argv)
    d = pathlib.Path(a.run_dir)
    recs = []
    try:
        for line in (d / "log.jsonl").read_text().splitlines():
            try:
                recs.append(json.loads(line))
            except ValueError:
                pass
    except OSError as e:
        print(f"plot-run: {e}", file=sys.stderr)
        return 2
    ev = sorted({r["env_steps"]: r for r in recs if r.get("type") == "eval_detail"}.values(), key=lambda r: r["env_steps"])
    tr = [r for r in recs if r.get("type") == "train"]
    base = [r for r in recs if r.get("type") == "baseline" and r.get("controller") == "mpc-ideal"]
    if not ev:
        print(f"plot-run: {d / 'log.jsonl'} has no evaluations", file=sys.stderr)
        return 2
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    x = [r["env_steps"] for r in ev]
    ax.plot(x, [r["gain_mean_pct"] for r in ev], "k-o", label="mean of the cases")
    for wd in ev[0]["gain_pct"]:
        ax.plot(x, [r["gain_pct"][wd] for r in ev], "--", alpha=0.7, label=f"wd {wd}")
    if base:
        ax.axhline(base[-1]["gain_mean_pct"], color="tab:green", ls=":", label="idealised MPC (mean)")
    ax.axhline(0.0, color="grey", lw=0.8)
    ax.set(ylabel="gain over greedy [%]", title=f"{d.name}: deterministic policy, controller C path, 1000 s")
    ax.legend(fontsize=8)
    ax2.plot([r["env_steps"] for r in tr if "v30_rolling_pct" in r], [r["v30_rolling_pct"] for r in tr if "v30_rolling_pct" in r],
             color="tab:red", label="V30 [%], last 1000 env steps")
    al = [r for r in tr if "alpha" in r]
    if al:
        ax3 = ax2.twinx()
        ax3.semilogy([r["env_steps"] for r in al], [r["alpha"] for r in al], color="tab:blue", label="alpha")
        ax3.set_ylabel("alpha", color="tab:blue")
    ax2.set(xlabel="training steps (transitions over all envs)", ylabel="V30 [%]")
    ax2.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    out = pathlib.Path(a.out) if a.out else d / "curve.png"
    fig.savefig(out, dpi=110)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
