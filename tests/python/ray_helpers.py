"""A two-node Ray cluster on this machine for the tests (`ray start --head`, then a second
`ray start --address`), on 127.0.0.1, one CPU a node, each node with a temp dir of its own; and
the process tree walk that finds and stops what it started.

Stopping is by process id, never `ray stop` (which stops every Ray process of the machine, other
users' included): every process whose command line names one of the cluster's temp dirs, and
their descendants (the workers, whose titles are ray::...)."""
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import pytest

START_TIMEOUT_S = 120


def _processes():
    """{pid: (parent pid, command line)} of the machine's processes."""
    out = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                state, ppid = f.read().rsplit(")", 1)[1].split()[:2]
            if state == "Z":
                continue  # exited, waiting for a parent that may never reap it
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                cmdline = f.read().replace(b"\0", b" ").decode(errors="replace").strip()
        except (OSError, IndexError, ValueError):
            continue  # gone meanwhile
        out[int(entry)] = (int(ppid), cmdline)
    return out


def children_of(root_pid: int, recursive: bool = True, table=None):
    """[(pid, command line)] of root_pid's children (all descendants when recursive)."""
    table = _processes() if table is None else table
    found, frontier = [], [root_pid]
    while frontier:
        parent = frontier.pop()
        for pid, (ppid, cmdline) in table.items():
            if ppid == parent:
                found.append((pid, cmdline))
                if recursive:
                    frontier.append(pid)
    return found


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def cluster_processes(temp_dirs, table=None):
    """[(pid, command line)] of the cluster of these temp dirs: the processes that name one of
    them and their descendants (the workers, titled ray::...)."""
    table = _processes() if table is None else table
    roots = [pid for pid, (_, cmdline) in table.items() if any(d in cmdline for d in temp_dirs)]
    found = {pid: table[pid][1] for pid in roots}
    for root in roots:
        found.update(children_of(root, table=table))
    found.pop(os.getpid(), None)
    return sorted(found.items())


def _cluster_pids(temp_dirs):
    return {pid for pid, _ in cluster_processes(temp_dirs)}


def stop_cluster(temp_dirs, grace_s: float = 2.0) -> None:
    """SIGTERM, then SIGKILL after grace_s, to every process of the cluster of these temp dirs."""
    pids = _cluster_pids(temp_dirs)
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pid in pids:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + grace_s
        while time.monotonic() < deadline and any(_alive(p) for p in pids):
            time.sleep(0.2)
        pids = {p for p in pids if _alive(p)} | _cluster_pids(temp_dirs)
        if not pids:
            return


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ray_start(*args):
    ray_cli = pathlib.Path(sys.executable).parent / "ray"
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    proc = subprocess.run([str(ray_cli), "start", "--node-ip-address=127.0.0.1", "--num-cpus=1",
                           "--disable-usage-stats", *args], capture_output=True, text=True,
                          timeout=START_TIMEOUT_S, env=env)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]


class Cluster:
    def __init__(self, address: str, temp_dirs):
        self.address, self.temp_dirs = address, temp_dirs


@pytest.fixture(scope="module")
def two_node_cluster():
    """The cluster (its head's address HOST:PORT, its temp dirs); stopped afterwards whatever happened."""
    pytest.importorskip("ray")
    # short paths: Ray's unix sockets live under the temp dir (108 bytes at most)
    temp_dirs = [tempfile.mkdtemp(prefix="wsray", dir="/tmp") for _ in range(2)]
    port = _free_port()
    try:
        _ray_start("--head", f"--port={port}", f"--temp-dir={temp_dirs[0]}", "--include-dashboard=false")
        _ray_start(f"--address=127.0.0.1:{port}", f"--temp-dir={temp_dirs[1]}", '--resources={"second_node": 1}')
        yield Cluster(f"127.0.0.1:{port}", temp_dirs)
    finally:
        stop_cluster(temp_dirs)
        for d in temp_dirs:
            shutil.rmtree(d, ignore_errors=True)


@pytest.fixture
def local_ray_env():
    """The environment of a driver that starts a local Ray (ray.init()): its Ray's files under a
    temp dir of its own (RAY_TMPDIR), whose processes are stopped afterwards even if the driver
    was killed before its ray.shutdown()."""
    temp_dir = tempfile.mkdtemp(prefix="wsray", dir="/tmp")
    try:
        yield dict(os.environ, RAY_TMPDIR=temp_dir, RAY_USAGE_STATS_ENABLED="0")
    finally:
        stop_cluster([temp_dir])
        shutil.rmtree(temp_dir, ignore_errors=True)
