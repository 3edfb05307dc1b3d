"""The LCM URL and the processes of a run: private URLs, the simulator and controller command lines,
and SimBus, the protocol client (protocol.py) of the tools that exit with one line on failure
(closed-loop evaluation, python/wakesteer/reliability/hil.py and soak.py)."""
from __future__ import annotations

import itertools
import os
import pathlib
import subprocess
import time
import urllib.parse
from typing import Optional

from wakesteer.common import paths

from wakesteer.bus import netns
from wakesteer.bus.protocol import HANDSHAKE_TRIES, ProcessExited, ProtocolClient

_instances = itertools.count()


def is_private_url(url: str) -> bool:
    """A udpm URL with ttl=0: LCM's multicast stays on this machine."""
    u = urllib.parse.urlsplit(url or "")
    return u.scheme == "udpm" and urllib.parse.parse_qs(u.query).get("ttl") == ["0"]


PRIVATE_PORT_FIRST, PRIVATE_PORT_COUNT = 20000, 12000  # udpm ports of private_lcm_url: 20000-31999


def private_lcm_url(base: Optional[str] = None, own_port: bool = True, make_namespace: bool = False) -> str:
    """A udpm URL on our own port: the group and ttl of `base` (default LCM_DEFAULT_URL, which
    must carry ttl=0), port derived from the pid and an instance counter. own_port=False: `base`
    itself (experiments that share one bus on purpose; run ids keep them apart). make_namespace:
    with no base and no LCM_DEFAULT_URL, move the calling thread into a private network namespace
    first (netns.py; what `gymnasium.make` from a plain program gets)."""
    if base is None:
        base = os.environ.get("LCM_DEFAULT_URL", "")
        if not base and make_namespace:
            base = netns.enter_private()
    if not is_private_url(base):
        raise RuntimeError("WakeSteer needs a private LCM namespace: LCM_DEFAULT_URL must be a udpm URL with "
                           "ttl=0 (run under `tools/wakesteer test` or `tools/wakesteer netns`), or pass lcm_url")
    u = urllib.parse.urlsplit(base)
    if not own_port:
        return base
    group = u.hostname or "239.255.76.67"
    # below Linux's ephemeral ports (32768 and up): a socket the kernel gave one of those (an
    # earlier LCM's sender) would make the bind fail
    port = PRIVATE_PORT_FIRST + (os.getpid() * 7 + next(_instances) * 101) % PRIVATE_PORT_COUNT
    return f"udpm://{group}:{port}?ttl=0&recv_buf_size=4194304"


def die_with_parent() -> None:
    """preexec_fn for the processes the trainer and tools start: Linux sends them SIGTERM when the
    starting thread exits (PR_SET_PDEATHSIG), so a killed trainer leaves no simulator or
    controller behind. A no-op where prctl is unavailable."""
    try:
        import ctypes
        import signal
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass


def binary(name: str, build: Optional[pathlib.Path] = None) -> str:
    """wakesteer-sim, wakesteer-controller, ... (wakesteer.common.paths: the one place that knows where)."""
    return str(paths.binary(name, build))


def worker_env_ids(n_envs: int, n_workers: int) -> list:
    """The env ids of each simulator worker, (first, last): contiguous blocks whose sizes differ by
    at most one (30 envs over 2 workers: (0, 14), (15, 29))."""
    if not 1 <= n_workers <= n_envs:
        raise ValueError(f"simulator workers must be in 1 .. {n_envs} (the envs), not {n_workers}")
    size, extra = divmod(n_envs, n_workers)
    blocks, first = [], 0
    for w in range(n_workers):
        last = first + size + (1 if w < extra else 0) - 1
        blocks.append((first, last))
        first = last + 1
    return blocks


def start_sim_and_controller(start, n_envs: int, run_id: int, sim_args=(), ctrl_args=(), sim_workers: int = 1,
                             build: Optional[pathlib.Path] = None) -> None:
    """Start the simulator (one process, or sim_workers processes serving disjoint blocks of env
    ids, --env-ids) and the one controller of all n_envs envs of run `run_id`.
    start(argv, name) launches one process ("sim", "sim1", ..., "controller")."""
    common = ["--run-id", str(run_id)]
    sim = binary("wakesteer-sim", build)
    if sim_workers == 1:
        start([sim, "--envs", str(n_envs), *common, *sim_args], "sim")
    else:
        for w, (first, last) in enumerate(worker_env_ids(n_envs, sim_workers)):
            start([sim, "--env-ids", f"{first}-{last}", *common, *sim_args], f"sim{w}")
    start([binary("wakesteer-controller", build), "--envs", str(n_envs), *common, *ctrl_args],
          "controller")


class SimBus(ProtocolClient):
    """The protocol client of the tools that end with one line on failure (the closed-loop
    evaluation, hil, soak): a process that exited, a timeout or a refused reset is a SystemExit
    naming the tool. Processes it starts inherit stdout and stderr."""

    def __init__(self, url: str, run_id: int, timeout_s: float, tool: str, key_file: Optional[str] = None):
        from wakesteer.bus.signing import KeyFileError
        try:
            super().__init__(url, run_id, timeout_s, tool, key_file)
        except KeyFileError as e:
            raise SystemExit(f"{tool}: --key: {e}") from None
        self.tool = tool
        self._deadline = time.monotonic() + timeout_s  # the tool's whole run, not each wait

    def start(self, *argv: str, name: Optional[str] = None) -> subprocess.Popen:
        proc = subprocess.Popen(list(argv), preexec_fn=die_with_parent, env=self.process_env())
        return self.watch(proc, name or pathlib.Path(argv[0]).name)

    def process_env(self) -> dict:
        """The environment of the processes it starts: the run's URL and its key."""
        env = dict(os.environ, LCM_DEFAULT_URL=self.url)
        if self.signing.key_file:
            env["WAKESTEER_KEY_FILE"] = os.path.abspath(self.signing.key_file)
        return env

    def start_processes(self, n_envs: int, sim_args=(), ctrl_args=(), sim_workers: int = 1) -> None:
        """The simulator (or its workers) and the controller of this run; waits for every env's
        announcement (STATE_IDLE)."""
        start_sim_and_controller(lambda argv, name: self.start(*argv, name=name), n_envs, self.run_id, sim_args,
                                 ctrl_args, sim_workers)
        self.wait_idle(n_envs)

    def pump(self, until, what: str = "", wait_s: Optional[float] = None) -> bool:
        """ProtocolClient.pump within the tool's deadline: SystemExit on a dead process or at the
        deadline; with wait_s, False once wait_s passed before it."""
        left_s = self._deadline - time.monotonic()
        try:
            if wait_s is not None and wait_s < left_s:
                return super().pump(until, what, wait_s)
            if super().pump(until, what, max(0.0, left_s)):
                return True
        except ProcessExited as e:
            raise SystemExit(str(e).splitlines()[0]) from None
        raise SystemExit(f"{self.tool}: timed out")

    def handshake(self, envs, reset, tries: int = HANDSHAKE_TRIES) -> dict:
        try:
            return super().handshake(envs, reset, tries)
        except (RuntimeError, TimeoutError) as e:
            raise SystemExit(str(e).splitlines()[0]) from None

    def close(self) -> None:
        """Close the simulator (the controller exits with it), make sure both are gone, and let go
        of the LCM instance (ProtocolClient.close)."""
        try:
            self.close_simulator()
            for p in self.processes:
                p.wait(timeout=30)
        finally:
            for p in self.processes:
                if p.poll() is None:
                    p.kill()
            super().close()
