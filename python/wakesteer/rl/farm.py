"""Training on the farm: SAC-MPC and SAC-RL (paper §2.5-2.6) over the real simulator and controller.

    python -m wakesteer.rl.farm [--config F.toml] [--set key=value ...] [--no-progress]
    (tools/wakesteer train does the same inside a private LCM namespace)

Config: sac.py's [run] and [sac] sections (run.env "sac-mpc" or "sac-rl") plus
  [farm]  the training episodes: WakeFarmVecEnv's settings (env.py).
  [eval]  the paper's evaluation (§3): every sac.eval_every transitions (25 000), the deterministic
          policy at eval.wds_deg (265, 270, 275 deg), ws 10 m/s, TI 7 %, 300 s burn-in, 1000 s,
          against greedy on the same seeds. The policy is exported to the controller's WSPOLICY file
          and run by the controller's C path (mpc-policy / rl-policy), which is what ships.
Results in the run folder (config.py): log.jsonl "eval" lines (mean and per-wd gain, per-turbine
power, V30, the mean |error| of the estimates) and eval/eval_<env steps>.json with the traces (yaw,
power, the MPC's inflow beside the true one); eval/greedy.json and eval/mpc-ideal.json (computed
once per run: the baselines' lines). "train" lines carry v30_rolling_pct: % of turbine 5 s samples
with |yaw| > 30 deg over the last run.v30_window env steps (1000).
"""
from __future__ import annotations

import collections
import copy
import json
import pathlib
import shutil
import sys
import tempfile
import time

import numpy as np

from wakesteer.envs import closed_loop
from wakesteer.rl import config as config_mod
from wakesteer.envs import fields as fieldsmod
from wakesteer.envs import scenarios
from wakesteer.envs import obs as obsmod
from wakesteer.bus import procstat
from wakesteer.bus import signing

FARM_DEFAULTS = {
    "farm": {
        "ws_mps": 10.0,
        "ti": 0.07,
        "wd_min_deg": 260.0,        # per-episode wind direction, uniform in [min, max] ("constant")
        "wd_max_deg": 280.0,
        "scenario": "constant",     # "constant" (one wd per episode) | "wander" (260-280 around 270) |
                                    # a simulator spec | a weighted mix "constant@2;wd-ramp:260:280:300:3900"
                                    # drawn per episode (scenarios.py)
        "episode_s": 3600.0,        # agent control per episode (60 SAC-MPC / 360 SAC-RL steps)
        "burn_in_s": 300.0,         # greedy before the agent acts; no transitions
        "model": "niayifar-jimenez",
        "layout": "row3",           # the farm (--layout: a name row3 | grid4x4 | hornsrev1, 'x,y;...' or a CSV)
        "turbine": "dtu10mw",       # its turbine (--turbine: dtu10mw | v80 | PATH:D=<m>:hub=<m>)
        "yaw_limit_deg": 33.0,
        "sim_workers": 1,           # simulator processes the envs are split over (--env-ids blocks)
        "estimator": "",            # the controller's estimator settings, e.g. "--estimate-filter adaptive
                                    # --estimate-wd all" (closed_loop.ESTIMATOR_FLAGS): what a correction corrects
        "training_fields": fieldsmod.DEFAULT_TRAINING,  # turbulence field ids episodes draw from
                                    # (ids >= 1000: validation and test ids are refused; fields.py)
        "obs_window_s": 0.0,        # observation: rolling means over this many seconds of 5 s
                                    # measurements (obs.py; 5: the latest alone; 0: the decision period)
        "obs_prev_action": False,   # the previous action after the means
        "wd_action": "absolute",    # SAC-MPC's wd: "absolute" (the paper's estimate) or "relative"
        "wd_relative_deg": 5.0,     #   (a correction of up to this many degrees to the measured wd)
        "inflow_action": "estimate",  # SAC-MPC's action: "estimate" (the paper's: the MPC's inflow) or
                                    # "correction" (dwd, dws, dti added to the controller's classical
                                    # estimate from the measurements, mpc-measured's)
        "correction_wd_deg": 3.0,   # "correction": its half ranges
        "correction_ws_mps": 4.0,
        "correction_ti": 0.04,
        "reward_offset": 0.0,       # taken off every reward (0: the paper's absolute power; env.py)
    },
    "eval": {
        "wds_deg": "265,270,275",
        "ws_mps": 10.0,
        "ti": 0.07,
        "burn_in_s": 300.0,
        "duration_s": 1000.0,
        "seed": 500,                # the simulator's seed and field of every case: a validation field
                                    # (fields.py; a test field is refused)
        "traces": True,             # write eval/eval_<steps>.json with the traces
        "baselines": "greedy,mpc-ideal",  # evaluated once per run; the first is the gain's reference
    },
}


