"""One closed-loop case with the monitor build of the controller (wakesteer-controller-monitor):
the native simulator, the controller as aarch64 firmware under qemu-aarch64 (or the native
build), driven by the evaluation (closed_loop.run_cases, --attach). Returns the monitor's report
(heap, painted stacks, each decision's env and time) and, with the QEMU plugin, the instructions
each handled message took (tools/firmware/insn_count.c)."""
from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import tempfile
import threading

from firmware_common import mode_policy, under_qemu

# The solve budget is wall-clock, and QEMU runs the controller tens of times slower than the board
# would: a budget that QEMU's pace could overrun would make the emulated run take another path.
# The decisions' cost on the target is what the instruction counts measure instead.
UNLIMITED_SOLVE_BUDGET_MS = 1e7


class ProcessDied(Exception):
    """The simulator or the controller ended while the evaluation was waiting for it."""


def insn_plugin() -> str:
    from wakesteer.common.paths import build_dir
    lib = build_dir() / "tools" / "libwakesteer-qemu-insn.so"
    if not lib.is_file():
        raise SystemExit(f"{lib} missing: build it with `tools/wakesteer build`")
    return str(lib)


def run_case(mode: str, layout: str, wd_deg: float, *, burn_in_s: float, duration_s: float, count_insns: bool,
             native: bool = False, timeout_s: float = 3600.0) -> dict:
    """The monitor's report of one case, with "insns": {"decision": [...], "other": [...], "threads": {...}}
    when count_insns (aarch64 only)."""
    from wakesteer.envs import closed_loop
    from wakesteer.bus.simbus import binary, die_with_parent, private_lcm_url
    with tempfile.TemporaryDirectory(prefix="wakesteer-fw-monitor-") as tmp:
        report_path, insn_path = pathlib.Path(tmp) / "monitor.json", pathlib.Path(tmp) / "insns.txt"
        url = private_lcm_url()
        run_id = int.from_bytes(os.urandom(4), "little")
        common = ["--envs", "1", "--run-id", str(run_id), *(["--layout", layout] if layout else [])]
        if native:
            from wakesteer.common.paths import build_dir
            ctrl = [str(build_dir() / "controller" / "firmware" / "wakesteer-controller-monitor")]
        else:
            ctrl = under_qemu("wakesteer-controller-monitor", f"{insn_plugin()},out={insn_path}" if count_insns else "")
        policy = mode_policy(mode)
        ctrl += [*common, "--mode", mode, "--start-after", repr(burn_in_s), "--model", "niayifar-jimenez",
                 "--solve-budget-ms", repr(UNLIMITED_SOLVE_BUDGET_MS), *(["--policy", policy] if policy else [])]
        env = dict(os.environ, LCM_DEFAULT_URL=url)
        sim_log = open(pathlib.Path(tmp) / "sim.log", "w")
        ctrl_log = open(pathlib.Path(tmp) / "controller.log", "w")
        # the simulator waits for the emulated controller's answer as long as it takes (a Horns Rev 1
        # solve under QEMU on a loaded host takes longer than its default 10 s)
        sim = [binary("wakesteer-sim"), *common, "--lockstep-timeout", "3600"]
        procs = [subprocess.Popen(sim, env=env, stdout=sim_log,
                                  stderr=subprocess.STDOUT, preexec_fn=die_with_parent),
                 subprocess.Popen(ctrl, env=dict(env, WAKESTEER_MONITOR_REPORT=str(report_path)),
                                  stdout=subprocess.DEVNULL, stderr=ctrl_log, preexec_fn=die_with_parent)]
        stop_watching = threading.Event()

        def watch():  # a process that dies while the evaluation waits for it: stop the wait
            while not stop_watching.wait(0.5):
                if any(p.poll() is not None for p in procs):
                    signal.pthread_kill(threading.main_thread().ident, signal.SIGUSR1)
                    return

        def on_died(signum, frame):
            raise ProcessDied()
        previous = signal.signal(signal.SIGUSR1, on_died)
        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        died = False
        try:
            result = closed_loop.run_cases(mode, [wd_deg], burn_in_s=burn_in_s, duration_s=duration_s, policy=policy,
                                           url=url, attach=run_id, layout=layout, timeout_s=timeout_s,
                                           tool="wakesteer firmware")
            stop_watching.set()
            for p in procs:
                p.wait(timeout=120)
        except ProcessDied:
            died = True
        finally:
            stop_watching.set()
            watcher.join()
            signal.signal(signal.SIGUSR1, previous)
            for p in procs:
                if p.poll() is None:
                    p.kill()
                    p.wait()
        if died:
            raise SystemExit(f"wakesteer firmware: {mode} on {layout or 'row3'}: a process ended during the run "
                             f"(simulator exit {procs[0].returncode}, controller exit {procs[1].returncode}); "
                             f"simulator log: {(pathlib.Path(tmp) / 'sim.log').read_text().strip()[-500:]!r}; "
                             f"controller: {(pathlib.Path(tmp) / 'controller.log').read_text().strip()[-500:]!r}")
        if procs[0].returncode != 0:
            raise SystemExit(f"wakesteer firmware: the simulator failed (exit {procs[0].returncode}): "
                             f"{(pathlib.Path(tmp) / 'sim.log').read_text().strip()[-500:]}")
        if procs[1].returncode != 0 or not report_path.is_file():
            raise SystemExit(f"wakesteer firmware: the monitor controller failed (exit {procs[1].returncode}): "
                             f"{(pathlib.Path(tmp) / 'controller.log').read_text().strip()[-500:]}")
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
