"""Model selection on validation seeds: which of a training's evaluated policies to ship.

A training keeps every evaluated policy beside its evaluation (eval/actor_<steps>.pt and
eval/policy_<steps>.bin, python/wakesteer/rl/farm.py keep_policy). On the paper's directions a policy's gain
moves by one to two points from one evaluation to the next, most of it at 270 deg, where +gamma and
-gamma are equally good and a small change of the estimate flips the plan. The final checkpoint is
then a draw among them. Selection runs the candidates from the second half of the training on
simulator seeds that neither the training's evaluations (seed 1) nor the held-out cases (seeds 2
and 3) nor the unseen-seed check (4, 5, 6) use, and keeps the one with the largest gain over greedy
on the summed farm power of those validation cases. The protocol's numbers are then measured on
the selected policy as on any other: the selection never sees them.
"""
from __future__ import annotations

import json
import pathlib
import re

CANDIDATE = re.compile(r"actor_(\d{9})\.pt$")


def candidates(run_dir: pathlib.Path, from_steps: int) -> list:
    """[(env_steps, actor_path, policy_path)] of the kept evaluated policies at >= from_steps."""
    out = []
    for actor in sorted((run_dir / "eval").glob("actor_*.pt")):
        m = CANDIDATE.search(actor.name)
        policy = actor.with_name(actor.name.replace("actor_", "policy_").replace(".pt", ".bin"))
        if m and int(m.group(1)) >= from_steps and policy.is_file():
            out.append((int(m.group(1)), actor, policy))
    return out


def farm_power_w(result: dict) -> float:
    return sum(c["mean_farm_power_w"] for c in result["cases"])


def select(algo: str, run_dir: pathlib.Path, cache_path: pathlib.Path, cfg: dict, seeds: list,
           greedy_of, from_steps: int) -> dict | None:
    """The candidate with the largest validation gain, with every candidate's gain; None when the
    run kept no policy from from_steps on. greedy_of(seed) -> greedy's result on the paper's
    directions at that seed. Each candidate's runs are cached in cache_path (keyed by its steps and
    the seeds), so a repeated call costs only the new candidates."""
    from wakesteer.envs import closed_loop
    from wakesteer.rl import farm
    found = candidates(run_dir, from_steps)
    if not found:
        return None
    cache = json.loads(cache_path.read_text()) if cache_path.is_file() else {}
    key = ",".join(map(str, seeds))
    if cache.get("seeds") != key:
        cache = {"seeds": key, "gain_pct": {}}
    e = cfg["eval"]
    greedy_w = sum(farm_power_w(greedy_of(s)) for s in seeds)
    for steps, _, policy in found:
        if str(steps) in cache["gain_pct"]:
            continue
        total = 0.0
        for s in seeds:
            r = closed_loop.run_cases(farm.POLICY_CONTROLLER[algo], farm.eval_wds(cfg), ws_mps=e["ws_mps"], ti=e["ti"],
                                      seed=s, burn_in_s=e["burn_in_s"], duration_s=e["duration_s"],
                                      model=cfg["farm"]["model"], policy=str(policy), tool="wakesteer reproduce",
                                      controller_args=closed_loop.estimator_args_from_text(cfg["farm"]["estimator"]),
                                      **farm.farm_kwargs(cfg))
            total += farm_power_w(r)
        cache["gain_pct"][str(steps)] = 100.0 * (total / greedy_w - 1.0)
        cache_path.parent.mkdir(parents=True, exist_ok=True)
        cache_path.write_text(json.dumps(cache, indent=1) + "\n")
    gains = {steps: cache["gain_pct"][str(steps)] for steps, _, _ in found}
    best = max(gains, key=lambda k: (gains[k], k))  # ties: the later policy
    actor = next(a for steps, a, _ in found if steps == best)
    return {"env_steps": best, "actor": str(actor), "validation_seeds": list(seeds),
            "validation_wds_deg": farm.eval_wds(cfg), "validation_gain_pct": gains[best],
            "candidates_gain_pct": {str(k): round(v, 3) for k, v in sorted(gains.items())}}
