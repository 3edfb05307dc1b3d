"""CPU time and memory of this process and of the farm processes it started (Linux /proc).

Used by `bench train` (CPU seconds and peak RSS of each process over a timed stretch) and by the
training's "wall" log lines (peak RSS of the trainer, the simulator and the controller)."""
from __future__ import annotations

import os
import pathlib
import resource


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process so far (NaN when it is gone)."""
    try:
        f = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def peak_rss_mb(pid: int) -> float:
    """A process's peak resident memory (VmHWM) [MB] (NaN when it is gone)."""
    try:
        for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError):
        pass
    return float("nan")


def self_peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def env_processes(envs) -> dict:
    """name -> pid of the processes a WakeFarmVecEnv started ({} for other envs)."""
    return {name: proc.pid for name, proc, _ in getattr(envs, "_procs", [])}


def peak_rss_of_run(envs) -> dict:
    """{"peak_rss_mb": {"trainer": .., "sim": .., "controller": ..}, "peak_rss_mb_total": ..}"""
    rss = {"trainer": self_peak_rss_mb(), **{k: peak_rss_mb(p) for k, p in env_processes(envs).items()}}
    rss = {k: round(v, 1) for k, v in rss.items()}
    return {"peak_rss_mb": rss, "peak_rss_mb_total": round(sum(v for v in rss.values() if v == v), 1)}


def wall_record(envs) -> dict:
    """A training's "wall" log line: peak_rss_of_run, and what the bus lost so far (steps resumed
    after a lost datagram, decision measurements lost, commands sent again)."""
    losses = {k: int(getattr(envs, k, 0)) for k in ("n_step_resumes", "n_dropped_meas", "n_retransmits")}
    return {**peak_rss_of_run(envs), "lcm_losses": losses}