def farm_defaults() -> dict:
    d = copy.deepcopy(config_mod.DEFAULTS)
    d["run"].update({"env": "sac-mpc", "num_envs": 30, "total_steps": 500_000, "eval_at_start": True,
                     "eval_episodes": 1})
    d["run"]["v30_window"] = 1000
    d["sac"].update({"eval_every": 25_000, "checkpoint_every": 500, "log_every": 10})
    d.update(copy.deepcopy(FARM_DEFAULTS))
    return d


def load_config(path=None, overrides=()) -> dict:
    cfg = config_mod.load_config(path, overrides, defaults=farm_defaults())
    env = cfg["run"]["env"]
    if env not in ("sac-mpc", "sac-rl"):
        raise config_mod.ConfigError(f"config: run.env = {env!r}: the farm trains 'sac-mpc' or 'sac-rl'")
    f, e = cfg["farm"], cfg["eval"]
    if f["wd_action"] not in ("absolute", "relative"):
        raise config_mod.ConfigError(f"config: farm.wd_action = {f['wd_action']!r}: 'absolute' or 'relative'")
    if not 0.0 < f["wd_relative_deg"] <= 45.0:
        raise config_mod.ConfigError("config: farm.wd_relative_deg must be in (0, 45]")
    if f["inflow_action"] not in ("estimate", "correction"):
        raise config_mod.ConfigError(f"config: farm.inflow_action = {f['inflow_action']!r}: 'estimate' or 'correction'")
    try:
        correction_ranges(cfg)
    except ValueError as err:
        raise config_mod.ConfigError(f"config: farm.correction_*: {err}") from None
    try:
        scenarios.parse_mix(f["scenario"])
    except ValueError as err:
        raise config_mod.ConfigError(f"config: farm.scenario: {err}") from None
    try:
        closed_loop.farm_turbines(f["layout"], f["turbine"])
    except closed_loop.FarmError as err:
        raise config_mod.ConfigError(f"config: farm.{err.flag}: {err.reason}") from None
    if not f["wd_min_deg"] <= f["wd_max_deg"]:
        raise config_mod.ConfigError("config: farm.wd_min_deg > farm.wd_max_deg")
    try:
        closed_loop.estimator_args_from_text(f["estimator"])
    except ValueError as err:
        raise config_mod.ConfigError(f"config: farm.estimator: {err}") from None
    try:
        check_fields(cfg)
    except ValueError as err:
        raise config_mod.ConfigError(f"config: {err}") from None
    try:
        wds = eval_wds(cfg)
    except ValueError:
        raise config_mod.ConfigError(f"config: eval.wds_deg = {e['wds_deg']!r}: comma-separated degrees") from None
    if not wds or not all(0 <= w < 360 for w in wds):
        raise config_mod.ConfigError(f"config: eval.wds_deg = {e['wds_deg']!r}: 1 or more directions in [0, 360)")
    for b in baselines(cfg):
        if b not in ("greedy", "mpc-ideal"):
            raise config_mod.ConfigError(f"config: eval.baselines: {b!r} (known: greedy, mpc-ideal)")
    if not 1 <= cfg["run"]["num_envs"] <= 256:
        raise config_mod.ConfigError("config: run.num_envs must be in 1 .. 256")
    if not 1 <= f["sim_workers"] <= cfg["run"]["num_envs"]:
        raise config_mod.ConfigError(f"config: farm.sim_workers = {f['sim_workers']}: 1 .. run.num_envs "
                                     f"({cfg['run']['num_envs']})")
    return cfg


