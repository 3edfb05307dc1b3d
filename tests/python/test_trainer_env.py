"""The trainer's environment: observation/action maps against the C policy,
and the Gymnasium envs with the real simulator and controller processes over LCM (run inside the
private namespace of `tools/wakesteer test`)."""
import ctypes
import ctypes.util
import os
import struct
import subprocess
import time
import zlib

import numpy as np
import pytest

from conftest import BUILD_DIR


from wakesteer.envs import obs as obsmod  # noqa: E402

POLICY_TOOL = BUILD_DIR / "controller" / "policy" / "wakesteer-policy-tool"
N_T = 3
# Tests keep to the turbulence box the env's start-up already built (sim seeds = 0 mod 4) and a
# short input timeout (a lost estimate shows as greedy yaw instead of a long wait).
FAST = dict(reset_options={"sim_seed": 4}, input_timeout_s=3.0, timeout_s=60.0)


def _measurement_stream(n_steps=200, seed=3):
    """A synthetic measurement stream inside the observation ranges (values in double, as LCM
    carries them)."""
    rng = np.random.default_rng(seed)
    ws = rng.uniform(0.0, 20.0, (n_steps, N_T))
    wd = rng.uniform(250.0, 290.0, (n_steps, N_T))
    yaw = rng.uniform(-45.0, 45.0, (n_steps, N_T))
    ws[0], wd[0], yaw[0] = [0.0, 20.0, 10.0], [250.0, 290.0, 270.0], [-45.0, 45.0, 0.0]  # the range ends
    return ws, wd, yaw


def _write_identity_policy(path, off, sc):
    """A WSPOLICY file (raw observation) whose network passes its normalised input through:
    hidden = ReLU([I; -I] x), mean = [I, -I] hidden = x exactly in float32; action = tanhf(x)."""
    d = len(off)
    w1 = np.vstack([np.eye(d), -np.eye(d)]).astype("<f4")
    w2 = np.hstack([np.eye(d), -np.eye(d)]).astype("<f4")
    tag = lambda s: s.encode("ascii").ljust(64, b"\0")[:64]  # noqa: E731
    head = b"WSPOLICY" + struct.pack("<10I", 1, d, d, 1, 2 * d, 0, 0, 1, 1, 0)
    head += struct.pack("<7d", 33.0, 0, 0, 0, 0, 0, 0)
    head += tag("identity test") + tag(obsmod.OBS_TAG) + tag("test_trainer_env")
    arrays = [off, sc, w1, np.zeros(2 * d), w2, np.zeros(d), np.ones(d), np.zeros(d)]
    body = head + b"".join(np.asarray(a, dtype="<f4").ravel().tobytes() for a in arrays)
    path.write_bytes(body + struct.pack("<I", zlib.crc32(body)))


def test_observation_layout_and_ranges():
    ws, wd, yaw = [10.0, 0.0, 20.0], [270.0, 250.0, 290.0], [0.0, -45.0, 45.0]
    o = obsmod.build_observation(ws, wd, yaw)
    assert o.dtype == np.float32 and o.shape == (9,)
    np.testing.assert_array_equal(o, [0, 0, 0, -1, -1, -1, 1, 1, 1])
    assert obsmod.build_observation([30.0] * 3, [300.0] * 3, [-60.0] * 3).tolist() == [1, 1, -1] * 3  # clipped
    off, sc = obsmod.obs_offset_scale(N_T)
    assert off.dtype == sc.dtype == np.float32 and off.shape == sc.shape == (9,)
    assert obsmod.denormalise_inflow([-1, -1, -1]) == (255.0, 6.0, 0.02)
    assert obsmod.denormalise_inflow([1, 1, 1]) == (285.0, 14.0, 0.12)
    assert obsmod.denormalise_inflow([0, 0, 0]) == (270.0, 10.0, pytest.approx(0.07))
    assert obsmod.denormalise_inflow([5, -5, 0])[:2] == (285.0, 6.0)
    np.testing.assert_array_equal(obsmod.denormalise_rates([1, -0.5, 3]), [0.5, -0.25, 0.5])


