"""Checkpoints: one torch.save file per checkpoint, written atomically, the last `keep` kept.

A checkpoint holds the agent (actor, critics, targets, the three optimisers, log_alpha, counters),
the replay buffer (its filled part and sampling RNG), the loop's TrainState (counters, current
observations, warm-up RNG, episode statistics), the global RNG states (python, numpy, torch), the
env state when the vector env offers `get_state()`, and the resolved config.

Atomic: written to `.ckpt_<step>.pt.tmp.<pid>` in the same folder, flushed, fsync'd, os.replace'd
to `ckpt_<step>.pt`, then the folder fsync'd; a `kill -9` leaves either the old set or the new
one plus at most one stray temp file (removed at the next save). Loading takes the newest file that
loads and falls back to the previous one (belt and braces: with os.replace a partial file cannot
carry a final name).
"""
from __future__ import annotations

import io
import os
import pathlib
import random
import re
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

if TYPE_CHECKING:
    from wakesteer.rl.loop import TrainState
    from wakesteer.rl.sac import Agent, ReplayBuffer


def rng_state() -> dict:
    return {"python": random.getstate(), "numpy": np.random.get_state(),
            "torch": torch.get_rng_state()}


def set_rng_state(s: dict) -> None:
    random.setstate(s["python"])
    np.random.set_state(s["numpy"])
    torch.set_rng_state(s["torch"])


def env_get_state(envs) -> Any:
    """A vector env's state for an exact resume, when it offers one (`get_state()`); else None."""
    f = getattr(envs, "get_state", None)
    return f() if callable(f) else None


_NAME = re.compile(r"^ckpt_(\d{12})\.pt$")


def list_checkpoints(folder) -> list[pathlib.Path]:
    """Checkpoint files in `folder`, oldest first."""
    folder = pathlib.Path(folder)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if _NAME.match(p.name))


def save_checkpoint(folder, agent: "Agent", rb: "ReplayBuffer", state: "TrainState",
                    envs=None, cfg: dict | None = None, keep: int = 2) -> pathlib.Path:
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    blob = {"format": "wakesteer-sac-checkpoint", "version": 1,
            "agent": agent.state_dict(), "replay": rb.state_dict(), "train": state.state_dict(),
            "rng": rng_state(), "env_state": env_get_state(envs) if envs is not None else None,
            "config": cfg}
    buf = io.BytesIO()
    torch.save(blob, buf)
    final = folder / f"ckpt_{state.env_steps:012d}.pt"
    for p in folder.glob(".ckpt_*.tmp.*"):  # leftovers of a killed writer
        try:
            p.unlink()
        except OSError:
            pass
    tmp = folder / f".{final.name}.tmp.{os.getpid()}"
    with open(tmp, "wb") as f:
        f.write(buf.getbuffer())
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, final)
    dfd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(dfd)
    finally:
        os.close(dfd)
    for old in list_checkpoints(folder)[:-max(1, keep)]:
        try:
            old.unlink()
        except OSError:
            pass
    return final


def load_latest(folder):
    """(path, checkpoint dict) of the newest checkpoint that loads, or (None, None) if none."""
    errors = []
    for p in reversed(list_checkpoints(folder)):
        try:
            ck = torch.load(p, map_location="cpu", weights_only=False)
            if ck.get("format") == "wakesteer-sac-checkpoint":
                return p, ck
            errors.append(f"{p.name}: not a checkpoint")
        except Exception as e:  # a damaged file: try the previous one
            errors.append(f"{p.name}: {e}")
    return None, None


def restore(ck: dict, agent: "Agent", rb: "ReplayBuffer", state: "TrainState",
            envs=None) -> bool:
    """Load a checkpoint into fresh objects. Returns True when the env state was restored too (an
    exact continuation); False when the envs must be reset by the caller — `state.obs` is then
    cleared so that `sac.train` resets them (the interrupted episodes are restarted)."""
    agent.load_state_dict(ck["agent"])
    rb.load_state_dict(ck["replay"])
    state.load_state_dict(ck["train"])
    set_rng_state(ck["rng"])
    env_state = ck.get("env_state")
    if envs is not None and env_state is not None and callable(getattr(envs, "set_state", None)):
        envs.set_state(env_state)
        return True
    state.obs = None
    return False