def eval_wds(cfg) -> list:
    return [float(w) for w in str(cfg["eval"]["wds_deg"]).split(",") if w.strip()]


def baselines(cfg) -> list:
    return [b.strip() for b in str(cfg["eval"]["baselines"]).split(",") if b.strip()]


def make_vec_env(cfg: dict):
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    f = cfg["farm"]
    return WakeFarmVecEnv(int(cfg["run"]["num_envs"]), cfg["run"]["env"], ws_mps=f["ws_mps"], ti=f["ti"],
                          wd_range_deg=(f["wd_min_deg"], f["wd_max_deg"]), scenario=f["scenario"],
                          episode_s=f["episode_s"], burn_in_s=f["burn_in_s"], model=f["model"],
                          yaw_limit_deg=f["yaw_limit_deg"], sim_workers=f["sim_workers"],
                          obs_window_s=obs_window_s(cfg), obs_prev_action=f["obs_prev_action"],
                          wd_action=f["wd_action"], wd_relative_deg=f["wd_relative_deg"],
                          inflow_action=f["inflow_action"], correction_ranges=correction_ranges(cfg),
                          reward_offset=f["reward_offset"], layout=f["layout"], turbine=f["turbine"],
                          training_fields=f["training_fields"], estimator=f["estimator"])


def check_fields(cfg: dict) -> None:
    """ValueError unless the training draws training fields only and evaluates on no test field."""
    fieldsmod.check_training(fieldsmod.parse(cfg["farm"]["training_fields"]), "farm.training_fields")
    fieldsmod.check_selection([int(cfg["eval"]["seed"])], "eval.seed")


def obs_window_s(cfg: dict) -> float:
    """farm.obs_window_s, 0 read as the mode's decision period (60 s SAC-MPC, 10 s SAC-RL)."""
    from wakesteer.envs.farm_env import MODES
    w = float(cfg["farm"]["obs_window_s"])
    return MODES[cfg["run"]["env"]][1] if w == 0 else w


def correction_ranges(cfg: dict) -> dict:
    """The "correction" action's ranges from farm.correction_* (ValueError if out of bounds)."""
    f = cfg["farm"]
    return obsmod.check_correction_ranges({
        "wd_deg": (-float(f["correction_wd_deg"]), float(f["correction_wd_deg"])),
        "ws_mps": (-float(f["correction_ws_mps"]), float(f["correction_ws_mps"])),
        "ti": (-float(f["correction_ti"]), float(f["correction_ti"]))})


def correction_of(cfg: dict):
    """The correction ranges when farm.inflow_action is "correction" (SAC-MPC), else None."""
    if cfg["run"]["env"] != "sac-mpc" or cfg["farm"]["inflow_action"] != "correction":
        return None
    return correction_ranges(cfg)


def wd_relative_deg(cfg: dict):
    """The relative wd action's half range when farm.wd_action is "relative", else None."""
    f = cfg["farm"]
    return float(f["wd_relative_deg"]) if f["wd_action"] == "relative" else None


def obs_layout(cfg: dict, n_turbines: int) -> dict:
    """The observation's layout for the policy file: window steps, previous action size, tag."""
    from wakesteer.envs.farm_env import DT_S
    k = obsmod.window_steps_of(obs_window_s(cfg), DT_S)
    prev = bool(cfg["farm"]["obs_prev_action"])
    act_dim = 3 if cfg["run"]["env"] == "sac-mpc" else n_turbines
    return {"window_steps": k, "prev_action_dim": act_dim if prev else 0, "tag": obsmod.obs_tag(k, prev, DT_S)}


