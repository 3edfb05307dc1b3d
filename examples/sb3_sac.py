"""Stable-Baselines3's SAC on WakeSteer's farm: the environment is a plain Gymnasium env.

    pip install .[test]                      # the package, SB3 and PettingZoo (tools/wakesteer setup does it)
    python examples/sb3_sac.py --steps 20000 # SAC-MPC: the action is the MPC's inflow estimate

`gymnasium.make("WakeSteer/Farm-v0")` starts the package's own simulator and controller (in a
private network namespace it makes, unless LCM_DEFAULT_URL names a private one) and stops them on
close(). At the end the deterministic policy flies one episode and the mean farm power is printed
as one JSON line.
"""
from __future__ import annotations

import argparse
import json

import gymnasium as gym
import numpy as np
from stable_baselines3 import SAC

import wakesteer  # registers WakeSteer/Farm-v0 and WakeSteer/FarmYaw-v0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--env", default="WakeSteer/Farm-v0", choices=wakesteer.ENV_IDS,
                    help="the registered env: Farm-v0 (SAC-MPC, the default) or FarmYaw-v0 (SAC-RL)")
    ap.add_argument("--steps", type=int, default=20000, help="agent steps (SAC-MPC: one a minute of farm time)")
    ap.add_argument("--episode-s", type=float, default=3600.0, help="farm seconds an episode")
    ap.add_argument("--seed", type=int, default=1, help="SB3's and the env's seed (default 1)")
    ap.add_argument("--save", default="", help="where to save the model (SB3's zip); nothing when empty")
    a = ap.parse_args()

    env = gym.make(a.env, episode_s=a.episode_s)
    model = SAC("MlpPolicy", env, seed=a.seed, learning_starts=min(1000, a.steps // 2), verbose=0)
    model.learn(total_timesteps=a.steps)
    if a.save:
        model.save(a.save)

    obs, _ = env.reset(seed=a.seed + 1000)
    powers, done = [], False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        powers.append(info["farm_power_w"])
        done = terminated or truncated
    env.close()
    print(json.dumps({"env": a.env, "steps": a.steps, "eval_decisions": len(powers),
                      "eval_mean_farm_power_w": float(np.mean(powers))}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
