"""The reproduction's written results: the markdown block computed from results.json, and
`reproduce --publish DOCS`, which puts a reproduction into a docs folder.

The block (results_markdown) holds the wall times, the table and the per-seed lines, every number
taken from the summary; docs/results/reproduction.md carries it between two markers, so a later
reproduction replaces it and nothing in it is typed by hand. publish() copies results.json, the
block and the figures of a results folder into DOCS (DOCS/results/reproduction/results.json,
DOCS/figures/results/*.png, the block of DOCS/results/reproduction.md), after checking that the
folder's results are whole.
"""
from __future__ import annotations

import json
import pathlib
import shutil

GENERATED_BEGIN = "<!-- reproduce: generated from results.json, do not edit -->"
GENERATED_END = "<!-- reproduce: end -->"
REQUIRED_KEYS = ("steps", "baselines", "algos", "figures")  # what a published results.json must hold


def _h(s: float) -> float:
    return s / 3600.0


def _header(summary: dict) -> list:
    lines = [GENERATED_BEGIN, "",
             f"Command: `{summary['command']}` ({summary['steps']} transitions a run). Wall time: "
             f"{_h(summary['wall_s_all_invocations']):.1f} h for the whole reproduction over its "
             f"{summary['invocations']} invocation(s), {_h(summary['train_wall_s_total']):.1f} h of it training "
             f"(evaluations during training included); machine: {summary['machine']['cpus']} cores."]
    for algo, a in summary["algos"].items():
        walls = ", ".join(f"seed {s}: {a['per_seed'][str(s)]['train_wall_s']:.0f} s" for s in a["seeds"])
        lines.append(f"{algo.upper()} trainings: {walls}.")
    return lines


def _table(summary: dict) -> list:
    bi = summary["baselines"]["mpc-ideal"]
    wds = list(bi["gain_pct"])
    lines = ["", "| controller | " + " | ".join(f"wd {w}" for w in wds) + " | mean | held-out mean | V30 early → late | paper |",
             "|---|" + "---|" * (len(wds) + 4)]
    held = [v["gain_mean_pct"] for k, v in bi.items() if k.startswith("held_out_seed")]
    lines.append("| idealised MPC | " + " | ".join(f"{bi['gain_pct'][w]:+.1f} %" for w in wds) +
                 f" | **{bi['gain_mean_pct']:+.1f} %** | {sum(held) / max(1, len(held)):+.1f} % | — | "
                 f"{summary['paper']['mpc-ideal_gain_pct']:+.1f} % |")
    for algo, a in summary["algos"].items():
        g = a["gain_mean_pct"]
        lines.append(f"| {algo.upper()} ({g['n']} seeds) | " +
                     " | ".join(f"{a['gain_pct_per_wd'][w]['mean']:+.1f} ± {a['gain_pct_per_wd'][w]['std']:.1f} %" for w in wds) +
                     f" | **{g['mean']:+.1f} ± {g['std']:.1f} %** | {a['held_out_gain_mean_pct']['mean']:+.1f} % | "
                     f"{a['v30_early_pct']['mean']:.1f} → {a['v30_late_pct']['mean']:.1f} % | "
                     f"{summary['paper'][algo + '_gain_pct']:+.1f} % |")
    return lines + [""]


def _seed_line(algo: str, sd: int, p: dict, ideal_gain_pct: float) -> str:
    pc = p["paper_cases"]
    err = pc.get("estimate_abs_error") or {}
    est = (f", mean |estimate − truth| wd {err['wd_deg']:.2f} deg, ws {err['ws_mps']:.2f} m/s, TI {err['ti']:.3f}"
           if err.get("wd_deg") is not None else "")
    sel = p.get("selected")
    chosen = f" (the policy of step {sel['env_steps']}, validation {sel['validation_gain_pct']:+.2f} %)" if sel else ""
    return (f"- {algo.upper()} seed {sd}{chosen}: {pc['gain_mean_pct']:+.2f} % (" +
            ", ".join(f"{w}: {v:+.1f}" for w, v in pc["gain_pct"].items()) +
            f"; vs idealised {pc['gain_mean_pct'] - ideal_gain_pct:+.2f} pt), held-out " +
            ", ".join(f"{k} {v['gain_mean_pct']:+.1f} %" for k, v in p["held_out"].items()) +
            f", V30 {pc['v30_pct']:.1f} %{est}, training {p['train_wall_s']:.0f} s; curve " +
            ", ".join(f"{st // 1000}k {gg:+.1f}" for st, gg in zip(p["curve"]["steps"], p["curve"]["gain_pct"])))


def results_markdown(summary: dict) -> str:
    """The wall times, the results table and the per-seed lines, computed from the summary."""
    lines = _header(summary) + _table(summary)
    ideal = summary["baselines"]["mpc-ideal"]["gain_mean_pct"]
    for algo, a in summary["algos"].items():
        lines += [_seed_line(algo, sd, a["per_seed"][str(sd)], ideal) for sd in a["seeds"]]
    return "\n".join(lines + ["", GENERATED_END])


def splice_markdown(doc: pathlib.Path, block: str) -> bool:
    """Replaces the generated block of `doc` (between the markers) with `block`; False if it has none."""
    text = doc.read_text()
    a, b = text.find(GENERATED_BEGIN), text.find(GENERATED_END)
    if a < 0 or b < a:
        return False
    doc.write_text(text[:a] + block + text[b + len(GENERATED_END):])
    return True


def check_docs(docs: pathlib.Path) -> pathlib.Path:
    """docs/results/reproduction.md, if it holds the generated block's markers; else ValueError
    (before any work)."""
    doc = docs / "results" / "reproduction.md"
    text = doc.read_text() if doc.is_file() else ""
    if GENERATED_BEGIN not in text or GENERATED_END not in text:
        raise ValueError(f"{doc}: no generated block (the lines {GENERATED_BEGIN!r} … {GENERATED_END!r}) to replace")
    return doc


def publish(root: pathlib.Path, docs: pathlib.Path) -> list:
    """Copies the reproduction in `root` into the docs folder `docs`; returns what it wrote.
    Refuses (ValueError, nothing written) a results.json without its keys or a figure, and a
    docs/results/reproduction.md without the generated block's markers."""
    summary = json.loads((root / "results.json").read_text())
    missing = [k for k in REQUIRED_KEYS if k not in summary]
    if missing or not summary["algos"]:
        raise ValueError(f"{root / 'results.json'}: no {', '.join(missing) or 'algos'}: not a whole reproduction")
    absent = [f for f in summary["figures"] if not (root / f).is_file()]
    if absent:
        raise ValueError(f"{root}: figures missing: {', '.join(absent)}")
    doc = check_docs(docs)
    figdir = docs / "figures" / "results"
    figdir.mkdir(parents=True, exist_ok=True)
    for f in summary["figures"]:
        shutil.copy2(root / f, figdir / f)
    json_out = docs / "results" / "reproduction" / "results.json"
    json_out.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(root / "results.json", json_out)
    splice_markdown(doc, results_markdown(summary))
    return [str(json_out), str(doc), *(str(figdir / f) for f in summary["figures"])]
