"""aep --mode dynamic on Ray: the same campaign serially, on a local Ray and on a two-node Ray cluster
started on this machine gives the same result bit for bit; a worker killed with -9 mid-run is run
again and the result is unchanged; a wrong --ray-address or a missing Ray is one line.
Every Ray process a test starts is stopped in a finally (ray_helpers), by process id."""
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time

import pytest

from ray_helpers import children_of, cluster_processes, local_ray_env, two_node_cluster  # noqa: F401  (fixtures)

AEP_TOOL = ["-m", "wakesteer.evaluation.aep"]  # the campaign, as `wakesteer aep` runs it
# 2 runs (2 controllers, 1 field) of 4 sectors (two along the row: the table steers); a run of
# about 2 s, long enough for a kill to land mid-run
SMALL = ["--mode", "dynamic", "--sectors", "4", "--speeds", "10", "--seeds", "4", "--controllers", "greedy,lut",
         "--burn-in", "0", "--duration", "300", "--no-progress"]
TASK_TITLE = "ray::closed_loop_run"  # a Ray worker's process title while it runs the task


def _need_namespace():
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


def _run(*args, env=None):
    return subprocess.run([sys.executable, *AEP_TOOL, *args], capture_output=True, text=True, timeout=300,
                          env=env)


def _campaign(out):
    """(the controllers' summary, {(controller, ws, seed): farm powers}) of a finished campaign."""
    result = json.loads((out / "result.json").read_text())
    lines = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()[1:]]
    return result, {(r["controller"], r["ws_mps"], r["seed"]): r["farm_power_w"] for r in lines}


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    _need_namespace()
    pytest.importorskip("ray")
    out = tmp_path_factory.mktemp("serial")
    proc = _run(*SMALL, "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    return _campaign(out)


def test_serial_local_ray_and_two_node_cluster_agree_bit_for_bit(serial, two_node_cluster, local_ray_env,  # noqa: F811
                                                                  tmp_path):
    local_args = [*SMALL, "--engine", "ray", "--ray-cpus", "2", "--out", str(tmp_path / "local")]
    stopped = _run(*local_args, "--stop-after", "1", env=local_ray_env)  # and resumed: the same too
    assert stopped.returncode == 2 and "run again to resume" in stopped.stderr, stopped.stderr
    local = _run(*local_args, env=local_ray_env)
    assert local.returncode == 0, local.stderr
    joined = _run(*SMALL, "--ray-address", two_node_cluster.address, "--sectors-per-task", "2", "--out", str(tmp_path / "cluster"))
    assert joined.returncode == 0, joined.stderr
    for name in ("local", "cluster"):
        result, runs = _campaign(tmp_path / name)
        assert runs == serial[1] and len(runs) == 2, name  # every run's powers, to the last bit
        assert result["controllers"] == serial[0]["controllers"], name
        assert result["engine"]["engine"] == "ray"
    steered = serial[0]["controllers"]
    assert steered["lut"]["aep_gwh"]["mean"] > steered["greedy"]["aep_gwh"]["mean"]  # the table travelled
    cluster = json.loads((tmp_path / "cluster" / "result.json").read_text())["engine"]
    assert cluster["nodes"] == 2 and cluster["cpus"] == 2 and len(cluster["tasks_per_node"]) == 2, cluster


def _worker_running_a_task(cluster):
    """A worker of the cluster that runs the task and has started its run's child, or None."""
    for pid, title in cluster_processes(cluster.temp_dirs):
        if title.startswith(TASK_TITLE) and children_of(pid, recursive=False):
            return pid
    return None


def _kill_a_worker_mid_run(cluster, *args):
    """Runs the campaign on the cluster and kills one worker with -9 while it runs a task: (the
    campaign's exit status, its stderr, the killed pid)."""
    driver = subprocess.Popen([sys.executable, *AEP_TOOL, *SMALL, "--ray-address", cluster.address, *args],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline, victim = time.monotonic() + 120, None
        while victim is None and time.monotonic() < deadline and driver.poll() is None:
            victim = _worker_running_a_task(cluster)
            time.sleep(0.05)
        assert victim is not None, "no worker ran a task"
        time.sleep(0.3)  # the run's simulator and controller are up: mid-run
        os.kill(victim, signal.SIGKILL)
        _, stderr = driver.communicate(timeout=240)
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.wait()
    return driver.returncode, stderr, victim


def test_a_worker_killed_mid_run_is_retried_and_the_result_is_unchanged(serial, two_node_cluster, tmp_path):  # noqa: F811
    status, stderr, victim = _kill_a_worker_mid_run(two_node_cluster, "--out", str(tmp_path / "killed"))
    assert status == 0, stderr
    result, runs = _campaign(tmp_path / "killed")
    assert runs == serial[1] and result["controllers"] == serial[0]["controllers"]
    assert victim not in dict(cluster_processes(two_node_cluster.temp_dirs))
    # without retries the same kill fails the campaign, in one line: the kill did hit a running task
    status, stderr, _ = _kill_a_worker_mid_run(two_node_cluster, "--ray-retries", "0", "--out", str(tmp_path / "once"))
    # (whichever run the worker had: greedy's or the table's, as the host schedules them)
    assert status == 2 and re.search(r"aep: run (greedy|lut) at 10 m/s, seed \d+: its worker died", stderr), stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr


def test_a_wrong_ray_address_is_one_line(tmp_path):
    pytest.importorskip("ray")
    for address, says in (("nohost", "not HOST:PORT"), ("127.0.0.1:1", "no Ray cluster answers there")):
        proc = _run(*SMALL, "--ray-address", address, "--out", str(tmp_path / "c"))
        assert proc.returncode == 2 and says in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    with socket.socket() as other:  # a port where something else than Ray listens
        other.bind(("127.0.0.1", 0))
        other.listen()
        env = dict(os.environ, WAKESTEER_RAY_CONNECT_TIMEOUT_S="5")
        proc = _run(*SMALL, "--ray-address", "127.0.0.1:%d" % other.getsockname()[1], "--out", str(tmp_path / "c"),
                    env=env)
    assert proc.returncode == 2 and "no Ray cluster joined within 5 s" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    steady = _run("--mode", "steady", "--engine", "ray")
    assert steady.returncode == 2 and "--mode dynamic only" in steady.stderr


def test_ray_missing_is_one_line_naming_the_extra(tmp_path):
    (tmp_path / "ray.py").write_text("raise ImportError('no ray here')\n")  # shadows an installed Ray
    env = dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    proc = _run(*SMALL, "--engine", "ray", "--out", str(tmp_path / "c"), env=env)
    assert proc.returncode == 2 and "pip install '.[cluster]'" in proc.stderr and "Traceback" not in proc.stderr
