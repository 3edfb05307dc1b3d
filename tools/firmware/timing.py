#!/usr/bin/env python3
"""firmware timing: the controller's instructions per control decision on aarch64, counted by QEMU.

For each farm (row3, grid4x4, hornsrev1) and mode (greedy, mpc-ideal, mpc-measured; mpc-policy
with the shipped SAC-MPC on row3, the farm it was trained for) one closed-loop case (wd 270,
10 m/s, TI 7 %, 300 s burn-in + 1000 s) with the monitor build of the aarch64 controller under
qemu-aarch64 and the instruction-counting plugin (tools/firmware/insn_count.c): the instructions
the controller's thread retired handling each measurement it answered, over the 1000 s (every
5 s decision, and the solve decisions every 60 s): median, p99 (nearest rank), max. Deterministic:
the same build and inputs give the same counts on any host.

The worst case of a solve decision, from the loop bounds of the code (controller/core/mpc.cpp):
a solve visits each of the n turbines once: begin_turbine, at most evals_per_turbine + 1
objective evaluations (DIRECT's maxeval and the hold plan), DIRECT's bookkeeping for that budget
and the update of the plan's sums (no more work than a begin_turbine); around it the largest
non-solve decision of the mode (decoding, checks, estimator, safety layer, publishing) and, for
mpc-policy, one policy inference. Each unit's largest count over seeded random inputs comes from
wakesteer-fw-units under the same counter:
    worst = n * (2 * begin_max + (E + 1) * objective_max + direct_max) + non_solve_max [+ policy_max]
It must lie above every measured decision. Time on a reference core: instructions / IPC / clock,
for a Cortex-A53 at 1.2 GHz (an in-order, dual-issue core: at most 2 instructions a cycle) at
IPC 0.5 (an assumption for dependent double-precision code, a quarter of its peak) and at its
peak of 2 (the least time any such core could take), against the 60 s control period and the
solve budget (--solve-budget-ms, 1000 ms; Horns Rev 1 10000 ms).
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from firmware_common import SHIPPED_POLICY, firmware_build_dir, provenance, qemu, QEMU_ARGS  # noqa: E402
from monitor_run import insn_plugin, run_case  # noqa: E402

from wakesteer.common.jsonreport import emit  # noqa: E402

FARMS = ("row3", "grid4x4", "hornsrev1")
MODES = ("greedy", "mpc-ideal", "mpc-measured", "mpc-policy")
BURN_IN_S, PERIOD_S, DT_S = 300.0, 60.0, 5.0
REFERENCE_CORE = {"core": "Arm Cortex-A53", "clock_hz": 1.2e9, "ipc_planning": 0.5, "ipc_peak": 2.0}
SOLVE_BUDGET_MS = {"row3": 1000.0, "grid4x4": 1000.0, "hornsrev1": 10000.0}
# The unit test's bound (tests/python/test_firmware.py): an MPC mode's largest solve decision over its
# median one. The solve's work is bounded by the same loops every time; what varies is how many
# of the DIRECT budget's evaluations a turbine uses and the memo hits of its sub-problem.
SOLVE_MAX_OVER_MEDIAN_BOUND = 3.0


def nearest_rank(values, q: float) -> int:
    s = sorted(values)
    return s[max(0, math.ceil(q * len(s)) - 1)]


def stats(values) -> dict:
    if not values:
        return {"n": 0}
    return {"n": len(values), "median": int(statistics.median_low(values)), "p99": nearest_rank(values, 0.99),
            "max": max(values), "max_over_median": round(max(values) / max(1, statistics.median_low(values)), 3)}


def is_solve_time(t_s: float) -> bool:
    k = (t_s - BURN_IN_S) / PERIOD_S
    return t_s >= BURN_IN_S - 1e-9 and abs(k - round(k)) < 1e-9


def decisions(report: dict, duration_s: float) -> dict:
    """The case's decisions (t in [burn-in, burn-in + duration]): all, solve ones, the others."""
    pairs = [(t, n) for t, n in zip(report["decision_t_s"], report["insns"]["decision"])
             if BURN_IN_S - 1e-9 <= t <= BURN_IN_S + duration_s + 1e-9]
    return {"all": [n for _, n in pairs], "solve": [n for t, n in pairs if is_solve_time(t)],
            "other": [n for t, n in pairs if not is_solve_time(t)]}


