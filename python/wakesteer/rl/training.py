"""A whole SAC run in its folder (`run_training`: resume, log, checkpoints, evaluation) and the
algorithm check on Pendulum-v1: `python -m wakesteer.rl.training [--config F.toml] [--set k=v ...]`."""
from __future__ import annotations

import json
import time
from typing import Any, Callable, Optional

import numpy as np
import torch

from wakesteer.rl import checkpoint as ckpt
from wakesteer.rl import config as config_mod
from wakesteer.rl.loop import JsonLogger, TrainState, train
from wakesteer.rl.sac import Agent, ReplayBuffer, evaluate, seed_everything


def make_stateful_sync_vector_env(env_fns):
    """A gymnasium SyncVectorEnv whose sub-envs are picklable (e.g. Pendulum) with
    get_state()/set_state() for an exact resume from a checkpoint."""
    import pickle

    import gymnasium as gym

    class StatefulSyncVectorEnv(gym.vector.SyncVectorEnv):
        def get_state(self) -> bytes:
            return pickle.dumps((self.envs, self._autoreset_envs))

        def set_state(self, blob: bytes) -> None:
            self.envs, autoreset = pickle.loads(blob)
            self._autoreset_envs = np.array(autoreset)

    return StatefulSyncVectorEnv(env_fns)


def pendulum_env_fn(seed_offset: int = 0):
    import gymnasium as gym
    return lambda: gym.make("Pendulum-v1")


def run_training(cfg: dict, make_vec_env: Callable[[dict], Any], make_eval_env: Callable | None = None,
                 progress: bool = False, resume: bool = True, make_evaluate: Callable | None = None,
                 step_hook: Optional[Callable[[dict], dict]] = None, postfix: str = "eval",
                 wall_hook: Optional[Callable[[Any], dict]] = None) -> dict:
    """A whole run in its folder (config.run_dir): resumes from the folder's newest checkpoint
    when there is one (and `resume`), logs to log.jsonl, checkpoints to checkpoints/, evaluates
    with `make_eval_env` (a single env: mean return) or with the function
    `make_evaluate(cfg, run_dir, logger)` returns (called (agent, state) -> score; with
    run.eval_at_start also once before the first step of a new run). Returns a summary dict."""
    run, sc = cfg["run"], cfg["sac"]
    torch.set_num_threads(int(run["torch_threads"]))
    d = config_mod.run_dir(cfg)
    seed_everything(int(sc["seed"]))
    envs = make_vec_env(cfg)
    obs_dim = int(np.prod(envs.single_observation_space.shape))
    act_dim = int(np.prod(envs.single_action_space.shape))
    agent = Agent(obs_dim, act_dim, envs.single_action_space.low, envs.single_action_space.high,
                  sc, run["device"])
    rb = ReplayBuffer(obs_dim, act_dim, int(sc["buffer_size"]), seed=int(sc["seed"]))
    state = TrainState(int(sc["seed"]))
    logger = JsonLogger(d / "log.jsonl")
    resumed_from = None
    if resume:
        path, ck = ckpt.load_latest(d / "checkpoints")
        if ck is not None:
            exact = ckpt.restore(ck, agent, rb, state, envs)
            resumed_from = str(path)
            logger({"type": "resume", "checkpoint": path.name, "env_steps": state.env_steps,
                    "exact_env_state": exact})
    if resumed_from is None:
        logger({"type": "start", "replay_buffer_bytes": rb.nbytes, "obs_dim": obs_dim,
                "act_dim": act_dim})
    try:
        evaluate_fn = None
        if make_evaluate is not None:
            evaluate_fn = make_evaluate(cfg, d, logger)
        elif make_eval_env is not None:
            evaluate_fn = lambda ag, _st: evaluate(ag, make_eval_env, int(run["eval_episodes"]),  # noqa: E731
                                                   seed=int(sc["seed"]) + 10_000)
        if evaluate_fn is not None and resumed_from is None and run.get("eval_at_start") and state.env_steps == 0:
            state.last_eval = float(evaluate_fn(agent, state))
            logger({"type": "eval", "env_steps": state.env_steps, "eval_return": state.last_eval})
        def save(st):
            return ckpt.save_checkpoint(d / "checkpoints", agent, rb, st, envs, cfg, keep=int(run["keep_checkpoints"]))
        t0 = time.perf_counter()
        steps0, upd0 = state.env_steps, agent.n_updates
        state = train(envs, agent, rb, sc, int(run["total_steps"]), state, logger, save,
                      evaluate_fn, progress, step_hook, postfix,
                      wall_hook=(lambda: wall_hook(envs)) if wall_hook else None)
    except BaseException:
        envs.close()
        logger.close()
        raise
    wall = time.perf_counter() - t0
    if int(sc["checkpoint_every"]) > 0:
        save(state)
    summary = {"type": "end", "env_steps": state.env_steps, "updates": agent.n_updates,
               "wall_s": wall, "wall_s_total": round(state.wall_s, 3),
               **(wall_hook(envs) if wall_hook else {}), "steps_per_s": (state.env_steps - steps0) / max(wall, 1e-9),
               "updates_per_s": (agent.n_updates - upd0) / max(wall, 1e-9),
               "last_eval": state.last_eval, "run_dir": str(d), "resumed_from": resumed_from}
    logger(summary)
    logger.close()
    envs.close()
    summary["agent"] = agent
    return summary


def make_pendulum_vec_env(cfg: dict):
    return make_stateful_sync_vector_env([pendulum_env_fn() for _ in range(int(cfg["run"]["num_envs"]))])


def main(argv=None) -> int:
    """python -m wakesteer.rl.training [--config F.toml] [--set k=v ...]: SAC on Pendulum-v1
    (the algorithm check; the farm has its own entry point)."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(prog="wakesteer.rl.training", description=main.__doc__)
    ap.add_argument("--config", help="TOML file (run.env = \"pendulum\")")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override, e.g. run.total_steps=5000")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    a = ap.parse_args(argv)
    try:
        cfg = config_mod.load_config(a.config, a.set)
    except config_mod.ConfigError as e:
        print(str(e), file=sys.stderr)
        return 2
    if cfg["run"]["env"] != "pendulum":
        print(f"config: run.env = {cfg['run']['env']!r}: this entry point trains 'pendulum' only",
              file=sys.stderr)
        return 2
    s = run_training(cfg, make_pendulum_vec_env, pendulum_env_fn(), progress=not a.no_progress)
    s.pop("agent")
    print(json.dumps(s))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
