"""Record and replay: a closed-loop run recorded (eval's --lcm-log), its simulator messages replayed
into a fresh controller (python/wakesteer/evaluation/replay.py), every yaw command and status identical byte for byte
(solve times aside); a replay with another controller option, or of a log with a lost message, is
told apart."""
import json
import os
import subprocess
import sys

import pytest

lcm = pytest.importorskip("lcm")


CASES = [("mpc-ideal", [265.0, 270.0], 400.0), ("greedy", [270.0], 200.0)]  # controller, wds, sim seconds


def _need_namespace():
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


def _replay(build_dir, log, *args):
    env = dict(os.environ, WAKESTEER_BUILD_DIR=str(build_dir))
    proc = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.replay", str(log), *args],
                          capture_output=True, text=True, env=env, timeout=300)
    out = json.loads(proc.stdout.strip().splitlines()[-1]) if proc.stdout.strip() else None
    return proc.returncode, out, proc.stderr


@pytest.fixture(scope="module")
def logs(build_dir, tmp_path_factory):
    _need_namespace()
    from wakesteer.envs import closed_loop
    out = {}
    for controller, wds, sim_s in CASES:
        path = tmp_path_factory.mktemp("replay") / f"{controller}.lcmlog"
        res = closed_loop.run_cases(controller, wds, burn_in_s=100.0, duration_s=sim_s - 100.0, seed=2,
                                    lcm_log=str(path), timeout_s=300)
        out[controller] = (path, res)
    return out


@pytest.mark.parametrize("controller", [c[0] for c in CASES])
def test_replay_reproduces_every_command_bit_for_bit(build_dir, logs, controller):
    path, res = logs[controller]
    rc, out, err = _replay(build_dir, path)
    assert rc == 0, (out, err)
    n_steps = sum(1 + 20 + c["samples"] for c in res["cases"])  # the reset's measurement, burn-in, duration
    assert out["commands"] == out["commands_identical"] == n_steps
    assert out["statuses"] == out["statuses_identical"] == n_steps
    assert out["first_difference"] is None


def test_replay_tells_a_different_controller_apart(build_dir, logs):
    path, _ = logs["mpc-ideal"]
    rc, out, _ = _replay(build_dir, path, "--", "--mode", "mpc-ideal", "--start-after", "100",
                         "--model", "bastankhah-jimenez")
    assert rc == 1
    assert out["commands_identical"] < out["commands"]
    assert out["first_difference"]["channel"] == "WAKESTEER_YAW_CMD"
    assert out["first_difference"]["fields"] == ["yaw_offset_deg"]


def test_a_log_that_lost_a_measurement_is_refused(build_dir, logs, tmp_path):
    path, _ = logs["greedy"]
    cut = tmp_path / "cut.lcmlog"
    src, dst = lcm.EventLog(str(path), "r"), lcm.EventLog(str(cut), "w", overwrite=True)
    n_meas = 0
    for ev in src:
        n_meas += ev.channel == "WAKESTEER_MEAS"
        if not (ev.channel == "WAKESTEER_MEAS" and n_meas == 10):
            dst.write_event(ev.timestamp, ev.channel, ev.data)
    dst.close()
    rc, _, err = _replay(build_dir, cut)
    assert rc == 2 and "lost by the recording" in err
