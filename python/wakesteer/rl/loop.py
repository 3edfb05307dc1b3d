"""The training loop of SAC (`train`) and its parts: the loop's state (TrainState), stepping the envs with the learner's updates
before or during the step (update_lag), storing a step's transitions, the progress bar, and the
run's JSON-line log. No torch here: the updates are the caller's (Agent.update)."""
from __future__ import annotations

import json
import os
import pathlib
import time
from typing import TYPE_CHECKING, Callable, Optional

import numpy as np

from wakesteer.rl import config

if TYPE_CHECKING:
    from wakesteer.rl.sac import Agent, ReplayBuffer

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


def _run_updates(agent: "Agent", rb: "ReplayBuffer", n: int, batch_size: int, losses: dict) -> None:
    for _ in range(n):
        losses.update(agent.update(rb.sample(batch_size, agent.device)))


def _store_step(state: "TrainState", rb: "ReplayBuffer", actions, step_out, same_step: bool, log) -> int:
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


def _progress_bar(total_steps: int, state: "TrainState"):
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


class TrainState:
    """Everything of the loop besides the agent and buffer: counters, the current observations,
    the RNG streams, episode statistics. Saved in every checkpoint."""

    def __init__(self, seed: int):
        self.global_step = 0        # vector steps taken
        self.env_steps = 0          # transitions (global_step x num_envs)
        self.obs: Optional[np.ndarray] = None
        self.autoreset: Optional[np.ndarray] = None  # NEXT_STEP: envs whose next step is a reset
        self.ep_return: Optional[np.ndarray] = None
        self.ep_length: Optional[np.ndarray] = None
        self.episodes = 0
        self.last_eval: Optional[float] = None
        self.rng = np.random.Generator(np.random.PCG64(seed + 7919))  # warm-up actions
        self.pending_updates = 0    # update_lag 1: the last step's updates, run during the next step
        self.wall_s = 0.0           # training wall time so far, over resumes (evaluations included)
        self.wall_mark_steps = 0    # env_steps of the last "wall" log line

    def state_dict(self) -> dict:
        return {"global_step": self.global_step, "env_steps": self.env_steps, "obs": self.obs,
                "autoreset": self.autoreset, "ep_return": self.ep_return,
                "ep_length": self.ep_length, "episodes": self.episodes,
                "last_eval": self.last_eval, "rng": self.rng.bit_generator.state,
                "pending_updates": self.pending_updates, "wall_s": self.wall_s,
                "wall_mark_steps": self.wall_mark_steps}

    def load_state_dict(self, s: dict) -> None:
        for k in ("global_step", "env_steps", "obs", "autoreset", "ep_return", "ep_length",
                  "episodes", "last_eval"):
            setattr(self, k, s[k])
        self.rng.bit_generator.state = s["rng"]
        # Older checkpoints have none of these: lockstep, no wall time recorded.
        self.pending_updates = int(s.get("pending_updates", 0))
        self.wall_s = float(s.get("wall_s", 0.0))
        self.wall_mark_steps = int(s.get("wall_mark_steps", s["env_steps"]))


