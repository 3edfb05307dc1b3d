"""The training loop's parts around SAC (sac.train): stepping the envs with the learner's updates
before or during the step (update_lag), storing a step's transitions, the progress bar, and the
run's JSON-line log. No torch here: the updates are the caller's (Agent.update)."""
from __future__ import annotations

import json
import os
import pathlib
import time
from typing import TYPE_CHECKING, Callable

import numpy as np

if TYPE_CHECKING:
    from . import sac

WALL_EVERY_STEPS = 25_000  # a "wall" log line every this many transitions: the run's wall time


UPDATE_THREAD_NICE = 5  # the learner's thread yields the CPU to the farms' processes


def _lower_priority() -> None:
    """The calling thread's nice value raised by UPDATE_THREAD_NICE (Linux: per thread)."""
    try:
        import threading
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + UPDATE_THREAD_NICE)
    except (AttributeError, OSError):
        pass


class _Stepper:
    """envs.step(actions) with the learner's updates before it (update_lag 0) or during it (1).

    With the overlap the updates run in one worker thread while this thread steps the envs: the
    farms step in their own processes and the env mostly waits for their LCM replies. The farms are
    the critical path (their CPU per transition is about twice the learner's), so the worker runs at
    a lower priority: it fills the cores' idle time instead of delaying the next reply. What the
    updates read and write (the agent, the replay buffer's samples) is not touched by the step,
    and the step reads only `actions`, so a run is the same whatever the two threads' timing."""

    def __init__(self, envs, lag: int):
        if lag not in (0, 1):
            raise ValueError(f"sac.update_lag = {lag}: 0 (lockstep) or 1 (updates overlap the env step)")
        self.envs, self.lag = envs, lag
        self.pool = None
        if lag:
            from concurrent.futures import ThreadPoolExecutor
            self.pool = ThreadPoolExecutor(1, thread_name_prefix="wakesteer-learner", initializer=_lower_priority)

    def step(self, actions, overlap: Callable[[], None]):
        """The step's results; `overlap()` runs during the step (lag 1) or before it (lag 0)."""
        if self.pool is None:
            overlap()
            return self.envs.step(actions)
        fut = self.pool.submit(overlap)
        try:
            out = self.envs.step(actions)
        finally:
            fut.result()  # the updates always end (or raise) before anything goes on
        return out

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True)


def _run_updates(agent: "sac.Agent", rb: "sac.ReplayBuffer", n: int, batch_size: int, losses: dict) -> None:
    for _ in range(n):
        losses.update(agent.update(rb.sample(batch_size, agent.device)))


def _store_step(state: "sac.TrainState", rb: "sac.ReplayBuffer", actions, step_out, same_step: bool, log) -> int:
    """The step's transitions into the buffer, episode bookkeeping; returns the transitions counted."""
    next_obs, rewards, terms, truncs, infos = step_out
    n = len(rewards)
    valid = ~state.autoreset  # NEXT_STEP: a step after a done only resets that env
    real_next = next_obs.copy()
    done = np.logical_or(terms, truncs)
    if same_step and "final_obs" in infos:
        for i in np.nonzero(done)[0]:
            real_next[i] = infos["final_obs"][i]
    if valid.any():
        rb.add(state.obs[valid], real_next[valid], actions[valid], rewards[valid], terms[valid])
    state.ep_return[valid] += rewards[valid]
    state.ep_length[valid] += 1
    for i in np.nonzero(done & valid)[0]:
        state.episodes += 1
        if log:
            log({"type": "episode", "env_steps": state.env_steps, "env": int(i),
                 "return": float(state.ep_return[i]), "length": int(state.ep_length[i])})
        state.ep_return[i] = 0.0
        state.ep_length[i] = 0
    state.autoreset = done.copy() if not same_step else np.zeros(n, bool)
    state.obs = next_obs
    state.global_step += 1
    return int(valid.sum()) if not same_step else n


def _progress_bar(total_steps: int, state: "sac.TrainState"):
    from tqdm import tqdm
    # unit_scale: "1.23k transitions/s"; the remaining time is tqdm's ETA at the current rate.
    return tqdm(total=total_steps, initial=state.env_steps, unit=" transitions", unit_scale=True,
                dynamic_ncols=True, smoothing=0.05)


class JsonLogger:
    """Appends one JSON object a line to `path`, each line one unbuffered write (a kill loses
    nothing written). A line cut by a kill (readers skip it) is ended first, so that the next
    record starts a line of its own instead of being glued to the torn one and lost with it."""

    def __init__(self, path):
        self.f = open(path, "ab", buffering=0)
        if self.f.tell() > 0:
            with open(path, "rb") as r:
                r.seek(-1, os.SEEK_END)
                if r.read(1) != b"\n":
                    self.f.write(b"\n")

    def __call__(self, rec: dict) -> None:
        self.f.write((json.dumps({"t": round(time.time(), 3), **rec}) + "\n").encode())

    def close(self) -> None:
        self.f.close()


def read_log(path: pathlib.Path) -> list:
    """A run's log.jsonl as records (the one reader: reproduce, ablation, the fault trials)."""
    out = []
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                out.append(json.loads(line))
            except ValueError:
                pass  # a line cut by a kill: the rest of the log still counts
    return out


def run_wall_s(recs: list) -> float:
    """A training's wall time over all its resumes: the largest wall_s_total of its log (the
    trainer keeps it in its checkpoints, evaluations included); logs from before that field: the
    sum of the "end" lines' wall_s."""
    totals = [r["wall_s_total"] for r in recs if "wall_s_total" in r]
    return max(totals) if totals else sum(r.get("wall_s", 0.0) for r in recs if r.get("type") == "end")
