"""A client of the simulator's LCM protocol (closed-loop evaluation, tools/reliability/hil.py): subscribes to the
simulator's replies, sends sim_control_t commands with increasing sequence numbers, waits for the
reply to a command, and stops waiting when a watched process dies or the deadline passes."""
from __future__ import annotations

import itertools
import os
import pathlib
import select
import subprocess
import time
import urllib.parse
from typing import Optional

from wakesteer import paths

from . import netns

_instances = itertools.count()
LCM_QUEUE_CAPACITY = 4096  # messages LCM holds a subscription (its default, 30, drops bursts of 30+ envs)
RETRANSMIT_S = 3.0  # a command unanswered this long is sent again (the simulator answers repeats)


def is_private_url(url: str) -> bool:
    """A udpm URL with ttl=0: LCM's multicast stays on this machine."""
    u = urllib.parse.urlsplit(url or "")
    return u.scheme == "udpm" and urllib.parse.parse_qs(u.query).get("ttl") == ["0"]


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
    port = 20000 + (os.getpid() * 7 + next(_instances) * 101) % 40000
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
    """wakesteer-sim, wakesteer-controller, ... (wakesteer.paths: the one place that knows where)."""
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


class SimBus:
    def __init__(self, url: str, run_id: int, timeout_s: float, tool: str):
        import lcm
        from wakesteer_msgs import channels, header_t, sim_control_t, sim_state_t
        self._channels, self._header_t, self._sim_control_t, self.sim_state_t = channels, header_t, sim_control_t, sim_state_t
        self.url = url
        self.lc = lcm.LCM(url)
        self.run_id, self.tool = run_id, tool
        self.deadline = time.time() + timeout_s
        self.states, self.processes, self._seq = [], [], 0
        self.episodes: dict = {}    # env -> episode its commands carry (1 unless a reset is repeated)
        self._sent: dict = {}       # seq -> (bytes, last sent) of commands awaiting their reply
        self.n_retransmits = 0
        self.lc.subscribe(channels.SIM_STATE, lambda c, d: self.states.append(sim_state_t.decode(d))
                          ).set_queue_capacity(LCM_QUEUE_CAPACITY)

    def subscribe(self, channel: str, handler) -> None:
        self.lc.subscribe(channel, handler).set_queue_capacity(LCM_QUEUE_CAPACITY)

    def start(self, *argv: str) -> subprocess.Popen:
        proc = subprocess.Popen(list(argv), preexec_fn=die_with_parent,
                                env=dict(os.environ, LCM_DEFAULT_URL=self.url))
        self.processes.append(proc)
        return proc

    def start_processes(self, n_envs: int, sim_args=(), ctrl_args=(), sim_workers: int = 1) -> None:
        """The simulator (or its workers) and the controller of this run; waits for every env's
        announcement (STATE_IDLE)."""
        start_sim_and_controller(lambda argv, _name: self.start(*argv), n_envs, self.run_id, sim_args, ctrl_args,
                                 sim_workers)
        self.wait_idle(n_envs)

    def pump(self, until) -> None:
        while time.time() < self.deadline:
            if until():
                return
            dead = [p for p in self.processes if p.poll() is not None]
            if dead:
                raise SystemExit(f"{self.tool}: {pathlib.Path(dead[0].args[0]).name} exited ({dead[0].returncode})")
            r, _, _ = select.select([self.lc.fileno()], [], [], 0.01)
            if r:
                self.lc.handle()
        raise SystemExit(f"{self.tool}: timed out")

    def wait_idle(self, n_envs: int) -> None:
        idle = self.sim_state_t.STATE_IDLE
        self.pump(lambda: len({s.header.env_id for s in self.states if s.state == idle and
                               s.header.run_id == self.run_id}) >= n_envs)

    def control(self, env: int, cmd: int, **fields) -> int:
        """Publish a command; returns its seq. The bytes are kept until its reply came, so that
        replies() can send it again when the reply (or the command) was lost by a socket."""
        c = self._sim_control_t()
        c.header = self._header_t()
        c.header.run_id, c.header.env_id, c.header.seq = self.run_id, env, self._seq
        c.header.episode = self.episodes.get(env, 1)
        self._seq += 1
        c.cmd = cmd
        c.n_steps = fields.pop("n_steps", 1)
        for k, v in fields.items():
            setattr(c, k, v)
        data = c.encode()
        self.lc.publish(self._channels.SIM_CTRL, data)
        self._sent[c.header.seq] = (data, time.time())
        return c.header.seq

    def replies(self, seqs: list, retransmit_s: float = RETRANSMIT_S) -> list:
        """The replies to the commands `seqs`, in their order. A command unanswered for retransmit_s
        is sent again: a paced step of many steps is answered only at its end, so its caller
        passes a retransmit_s beyond the step's duration (a repeat while it runs is refused)."""
        mine = lambda s, q: s.ack_seq == q and s.header.run_id == self.run_id  # noqa: E731
        got = {}

        def done():
            for q in seqs:
                if q not in got:
                    r = next((s for s in self.states if mine(s, q)), None)
                    if r is not None:
                        got[q] = r
                        self._sent.pop(q, None)
                    elif q in self._sent and time.time() - self._sent[q][1] > retransmit_s:
                        self.n_retransmits += 1
                        self.lc.publish(self._channels.SIM_CTRL, self._sent[q][0])
                        self._sent[q] = (self._sent[q][0], time.time())
            return len(got) == len(seqs)
        self.pump(done)
        self.states = [s for s in self.states if s.ack_seq not in got]  # bounded: answered replies go
        return [got[q] for q in seqs]

    def close(self) -> None:
        """Close the simulator (the controller exits with it) and make sure both are gone."""
        try:
            self.control(-1, self._sim_control_t.CMD_CLOSE)
            for p in self.processes:
                p.wait(timeout=30)
        finally:
            for p in self.processes:
                if p.poll() is None:
                    p.kill()