def train(envs, agent: "Agent", rb: "ReplayBuffer", cfg: dict, total_steps: int,
          state: Optional[TrainState] = None, log: Optional[Callable[[dict], None]] = None,
          checkpoint: Optional[Callable[[TrainState], None]] = None,
          evaluate_fn: Optional[Callable[["Agent", "TrainState"], float]] = None,
          progress: bool = False, step_hook: Optional[Callable[[dict], dict]] = None,
          postfix: str = "eval", wall_hook: Optional[Callable[[], dict]] = None) -> TrainState:
    """Run until `state.env_steps >= total_steps` transitions (summed over envs).

    envs: a Gymnasium vector env with Box spaces. When `state.obs` is None the envs are reset
    with seed cfg["seed"]; otherwise (resume) the loop continues from state.obs — the caller has
    restored the envs (their `set_state`) or reset them and set state.obs (episode restarted).
    cfg: the [sac] section. log: called with one dict per log line. checkpoint: called with the
    state every cfg["checkpoint_every"] vector steps (after the step's update). evaluate_fn:
    called (agent, state) every cfg["eval_every"] transitions, its value logged as "eval_return"
    and shown in the progress bar as `postfix`. step_hook: called with every step's infos; the
    dict it returns is added to the "train" log lines (e.g. the farm's rolling V30). Every
    WALL_EVERY_STEPS transitions a "wall" line records the run's wall time so far (over resumes,
    evaluations included) and what wall_hook() returns (e.g. the processes' peak memory).

    Schedule (cfg["update_lag"]): with 0, vector step k acts with the weights after the updates
    of step k-1, then steps, then runs its own updates (CleanRL). With 1, step k acts with the
    weights after the updates of step k-2 and runs step k-1's updates while the envs step; the
    pending updates are part of the TrainState, so a resumed run continues exactly. The last
    step's updates run before train() returns."""
    state = state or TrainState(int(cfg["seed"]))
    n = envs.num_envs
    mode = envs.metadata.get("autoreset_mode", None)
    same_step = getattr(mode, "name", str(mode)).upper().endswith("SAME_STEP")
    low = envs.single_action_space.low.astype(np.float32)
    high = envs.single_action_space.high.astype(np.float32)
    if state.obs is None:
        state.obs, _ = envs.reset(seed=int(cfg["seed"]) + state.env_steps)
        state.autoreset = np.zeros(n, bool)
        state.ep_return = np.zeros(n)
        state.ep_length = np.zeros(n, np.int64)
    learning_starts = int(cfg["learning_starts"])
    ups, bs = int(cfg["updates_per_step"]), int(cfg["batch_size"])
    log_every, ck_every, eval_every = int(cfg["log_every"]), int(cfg["checkpoint_every"]), int(cfg["eval_every"])
    stepper = _Stepper(envs, int(cfg.get("update_lag", 0)))
    t0, steps0, upd0 = time.perf_counter(), state.env_steps, agent.n_updates
    t_wall = t0
    bar = _progress_bar(total_steps, state) if progress else None
    losses: dict = {}

    def pending_updates():
        _run_updates(agent, rb, state.pending_updates, bs, losses)
        state.pending_updates = 0

    try:
        while state.env_steps < total_steps:
            if state.env_steps < learning_starts:
                actions = state.rng.uniform(low, high, size=(n,) + low.shape).astype(np.float32)
            else:
                actions = agent.act(state.obs).astype(np.float32)
            step_out = stepper.step(actions, pending_updates)
            extra = step_hook(step_out[4]) if step_hook else {}
            prev_steps = state.env_steps
            state.env_steps += _store_step(state, rb, actions, step_out, same_step, log)
            state.pending_updates = ups if state.env_steps > learning_starts else 0
            if state.pending_updates:
                # set before the updates are pending, so the rates travel in a checkpoint with them
                agent.set_lr_scale(config.lr_scale(cfg, state.env_steps, total_steps))
            if stepper.lag == 0:
                pending_updates()
            now = time.perf_counter()
            state.wall_s += now - t_wall
            t_wall = now
            if log and log_every > 0 and state.global_step % log_every == 0:
                dt = now - t0
                log({"type": "train", "env_steps": state.env_steps, "global_step": state.global_step,
                     "updates": agent.n_updates, "steps_per_s": (state.env_steps - steps0) / max(dt, 1e-9),
                     "updates_per_s": (agent.n_updates - upd0) / max(dt, 1e-9), **losses, **extra})
            if evaluate_fn and eval_every > 0 and state.env_steps // eval_every > prev_steps // eval_every:
                state.last_eval = float(evaluate_fn(agent, state))
                if log:
                    log({"type": "eval", "env_steps": state.env_steps, "eval_return": state.last_eval})
            now = time.perf_counter()
            state.wall_s += now - t_wall  # the evaluation counts: it is part of the run's time
            t_wall = now
            if log and state.env_steps // WALL_EVERY_STEPS > state.wall_mark_steps // WALL_EVERY_STEPS:
                log({"type": "wall", "env_steps": state.env_steps, "wall_s_total": round(state.wall_s, 3),
                     **(wall_hook() if wall_hook else {})})
                state.wall_mark_steps = state.env_steps
            if bar is not None:
                bar.update(state.env_steps - prev_steps)
                if state.global_step % 10 == 0 or state.env_steps >= total_steps:
                    bar.set_postfix({postfix: None if state.last_eval is None else round(state.last_eval, 2),
                                     "alpha": round(agent.alpha, 4)}, refresh=False)
            if checkpoint and ck_every > 0 and state.global_step % ck_every == 0:
                checkpoint(state)
        pending_updates()  # the last step's updates (update_lag 1): the returned agent has them all
    finally:
        stepper.close()
        if bar is not None:
            bar.close()
    return state
