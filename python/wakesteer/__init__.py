"""WakeSteer — wake steering by hierarchical RL-MPC, as a Python package.

    import gymnasium as gym
    import wakesteer                         # registers the environments below
    env = gym.make("WakeSteer/Farm-v0")      # SAC-MPC's farm: the action is the MPC's inflow estimate
    env = gym.make("WakeSteer/FarmYaw-v0")   # SAC-RL's farm: the action is the turbines' yaw rates
    envs = gym.make_vec("WakeSteer/Farm-v0", num_envs=4)  # N farms, one simulator and one controller

Each env starts the package's own simulator and controller processes (on the caller's private LCM
URL, LCM_DEFAULT_URL with ttl=0, or in a network namespace it makes: python/wakesteer/bus/netns.py) and stops
them on close(). Keyword arguments are the farm's settings (wakesteer.envs.farm_env.WakeFarmVecEnv).
`gym.make_vec` builds that vector env itself (its vector entry point): N farms served by one
simulator and one controller process, not N copies of the one-farm env.

Layers, bottom up (a module imports only from its own layer or below): common (paths, angles,
reports), libwake (the steady wake model), steady (wind roses, AEP) and bus (the LCM client, the
processes), envs (Gymnasium, PettingZoo one agent a turbine, the closed loop), rl (SAC, configs,
export, the farm training), evaluation / reliability / figures (the experiments), bench, cli.
"""
from __future__ import annotations

import gymnasium

try:
    from importlib.metadata import PackageNotFoundError, version
    __version__ = version("wakesteer")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

ENV_IDS = ("WakeSteer/Farm-v0", "WakeSteer/FarmYaw-v0")


def _register() -> None:
    for env_id, mode in zip(ENV_IDS, ("sac-mpc", "sac-rl")):
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="wakesteer.envs.farm_env:WakeFarmEnv",
                               vector_entry_point="wakesteer.envs.farm_env:WakeFarmVecEnv", kwargs={"mode": mode},
                               disable_env_checker=False)


_register()
