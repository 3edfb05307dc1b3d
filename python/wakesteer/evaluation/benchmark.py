#!/usr/bin/env python3
"""benchmark: the test protocol — every controller an operator could deploy, on test fields.

Every variant (greedy, the look-up table and the MPC on a measured estimate, each with the smooth
and the fast classical estimate, the MPC on the adaptive estimate, the idealised MPC, the shipped
SAC-MPC and SAC-RL) runs every scenario on the same turbulence fields (test fields, which no
shipped policy was trained or selected on: wakesteer.envs.fields), on the paper's farm (3 x DTU
10 MW at 5 D), 300 s of greedy burn-in then 1000 s evaluated; the scenario clock starts with the
burn-in. Per field: the gain of the farm power summed over the scenario's wind directions over
greedy on the same field; per variant the mean, std, n and 95 % interval of those gains, and the
paired differences against the smooth and the fast table and the idealised MPC, with the verdict
"ahead" / "behind" only where the interval excludes zero ("level" otherwise); V30 and the
nacelles' yaw travel [deg/h]. Runs inside an LCM namespace (tools/wakesteer benchmark makes one);
--parallel N evaluations at a time, each its own simulator and controller.
  tools/wakesteer benchmark --parallel 2 --json docs/results/benchmark/benchmark.json \
    --markdown docs/results/benchmark/table.md --summary docs/results/benchmark.md
"""
from __future__ import annotations

import argparse
import concurrent.futures as futures
import os
import pathlib
import statistics
import sys
import time

from wakesteer.common.jsonreport import emit, provenance
from wakesteer.bus import signing

REPO = pathlib.Path(__file__).resolve().parents[3]
BURN_IN_S, DURATION_S = 300.0, 1000.0
T_MID_S = BURN_IN_S + DURATION_S / 2
T_END_S = BURN_IN_S + DURATION_S
# name -> (spec, base wind directions, fields: 1 = the protocol's count, 2 = twice as many). The
# wander's spread over fields is about four times the others', hence twice the fields.
SCENARIOS = {
    "paper": ("", (265.0, 270.0, 275.0), 1),
    "inside": ("", (262.0, 268.0, 272.0, 278.0), 1),
    "outside": ("", (255.0, 285.0), 1),
    "wd-ramp": (f"wd-ramp:260:280:{BURN_IN_S:g}:{T_END_S:g}", (270.0,), 1),
    "wd-wander": ("wd-wander:260:280", (270.0,), 2),
    "wd-step-up": (f"wd-step:265:275:{T_MID_S:g}", (265.0,), 1),
    "wd-step-down": (f"wd-step:275:265:{T_MID_S:g}", (275.0,), 1),
    "ws-step": (f"ws-step:8:11:{T_MID_S:g}", (270.0,), 1),
    "ti-step": (f"ti-step:0.05:0.10:{T_MID_S:g}", (270.0,), 1),
    "wander-unseen": ("wd-wander:255:285:300", (270.0,), 1),  # wider and faster than any training's
}
SMOOTH, FAST = [], ["--estimate-ema", "1.0"]  # the classical estimate's EMA weight 0.3 (default) / 1
ADAPTIVE = ["--estimate-filter", "adaptive", "--estimate-wd", "all"]  # mpc-adaptive's estimate, for a policy
# variant -> (controller mode, controller arguments, shipped policy, label)
VARIANTS = {
    "greedy": ("greedy", [], None, "greedy"),
    "lut": ("lut", SMOOTH, None, "look-up table, smooth estimate (shipped)"),
    "lut-fast": ("lut", FAST, None, "look-up table, fast estimate"),
    "lut-adaptive": ("lut-adaptive", [], None, "look-up table, adaptive estimate (lut-adaptive)"),
    "mpc-ideal": ("mpc-ideal", [], None, "MPC, true inflow (idealised)"),
    "mpc-measured": ("mpc-measured", SMOOTH, None, "MPC, smooth measured estimate (shipped)"),
    "mpc-measured-fast": ("mpc-measured", FAST, None, "MPC, fast measured estimate"),
    "mpc-adaptive": ("mpc-adaptive", [], None, "MPC, adaptive measured estimate (mpc-adaptive)"),
    "sac-mpc": ("mpc-policy", [], "sac-mpc", "SAC-MPC (shipped: a correction of the smooth estimate)"),
    "sac-rl": ("rl-policy", [], "sac-rl", "SAC-RL (shipped)"),
    "sac-mpc-adaptive": ("mpc-policy", ADAPTIVE, "sac-mpc-adaptive",
                         "SAC-MPC, a correction of the adaptive estimate (python/wakesteer/rl/configs/sac-mpc-adaptive.toml)"),
}
POLICY_MODELS = ("sac-mpc", "sac-rl", "sac-mpc-adaptive")  # models/<name>/policy.bin
OPTIONAL_VARIANTS = ("sac-mpc-adaptive",)  # run when named: no model of it ships yet
REFERENCES = {"vs_lut": "lut", "vs_lut_fast": "lut-fast", "vs_mpc_ideal": "mpc-ideal"}
# a policy's "vs_base": the controller whose estimate it corrects, run without the correction
BASES = {"sac-mpc": "mpc-measured", "sac-mpc-adaptive": "mpc-adaptive"}
# The fields every policy trained before fields were a protocol resource drew from (seed % 4).
LEGACY_TRAINING_FIELDS = [0, 1, 2, 3]
DEFAULT_FIRST_TEST_FIELD = 100  # clear of the legacy training fields and of eval's default seeds


