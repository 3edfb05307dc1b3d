"""Faults: the simulator, the controller and the trainer killed (or stopped) at seeded
moments and restarted, each trial in its own network namespace (python/wakesteer/reliability/fault_trials.py; the long
run is `tools/wakesteer fault-trials --trials 100`). One trial of each kind and variant here."""
import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

from conftest import BUILD_DIR

from wakesteer.reliability import fault_trials

# (kind, trial seed) -> the variant that seed draws (asserted, so a changed draw is noticed)
CASES = [("sim", 1, "kill"), ("sim", 4, "stop"), ("controller", 1, "paced"), ("controller", 4, "lockstep"),
         ("trainer", 1, "env-client"), ("trainer", 5, "training")]


def _needs_processes():
    for part, name in (("simulator", "wakesteer-sim"), ("controller", "wakesteer-controller")):
        if not (BUILD_DIR / part / "process" / name).exists():
            pytest.fail(f"{name} not built: run `tools/wakesteer build`")
    if not shutil.which("unshare"):
        pytest.skip("unshare missing: no private namespace for a trial")


@pytest.mark.parametrize("kind,seed,variant", CASES, ids=[f"{k}-{v}" for k, _, v in CASES])
def test_fault_trial(kind, seed, variant):
    _needs_processes()
    r = fault_trials.run_isolated(kind, seed)
    assert r["ok"], json.dumps(r, indent=1)
    assert r["variant"] == variant
    if kind == "sim":
        # the controller reports a dead or stopped simulator within --meas-timeout of its last measurement
        assert r["detect_after_last_meas_s"] <= fault_trials.MEAS_TIMEOUT_S + 0.02 + fault_trials.SLACK_S
    if kind == "trainer" and variant == "env-client":
        assert r["detect_s"] <= fault_trials.INPUT_TIMEOUT_S + 0.05 + fault_trials.SLACK_S and r["rejoined"]
    if "commands" in r:
        assert r["commands"] > 10 and r["max_abs_yaw_deg"] <= fault_trials.YAW_LIMIT_DEG + 1e-9
        assert r["max_step_deg"] <= fault_trials.RATE_STEP_DEG + 1e-6


def test_json_logger_ends_a_torn_line(tmp_path):
    """A kill that cut the log's last line: the next record starts a line of its own, the readers
    skip only the torn one."""
    pytest.importorskip("torch")
    from wakesteer.rl.loop import JsonLogger
    from wakesteer.rl.loop import read_log
    path = tmp_path / "log.jsonl"
    path.write_bytes(b'{"type": "train", "env_steps": 10}\n{"type": "train", "env_ste')
    log = JsonLogger(path)
    log({"type": "resume", "env_steps": 10})
    log.close()
    lines = path.read_bytes().split(b"\n")
    assert lines[1] == b'{"type": "train", "env_ste' and json.loads(lines[2])["type"] == "resume"
    assert [r["type"] for r in read_log(path)] == ["train", "resume"]


def test_tool_refuses_bad_arguments():
    for args in (["--trials", "0"], ["--trials", "x"], ["--kinds", "sim,nothing"]):
        p = subprocess.run([sys.executable, "-m", "wakesteer.reliability.fault_trials", *args], capture_output=True,
                           text=True, env={k: v for k, v in os.environ.items()})
        assert p.returncode == 2 and "error" in p.stderr.splitlines()[-1], p.stderr


def test_trial_outside_a_namespace_is_refused():
    env = {k: v for k, v in os.environ.items() if k != "LCM_DEFAULT_URL"}
    p = subprocess.run([sys.executable, str(pathlib.Path(fault_trials.__file__)), "--one", "sim"], capture_output=True,
                       text=True, env=env)
    assert p.returncode != 0 and "private namespace" in p.stderr