def export_policy(actor, mode: str, outdir, label: str = "", yaw_limit_deg: float = 33.0,
                  c_source: bool = True, n_turbines=None, layout: dict | None = None,
                  wd_relative_deg: float | None = None, correction: dict | None = None) -> dict:
    """The actor as the controller runs it: raw-observation WSPOLICY (obs.py's normalisation in
    the file, the observation's layout in its obs_tag: `layout` as obs_layout gives it, by default
    the single sample), the SAC-MPC inflow ranges or the SAC-RL yaw limit; plus TorchScript and C
    source."""
    from wakesteer.rl import export
    layout = layout or {"window_steps": 1, "prev_action_dim": 0, "tag": obsmod.OBS_TAG}
    prev = int(layout["prev_action_dim"])
    n = n_turbines or (actor.fc1.in_features - prev) // obsmod.OBS_PER_TURBINE
    off, scale = obsmod.obs_offset_scale(n, prev)
    r = obsmod.INFLOW_RANGES
    kw = dict(obs_offset=off, obs_scale=scale, obs_input="raw", obs_tag=layout["tag"], label=label[:63],
              yaw_limit_deg=yaw_limit_deg, c_source=c_source)
    if mode == "sac-mpc":
        tag, wd = export.TAG_MPC_ESTIMATE, r["wd_deg"]
        ws, ti = r["ws_mps"], r["ti"]
        if wd_relative_deg:
            tag, wd = export.TAG_MPC_ESTIMATE_DWD, (-float(wd_relative_deg), float(wd_relative_deg))
        if correction:  # (dwd, dws, dti) on these ranges, added to the controller's classical estimate
            tag, wd, ws, ti = export.TAG_MPC_CORRECTION, correction["wd_deg"], correction["ws_mps"], correction["ti"]
        return export.export_actor(actor, outdir, action_tag=tag, wd=wd, ws=ws, ti=ti, **kw)
    return export.export_actor(actor, outdir, action_tag=export.TAG_RL_DIRECT, **kw)


POLICY_CONTROLLER = {"sac-mpc": "mpc-policy", "sac-rl": "rl-policy"}


def _summary(res: dict, base: dict) -> dict:
    g = closed_loop.gains_over(res, base)
    return {"gain_mean_pct": g["mean_pct"], "gain_pct": g["per_wd_pct"],
            "farm_power_w": {f"{c['wd_deg']:g}": c["mean_farm_power_w"] for c in res["cases"]},
            "turbine_power_w": {f"{c['wd_deg']:g}": c["mean_turbine_power_w"] for c in res["cases"]},
            "v30_pct": float(np.mean([c["v30_pct"] for c in res["cases"]])),
            "yaw_deg_max_abs": max(c["yaw_deg_max_abs"] for c in res["cases"]),
            "deadline_misses": sum(c["deadline_misses"] for c in res["cases"])}


def _estimate_errors(res: dict) -> dict:
    """Mean |estimate - truth| of the MPC's inflow over the solves (SAC-MPC), per quantity."""
    err = {"wd_deg": [], "ws_mps": [], "ti": []}
    for c in res["cases"]:
        for s in c.get("mpc_inflow", []):
            if s["true"] is None:
                continue
            ws, wd, ti = s["true"]
            err["ws_mps"].append(abs(s["ws_mps"] - ws))
            err["wd_deg"].append(abs(s["wd_deg"] - wd))
            err["ti"].append(abs(s["ti"] - ti))
    return {k: (float(np.mean(v)) if v else None) for k, v in err.items()}


def farm_kwargs(cfg: dict) -> dict:
    """run_cases' layout / turbine of the config's farm ("" for the paper's defaults, so that the
    processes' command lines and the cached baselines of earlier runs stay as they were)."""
    f = cfg["farm"]
    return {"layout": "" if f["layout"] == "row3" else f["layout"],
            "turbine": "" if f["turbine"] == "dtu10mw" else f["turbine"]}