def test_observation_identical_to_c_policy(tmp_path):
    """One measurement stream through obs.py and through the controller's C policy (policy.h:
    (obs - offset) * scale in float32, obs_input raw): bit-identical normalised observations."""
    ws, wd, yaw = _measurement_stream()
    py = np.stack([obsmod.build_observation(ws[k], wd[k], yaw[k]) for k in range(len(ws))])
    off, sc = obsmod.obs_offset_scale(N_T)
    # The C formula, as policy.c computes it, on the controller's raw float observation.
    raw = np.stack([obsmod.raw_observation(ws[k], wd[k], yaw[k]) for k in range(len(ws))])
    c_formula = (raw - off) * sc
    assert c_formula.dtype == np.float32
    np.testing.assert_array_equal(py, c_formula)
    # The real C code: an identity network, its action is tanhf(normalised input).
    if not POLICY_TOOL.exists():
        pytest.skip("wakesteer-policy-tool not built")
    pol = tmp_path / "identity.bin"
    _write_identity_policy(pol, off, sc)
    text = "\n".join(" ".join(f"{v:.9g}" for v in row) for row in raw) + "\n"
    out = subprocess.run([str(POLICY_TOOL), "eval", str(pol)], input=text, capture_output=True, text=True,
                         check=True).stdout
    c_act = np.array([[float(v) for v in line.split()] for line in out.splitlines()], dtype=np.float32)
    libm = ctypes.CDLL(ctypes.util.find_library("m"))
    libm.tanhf.restype, libm.tanhf.argtypes = ctypes.c_float, [ctypes.c_float]
    py_act = np.array([[libm.tanhf(float(v)) for v in row] for row in py], dtype=np.float32)
    assert c_act.shape == py_act.shape
    np.testing.assert_array_equal(c_act, py_act)
    np.testing.assert_allclose(np.arctanh(c_act.astype(np.float64)), py, atol=2e-6)


OBS_TOOL = BUILD_DIR / "tests" / "controller" / "test_ctrl_observation"


@pytest.mark.parametrize("k", [1, 2, 12])
def test_window_mean_identical_to_the_controllers(k):
    """obs.window_mean (the trainer) and ObsWindow::mean (the controller's C++ core) over one
    measurement stream: the same float32 observation bit for bit at every measurement, the
    window filling up and sliding; with wind directions that straddle north too."""
    if not OBS_TOOL.exists():
        pytest.skip("test_ctrl_observation not built")
    ws, wd, yaw = _measurement_stream(80, seed=k)
    wd[40:] = (wd[40:] + 90.0) % 360.0  # 340 .. 20 deg: the wrap-around
    yaw[:k + 2, 1] = -0.0  # a signed zero: summed from +0.0 in both
    text = "\n".join(" ".join(repr(float(v)) for v in np.concatenate([ws[j], wd[j], yaw[j]])) for j in range(len(ws)))
    out = subprocess.run([str(OBS_TOOL), str(k)], input=text + "\n", capture_output=True, text=True, check=True).stdout
    rows = [line.split() for line in out.splitlines()]
    c = np.array([[float(v) for v in r[:9]] for r in rows], dtype=np.float32)
    for j in range(len(ws)):
        lo = max(0, j + 1 - k)
        py = obsmod.window_mean(ws[lo:j + 1], wd[lo:j + 1], yaw[lo:j + 1])
        assert py.tobytes() == c[j].tobytes(), f"measurement {j}: {py} != {c[j]}"  # bits, the zeros' signs too
        assert obsmod.farm_wd_reference(py, 3) == float(rows[j][9]), f"wd reference of measurement {j}"
    one = obsmod.window_mean(ws[:1], wd[:1], yaw[:1])
    np.testing.assert_array_equal(one, obsmod.raw_observation(ws[0], wd[0], yaw[0]))  # K = 1: the sample


def test_obs_tags_and_windows():
    assert obsmod.obs_tag(1, False) == "raw ws,wd,yaw per turbine"
    assert obsmod.obs_tag(12, False) == "raw ws,wd,yaw per turbine mean 60s"
    assert obsmod.obs_tag(2, True) == "raw ws,wd,yaw per turbine mean 10s +prev action"
    assert obsmod.window_steps_of(60.0) == 12 and obsmod.window_steps_of(5.0) == 1
    for bad in (0.0, -5.0, 7.0, 5.0 * 721):
        with pytest.raises(ValueError, match="observation window"):
            obsmod.window_steps_of(bad)
    off, sc = obsmod.obs_offset_scale(3, 3)
    assert off.shape == sc.shape == (12,) and off[9:].tolist() == [0, 0, 0] and sc[9:].tolist() == [1, 1, 1]
    x = obsmod.normalise_raw(np.array([10, 270, 0] * 3 + [0.5, -2.0, 1.0], np.float32), prev_action_dim=3)
    assert x.tolist() == [0, 0, 0] * 3 + [0.5, -1.0, 1.0]