def units(farm: str, samples: int) -> dict:
    """The largest count of each unit of wakesteer-fw-units (per turbine where it has one)."""
    exe = firmware_build_dir() / "controller" / "firmware" / "wakesteer-fw-units"
    with tempfile.TemporaryDirectory(prefix="wakesteer-fw-units-") as tmp:
        out = pathlib.Path(tmp) / "insns.txt"
        run = subprocess.run([qemu(), *QEMU_ARGS, "-plugin", f"{insn_plugin()},out={out}", str(exe), "--layout", farm,
                              "--samples", str(samples), "--policy", str(SHIPPED_POLICY)],
                             capture_output=True, text=True, timeout=3600)
        if run.returncode != 0:
            raise SystemExit(f"wakesteer firmware timing: wakesteer-fw-units failed: {run.stderr.strip()[-400:]}")
        counts = [int(line.split()[1]) for line in out.read_text().splitlines() if line.startswith("decision ")]
    head, *lines = run.stdout.splitlines()
    words = head.split()
    info = {"turbines": int(words[1]), "evals_per_turbine": int(words[3]), "steps": int(words[5])}
    labels = [line.split() for line in lines if not line.startswith("solve_evaluations")]
    evaluations = [int(line.split()[1]) for line in lines if line.startswith("solve_evaluations")]
    if len(labels) != len(counts):
        raise SystemExit(f"wakesteer firmware timing: {len(labels)} units, {len(counts)} counts")
    best = {}
    for (unit, _turbine), n in zip(labels, counts):
        best[unit] = max(best.get(unit, 0), n)
    return {**info, "max": best, "solve_evaluations_max": max(evaluations)}


def worst_case(u: dict, non_solve_max: int, with_policy: bool) -> dict:
    m, n, e = u["max"], u["turbines"], u["evals_per_turbine"]
    solve = n * (2 * m["begin_turbine"] + (e + 1) * m["objective"] + m["direct"])
    return {"solve": solve, "decision": solve + non_solve_max + (m["policy"] if with_policy else 0),
            "formula": f"{n} * (2 * {m['begin_turbine']} + {e + 1} * {m['objective']} + {m['direct']}) + "
                       f"{non_solve_max}" + (f" + {m['policy']}" if with_policy else "")}


def seconds(insns: int, ipc: float) -> float:
    return insns / ipc / REFERENCE_CORE["clock_hz"]


