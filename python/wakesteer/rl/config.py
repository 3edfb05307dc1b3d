"""Configs: TOML files (tomllib) over defaults, `--set section.key=value` overrides, run folders.

A config is a dict of sections (dicts). Every key must exist in the defaults; a value's type is the
default's (an int is accepted for a float). `--set key=value` may omit the section when the key is
in exactly one section. Errors are `ConfigError` with one line.

Run folder runs/<name>/: config.toml (the resolved config), run.json (git revision, start time,
command line), log.jsonl (JSON lines), checkpoints/.
"""
from __future__ import annotations

import copy
import json
import os
import pathlib
import subprocess
import sys
import time
import tomllib

SOURCE_DIR = pathlib.Path(__file__).resolve().parent  # git finds the clone from here (a wheel has none)
CONFIG_DIR = SOURCE_DIR / "configs"  # the shipped configs (sac-mpc.toml, sac-rl.toml, ...), in the wheel too

RUN_DEFAULTS = {
    "name": "",             # run folder name; "" -> <env>-s<seed>-<UTC time>
    "runs_dir": "runs",     # relative to the current directory
    "env": "pendulum",      # which environment the CLI builds
    "num_envs": 1,
    "total_steps": 15000,   # transitions summed over all envs
    "torch_threads": 1,
    "device": "cpu",
    "eval_episodes": 5,
    "keep_checkpoints": 2,
    "eval_at_start": False, # evaluate the untrained policy once (step 0 of the curve)
}

SAC_DEFAULTS = {
    "seed": 1,
    "hidden": 256,
    "buffer_size": 1_000_000,
    "gamma": 0.99,
    "tau": 0.005,
    "batch_size": 256,
    "learning_starts": 5000,        # transitions of uniform random actions before learning
    "policy_lr": 3e-4,
    "q_lr": 3e-4,                   # CleanRL: 1e-3; the paper: 3e-4
    "lr_schedule": "constant",      # "linear": every learning rate (actor, critics, alpha) falls
                                    # linearly over run.total_steps to lr_final_frac of its value
                                    # (SB3's linear_schedule, CleanRL's anneal_lr)
    "lr_final_frac": 0.0,           # the linear schedule's end, a fraction of the initial rates
    "policy_frequency": 2,
    "target_network_frequency": 1,
    "alpha": 0.2,                   # used when autotune is false
    "alpha_init": 1.0,              # autotune's starting alpha (CleanRL, SB3: 1; SB3's "auto_0.1": 0.1)
    "autotune": True,               # target entropy -|A|
    "updates_per_step": 1,          # gradient updates per vector step (CleanRL: 1)
    "action_prior_l2": 0.0,         # the actor's loss + this x |deterministic action|^2 (normalised to
                                    # [-1, 1]): a pull towards the middle of the range (SAC-MPC's
                                    # correction action: no correction); 0: CleanRL's loss
    "update_lag": 0,                # 0: act after the previous step's updates (CleanRL); 1: those updates
                                    # run while the envs step, the actor acting one vector step behind
    "log_every": 1000,              # vector steps
    "checkpoint_every": 5000,       # vector steps; 0: none
    "eval_every": 5000,             # transitions; 0: none
}

DEFAULTS = {"run": RUN_DEFAULTS, "sac": SAC_DEFAULTS}


class ConfigError(ValueError):
    pass


def _typed(value, default, where: str):
    t = type(default)
    if t is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false", "1", "0", "yes", "no"):
            return value.lower() in ("true", "1", "yes")
    elif t is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, str):
            try:
                return int(value.replace("_", ""))
            except ValueError:
                try:
                    f = float(value)
                    if f.is_integer():
                        return int(f)
                except ValueError:
                    pass
    elif t is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if isinstance(value, str):
            try:
                return float(value)
            except ValueError:
                pass
    elif t is str:
        if isinstance(value, str):
            return value
    else:
        return value
    raise ConfigError(f"config: {where} = {value!r}: expected {t.__name__}")