# ---------------------------------------------------------------- the envs with the real processes

def _needs_lcm():
    url = os.environ.get("LCM_DEFAULT_URL", "")
    if "ttl=0" not in url:
        pytest.skip("needs the private LCM namespace (tools/wakesteer test)")
    for part, name in (("simulator", "wakesteer-sim"), ("controller", "wakesteer-controller")):
        if not (BUILD_DIR / part / "process" / name).exists():
            pytest.skip(f"{name} not built")


def _gone(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    # a zombie of ours would still answer; Popen.wait reaped them, so this is a live process
    return False


def test_sac_mpc_vec_env_random_agent():
    _needs_lcm()
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    env = WakeFarmVecEnv(2, "sac-mpc", **FAST)
    pids = [p.pid for _, p, _ in env._procs]
    try:
        assert env.single_observation_space.shape == (9,) and env.single_action_space.shape == (3,)
        obs, info = env.reset(seed=7)
        assert obs.shape == (2, 9) and obs.dtype == np.float32 and np.all(np.abs(obs) <= 1)
        assert np.all(info["t_s"] == 300.0)
        wd0 = info["episode_wd_deg"].copy()
        assert np.all((wd0 >= 260) & (wd0 <= 280))
        t0 = time.monotonic()
        yaws = []
        for k in range(2):
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            assert obs.shape == (2, 9) and np.all(np.abs(obs) <= 1) and obs in env.observation_space
            assert r.shape == (2,) and np.all((r > 0) & (r < 1.2)), r
            assert not term.any() and not trunc.any()
            assert np.all(info["t_s"] == 300.0 + 60.0 * (k + 1))
            assert np.all(info["turbine_samples"] + 3 * info["meas_lost"] == 12 * 3)  # lost: normally none
            assert np.all((info["est_wd_deg"] >= 255) & (info["est_wd_deg"] <= 285))
            np.testing.assert_allclose(info["true_wd_deg"], wd0)  # constant scenario: truth = the draw
            np.testing.assert_allclose(info["farm_power_w"], info["power_w"].sum(axis=1))
            yaws.append(info["yaw_deg"])
        # The estimates reached the MPC: it yaws (greedy, i.e. 0, until then; a lost estimate would
        # leave it greedy after the 3 s input timeout) and did not wait for the input timeout.
        assert np.abs(np.array(yaws)).max() > 1.0
        assert time.monotonic() - t0 < 2.5
    finally:
        env.close()
    assert all(_gone(p) for p in pids)


def test_sac_rl_env_yaw_follows_rates():
    _needs_lcm()
    from gymnasium.utils.passive_env_checker import (check_action_space, check_observation_space,
                                                     env_reset_passive_checker, env_step_passive_checker)
    from wakesteer.envs.farm_env import WakeFarmEnv
    with WakeFarmEnv("sac-rl", obs_window_s=5.0, **FAST) as env:  # the latest sample: the yaw now
        pids = [p.pid for _, p, _ in env._vec._procs]
        assert env.observation_space.shape == (9,) and env.action_space.shape == (3,)
        obs, info = env.reset(seed=1)
        yaw0 = obs[2::3] * 45.0
        np.testing.assert_allclose(yaw0, 0.0, atol=1e-6)  # greedy burn-in
        up = np.array([1.0, 0.5, -1.0], np.float32)
        for k in range(3):
            obs, r, term, trunc, info = env.step(up)
            assert 0 < r < 1.2 and not term and not trunc
            np.testing.assert_allclose(info["yaw_rate_deg_s"], [0.5, 0.25, -0.5])
            # rate * 10 s a step, through the controller's safety layer and the actuator
            np.testing.assert_allclose(info["yaw_deg"], (k + 1) * 10.0 * np.array([0.5, 0.25, -0.5]), atol=0.2)
            np.testing.assert_allclose(obs[2::3], info["yaw_deg"] / 45.0, atol=1e-6)
        obs, r, _, _, info = env.step(-up)
        np.testing.assert_allclose(info["yaw_deg"], 2 * 10.0 * np.array([0.5, 0.25, -0.5]), atol=0.2)
        # Gymnasium's API checks (all of check_env but its determinism check: see below)
        check_observation_space(env.observation_space)
        check_action_space(env.action_space)
        env_reset_passive_checker(env, seed=5)
        env_step_passive_checker(env, env.action_space.sample())
    assert all(_gone(p) for p in pids)


def test_check_env():
    """Gymnasium's own checker, its determinism check included (same seed, same episode)."""
    _needs_lcm()
    from gymnasium.utils.env_checker import check_env
    from wakesteer.envs.farm_env import WakeFarmEnv
    with WakeFarmEnv("sac-mpc", **FAST) as env:
        check_env(env, skip_render_check=True)


def test_autoreset_same_step():
    _needs_lcm()
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    with WakeFarmVecEnv(2, "sac-rl", episode_s=20.0, burn_in_s=30.0, obs_window_s=5.0, **FAST) as env:
        pids = [p.pid for _, p, _ in env._procs]
        obs, info = env.reset(seed=3)
        _, _, _, trunc, info = env.step(np.zeros((2, 3), np.float32))
        assert not trunc.any()
        obs, r, term, trunc, info = env.step(np.ones((2, 3), np.float32))
        assert trunc.all() and not term.any()
        assert info["_final_obs"].all() and info["final_obs"][0].shape == (9,)
        np.testing.assert_allclose(info["final_obs"][0][2::3] * 45.0, 5.0, atol=0.3)  # 10 s at 0.5 deg/s
        np.testing.assert_allclose(obs[:, 2::3], 0.0, atol=1e-6)  # the new episode after its greedy burn-in
        assert np.all(info["t_s"] == 30.0)
        _, r, _, trunc, info = env.step(np.zeros((2, 3), np.float32))
        assert not trunc.any() and np.all(info["t_s"] == 40.0)
    assert all(_gone(p) for p in pids)


def test_refuses_without_private_namespace(monkeypatch):
    from wakesteer.bus.simbus import private_lcm_url
    monkeypatch.setenv("LCM_DEFAULT_URL", "udpm://239.255.76.67:7667?ttl=1")
    with pytest.raises(RuntimeError, match="ttl=0"):
        private_lcm_url()
    monkeypatch.delenv("LCM_DEFAULT_URL")
    with pytest.raises(RuntimeError):
        private_lcm_url()
    a, b = private_lcm_url("udpm://239.255.76.67:7667?ttl=0"), private_lcm_url("udpm://239.255.76.67:7667?ttl=0")
    assert a != b and "ttl=0" in a


def test_attach_to_running_processes_and_rejoin():
    """The env joins a simulator and a controller that run already (attach_run_id), leaves them
    running on close, and a second env — a restarted trainer — rejoins the same run."""
    _needs_lcm()
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    url = "udpm://239.255.76.67:7931?ttl=0&recv_buf_size=4194304"
    penv = dict(os.environ, LCM_DEFAULT_URL=url)
    common = ["--envs", "2", "--run-id", "4242"]
    procs = [subprocess.Popen([str(BUILD_DIR / "simulator" / "process" / "wakesteer-sim"), *common], env=penv,
                              stderr=subprocess.DEVNULL),
             subprocess.Popen([str(BUILD_DIR / "controller" / "process" / "wakesteer-controller"), *common,
                               "--mode", "mpc-estimate", "--start-after", "300", "--input-timeout", "3"], env=penv,
                              stderr=subprocess.DEVNULL)]
    try:
        time.sleep(0.5)  # the simulator's start announcement is long gone when the env comes
        for attempt in range(2):
            env = WakeFarmVecEnv(2, "sac-mpc", attach_run_id=4242, lcm_url=url, **FAST)
            assert env._procs == [] and env.n_turbines == 3
            obs, info = env.reset(seed=attempt)
            assert np.all(info["t_s"] == 300.0)
            obs, r, *_ , info = env.step(np.zeros((2, 3), np.float32))
            assert np.all(info["t_s"] == 360.0) and np.all(r > 0)
            env.close()
            assert all(p.poll() is None for p in procs)  # still serving
    finally:
        for p in procs:
            p.kill()
            p.wait()


def test_reward_offset_shifts_every_reward():
    """farm.reward_offset: the same episode (seed, actions) gives every reward less the offset."""
    _needs_lcm()
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    out = {}
    for offset in (0.0, 0.6):
        with WakeFarmVecEnv(1, "sac-mpc", episode_s=180.0, burn_in_s=60.0, reward_offset=offset, **FAST) as env:
            env.reset(seed=5)
            out[offset] = [float(env.step(np.zeros((1, 3), np.float32))[1][0]) for _ in range(3)]
    assert all(0.3 < r < 1.2 for r in out[0.0])
    np.testing.assert_allclose(out[0.6], np.array(out[0.0]) - 0.6, rtol=0, atol=1e-12)


class _LosesOneInput:
    """The env's LCM handle, but the n-th estimate or rates message it publishes is lost."""

    def __init__(self, lc, channels, n):
        self._lc, self._channels, self._left, self.lost = lc, channels, n, 0

    def publish(self, channel, data):
        if channel in (self._channels.INFLOW_EST, self._channels.YAW_RATE):
            self._left -= 1
            if self._left == 0:
                self.lost += 1
                return None
        return self._lc.publish(channel, data)

    def __getattr__(self, name):
        return getattr(self._lc, name)


@pytest.mark.parametrize("mode", ["sac-mpc", "sac-rl"])
def test_a_lost_input_resumes_the_step_and_changes_nothing(mode):
    """The trainer's estimate (or rates) of the second decision is lost: the controller waits, the
    simulator refuses the STEP with ERR_TIMEOUT (--lockstep-timeout 0.5 s) and sends its
    measurement again; the env publishes the input again and resumes the step. Observations and
    rewards equal those of the run that lost nothing (lockstep never advances without an answer)."""
    _needs_lcm()
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    from wakesteer_msgs import channels
    actions = np.array([[0.3, -0.2, -0.5], [-0.4, 0.1, 0.2], [0.0, 0.5, -0.1]], np.float32)
    out = {}
    for lose in (False, True):
        with WakeFarmVecEnv(1, mode, episode_s=180.0, burn_in_s=60.0, extra_sim_args=("--lockstep-timeout", "0.5"),
                            **FAST) as env:
            obs0, _ = env.reset(seed=5)
            if lose:
                env._bus.lc = lossy = _LosesOneInput(env._bus.lc, channels, 2)
            steps = [env.step(a[None, :])[:2] for a in actions[: (3 if mode == "sac-mpc" else 2)]]
            out[lose] = (obs0, [o for o, _ in steps], [float(r[0]) for _, r in steps], env.n_step_resumes)
    assert lossy.lost == 1 and out[True][3] == 1 and out[False][3] == 0
    np.testing.assert_array_equal(out[True][0], out[False][0])
    for a, b in zip(out[True][1], out[False][1]):
        np.testing.assert_array_equal(a, b)
    assert out[True][2] == out[False][2]


class _StallsTheController:
    """The env's LCM handle; the n-th simulator command it sends stops the controller (SIGSTOP) for
    stall_s: its answers come after the simulator's lockstep timeout, as lost ones would."""

    def __init__(self, lc, channels, controller, n, stall_s):
        self._lc, self._channels, self._ctrl, self._left, self._stall_s = lc, channels, controller, n, stall_s

    def publish(self, channel, data):
        if channel == self._channels.SIM_CTRL:
            self._left -= 1
            if self._left == 0:
                import signal
                import threading
                os.kill(self._ctrl.pid, signal.SIGSTOP)
                threading.Timer(self._stall_s, os.kill, (self._ctrl.pid, signal.SIGCONT)).start()
        return self._lc.publish(channel, data)

    def __getattr__(self, name):
        return getattr(self._lc, name)


def test_a_stalled_burn_in_resumes_and_changes_nothing():
    """The controller stops for 1.2 s in the first burn-in (--lockstep-timeout 0.5 s): the STEP
    is refused with ERR_TIMEOUT, the env resumes it where it stopped, and the episode is the one
    drawn: its observations and rewards equal those of the run without the stall."""
    _needs_lcm()
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    from wakesteer_msgs import channels
    out = {}
    for stall in (False, True):
        with WakeFarmVecEnv(1, "sac-mpc", episode_s=180.0, burn_in_s=120.0,
                            extra_sim_args=("--lockstep-timeout", "0.5"), **FAST) as env:
            if stall:
                ctrl = next(p for name, p, _ in env._bus.watched if "controller" in name)
                env._bus.lc = _StallsTheController(env._bus.lc, channels, ctrl, 2, 1.2)  # 1: reset, 2: burn-in
            obs0, info = env.reset(seed=6)
            steps = [env.step(np.full((1, 3), 0.2, np.float32))[:2] for _ in range(2)]
            out[stall] = (obs0, info["episode_wd_deg"], [o for o, _ in steps], [float(r[0]) for _, r in steps],
                          env.n_step_resumes)
    assert out[True][4] >= 1 and out[False][4] == 0
    np.testing.assert_array_equal(out[True][0], out[False][0])
    assert out[True][1] == out[False][1]
    for a, b in zip(out[True][2], out[False][2]):
        np.testing.assert_array_equal(a, b)
    assert out[True][3] == out[False][3]


def test_scenario_mix_draws_per_episode():
    """[farm] scenario as a weighted mix: each episode draws one entry from the env's own stream; a
    spec entry reaches the simulator with the drawn wd as base (its inflow moves as the spec says),
    a constant one keeps the drawn wd; a bad mix or spec is a clear error."""
    _needs_lcm()
    from wakesteer.envs import scenarios
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    mix = scenarios.parse_mix("constant@3; wd-ramp:250:290:0:400 ;wander")
    assert [(e.name, e.scenario_id, e.spec) for e in mix] == [
        ("constant", 0, ""), ("wd-ramp:250:290:0:400", 0, "wd-ramp:250:290:0:400"), ("wander", 1, "")]
    assert scenarios.probabilities(mix) == pytest.approx([0.6, 0.2, 0.2])
    for bad, why in (("", "empty"), ("constant@0", "> 0"), ("constant@x", "not a number"),
                     ("wd-ramp:260:\x07280:0:60", "printable"), ("gusty", "not constant"),
                     ("wd-ramp:260:280:0:60,wd-jump:3", "'wd-jump:3' is not")):
        with pytest.raises(ValueError, match=why):
            scenarios.parse_mix(bad)
    seen = {}
    with WakeFarmVecEnv(2, "sac-mpc", episode_s=60.0, burn_in_s=60.0,
                        scenario="constant;wd-ramp:250:290:0:400", **FAST) as env:
        env.reset(seed=11)
        for _ in range(6):  # one step an episode: every step ends one and draws the next
            _, _, _, trunc, info = env.step(np.zeros((2, 3), np.float32))
            assert trunc.all()
            for e in range(2):
                fin = {k: v[e] for k, v in info["final_info"].items() if not k.startswith("_")}
                seen.setdefault(fin["scenario"], []).append((fin["episode_wd_deg"], fin["true_wd_deg"]))
    assert set(seen) == {"constant", "wd-ramp:250:290:0:400"}, seen
    assert all(abs(w - t) < 1e-9 for w, t in seen["constant"])
    # the truth of the step's decision (t = 60 s, the burn-in's end) on the spec's ramp, whatever the draw
    assert all(t == pytest.approx(250.0 + 40.0 * 60.0 / 400.0) for _, t in seen["wd-ramp:250:290:0:400"])
    with pytest.raises(RuntimeError, match="wd-ramp:1"):  # the kind is known, its numbers are not
        with WakeFarmVecEnv(1, "sac-mpc", episode_s=60.0, burn_in_s=60.0, scenario="wd-ramp:1", **FAST) as env:
            env.reset(seed=1)


def test_env_on_a_grid_of_v80():
    """layout / turbine reach both processes: the observation and the action follow the farm (16
    V80 at grid4x4: 48 observation values), the reward is normalised by the V80's power."""
    _needs_lcm()
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    with WakeFarmVecEnv(1, "sac-rl", episode_s=20.0, burn_in_s=60.0, layout="grid4x4", turbine="v80",
                        **FAST) as env:
        assert env.n_turbines == 16 and env.single_observation_space.shape == (48,)
        assert env.single_action_space.shape == (16,)
        env.reset(seed=3)
        _, r, _, _, info = env.step(np.zeros((1, 16), np.float32))
        assert info["power_w"].shape == (1, 16) and 0.3 < r[0] < 1.2  # the V80's 2 MW, not 10 MW