def _names(text: str, known, what: str) -> list:
    out = [t.strip() for t in text.split(",") if t.strip()]
    bad = [t for t in out if t not in known]
    if bad or not out:
        raise SystemExit(f"wakesteer benchmark: --{what}: {', '.join(bad) or 'none'} (known: {', '.join(known)})")
    return out


def policy_files(overrides: dict) -> dict:
    """shipped policy name -> its file (models/<name>/policy.bin unless overridden)."""
    return {name: pathlib.Path(overrides.get(name) or REPO / "models" / name / "policy.bin").resolve()
            for name in POLICY_MODELS}


def training_fields_of(policy: pathlib.Path) -> list:
    """The fields a shipped policy was trained on: its MODEL.md's 'training fields:' line, else the
    legacy pool every earlier training drew from."""
    model_md = policy.parent / "MODEL.md"
    if model_md.is_file():
        for line in model_md.read_text().splitlines():
            if line.lower().startswith("training fields:"):
                from wakesteer.envs import fields
                return fields.parse(line.split(":", 1)[1].strip())
    return list(LEGACY_TRAINING_FIELDS)


def run_job(job: dict) -> dict:
    """One variant on one scenario over all its fields (a process of its own)."""
    from wakesteer.envs import closed_loop
    spec, wds, _ = SCENARIOS[job["scenario"]]
    mode, args, _, _ = VARIANTS[job["variant"]]
    res = closed_loop.run_cases(mode, list(wds), fields=job["fields"], burn_in_s=BURN_IN_S, duration_s=DURATION_S,
                                policy=job.get("policy"), scenario=spec, controller_args=args,
                                timeout_s=job["timeout_s"], tool="wakesteer benchmark")
    per_field = {}
    for c in res["cases"]:
        per_field.setdefault(c["field"], []).append(c)
    return {"variant": job["variant"], "scenario": job["scenario"], "wall_s": res["wall_s"],
            "estimate_abs_error": res.get("estimate_abs_error"),
            "fields": {f: {"farm_power_w": sum(c["mean_farm_power_w"] for c in cs),
                           "v30_pct": statistics.fmean(c["v30_pct"] for c in cs),
                           "yaw_travel_deg_per_h": statistics.fmean(c["yaw_travel_deg_per_h"] for c in cs)}
                       for f, cs in per_field.items()}}