def _find_key(cfg: dict, key: str) -> tuple[str, str]:
    if "." in key:
        sec, k = key.split(".", 1)
        if sec not in cfg or k not in cfg[sec]:
            raise ConfigError(f"config: unknown key {key!r}")
        return sec, k
    hits = [s for s in cfg if key in cfg[s]]
    if len(hits) != 1:
        raise ConfigError(f"config: unknown key {key!r}" if not hits else
                          f"config: key {key!r} is in several sections {hits}: name one")
    return hits[0], key


def load_config(path=None, overrides=(), defaults=None) -> dict:
    """defaults (DEFAULTS unless given; other modules may add sections) <- TOML file <- overrides
    ('section.key=value' strings)."""
    cfg = copy.deepcopy(defaults if defaults is not None else DEFAULTS)
    if path:
        try:
            with open(path, "rb") as f:
                data = tomllib.load(f)
        except (OSError, tomllib.TOMLDecodeError) as e:
            raise ConfigError(f"config: {path}: {e}".replace("\n", " ")) from None
        for sec, table in data.items():
            if sec not in cfg or not isinstance(table, dict):
                raise ConfigError(f"config: {path}: unknown section {sec!r}")
            for k, v in table.items():
                if k not in cfg[sec]:
                    raise ConfigError(f"config: {path}: unknown key '{sec}.{k}'")
                cfg[sec][k] = _typed(v, cfg[sec][k], f"{sec}.{k}")
    for ov in overrides:
        if "=" not in ov:
            raise ConfigError(f"config: --set {ov!r}: expected key=value")
        key, value = ov.split("=", 1)
        sec, k = _find_key(cfg, key.strip())
        cfg[sec][k] = _typed(value.strip(), cfg[sec][k], f"{sec}.{k}")
    return cfg


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    return json.dumps(str(v))


def dump_toml(cfg: dict) -> str:
    lines = []
    for sec, table in cfg.items():
        lines.append(f"[{sec}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        lines.append("")
    return "\n".join(lines)


def git_revision(cwd=SOURCE_DIR) -> str:
    try:
        r = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True,
                           timeout=10)
        return r.stdout.strip() if r.returncode == 0 and r.stdout.strip() else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def run_dir(cfg: dict, create: bool = True) -> pathlib.Path:
    """runs/<name>/ for the config (naming it when the name is empty); with create, writes
    config.toml and run.json unless the folder already has them (a resumed run keeps its own)."""
    run = cfg["run"]
    if not run["name"]:
        run["name"] = f"{run['env']}-s{cfg['sac']['seed']}-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}"
    d = pathlib.Path(run["runs_dir"]) / run["name"]
    if create:
        (d / "checkpoints").mkdir(parents=True, exist_ok=True)
        if not (d / "config.toml").exists():
            (d / "config.toml").write_text(dump_toml(cfg))
            (d / "run.json").write_text(json.dumps(
                {"git_revision": git_revision(), "started_utc": time.strftime(
                    "%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "argv": sys.argv,
                 "pid": os.getpid()}, indent=1) + "\n")
    return d


def lr_scale(cfg: dict, env_steps: int, total_steps: int) -> float:
    """The learning rates' factor at env_steps of total_steps: 1 (constant) or linear to
    lr_final_frac at total_steps."""
    schedule = str(cfg.get("lr_schedule", "constant"))
    if schedule == "constant":
        return 1.0
    if schedule != "linear":
        raise ValueError(f"sac.lr_schedule = {schedule!r}: \"constant\" or \"linear\"")
    final = float(cfg.get("lr_final_frac", 0.0))
    if not 0.0 <= final <= 1.0:
        raise ValueError(f"sac.lr_final_frac = {final}: expected 0 ... 1")
    progress = min(max(env_steps / max(total_steps, 1), 0.0), 1.0)
    return 1.0 - (1.0 - final) * progress
