"""tools/wakesteer spy against a live run.

The run is a real experiment started as a user starts it, `tools/wakesteer eval` in a private
network namespace of its own, on its own port: spy has to join it from outside. `spy --list`
finds each channel's class the way lcm-spy does (lcm.spy.LCMTypeDatabase over the build's
wakesteer_msgs.jar) and decodes every message, re-encoding it to its own bytes; lcm-spy's window,
under Xvfb, has to find all the project's types and stay up inside the run's namespace.

It never skips: spy needs the Debian packages `tools/wakesteer setup` installs (liblcm-java,
libjchart2d-java, default-jdk (AWT with X11), xvfb); a missing one fails the test, naming it.
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from conftest import BUILD_DIR, REPO_ROOT

from wakesteer_msgs import channels

LAUNCHER = str(REPO_ROOT / "tools" / "wakesteer")
N_TYPES = len(list((REPO_ROOT / "lcm_types" / "msg").glob("*.lcm")))
# What a lockstep evaluation publishes (no trainer: no estimates or yaw rates; no snapshots).
EVAL_CHANNELS = {channels.SIM_CTRL, channels.SIM_STATE, channels.MEAS, channels.TRUTH, channels.YAW_CMD,
                 channels.CTRL_STATUS}
TYPE_OF = {ch: "wakesteer_msgs." + t for t, ch in channels.BY_TYPE.items()}
EVAL = ["eval", "--controller", "mpc-ideal", "--wd", "270", "--burn-in", "100"]


def _env():
    """The caller's environment without LCM_DEFAULT_URL (so every launcher command makes its own
    namespace, as in a user's shell), the build and venv of this test run."""
    env = {k: v for k, v in os.environ.items() if k != "LCM_DEFAULT_URL"}
    env.setdefault("WAKESTEER_VENV", sys.prefix)
    env.setdefault("WAKESTEER_BUILD_DIR", str(BUILD_DIR))
    return env


def _descendant_sim(pid):
    """The first wakesteer-sim among the descendants of pid, or None."""
    queue = [pid]
    while queue:
        p = queue.pop(0)
        try:
            if open(f"/proc/{p}/comm").read().strip() == "wakesteer-sim":
                return p
            for task in os.listdir(f"/proc/{p}/task"):
                queue += [int(c) for c in open(f"/proc/{p}/task/{task}/children").read().split()]
        except OSError:  # it exited meanwhile
            pass
    return None


def _stop(proc):
    """SIGTERM to the process group we started (start_new_session), SIGKILL if it lingers."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=20)


def test_spy_alongside_a_command_keeps_its_exit_status(build_dir):
    # First in the module: the live run below would take the CPU this evaluation needs to outlast
    # the listing's start (~10 s of lockstep alone, the JVM up in 2-4 s).
    proc = subprocess.run([LAUNCHER, "spy", "--list", "4", "--", LAUNCHER, *EVAL, "--duration", "20000"],
                          env=_env(), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    result = [line for line in proc.stdout.splitlines() if '"cases"' in line]  # the evaluation's own line
    assert len(result) == 1 and json.loads(result[0])["cases"][0]["samples"] == 4000
    _check_listing("\n".join(line for line in proc.stdout.splitlines() if line not in result), EVAL_CHANNELS)
    proc = subprocess.run([LAUNCHER, "spy", "--list", "1", "--", "sh", "-c", "exit 3"], env=_env(),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 3 and "started no wakesteer-sim" in proc.stderr, proc.stderr


@pytest.fixture(scope="module")
def live_run(build_dir, tmp_path_factory):
    """A long evaluation in its own namespace (killed at the end); yields its simulator's pid."""
    log = tmp_path_factory.mktemp("spy") / "eval.log"
    with open(log, "w") as out:
        proc = subprocess.Popen([LAUNCHER, *EVAL, "--duration", "500000", "--timeout", "900"], env=_env(),
                                stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        end, sim = time.time() + 120, None
        while sim is None and proc.poll() is None and time.time() < end:
            sim = _descendant_sim(proc.pid)
            time.sleep(0.2)
        assert sim, f"the evaluation started no simulator: {log.read_text()[-2000:]}"
        assert os.readlink(f"/proc/{sim}/ns/net") != os.readlink("/proc/self/ns/net")  # a namespace of its own
        yield sim
        assert proc.poll() is None, f"the evaluation ended early: {log.read_text()[-2000:]}"
    finally:
        _stop(proc)


def _check_listing(stdout, expect):
    rows = {r["channel"]: r for r in map(json.loads, stdout.splitlines())}
    assert expect <= set(rows), f"channels heard: {sorted(rows)}"
    for ch, r in rows.items():  # every channel heard, the expected ones and any other
        assert r["type"] == TYPE_OF.get(ch), r
        assert r["messages"] > 0 and r["decoded"] == r["messages"] and r["failed"] == 0, r


def test_list_decodes_every_channel_of_a_running_experiment(live_run):
    proc = subprocess.run([LAUNCHER, "spy", "--list", "5", "--join", str(live_run)], env=_env(),
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    assert f"Found {N_TYPES} LCM types" in proc.stderr  # lcm-spy's type database, on the build's jar
    _check_listing(proc.stdout, EVAL_CHANNELS)


def test_lcm_spy_window_stays_up_inside_the_run_namespace(live_run, tmp_path):
    if not shutil.which("Xvfb"):
        pytest.fail("Xvfb missing: install the Debian package xvfb (tools/wakesteer setup does)")
    read_fd, write_fd = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(write_fd), "-nolisten", "tcp", "-screen", "0", "1024x768x24"],
                            pass_fds=[write_fd], stderr=subprocess.DEVNULL, start_new_session=True)
    os.close(write_fd)
    spy = None
    try:
        display = os.read(read_fd, 64).decode().strip()
        assert display.isdigit(), "Xvfb gave no display"
        log = tmp_path / "spy.log"
        with open(log, "w") as out:
            spy = subprocess.Popen([LAUNCHER, "spy", "--join", str(live_run)], env=dict(_env(), DISPLAY=f":{display}"),
                                   stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        end = time.time() + 120
        while "Found 0 plugins" not in log.read_text() and spy.poll() is None and time.time() < end:
            time.sleep(0.2)  # lcm-spy prints it once its window and LCM are up
        time.sleep(5.0)
        text = log.read_text()
        assert spy.poll() is None, f"lcm-spy exited ({spy.returncode}): {text}"
        assert f"Found {N_TYPES} LCM types" in text and "Found 0 plugins" in text, text
        assert "Exception" not in text and "Error" not in text, text
        # The launcher exec'd into java inside the run's network namespace.
        assert open(f"/proc/{spy.pid}/comm").read().strip() == "java"
        assert os.readlink(f"/proc/{spy.pid}/ns/net") == os.readlink(f"/proc/{live_run}/ns/net")
    finally:
        if spy:
            _stop(spy)
        _stop(xvfb)
        os.close(read_fd)