def scenario_report(results: dict, variants: list) -> dict:
    """results: variant -> run_job's result of one scenario. The gains over greedy per field, their
    summary and the paired differences against the references."""
    from wakesteer.evaluation.paired import paired, summary
    greedy = results["greedy"]["fields"]
    gains = {v: {f: 100.0 * (x["farm_power_w"] / greedy[f]["farm_power_w"] - 1.0)
                 for f, x in results[v]["fields"].items()} for v in variants}
    out = {"controllers": {}, "paired": {}}
    for v in variants:
        fl = results[v]["fields"]
        out["controllers"][v] = {
            "gain_pct": summary(list(gains[v].values())),
            "gain_pct_per_field": {str(f): g for f, g in sorted(gains[v].items())},
            "v30_pct": statistics.fmean(x["v30_pct"] for x in fl.values()),
            "yaw_travel_deg_per_h": summary([x["yaw_travel_deg_per_h"] for x in fl.values()]),
            "estimate_abs_error": results[v]["estimate_abs_error"], "wall_s": results[v]["wall_s"]}
        if v != "greedy":
            out["paired"][v] = {key: paired(gains[v], gains[ref]) for key, ref in REFERENCES.items()
                                if ref in gains and ref != v}
            if BASES.get(v) in gains:
                out["paired"][v]["vs_base"] = paired(gains[v], gains[BASES[v]])
    return out


def markdown(report: dict) -> str:
    from wakesteer.evaluation.paired import verdict  # noqa: F401  (the words come from the JSON)
    pr = report["protocol"]
    field_ids = pr.get("test_fields") or pr["validation_fields"]
    lines = ["# The test protocol" if "test_fields" in pr else "The protocol on validation fields (design)", "",
             "Generated by `tools/wakesteer benchmark` (python/wakesteer/evaluation/benchmark.py) from "
             "`docs/results/benchmark/benchmark.json`; do not edit by hand.", "",
             f"3 × DTU 10 MW at 5 D, 10 m/s, TI 7 % unless a scenario changes it; 300 s greedy burn-in, 1000 s "
             f"evaluated. {pr.get('field_role', 'test').capitalize()} fields {field_ids[0]}–{field_ids[-1]} "
             f"(no shipped policy was trained or selected on them). Gain of the farm power over greedy [%]: mean ± "
             f"95 % interval over fields; the paired differences against the smooth table (`lut`), the fast table and "
             f"the idealised MPC say *ahead* or *behind* only where their 95 % interval excludes 0, else *level*.", ""]
    for sc, body in report["scenarios"].items():
        spec, wds = report["protocol"]["scenarios"][sc]["spec"], report["protocol"]["scenarios"][sc]["wds_deg"]
        lines += [f"## {sc}: `{spec or 'constant'}` at wd {', '.join(f'{w:g}' for w in wds)}", "",
                  "| controller | gain [%] | n | vs lut | vs lut-fast | vs mpc-ideal | yaw travel [deg/h] | V30 [%] |",
                  "|---|---:|---:|---|---|---|---:|---:|"]
        for v, c in body["controllers"].items():
            g = c["gain_pct"]
            cells = []
            for key in ("vs_lut", "vs_lut_fast", "vs_mpc_ideal"):
                p = body["paired"].get(v, {}).get(key)
                cells.append(f"{p['mean']:+.2f} ± {p['ci95']:.2f} {p['verdict']}" if p else "—")
            lines.append(f"| {report['labels'][v]} | {g['mean']:+.2f} ± {g['ci95']:.2f} | {g['n']} | " +
                         " | ".join(cells) + f" | {c['yaw_travel_deg_per_h']['mean']:.0f} | {c['v30_pct']:.2f} |")
        lines.append("")
    if report.get("targets"):
        lines += ["## Targets of dynamic wake steering", "",
                  "\"Not below X\": the upper end of the paired 95 % interval of the controller − X is ≥ 0.", "",
                  "| target | " + " | ".join(report["targets"]) + " |", "|---|" + "---|" * len(report["targets"])]
        names = list(next(iter(report["targets"].values())))
        for t in names:
            cells = []
            for v, ts in report["targets"].items():
                x = ts[t]
                num = (f"{x['mean']:+.2f} ± {x['ci95']:.2f}" if "mean" in x else
                       f"{x['difference']:+.2f}" if "difference" in x else f"{x['travel']:.0f} vs {x['lut']:.0f}")
                cells.append(f"{num} {'met' if x['met'] else 'not met'}")
            lines.append(f"| {t} | " + " | ".join(cells) + " |")
        lines.append("")
    p = report["provenance"]
    lines += [f"Command: `{p['command']}`; {report['wall_s'] / 60:.0f} min on {p['cpu_model']} "
              f"({report['parallel']} at a time), git {p['git_revision'][:12]}, {p['date']}. Policies: " +
              ", ".join(f"{k} sha256 {v['sha256'][:12]}" for k, v in p["policies"].items()) + "."]
    return "\n".join(lines) + "\n"


