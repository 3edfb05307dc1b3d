"""One agent a turbine: WakeSteer's SAC-RL farm as a PettingZoo ParallelEnv.

Each agent `turbine_<i>` (layout order) sets its own turbine's yaw rate, in [-1, 1] of the
controller's 0.5 deg/s, as WindGym's multi-agent env does; all agents act at once every 10 s
decision. Each observes the whole farm (the 3 N_T rolling means of wakesteer.envs.obs: the wake
couples the turbines, so a turbine's own sensors do not tell its neighbours' state) and all share
the reward, the farm's power (the team's common goal). The episode ends for all agents together by
truncation. Keyword arguments are the farm's settings (wakesteer.envs.farm_env.WakeFarmVecEnv).

    from wakesteer.envs.multiagent import FarmParallelEnv
    env = FarmParallelEnv()
    obs, infos = env.reset(seed=1)
    obs, rewards, terms, truncs, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
"""
from __future__ import annotations

import functools

import numpy as np
from pettingzoo import ParallelEnv

from wakesteer.envs.farm_env import WakeFarmEnv


class FarmParallelEnv(ParallelEnv):
    metadata = {"name": "wakesteer_farm_yaw_v0", "render_modes": []}

    def __init__(self, **farm_kwargs):
        self._farm = WakeFarmEnv(mode="sac-rl", **farm_kwargs)
        self.n_turbines = int(self._farm.n_turbines)
        self.possible_agents = [f"turbine_{i}" for i in range(self.n_turbines)]
        self.agents: list = []
        self.render_mode = None

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return self._farm.observation_space

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        low, high = self._farm.action_space.low[:1], self._farm.action_space.high[:1]
        return type(self._farm.action_space)(low, high, (1,), np.float32)

    def reset(self, seed=None, options=None):
        obs, info = self._farm.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        return {a: obs.copy() for a in self.agents}, {a: dict(info) for a in self.agents}

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("step() after the episode ended: call reset()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for {', '.join(missing)} (every agent acts at each decision)")
        joint = np.array([float(np.asarray(actions[a], np.float32).reshape(-1)[0]) for a in self.possible_agents],
                         np.float32)
        obs, reward, term, trunc, info = self._farm.step(joint)
        agents = self.agents
        if term or trunc:
            self.agents = []
        return ({a: obs.copy() for a in agents}, {a: float(reward) for a in agents},
                {a: bool(term) for a in agents}, {a: bool(trunc) for a in agents}, {a: dict(info) for a in agents})

    def close(self):
        self._farm.close()
