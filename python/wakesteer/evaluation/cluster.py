"""Closed-loop runs as Ray tasks: a local Ray instance (`ray.init()`) or an existing cluster
(`--ray-address`), each run in a network namespace of its own on whichever node takes it
(wakesteer.evaluation.isolated). Ray is the optional extra `cluster` (`pip install .[cluster]`); without it
everything else in WakeSteer works and only this module refuses, with one line.

A task is a pure function of its arguments (the simulator and the controller are deterministic
in lockstep), so a result does not depend on the node, the order or a retry: a worker killed
mid-run (kill -9) is run again from the start, up to `retries` times.
"""
from __future__ import annotations

import os
import socket
import sys
import threading
from typing import Callable, Iterable, Mapping, Optional

ADDRESS_PROBE_TIMEOUT_S = 5.0
# ray.init waits for ever on a port where something other than Ray answers
CONNECT_TIMEOUT_S = float(os.environ.get("WAKESTEER_RAY_CONNECT_TIMEOUT_S", "60"))
TASK_CPUS = 1  # a run's driver, simulator and controller take turns (lockstep): one CPU between them


class ClusterError(RuntimeError):
    """What the user has to change, in one line (no Ray traceback)."""


def import_ray():
    """The ray module, or ClusterError saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ClusterError("--engine ray needs Ray: pip install '.[cluster]' (or pip install 'ray==2.40.0')") from None
    return ray


def parse_address(address: str) -> Optional[tuple]:
    """(host, port) of HOST:PORT or ray://HOST:PORT, None for "auto"; ClusterError for anything
    else (no Ray needed: a typo is refused before anything starts)."""
    if address == "auto":
        return None
    hostport = address[len("ray://"):] if address.startswith("ray://") else address
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ClusterError(f"--ray-address {address!r}: not HOST:PORT (the head's `ray start --head --port`), "
                           "ray://HOST:PORT or auto")
    return host, int(port)


def check_address(address: str) -> None:
    """ClusterError unless `address` is "auto" or host:port (ray://host:port) with something
    listening: a wrong address fails in seconds, not after Ray's minute of retries."""
    parsed = parse_address(address)
    if parsed is None:
        return
    host, port = parsed
    try:
        with socket.create_connection((host.strip("[]"), port), timeout=ADDRESS_PROBE_TIMEOUT_S):
            pass
    except OSError as e:
        raise ClusterError(f"--ray-address {address}: no Ray cluster answers there ({e.strerror or e}); "
                           "start one with `ray start --head --port=PORT`, or leave --ray-address out "
                           "for a local Ray") from None


def _exit_unless_joined(joined: threading.Event, address: str, tool: str) -> None:
    """A watchdog: one line and exit 2 when ray.init has not joined within CONNECT_TIMEOUT_S
    (it cannot be interrupted from Python)."""
    if not joined.wait(CONNECT_TIMEOUT_S):
        sys.stderr.write(f"{tool}: --ray-address {address}: no Ray cluster joined within {CONNECT_TIMEOUT_S:g} s "
                         "(is it a Ray head's port, `ray start --head --port`? the same Ray version?)\n")
        sys.stderr.flush()
        os._exit(2)


def start(address: Optional[str] = None, num_cpus: Optional[int] = None, tool: str = "wakesteer") -> dict:
    """Joins the cluster at `address`, or starts a local Ray with num_cpus CPUs (on 127.0.0.1);
    the cluster's description {"address", "nodes", "cpus"}. ClusterError on failure; an address
    where no Ray answers exits with one line after CONNECT_TIMEOUT_S."""
    ray = import_ray()
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # Ray's usage report would leave the machine
    if address is not None:
        check_address(address)
    settings = {"include_dashboard": False, "logging_level": "ERROR", "log_to_driver": False}
    joined = threading.Event()
    try:
        if address is None:
            ray.init(num_cpus=num_cpus, _node_ip_address="127.0.0.1", **settings)
        else:
            threading.Thread(target=_exit_unless_joined, args=(joined, address, tool), daemon=True).start()
            ray.init(address=address, **settings)
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as e:
        raise ClusterError(f"--ray-address {address}: Ray could not join it: {str(e).splitlines()[0]}") from None
    finally:
        joined.set()
    nodes = [n for n in ray.nodes() if n.get("Alive")]
    cpus = int(ray.cluster_resources().get("CPU", 0))
    if cpus < TASK_CPUS:
        shutdown()
        raise ClusterError(f"the Ray cluster at {address or 'local'} has no CPU for a task (ray start --num-cpus)")
    return {"address": address or "local", "nodes": len(nodes), "cpus": cpus}


def shutdown() -> None:
    """Disconnects (a local Ray: stops its processes). Safe to call when Ray never started."""
    try:
        import ray
    except ImportError:
        return
    if ray.is_initialized():
        ray.shutdown()


def closed_loop_run(kwargs: Mapping, files: Mapping[str, bytes]) -> dict:
    """The task: one run in its own namespace, and the node that ran it."""
    import ray

    from wakesteer.evaluation.isolated import run_closed_loop
    result = run_closed_loop(kwargs, files)
    result["ray_node_id"] = ray.get_runtime_context().get_node_id()
    return result


def run_all(runs: Iterable[tuple], on_done: Callable[[object, dict], None], retries: int = 3,
            stop_after: Optional[int] = None, name_of: Callable[[object], str] = str) -> int:
    """Submits every (key, kwargs, files) of `runs` and calls on_done(key, result) as each
    finishes, in the order they finish; the number finished. stop_after: cancel the rest after
    that many (or raise from on_done). A failed run is ClusterError naming it (name_of(key)):
    the child's line, or its worker's death once the retries are spent."""
    ray = import_ray()
    task = ray.remote(num_cpus=TASK_CPUS, max_retries=retries, retry_exceptions=False)(closed_loop_run)
    pending = {task.remote(kwargs, files): key for key, kwargs, files in runs}
    finished = 0
    try:
        while pending and (stop_after is None or finished < stop_after):
            ready, _ = ray.wait(list(pending), num_returns=1)
            key = pending.pop(ready[0])
            on_done(key, _result(ray, ready[0], name_of(key), retries))
            finished += 1
    finally:
        for ref in pending:  # stopped early or failed: the rest need not run
            ray.cancel(ref, force=True)
    return finished


def _result(ray, ref, name: str, retries: int) -> dict:
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as e:  # the run itself failed: its child's line
        cause = getattr(e, "cause", None)
        text = str(cause) if cause is not None else str(e)
        raise ClusterError(f"run {name}: {text.strip().splitlines()[-1] if text.strip() else type(e).__name__}") from None
    except ray.exceptions.RayError as e:  # its worker or node died more often than the retries
        raise ClusterError(f"run {name}: its worker died {retries + 1} time(s) ({type(e).__name__}; "
                           "--ray-retries N runs it again N times)") from None