def evaluate_baseline(cfg: dict, controller: str, run_dir=None) -> dict:
    """A baseline at the eval cases, cached in run_dir/eval/<controller>.json (same settings)."""
    e = cfg["eval"]
    settings = {"wds_deg": eval_wds(cfg), "ws_mps": e["ws_mps"], "ti": e["ti"], "seed": e["seed"],
                "burn_in_s": e["burn_in_s"], "duration_s": e["duration_s"], "model": cfg["farm"]["model"],
                **{k: v for k, v in farm_kwargs(cfg).items() if v}}
    path = pathlib.Path(run_dir) / "eval" / f"{controller}.json" if run_dir else None
    if path and path.is_file():
        cached = json.loads(path.read_text())
        if cached.get("settings") == settings:
            return cached["result"]
    res = closed_loop.run_cases(controller, settings["wds_deg"], ws_mps=e["ws_mps"], ti=e["ti"], seed=e["seed"],
                                burn_in_s=e["burn_in_s"], duration_s=e["duration_s"], model=settings["model"],
                                traces=bool(e["traces"]), tool="wakesteer train", **farm_kwargs(cfg))
    if path:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps({"settings": settings, "result": res}) + "\n")
        tmp.replace(path)
    return res


def evaluate_policy(cfg: dict, actor, outdir, label: str = "") -> dict:
    """The deterministic policy through the controller's C path at the eval cases."""
    e = cfg["eval"]
    mode = cfg["run"]["env"]
    info = export_trained(actor, cfg, outdir, label=label, c_source=False)
    return closed_loop.run_cases(POLICY_CONTROLLER[mode], eval_wds(cfg), ws_mps=e["ws_mps"], ti=e["ti"],
                                 seed=e["seed"], burn_in_s=e["burn_in_s"], duration_s=e["duration_s"],
                                 model=cfg["farm"]["model"], policy=info["policy_bin"], traces=bool(e["traces"]),
                                 controller_args=closed_loop.estimator_args_from_text(cfg["farm"]["estimator"]),
                                 tool="wakesteer train", **farm_kwargs(cfg))


def export_trained(actor, cfg: dict, outdir, label: str = "", c_source: bool = True) -> dict:
    """export_policy with everything a training's config says: its mode, yaw limit, turbine
    count, observation layout and wd action."""
    n = closed_loop_turbines(actor, cfg)
    return export_policy(actor, cfg["run"]["env"], outdir, label=label, yaw_limit_deg=cfg["farm"]["yaw_limit_deg"],
                         c_source=c_source, n_turbines=n, layout=obs_layout(cfg, n),
                         wd_relative_deg=wd_relative_deg(cfg), correction=correction_of(cfg))


def closed_loop_turbines(actor, cfg: dict) -> int:
    """The farm's turbine count from the actor's input size and the configured layout."""
    prev = bool(cfg["farm"]["obs_prev_action"])
    d = actor.fc1.in_features
    if cfg["run"]["env"] == "sac-mpc":
        return (d - (3 if prev else 0)) // obsmod.OBS_PER_TURBINE
    return d // (obsmod.OBS_PER_TURBINE + (1 if prev else 0))


def keep_policy(policy_bin: pathlib.Path, actor, eval_dir: pathlib.Path, env_steps: int) -> pathlib.Path:
    """The evaluated policy kept beside its evaluation, a few hundred kB each: its policy file
    (eval/policy_<steps>.bin) and the actor's weights (eval/actor_<steps>.pt, a state dict), so
    that any evaluated policy can be run, selected or shipped later."""
    import torch
    eval_dir.mkdir(parents=True, exist_ok=True)
    out = eval_dir / f"policy_{env_steps:09d}.bin"
    for path, write in ((eval_dir / f"actor_{env_steps:09d}.pt", lambda t: torch.save(actor.state_dict(), t)),
                        (out, lambda t: shutil.copyfile(policy_bin, t))):
        tmp = path.with_suffix(".tmp")
        write(tmp)
        tmp.replace(path)
    return out


