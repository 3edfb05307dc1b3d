"""One closed-loop case with the monitor build of the controller (wakesteer-controller-monitor):
the native simulator, the controller as aarch64 firmware under qemu-aarch64 (or the native
build), driven by the evaluation (closed_loop.run_cases, --attach). Returns the monitor's report
(heap, painted stacks, each decision's env and time) and, with the QEMU plugin, the instructions
each handled message took (tools/firmware/insn_count.c)."""
from __future__ import annotations

import json
import os
import pathlib
import subprocess
import tempfile

from firmware_common import mode_policy, under_qemu

# The solve budget is wall-clock, and QEMU runs the controller tens of times slower than the board
# would: a budget that QEMU's pace could overrun would make the emulated run take another path.
# The decisions' cost on the target is what the instruction counts measure instead.
UNLIMITED_SOLVE_BUDGET_MS = 1e7


def insn_plugin() -> str:
    from wakesteer.paths import build_dir
    lib = build_dir() / "tools" / "libwakesteer-qemu-insn.so"
    if not lib.is_file():
        raise SystemExit(f"{lib} missing: build it with `tools/wakesteer build`")
    return str(lib)


def run_case(mode: str, layout: str, wd_deg: float, *, burn_in_s: float, duration_s: float, count_insns: bool,
             native: bool = False, timeout_s: float = 3600.0) -> dict:
    """The monitor's report of one case, with "insns": {"decision": [...], "other": [...], "threads": {...}}
    when count_insns (aarch64 only)."""
    from wakesteer.trainer import closed_loop
    from wakesteer.trainer.simbus import binary, die_with_parent, private_lcm_url
    with tempfile.TemporaryDirectory(prefix="wakesteer-fw-monitor-") as tmp:
        report_path, insn_path = pathlib.Path(tmp) / "monitor.json", pathlib.Path(tmp) / "insns.txt"
        url = private_lcm_url()
        run_id = int.from_bytes(os.urandom(4), "little")
        common = ["--envs", "1", "--run-id", str(run_id), *(["--layout", layout] if layout else [])]
        if native:
            from wakesteer.paths import build_dir
            ctrl = [str(build_dir() / "controller" / "firmware" / "wakesteer-controller-monitor")]
        else:
            ctrl = under_qemu("wakesteer-controller-monitor", f"{insn_plugin()},out={insn_path}" if count_insns else "")
        policy = mode_policy(mode)
        ctrl += [*common, "--mode", mode, "--start-after", repr(burn_in_s), "--model", "niayifar-jimenez",
                 "--solve-budget-ms", repr(UNLIMITED_SOLVE_BUDGET_MS), *(["--policy", policy] if policy else [])]
        env = dict(os.environ, LCM_DEFAULT_URL=url)
        procs = [subprocess.Popen([binary("wakesteer-sim"), *common], env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, preexec_fn=die_with_parent),
                 subprocess.Popen(ctrl, env=dict(env, WAKESTEER_MONITOR_REPORT=str(report_path)),
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                  preexec_fn=die_with_parent)]
        try:
            result = closed_loop.run_cases(mode, [wd_deg], burn_in_s=burn_in_s, duration_s=duration_s, policy=policy,
                                           url=url, attach=run_id, layout=layout, timeout_s=timeout_s,
                                           tool="wakesteer firmware")
            for p in procs:
                p.wait(timeout=120)
        finally:
            for p in procs:
                if p.poll() is None:
                    p.kill()
                    p.wait()
        if procs[1].returncode != 0 or not report_path.is_file():
            raise SystemExit(f"wakesteer firmware: the monitor controller failed (exit {procs[1].returncode}): "
                             f"{procs[1].stderr.read().strip()[-500:]}")
        report = json.loads(report_path.read_text())
        report["mean_farm_power_w"] = result["cases"][0]["mean_farm_power_w"]
        if count_insns:
            insns = {"decision": [], "other": [], "threads": {}}
            for line in insn_path.read_text().splitlines():
                kind, *rest = line.split()
                if kind == "thread":
                    insns["threads"][rest[0]] = int(rest[1])
                else:
                    insns[kind].append(int(rest[0]))
            if len(insns["decision"]) != len(report["decision_t_s"]):
                raise SystemExit(f"wakesteer firmware: {len(insns['decision'])} counted decisions, "
                                 f"{len(report['decision_t_s'])} published commands: the markers are broken")
            report["insns"] = insns
        return report