TARGET_CANDIDATES = ("mpc-adaptive", "lut-adaptive", "sac-mpc", "sac-mpc-adaptive")


def targets(report: dict, v: str) -> dict:
    """The dynamic-steering targets for variant v, each with its numbers and whether it is met.
    "Not below X": the upper end of the paired interval of v - X is >= 0."""
    sc = report["scenarios"]
    out = {}

    def pair(name, ref):
        p = sc[name]["paired"][v][ref]
        return p["mean"], p["ci95"]

    def gain(name, variant):
        return sc[name]["controllers"][variant]["gain_pct"]["mean"]

    if "paper" in sc:
        m, ci = pair("paper", "vs_lut")
        out["paper_not_below_lut"] = {"mean": m, "ci95": ci, "met": m + ci >= 0}
        d = gain("paper", v) - gain("paper", "mpc-ideal")
        out["paper_mean_within_0.5_of_mpc_ideal"] = {"difference": d, "met": d >= -0.5}
        t, t_lut = (sc["paper"]["controllers"][x]["yaw_travel_deg_per_h"]["mean"] for x in (v, "lut"))
        out["paper_travel_within_1.5x_lut"] = {"travel": t, "lut": t_lut, "met": t <= 1.5 * t_lut}
    if "wd-ramp" in sc:
        m, ci = pair("wd-ramp", "vs_lut_fast")
        d = gain("wd-ramp", v) - gain("wd-ramp", "mpc-ideal")
        out["ramp_not_below_lut_fast"] = {"mean": m, "ci95": ci, "met": m + ci >= 0}
        out["ramp_mean_within_0.5_of_mpc_ideal"] = {"difference": d, "met": d >= -0.5}
    if "wd-wander" in sc:
        m, ci = pair("wd-wander", "vs_lut_fast")
        out["wander_2_above_lut_fast"] = {"mean": m, "ci95": ci, "met": m >= 2.0 and m - ci > 0}
    for name in sc:
        if name in ("paper", "wd-ramp", "wd-wander"):
            continue
        better = max(("vs_lut", "vs_lut_fast"), key=lambda k: gain(name, REFERENCES[k]))
        m, ci = pair(name, better)
        out[f"{name}_not_below_{REFERENCES[better]}"] = {"mean": m, "ci95": ci, "met": m + ci >= 0}
    return out


SUMMARY_BEGIN = "<!-- benchmark: generated from docs/results/benchmark/benchmark.json by tools/wakesteer benchmark, do not edit -->"
SUMMARY_END = "<!-- benchmark: end -->"
SUMMARY_SCENARIOS = ("paper", "wd-ramp", "wd-wander", "wd-step-up", "ws-step", "ti-step", "wander-unseen")


def summary_block(report: dict) -> str:
    """The summary of docs/results/benchmark.md: gain ± 95 % interval per variant and scenario, the yaw travel in the
    paper's cases, and each variant's verdicts against the better table of each scenario."""
    scs = [sc for sc in SUMMARY_SCENARIOS if sc in report["scenarios"]]
    head = "| controller | " + " | ".join(scs) + " | yaw travel, paper [deg/h] |"
    lines = [SUMMARY_BEGIN, head, "|---|" + "---:|" * (len(scs) + 1)]
    for v in report["variants"]:
        if v == "greedy":
            continue
        cells = []
        for sc in scs:
            g = report["scenarios"][sc]["controllers"][v]["gain_pct"]
            cells.append(f"{g['mean']:+.1f} ± {g['ci95']:.1f}")
        travel = report["scenarios"]["paper"]["controllers"][v]["yaw_travel_deg_per_h"]["mean"] if "paper" in scs else float("nan")
        lines.append(f"| {report['labels'][v]} | " + " | ".join(cells) + f" | {travel:.0f} |")
    n = report["protocol"]["fields_per_scenario"]
    lines += ["", f"Gain over greedy [%], mean ± 95 % interval over test fields ({', '.join(f'{sc} {n[sc]}' for sc in scs)}); "
              f"`{report['command']}`, {report['wall_s'] / 60:.0f} min on {report['provenance']['cpu_model']}.",
              SUMMARY_END]
    return "\n".join(lines)