def make_evaluate(cfg: dict, run_dir, logger):
    """(agent, state) -> mean gain over greedy [%]; logs an "eval" line and writes the traces."""
    run_dir = pathlib.Path(run_dir)
    names = baselines(cfg)
    base = {b: evaluate_baseline(cfg, b, run_dir) for b in names}
    ref = base[names[0]]
    for b in names[1:]:
        logger({"type": "baseline", "controller": b, **_summary(base[b], ref)})

    def evaluate(agent, state) -> float:
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="wakesteer-eval-") as tmp:
            res = evaluate_policy(cfg, agent.actor, tmp, label=f"{cfg['run']['name']} step {state.env_steps}")
            kept = keep_policy(pathlib.Path(tmp) / "policy.bin", agent.actor, run_dir / "eval", state.env_steps)
        agent.actor.to(agent.device).train()
        s = _summary(res, ref)
        res["policy"] = str(kept)
        rec = {"type": "eval_detail", "env_steps": state.env_steps, "controller": res["controller"], **s,
               "estimate_abs_error": _estimate_errors(res), "eval_wall_s": round(time.perf_counter() - t0, 2)}
        logger(rec)
        if cfg["eval"]["traces"]:
            out = run_dir / "eval" / f"eval_{state.env_steps:09d}.json"
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp_path = out.with_suffix(".tmp")
            tmp_path.write_text(json.dumps({**rec, "result": res}) + "\n")
            tmp_path.replace(out)
        return s["gain_mean_pct"]

    return evaluate


class RollingV30:
    """V30 over the last `window` env steps: % of turbine 5 s samples with |yaw| > 30 deg (the
    env's infos v30_count / turbine_samples; a finished env's step is in infos["final_info"])."""

    def __init__(self, window: int = 1000):
        self.window = collections.deque(maxlen=int(window))
        self.count = 0
        self.samples = 0

    def _add(self, c: int, n: int) -> None:
        if len(self.window) == self.window.maxlen:
            oc, on = self.window[0]
            self.count -= oc
            self.samples -= on
        self.window.append((c, n))
        self.count += c
        self.samples += n

    def __call__(self, infos: dict) -> dict:
        for src in (infos, infos.get("final_info") or {}):
            if "v30_count" not in src:
                continue
            mask = src.get("_v30_count", np.ones(len(src["v30_count"]), bool))
            for c, n, m in zip(src["v30_count"], src["turbine_samples"], mask):
                if m:
                    self._add(int(c), int(n))
        return {"v30_rolling_pct": 100.0 * self.count / self.samples if self.samples else 0.0,
                "v30_window_steps": len(self.window)}


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="wakesteer train", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", help="TOML file (python/wakesteer/rl/configs/sac-mpc.toml, sac-rl.toml)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override, e.g. run.total_steps=50000")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--no-resume", action="store_true", help="ignore the run folder's checkpoints")
    signing.add_key_argument(ap)
    a = ap.parse_args(argv)
    signing.use_key_argument(ap, a)
    from wakesteer.rl.training import run_training  # after the arguments: --help answers without loading torch
    try:
        cfg = load_config(a.config, a.set)
    except config_mod.ConfigError as e:
        print(str(e), file=sys.stderr)
        return 2
    try:
        s = run_training(cfg, make_vec_env, progress=not a.no_progress, resume=not a.no_resume,
                         make_evaluate=make_evaluate, step_hook=RollingV30(cfg["run"]["v30_window"]),
                         postfix="gain%", wall_hook=procstat.wall_record)
    except SystemExit as e:  # a process died / a timeout in the evaluation: one line, exit 1
        print(str(e), file=sys.stderr)
        return 1
    s.pop("agent")
    print(json.dumps(s))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
