#!/usr/bin/env python3
"""SAC learning check on Gymnasium's Pendulum-v1 (random play about -1200; a working SAC passes
-400 within 15 k steps). Trains with the trainer's defaults (seeded), then evaluates the
deterministic policy over 10 episodes and prints one JSON line:
  {"final_eval_return": ..., "passed": ..., "steps_per_s": ..., "updates_per_s": ..., ...}
Usage: python/wakesteer/bench/sac_pendulum.py [--steps 15000] [--seed 1] [--threads 1] [--set k=v ...]"""
import argparse
import json
import pathlib
import tempfile

from wakesteer.rl import config, sac, training

REPO_ROOT = pathlib.Path(__file__).resolve().parents[3]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=15000, help="training transitions (default 15000)")
    ap.add_argument("--seed", type=int, default=1, help="SAC's seed; the evaluation uses seed + 20000 (default 1)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (run.torch_threads, default 1)")
    ap.add_argument("--eval-episodes", type=int, default=10, help="episodes of the final evaluation (default 10)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="config override, e.g. sac.lr=1e-3 (repeatable)")
    ap.add_argument("--progress", action="store_true", help="show a progress bar")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cfg = config.load_config(None, [
            f"run.total_steps={a.steps}", f"sac.seed={a.seed}", f"run.torch_threads={a.threads}",
            f"run.runs_dir={tmp}", "run.name=bench", "sac.checkpoint_every=0",
            "sac.eval_every=5000", "run.eval_episodes=3", *a.set])
        s = training.run_training(cfg, training.make_pendulum_vec_env, training.pendulum_env_fn(), a.progress)
        evals = [json.loads(line) for line in open(pathlib.Path(s["run_dir"]) / "log.jsonl")
                 if '"eval"' in line]
    ret = sac.evaluate(s["agent"], training.pendulum_env_fn(), a.eval_episodes, seed=a.seed + 20_000)
    print(json.dumps({"bench": "sac_pendulum", "env_steps": s["env_steps"], "seed": a.seed,
                      "final_eval_return": round(ret, 1), "passed": ret > -400,
                      "eval_curve": [[e["env_steps"], round(e["eval_return"], 1)] for e in evals],
                      "steps_per_s": round(s["steps_per_s"], 1),
                      "updates_per_s": round(s["updates_per_s"], 1), "wall_s": round(s["wall_s"], 1),
                      "torch_threads": a.threads}))
    return 0 if ret > -400 else 1


if __name__ == "__main__":
    raise SystemExit(main())