def markdown(report: dict) -> str:
    """The docs' table: per farm and mode the decisions' counts, the worst case over them, and
    both on the reference core."""
    mi = lambda n: f"{n / 1e6:.3f}"  # noqa: E731  (millions of instructions)
    ms = lambda s: f"{s * 1e3:.3g}"  # noqa: E731
    lines = ["| farm | mode | worst case (M insns) | solve decisions: median / p99 / max (M) | max / median | "
             "all decisions: median / p99 / max (M) | A53, IPC 0.5: worst / max measured (ms) | "
             "A53, IPC 2: worst (ms) | solve budget (ms) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in report["rows"]:
        if "mode" not in r:
            continue
        a, sd, t = r["decisions"], r["solve_decisions"], r["reference_core_s"]
        w = r.get("worst_case")
        lines.append(f"| {r['farm']} | {r['mode']} | {mi(w['decision']) if w else '-'} | "
                     f"{mi(sd['median'])} / {mi(sd['p99'])} / {mi(sd['max'])} | {sd['max_over_median']} | "
                     f"{mi(a['median'])} / {mi(a['p99'])} / {mi(a['max'])} | "
                     f"{ms(t['worst_case_at_ipc_planning']) + ' / ' if w else '- / '}"
                     f"{ms(t['max_measured_at_ipc_planning'])} | "
                     f"{ms(t['worst_case_at_ipc_peak']) if w else '-'} | {ms(t['solve_budget_s']) if w else '-'} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer firmware timing", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--farms", default=",".join(FARMS), help="farms to count, comma-separated")
    ap.add_argument("--modes", default=",".join(MODES), help="controller modes to count, comma-separated")
    ap.add_argument("--duration", type=float, default=1000.0, help="seconds after the 300 s burn-in")
    ap.add_argument("--samples", type=int, default=24, help="seeded inputs per unit of the worst case")
    ap.add_argument("--json", help="write the result here as well")
    ap.add_argument("--markdown", help="write the docs' table here")
    args = ap.parse_args(argv)
    farms, modes = [f for f in args.farms.split(",") if f], [m for m in args.modes.split(",") if m]
    if not farms or any(f not in FARMS for f in farms) or not modes or any(m not in MODES for m in modes):
        ap.error(f"--farms from {', '.join(FARMS)}, --modes from {', '.join(MODES)}")
    if args.duration <= 0 or args.samples < 1:
        ap.error("--duration > 0 and --samples >= 1")
    rows, bound_ok = [], True
    for farm in farms:
        u = units(farm, args.samples)
        for mode in modes:
            if mode == "mpc-policy" and farm != "row3":
                continue  # the shipped policy was trained on the paper's row
            r = run_case(mode, farm, 270.0, burn_in_s=BURN_IN_S, duration_s=args.duration, count_insns=True)
            d = decisions(r, args.duration)
            row = {"farm": farm, "mode": mode, "decisions": stats(d["all"]), "solve_decisions": stats(d["solve"]),
                   "other_decisions": stats(d["other"]), "lcm_thread_insns": r["insns"]["threads"].get("1")}
            if mode != "greedy":
                w = worst_case(u, max(d["other"]), mode == "mpc-policy")
                row["worst_case"] = w
                row["worst_case_above_every_decision"] = w["decision"] >= max(d["all"])
                bound_ok = bound_ok and row["worst_case_above_every_decision"]
                budget_s = SOLVE_BUDGET_MS[farm] / 1e3
                row["reference_core_s"] = {
                    "worst_case_at_ipc_planning": seconds(w["decision"], REFERENCE_CORE["ipc_planning"]),
                    "max_measured_at_ipc_planning": seconds(max(d["all"]), REFERENCE_CORE["ipc_planning"]),
                    "worst_case_at_ipc_peak": seconds(w["decision"], REFERENCE_CORE["ipc_peak"]),
                    "solve_budget_s": budget_s, "period_s": PERIOD_S,
                    "worst_case_within_budget": seconds(w["decision"], REFERENCE_CORE["ipc_planning"]) <= budget_s}
            else:
                row["reference_core_s"] = {"max_measured_at_ipc_planning":
                                           seconds(max(d["all"]), REFERENCE_CORE["ipc_planning"]), "period_s": PERIOD_S}
            rows.append(row)
            if args.json:  # what is done so far (a long run's cases one by one)
                pathlib.Path(args.json).write_text(json.dumps({"rows": [*rows, {"farm": farm, "units": u}],
                                                               "complete": False}) + "\n")
        rows.append({"farm": farm, "units": u})
    report = {"tool": "wakesteer firmware timing", **provenance([SHIPPED_POLICY]),
              "counted_by": "qemu-aarch64 TCG plugin (tools/firmware/insn_count.c): guest instructions retired by "
                            "the controller's thread between the monitor's markers around each subscription handler",
              "case": {"wd_deg": 270.0, "ws_mps": 10.0, "ti": 0.07, "seed": 1, "burn_in_s": BURN_IN_S,
                       "duration_s": args.duration},
              "reference_core": REFERENCE_CORE, "solve_max_over_median_bound": SOLVE_MAX_OVER_MEDIAN_BOUND,
              "rows": rows, "worst_case_above_every_decision": bound_ok}
    emit(report, args.json)
    if args.markdown:
        pathlib.Path(args.markdown).write_text(markdown(report))
    return 0 if bound_ok else 1


if __name__ == "__main__":
    sys.exit(main())
