"""The package as a researcher uses it: `import wakesteer` registers the Gymnasium envs, which pass
Gymnasium's and Stable-Baselines3's checkers; `gymnasium.make` with no kwargs works from any
directory with no LCM URL (it makes its own namespace); SB3's SAC trains on it (examples/); the
one-agent-a-turbine PettingZoo env passes PettingZoo's parallel API test."""
import json
import os
import subprocess
import sys

import pytest

from conftest import REPO_ROOT

gym = pytest.importorskip("gymnasium")


@pytest.fixture(autouse=True)
def _private_namespace():
    url = os.environ.get("LCM_DEFAULT_URL", "")
    if "ttl=0" not in url:
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


def test_import_registers_both_envs():
    import wakesteer
    for env_id in ("WakeSteer/Farm-v0", "WakeSteer/FarmYaw-v0"):
        assert env_id in gym.registry and env_id in wakesteer.ENV_IDS
    assert gym.registry["WakeSteer/Farm-v0"].kwargs == {"mode": "sac-mpc"}
    assert gym.registry["WakeSteer/FarmYaw-v0"].kwargs == {"mode": "sac-rl"}


@pytest.mark.parametrize("env_id", ["WakeSteer/Farm-v0", "WakeSteer/FarmYaw-v0"])
def test_gymnasium_and_sb3_checkers_pass(env_id):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env
    import wakesteer  # noqa: F401
    env = gym.make(env_id, episode_s=300.0)
    try:
        check_env(env.unwrapped, skip_render_check=True)
        with _no_sb3_warnings():
            sb3_check_env(env.unwrapped, warn=True)
        obs, info = env.reset(seed=3)
        assert env.observation_space.contains(obs)
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and 0.0 < reward < 2.0 and info["farm_power_w"] > 1e6
    finally:
        env.close()


class _no_sb3_warnings:
    """SB3's checker reports what it finds doubtful as warnings: none is expected here."""
    def __enter__(self):
        import warnings
        self._cm = warnings.catch_warnings(record=True)
        self.caught = self._cm.__enter__()
        warnings.simplefilter("always")
        return self

    def __exit__(self, *exc):
        self._cm.__exit__(*exc)
        doubtful = [str(w.message) for w in self.caught if "stable_baselines3" in (w.filename or "")]
        assert not doubtful, doubtful
        return False


@pytest.mark.parametrize("env_id, act_dim", [("WakeSteer/Farm-v0", 3), ("WakeSteer/FarmYaw-v0", 3)])
def test_make_vec_builds_the_n_farm_vector_env(env_id, act_dim):
    """gym.make_vec uses the registered vector entry point: one WakeFarmVecEnv for N farms (one
    simulator and one controller process), the registered mode and the caller's settings passed on."""
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    import wakesteer  # noqa: F401
    assert gym.registry[env_id].vector_entry_point == "wakesteer.envs.farm_env:WakeFarmVecEnv"
    envs = gym.make_vec(env_id, num_envs=2, episode_s=300.0)
    try:
        assert isinstance(envs, WakeFarmVecEnv) and envs.num_envs == 2
        assert envs.mode == gym.registry[env_id].kwargs["mode"] and envs.spec.id == env_id
        obs, info = envs.reset(seed=5)
        assert obs.shape == (2, 9) and envs.action_space.shape == (2, act_dim)
        obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        assert obs.shape == (2, 9) and reward.shape == (2,) and all(0.0 < r < 2.0 for r in reward)
    finally:
        envs.close()
    with pytest.raises(ValueError, match="num_envs must be in 1 .. 256"):
        gym.make_vec(env_id, num_envs=0)


def test_a_bad_setting_is_a_clear_error():
    import wakesteer  # noqa: F401
    with pytest.raises(ValueError, match="'hurricane' is not constant, wander, csv:PATH or one of"):
        gym.make("WakeSteer/Farm-v0", scenario="hurricane")


def _outside_the_clone(tmp_path, code, timeout_s=240):
    """Runs `code` with the venv's Python in an empty folder, with no LCM URL and no build folder
    named: what a user's own script gets."""
    env = {k: v for k, v in os.environ.items() if k not in ("LCM_DEFAULT_URL", "WAKESTEER_BUILD_DIR", "PYTHONPATH")}
    return subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=timeout_s)


def test_make_with_no_kwargs_from_any_directory_starts_and_stops_its_processes(tmp_path):
    code = """
import json, os, gymnasium as gym, wakesteer
env = gym.make("WakeSteer/Farm-v0")
obs, info = env.reset(seed=1)
obs, r, term, trunc, info = env.step(env.action_space.sample())
pids = [p.pid for _, p, _ in env.unwrapped._vec._procs]
alive = [os.path.exists(f"/proc/{p}") for p in pids]
env.close()
gone = [not os.path.exists(f"/proc/{p}") or open(f"/proc/{p}/stat").read().split()[2] == "Z" for p in pids]
print(json.dumps({"reward": r, "alive": alive, "gone": gone, "url": os.environ["LCM_DEFAULT_URL"]}))
"""
    proc = _outside_the_clone(tmp_path, code)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["reward"] > 0.1 and len(out["alive"]) >= 2 and all(out["alive"]) and all(out["gone"])
    assert "ttl=0" in out["url"]  # the namespace the env made
    assert not any(tmp_path.iterdir()), "the env left files in the caller's folder"


def test_sb3_sac_example_trains_a_few_hundred_steps(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, str(REPO_ROOT / "examples" / "sb3_sac.py"), "--steps", "300",
                           "--episode-s", "600", "--save", str(tmp_path / "sac")], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["steps"] == 300 and out["eval_decisions"] == 10 and out["eval_mean_farm_power_w"] > 5e6
    assert (tmp_path / "sac.zip").is_file()


def test_pettingzoo_parallel_env_passes_the_api_test():
    from pettingzoo.test import parallel_api_test
    from wakesteer.envs.multiagent import FarmParallelEnv
    env = FarmParallelEnv(episode_s=300.0)
    try:
        assert env.possible_agents == ["turbine_0", "turbine_1", "turbine_2"]
        parallel_api_test(env, num_cycles=40)
        obs, _ = env.reset(seed=2)
        assert all(o.shape == (9,) for o in obs.values())
        with pytest.raises(ValueError, match="no action for turbine_2"):
            env.step({"turbine_0": [0.0], "turbine_1": [0.0]})
        steps = 0
        while env.agents:
            _, rewards, _, truncs, _ = env.step({a: env.action_space(a).sample() for a in env.agents})
            assert len(set(rewards.values())) == 1  # one shared reward: the farm's power
            steps += 1
        assert steps == 30 and all(truncs.values())  # 300 s of 10 s decisions, all agents together
    finally:
        env.close()