def replace_block(text: str, block: str, where: str) -> str:
    """text with the generated block between the markers replaced; ValueError without them."""
    i, j = text.find(SUMMARY_BEGIN), text.find(SUMMARY_END)
    if i < 0 or j < i:
        raise ValueError(f"{where}: no generated block ({SUMMARY_BEGIN} ... {SUMMARY_END})")
    return text[:i] + block + text[j + len(SUMMARY_END):]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer benchmark", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--variants", default=",".join(v for v in VARIANTS if v not in OPTIONAL_VARIANTS),
                    help=f"controllers to run (greedy always runs first; default all but {', '.join(OPTIONAL_VARIANTS)})")
    ap.add_argument("--scenarios", default=",".join(SCENARIOS), help="scenarios to run")
    ap.add_argument("--fields", type=int, default=20, metavar="N",
                    help="test fields a scenario (the wander twice as many); from --first-field (default 20)")
    ap.add_argument("--first-field", type=int, metavar="ID",
                    help=f"the first field (default {DEFAULT_FIRST_TEST_FIELD}, with --validation 500); the set "
                         "must be test fields (validation fields with --validation)")
    ap.add_argument("--validation", action="store_true",
                    help="design and selection: the fields are validation fields (from 500), not test fields")
    ap.add_argument("--parallel", type=int, default=2, help="evaluations at a time (default 2: this machine's cores)")
    ap.add_argument("--sac-mpc-policy", metavar="FILE", help="the SAC-MPC policy (default: models/sac-mpc/policy.bin)")
    ap.add_argument("--sac-rl-policy", metavar="FILE", help="the SAC-RL policy (default: models/sac-rl/policy.bin)")
    ap.add_argument("--sac-mpc-adaptive-policy", metavar="FILE",
                    help="the SAC-MPC policy on the adaptive estimate (default: models/sac-mpc-adaptive/policy.bin)")
    ap.add_argument("--json", help="write the report here (it is printed as well)")
    ap.add_argument("--markdown", help="write the tables here")
    ap.add_argument("--summary", metavar="FILE", help="replace FILE's generated benchmark block with the summary "
                    "(docs/results/benchmark.md)")
    ap.add_argument("--render", metavar="JSON", help="run nothing: write --markdown / --summary from this report")
    ap.add_argument("--timeout", type=float, default=1800.0, help="wall seconds an evaluation may take")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    signing.add_key_argument(ap)
    a = ap.parse_args(argv)
    signing.use_key_argument(ap, a)
    if a.render:
        import json
        report = json.loads(pathlib.Path(a.render).read_text())
        write_outputs(report, a.markdown, a.summary)
        return 0
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        ap.error("no private LCM URL: run it as `tools/wakesteer benchmark`")
    from wakesteer.envs import fields as fieldsmod
    variants = _names(a.variants, list(VARIANTS), "variants")
    variants = ["greedy"] + [v for v in variants if v != "greedy"]
    scenarios = _names(a.scenarios, list(SCENARIOS), "scenarios")
    if not 1 <= a.parallel <= 64 or a.fields < 2:
        ap.error("--parallel in 1 .. 64, --fields >= 2")
    role = "validation" if a.validation else "test"
    first = a.first_field if a.first_field is not None else (
        fieldsmod.VALIDATION.start if a.validation else DEFAULT_FIRST_TEST_FIELD)
    field_sets = {sc: list(range(first, first + a.fields * SCENARIOS[sc][2])) for sc in scenarios}
    ids = fieldsmod.VALIDATION if a.validation else fieldsmod.TEST
    for fs in field_sets.values():
        if any(fieldsmod.role(f) != role for f in fs):
            ap.error(f"--first-field {first} with --fields {a.fields}: the set leaves the {role} ids "
                     f"{ids.start}-{ids.stop - 1}")
    policies = policy_files({"sac-mpc": a.sac_mpc_policy, "sac-rl": a.sac_rl_policy,
                             "sac-mpc-adaptive": a.sac_mpc_adaptive_policy})
    used = {VARIANTS[v][2]: policies[VARIANTS[v][2]] for v in variants if VARIANTS[v][2]}
    for name, path in used.items():
        if not path.is_file():
            ap.error(f"{name} needs {path} (ship a model, give it, or leave the variant out)")
        overlap = set(training_fields_of(path)) & {f for fs in field_sets.values() for f in fs}
        if overlap:
            ap.error(f"{name} was trained on {role} fields {sorted(overlap)}: choose other {role} fields")
    jobs = [{"variant": v, "scenario": sc, "fields": field_sets[sc], "timeout_s": a.timeout,
             "policy": str(used[VARIANTS[v][2]]) if VARIANTS[v][2] else None} for sc in scenarios for v in variants]
    bar = None
    if not a.no_progress:
        from tqdm import tqdm
        bar = tqdm(total=len(jobs), desc="benchmark", unit="evaluation", file=sys.stderr)
    command = "tools/wakesteer benchmark " + " ".join(argv if argv is not None else sys.argv[1:])
    started = provenance(command, used, cwd=REPO)  # the code and policies the run starts with
    t0, done = time.time(), {}
    with futures.ProcessPoolExecutor(max_workers=a.parallel) as pool:
        pending = {pool.submit(run_job, j): j for j in jobs}
        for fut in futures.as_completed(pending):
            r = fut.result()  # an evaluation's SystemExit ends the benchmark with its line
            done[(r["scenario"], r["variant"])] = r
            if bar:
                bar.set_postfix_str(f"{r['variant']} {r['scenario']}")
                bar.update(1)
    if bar:
        bar.close()
    what = ("the test protocol: every deployable controller on test fields, paired 95 % intervals against both "
            "tables and the idealised MPC") if role == "test" else (
            "the protocol on validation fields (design and selection, not a test result): paired 95 % intervals")
    report = {"type": "benchmark", "what": what,
              "command": command, "variants": variants, "labels": {v: VARIANTS[v][3] for v in variants},
              "controller_args": {v: [VARIANTS[v][0], *VARIANTS[v][1]] for v in variants},
              "protocol": {"field_role": role,
                           "test_fields" if role == "test" else "validation_fields":
                               sorted({f for fs in field_sets.values() for f in fs}),
                           "fields_per_scenario": {sc: len(fs) for sc, fs in field_sets.items()},
                           "training_fields": {name: training_fields_of(p) for name, p in used.items()},
                           "scenarios": {sc: {"spec": SCENARIOS[sc][0], "wds_deg": list(SCENARIOS[sc][1])}
                                         for sc in scenarios},
                           "burn_in_s": BURN_IN_S, "duration_s": DURATION_S},
              "parallel": a.parallel, "wall_s": round(time.time() - t0, 1),
              "provenance": started,
              "scenarios": {sc: scenario_report({v: done[(sc, v)] for v in variants}, variants) for sc in scenarios}}
    if all(r in variants for r in REFERENCES.values()):
        report["targets"] = {v: targets(report, v) for v in TARGET_CANDIDATES if v in variants}
    write_outputs(report, a.markdown, a.summary)
    emit(report, a.json)
    return 0


def write_outputs(report: dict, markdown_path=None, summary_path=None) -> None:
    if summary_path:  # checked first: a file without the block is refused before anything is written
        doc = pathlib.Path(summary_path)
        try:
            text = replace_block(doc.read_text(), summary_block(report), summary_path)
        except (OSError, ValueError) as e:
            raise SystemExit(f"wakesteer benchmark: --summary: {e}") from None
        doc.write_text(text)
    if markdown_path:
        pathlib.Path(markdown_path).write_text(markdown(report))


if __name__ == "__main__":
    sys.exit(main())
