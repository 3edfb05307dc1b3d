#!/usr/bin/env python3
"""bench train: the trainer's speed with the real simulator and controller processes (one JSON line).

For SAC-MPC and SAC-RL: a real stretch of training with the shipped configs (30 envs, batch 256,
2 x 256 networks, their updates a vector step and update_lag) — a warm-up of random actions
(stepping alone), then steps with gradient updates (overlapping the step when update_lag is 1),
then one evaluation (the paper's three 1000 s cases through the controller's C path) — and the
projected wall time of the paper's 500 k-step run from the measured rates:
    learning_starts x t_stepping + (500 k - learning_starts) x t_with_updates
    + (500 k / eval_every + 1) x t_eval + the baselines once.
Keys per mode: env_steps_per_s_<mode> (with updates), env_steps_per_s_stepping_<mode>,
updates_per_s_<mode> (the learner's own rate), cpu_ms_per_transition_<mode> (simulator,
controller, trainer), peak_rss_mb_<mode> (each process), projected_500k_s_<mode>; the profile:
wall seconds in the env's step, in the updates, in action selection, in the evaluation; CPU
seconds of each process and the cores they kept busy.
The simulator's pooled turbulence boxes (built once a process) are built before the timing starts.
--sim-workers 1,2 compares simulator worker counts instead (farm.sim_workers: the envs split over
that many wakesteer-sim processes), stepping with and without updates, no evaluation.
Runs inside an LCM namespace (tools/wakesteer bench train makes one).
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import tempfile
import time

from wakesteer.rl.config import CONFIG_DIR

REPO = pathlib.Path(__file__).resolve().parents[3]


class TimedEnv:
    """Forwards to a vector env, adding up the wall time of step()."""

    def __init__(self, env):
        self.env, self.step_s = env, 0.0

    def __getattr__(self, k):
        return getattr(self.env, k)

    def step(self, actions):
        t = time.perf_counter()
        out = self.env.step(actions)
        self.step_s += time.perf_counter() - t
        return out


def bench_mode(mode: str, warm: int, learn: int, num_envs: int, total: int, overrides=(), evaluate: bool = True) -> dict:
    import torch

    from wakesteer.rl import farm, loop, sac
    from wakesteer.bus import procstat
    _cpu_s = procstat.cpu_s
    cfg = farm.load_config(CONFIG_DIR / f"{mode}.toml",
                           [f"run.num_envs={num_envs}", f"sac.learning_starts={warm}", *overrides])
    cfg_shipped = farm.load_config(CONFIG_DIR / f"{mode}.toml", list(overrides))
    sc = cfg["sac"]
    torch.set_num_threads(int(cfg["run"]["torch_threads"]))
    sac.seed_everything(int(sc["seed"]))
    env = farm.make_vec_env(cfg)
    try:
        obs_dim = env.single_observation_space.shape[0]
        act_dim = env.single_action_space.shape[0]
        agent = sac.Agent(obs_dim, act_dim, env.single_action_space.low, env.single_action_space.high, sc)
        t_upd = [0.0]
        upd = agent.update

        def timed_update(batch):
            t = time.perf_counter()
            r = upd(batch)
            t_upd[0] += time.perf_counter() - t
            return r
        agent.update = timed_update
        act = agent.act
        t_act = [0.0]

        def timed_act(o, deterministic=False):
            t = time.perf_counter()
            r = act(o, deterministic)
            t_act[0] += time.perf_counter() - t
            return r
        agent.act = timed_act
        rb = sac.ReplayBuffer(obs_dim, act_dim, int(sc["buffer_size"]), seed=1)
        tenv = TimedEnv(env)
        pids = {name: proc.pid for name, proc, _ in env._procs}
        env.reset(seed=12345)  # builds the simulator's pooled turbulence boxes (once a process) before timing
        # CPU counted from here, as the wall time is: the reset's box building is neither (it made
        # cores_busy read 3.7 on 2 cores).
        cpu0 = {k: _cpu_s(p) for k, p in pids.items()}
        me0 = time.process_time()
        state = loop.TrainState(1)
        t0 = time.perf_counter()
        state = loop.train(tenv, agent, rb, sc, warm, state)        # random actions, no updates
        t_warm = time.perf_counter() - t0
        steps_warm = state.env_steps
        step_s_warm = tenv.step_s
        t1 = time.perf_counter()
        state = loop.train(tenv, agent, rb, sc, warm + learn, state)  # with one update per vector step
        t_learn = time.perf_counter() - t1
        steps_learn = state.env_steps - steps_warm
        cpu = {k: _cpu_s(p) - cpu0[k] for k, p in pids.items()}
        me = time.process_time() - me0
        n_updates = agent.n_updates
        memory = procstat.peak_rss_of_run(env)
    finally:
        env.close()
    per_warm = t_warm / steps_warm
    per_learn = t_learn / steps_learn
    if not evaluate:  # stepping and updates only (the simulator-worker comparison)
        return {"env_steps_per_s": steps_learn / t_learn, "env_steps_per_s_warmup": steps_warm / t_warm,
                "updates_per_s": n_updates / t_upd[0] if t_upd[0] else None, "updates": n_updates,
                "profile": {"steps_measured": steps_warm + steps_learn, "wall_s": t_warm + t_learn,
                            "env_step_s": tenv.step_s, "env_step_s_warmup": step_s_warm, "update_s": t_upd[0],
                            "act_s": t_act[0], "cpu_s": {**cpu, "trainer": me}}}
    # The evaluation (its own simulator and controller processes) and the baselines.
    with tempfile.TemporaryDirectory(prefix="wakesteer-bench-") as d:
        t2 = time.perf_counter()
        for b in farm.baselines(cfg):
            farm.evaluate_baseline(cfg, b, None)
        t_base = time.perf_counter() - t2
        t3 = time.perf_counter()
        farm.evaluate_policy(cfg, agent.actor, d, label="bench")
        t_eval = time.perf_counter() - t3
    n_evals = total // int(sc["eval_every"]) + 1
    # The shipped run: its own warm-up (learning_starts) at the random-action rate, the rest at the
    # measured rate with updates, its evaluations and the baselines once.
    warm_run = min(int(cfg_shipped["sac"]["learning_starts"]), total)
    projected = warm_run * per_warm + (total - warm_run) * per_learn + n_evals * t_eval + t_base
    transitions = steps_warm + steps_learn
    cpu_all = {**cpu, "trainer": me}
    return {
        "env_steps_per_s": steps_learn / t_learn,           # with updates (the run's steady state)
        "env_steps_per_s_stepping": steps_warm / t_warm,    # random actions, no updates
        "updates_per_s": n_updates / t_upd[0] if t_upd[0] else None,  # the learner's own rate
        "updates": n_updates,
        "projected_500k_s": projected,
        "cpu_ms_per_transition": {k: round(1e3 * v / transitions, 3) for k, v in cpu_all.items()},
        **memory,
        "profile": {
            "steps_measured": transitions, "steps_stepping": steps_warm, "steps_with_updates": steps_learn,
            "update_lag": int(sc["update_lag"]), "updates_per_step": int(sc["updates_per_step"]),
            "wall_s": t_warm + t_learn,
            "env_step_s": tenv.step_s, "env_step_s_warmup": step_s_warm,
            "update_s": t_upd[0], "act_s": t_act[0],
            "eval_s_each": t_eval, "evals_in_500k": n_evals, "baselines_s": t_base,
            "cpu_s": cpu_all, "cores_busy": round(sum(cpu_all.values()) / (t_warm + t_learn), 2),
        },
    }


def compare_workers(a, workers: list) -> dict:
    """Each mode at each worker count, the counts alternating round by round (so that load from
    elsewhere on the machine falls on all of them alike); medians and their ratios to workers[0]."""
    import statistics
    out = {"benchmark": "train-sim-workers", "num_envs": a.envs, "machine_cpus": os.cpu_count(),
           "overrides": a.set, "sim_workers": workers, "rounds": a.repeat, "warmup": a.warmup, "learn": a.learn}
    for mode in [m.strip() for m in a.modes.split(",")]:
        runs = {w: [] for w in workers}
        for _ in range(a.repeat):
            for w in workers:
                runs[w].append(bench_mode(mode, a.warmup, a.learn, a.envs, a.total,
                                          [*a.set, f"farm.sim_workers={w}"], evaluate=False))
        key = mode.replace("-", "_")
        med = {w: {"env_steps_per_s_stepping": statistics.median(r["env_steps_per_s_warmup"] for r in rs),
                   "env_steps_per_s_with_updates": statistics.median(r["env_steps_per_s"] for r in rs)}
               for w, rs in runs.items()}
        base = med[workers[0]]
        out[key] = {
            str(w): {**{k: round(v, 1) for k, v in m.items()},
                     "speedup_stepping": round(m["env_steps_per_s_stepping"] / base["env_steps_per_s_stepping"], 3),
                     "speedup_with_updates": round(m["env_steps_per_s_with_updates"] /
                                                   base["env_steps_per_s_with_updates"], 3),
                     "runs": runs[w]}
            for w, m in med.items()}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer bench train", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--envs", type=int, default=30, help="farms in the vector env (default 30)")
    ap.add_argument("--warmup", type=int, default=1500, help="transitions of random actions (default 1500)")
    ap.add_argument("--learn", type=int, default=4500, help="transitions with updates (default 4500)")
    ap.add_argument("--modes", default="sac-mpc,sac-rl", help="comma-separated: sac-mpc, sac-rl (default both)")
    ap.add_argument("--total", type=int, default=500_000, help="the run to project (default 500 k)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="config override, e.g. sac.updates_per_step=1 (the paper's ratio)")
    ap.add_argument("--sim-workers", metavar="N,M,...",
                    help="compare simulator worker counts (e.g. 1,2; farm.sim_workers), stepping and updates "
                         "only (no evaluation), alternating --repeat times; the speed-ups over the first")
    ap.add_argument("--repeat", type=int, default=1, help="rounds of --sim-workers (default 1; medians)")
    a = ap.parse_args(argv)
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        ap.error("no private LCM URL: run it as `tools/wakesteer bench train`")
    if a.warmup < a.envs or a.learn < a.envs:
        ap.error("--warmup and --learn must each be at least --envs transitions")
    if not 1 <= a.repeat <= 20:
        ap.error("--repeat must be in 1 .. 20")
    if a.sim_workers is not None:
        try:
            workers = [int(w) for w in a.sim_workers.split(",")]
        except ValueError:
            ap.error(f"--sim-workers {a.sim_workers!r}: comma-separated whole numbers")
        if not workers or not all(1 <= w <= a.envs for w in workers):
            ap.error(f"--sim-workers {a.sim_workers!r}: each in 1 .. --envs ({a.envs})")
        print(json.dumps(compare_workers(a, workers)))
        return 0
    out = {"benchmark": "train", "num_envs": a.envs, "machine_cpus": os.cpu_count(), "overrides": a.set}
    for mode in a.modes.split(","):
        r = bench_mode(mode.strip(), a.warmup, a.learn, a.envs, a.total, a.set)
        key = mode.strip().replace("-", "_")
        out[f"env_steps_per_s_{key}"] = round(r["env_steps_per_s"], 1)
        out[f"env_steps_per_s_stepping_{key}"] = round(r["env_steps_per_s_stepping"], 1)
        out[f"projected_500k_s_{key}"] = round(r["projected_500k_s"], 0)
        out[f"updates_per_s_{key}"] = round(r["updates_per_s"], 1) if r["updates_per_s"] else None
        out[f"cpu_ms_per_transition_{key}"] = r["cpu_ms_per_transition"]
        out[f"peak_rss_mb_{key}"] = r["peak_rss_mb"]
        out[f"detail_{key}"] = r
    ups = [out[k] for k in out if k.startswith("updates_per_s_") and out[k]]
    out["updates_per_s"] = round(min(ups), 1) if ups else None
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
