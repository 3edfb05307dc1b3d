"""The one client of the simulator's and the controller's LCM protocol.

Every Python program that talks to `wakesteer-sim` and `wakesteer-controller` (the envs, the
closed-loop evaluation, hil and soak, replay, the fault trials) does it through `ProtocolClient`:
the LCM handle on the run's URL, the processes it watches, the sim_control_t commands with their
sequence numbers and episodes, retransmission of unanswered commands on the monotonic clock,
the replies matched to their commands, the handshake with the controller, and the accounting of
bad messages.

Bad messages: anything can be published on a shared URL. Every handler the client
installs checks a message's length and fingerprint before decoding it and drops, counted per
channel in `BadMessages`, what is
  * "malformed": shorter or longer than its type's fixed size, or undecodable;
  * "wrong_fingerprint": of another type (or random bytes);
  * "foreign_run": well formed, of another run id (another experiment on the URL, or a forgery).
With a key (key_file, or WAKESTEER_KEY_FILE: wakesteer.bus.signing) every message is signed and every
one received is verified first, dropped and counted as "no_signature", "bad_mac", "replayed" or
"unknown_sender" when it fails. Nothing a sender puts on the wire raises into the caller's loop.

Unsigned (no key), the protocol has no checksum: a same-length copy of a real message with a payload
bit flipped is a well-formed message and is taken as one (the processes' plausibility checks see it).
"""
from __future__ import annotations

import collections
import pathlib
import struct
import subprocess
import time
from typing import Callable, Dict, Iterable, List, Optional

from wakesteer.bus import signing

LCM_QUEUE_CAPACITY = 4096  # messages LCM holds a subscription (its default, 30, drops bursts of 30+ envs)
RETRANSMIT_S = 3.0         # a command unanswered this long is sent again (the simulator answers repeats)
HANDSHAKE_TRIES = 20       # resets (a new episode each) until the controller answers the t = 0 measurement
BAD_KINDS = ("malformed", "wrong_fingerprint", "foreign_run", *signing.VERDICTS)

# Every WakeSteer message starts with its type's 8-byte fingerprint and header_t (run_id first).
FINGERPRINT_AND_RUN_ID = struct.Struct(">Qq")


def scenario_spec_field(spec: str, capacity: int = 512) -> tuple:
    """A scenario spec (wakesteer-sim's --scenario syntax) as sim_control_t's (scenario_spec_len,
    scenario_spec): printable ASCII, at most `capacity` bytes (MAX_SCENARIO_SPEC); else ValueError
    naming the spec, before anything is sent."""
    raw = spec.encode("ascii", "replace") if isinstance(spec, str) else bytes(spec)
    if len(raw) > capacity:
        raise ValueError(f"scenario spec {spec[:60]!r}...: {len(raw)} bytes, at most {capacity}")
    if any(b < 32 or b > 126 for b in raw) or (isinstance(spec, str) and not spec.isascii()):
        raise ValueError(f"scenario spec {spec!r}: printable ASCII only")
    return len(raw), list(raw) + [0] * (capacity - len(raw))


def flag_names(msg_type, prefix: str) -> Dict[int, str]:
    """{bit: name} of a generated type's bit constants, e.g. controller_status_t's FALLBACK_*:
    {1: "inflow_stale", 2: "meas_stale", ...} (the *_MASK constant left out)."""
    return {value: name[len(prefix):].lower() for name, value in vars(msg_type).items()
            if name.startswith(prefix) and not name.endswith("_MASK") and isinstance(value, int)}


class BadMessages:
    """Counts per channel of the messages dropped (BAD_KINDS) and of those taken ("ok")."""

    def __init__(self):
        self.by_channel: Dict[str, collections.Counter] = collections.defaultdict(collections.Counter)

    def count(self, channel: str, kind: str) -> None:
        self.by_channel[channel][kind] += 1

    def dropped(self, channel: Optional[str] = None) -> int:
        """Bad messages dropped on `channel` (all channels: None)."""
        chans = [channel] if channel is not None else list(self.by_channel)
        return sum(self.by_channel[c][k] for c in chans for k in BAD_KINDS)

    def as_dict(self) -> dict:
        return {c: dict(sorted(k.items())) for c, k in sorted(self.by_channel.items())}


class MessageCheck:
    """The fixed size and the fingerprint of one generated type (all WakeSteer types but
    flow_snapshot_t have a fixed size): check(data) says what is wrong, or None."""

    def __init__(self, msg_type):
        self.type = msg_type
        self.fingerprint = msg_type._get_packed_fingerprint()
        self.size = len(msg_type().encode())

    def check(self, data: bytes, run_id: Optional[int]) -> Optional[str]:
        if len(data) < len(self.fingerprint):
            return "malformed"
        if data[:len(self.fingerprint)] != self.fingerprint:
            return "wrong_fingerprint"
        if len(data) != self.size:
            return "malformed"
        if run_id is not None and FINGERPRINT_AND_RUN_ID.unpack_from(data)[1] != run_id:
            return "foreign_run"
        return None

    def decode(self, data: bytes):
        """The message, or None when the generated decoder refuses it (struct.error, ValueError)."""
        try:
            return self.type.decode(data)
        except (struct.error, ValueError, IndexError):
            return None


class ProcessExited(RuntimeError):
    """A watched process ended while the client waited for it."""


class ProtocolClient:
    """One run's side of the protocol on `url`: see the module docstring.
    run_id None: no run filter (a listener of every run on the URL). key_file: the run's key
    (default WAKESTEER_KEY_FILE; neither: unsigned); a refused one raises signing.KeyFileError."""

    def __init__(self, url: str, run_id: Optional[int], timeout_s: float = 120.0, what: str = "wakesteer",
                 key_file: Optional[str] = None):
        import lcm
        from wakesteer_msgs import channels, controller_status_t, header_t, sim_control_t, sim_state_t
        self._channels, self._header_t, self._sim_control_t = channels, header_t, sim_control_t
        self._sim_state_t, self._controller_status_t = sim_state_t, controller_status_t
        self.url, self.run_id, self.timeout_s, self.what = url, run_id, float(timeout_s), what
        self.signing = signing.Signing(key_file, what)
        self.lc = lcm.LCM(url)
        self.bad = BadMessages()
        self.watched: List[tuple] = []   # (name, subprocess.Popen, log path or None)
        self.seq = 0
        self.episodes: Dict[int, int] = {}   # env -> episode its commands carry (default 1)
        self._sent: Dict[int, tuple] = {}    # seq -> (bytes, monotonic time last sent), awaiting a reply
        self.replies_by_seq: Dict[int, object] = {}
        # this run's newest replies to no command awaited: a second answer, another client's of the run
        self.extra_replies = collections.deque(maxlen=1000)
        self.idle_envs: set = set()          # envs whose simulator announced itself (STATE_IDLE)
        self.announced_turbines = 0
        self.status_seen: set = set()        # (env, episode) the controller's status answered
        self.n_retransmits = 0
        self._subs: Dict[str, tuple] = {}    # channel -> (LCM subscription, [handlers])
        self.subscribe(channels.SIM_STATE, sim_state_t, self._on_state)

    # ------------------------------------------------------------------ subscriptions
    def subscribe(self, channel: str, msg_type, handler: Callable) -> Callable:
        """handler(msg) gets this run's well-formed messages of msg_type on channel, decoded once
        for all handlers of the channel; the rest is counted and dropped. Returns the handler,
        the token unsubscribe() takes."""
        if channel not in self._subs:
            check, handlers, signed = MessageCheck(msg_type), [], self.signing.signing

            def on_message(_channel, data, check=check, handlers=handlers):
                if not handlers:  # unsubscribed: the LCM subscription stays (below), nothing is decoded
                    return
                if signed:
                    data = self.verified(channel, data)
                    if data is None:
                        return
                bad = check.check(data, self.run_id)
                msg = check.decode(data) if bad is None else None
                if msg is None:
                    self.bad.count(channel, bad or "malformed")
                    return
                for h in handlers:
                    h(msg)
            sub = self.lc.subscribe(channel, on_message)
            if sub is None:  # LCM could not listen: its socket did not bind (it printed why)
                raise RuntimeError(f"{self.what}: LCM cannot listen on {self.url} (is its port taken?)")
            sub.set_queue_capacity(LCM_QUEUE_CAPACITY)
            self._subs[channel] = (sub, handlers)
        self._subs[channel][1].append(handler)
        return handler

    def subscribe_raw(self, channel: str, handler: Callable) -> Callable:
        """handler(data) reads the bytes itself (the env's hot path: one struct call a message)
        and returns None when it took the message, else the BAD_KINDS name it was dropped as."""
        signed = self.signing.signing  # unsigned: the hot path as it was

        def on_message(_channel, data):
            if signed:
                data = self.verified(channel, data)
            bad = "" if data is None else handler(data)
            if bad:
                self.bad.count(channel, bad)
        sub = self.lc.subscribe(channel, on_message)
        sub.set_queue_capacity(LCM_QUEUE_CAPACITY)
        self._subs[channel] = (sub, [handler])
        return handler

    def verified(self, channel: str, data: bytes) -> Optional[bytes]:
        """The message without its signature when it passes (unsigned: data itself), else None,
        counted under its verdict. Every handler runs this first: nothing unverified is decoded."""
        payload, verdict = self.signing.verify(channel, data)
        if verdict is not None:
            self.bad.count(channel, verdict)
        return payload

    def publish(self, channel: str, data: bytes) -> None:
        """Publish encoded bytes, signed when the client has a key (a repeat is signed anew: a
        copy of the first would be a replay)."""
        self.lc.publish(channel, self.signing.sign(channel, data))

    def unsubscribe(self, channel: str, handler: Callable) -> None:
        """Remove one handler. The channel's LCM subscription stays for the client's life, with
        nothing decoded while it has no handler: one subscription a channel, never LCM's own
        unsubscribe (lcm-proj/lcm#616 reports segfaults around it; the crash that made us look,
        a descriptor leak, is fixed in close())."""
        self._subs[channel][1].remove(handler)

    def _on_state(self, s) -> None:
        if s.ack_seq < 0:
            if s.state == self._sim_state_t.STATE_IDLE:
                self.idle_envs.add(s.header.env_id)
                self.announced_turbines = s.n_turbines
        elif s.ack_seq in self._sent and s.ack_seq not in self.replies_by_seq:
            self.replies_by_seq[s.ack_seq] = s
        else:
            self.extra_replies.append(s)

    def _on_status(self, s) -> None:
        self.status_seen.add((s.header.env_id, s.header.episode))

    # ------------------------------------------------------------------ processes
    def watch(self, proc: subprocess.Popen, name: str, log_path: Optional[str] = None) -> subprocess.Popen:
        """Waiting (pump) stops with ProcessExited when `proc` ends."""
        self.watched.append((name, proc, log_path))
        return proc

    @property
    def processes(self) -> list:
        return [p for _, p, _ in self.watched]

    def log_tail(self, chars: int = 1500) -> str:
        out = []
        for name, _, path in self.watched:
            if path:
                try:
                    out.append(f"[{name}] " + pathlib.Path(path).read_text(errors="replace")[-chars:])
                except OSError:
                    pass
        return "\n".join(out)

    def _check_processes(self, what: str) -> None:
        for name, p, _ in self.watched:
            if p.poll() is not None:
                raise ProcessExited(f"{self.what}: {name} exited ({p.returncode}) while waiting for {what}\n"
                                    + self.log_tail())

    # ------------------------------------------------------------------ waiting
    def handle(self, timeout_ms: int = 50) -> None:
        """Handle what LCM has (waiting up to timeout_ms for the first message)."""
        if self.lc.handle_timeout(timeout_ms) > 0:
            while self.lc.handle_timeout(0) > 0:  # drain what is there before the caller tests again
                pass

    def pump(self, until: Callable[[], bool], what: str = "", wait_s: Optional[float] = None) -> bool:
        """Handle messages until until() holds (True). After wait_s (default timeout_s) seconds:
        False when wait_s was given, else TimeoutError. ProcessExited when a watched one ends."""
        deadline = time.monotonic() + (self.timeout_s if wait_s is None else wait_s)
        while True:
            if until():
                return True
            self._check_processes(what)
            if time.monotonic() > deadline:
                if wait_s is not None:
                    return False
                raise TimeoutError(f"{self.what}: timed out waiting for {what or 'an answer'}\n" + self.log_tail())
            self.handle(min(50, max(1, int(1e3 * (deadline - time.monotonic())))))

    # ------------------------------------------------------------------ commands
    def header(self, env: int, episode: Optional[int] = None, t_s: float = 0.0):
        """A header of this run with the next sequence number (every message the client sends)."""
        h = self._header_t()
        h.run_id, h.env_id, h.seq, h.t_s = self.run_id, env, self.seq, t_s
        h.episode = self.episodes.get(env, 1) if episode is None else episode
        self.seq += 1
        return h

    def control(self, env: int, cmd: int, episode: Optional[int] = None, **fields) -> int:
        """Publish a sim_control_t; returns its seq. Its bytes are kept until its reply came, so that
        replies() can send it again when the command or its reply was lost by a socket."""
        c = self._sim_control_t()
        c.header = self.header(env, episode)
        c.cmd = cmd
        c.n_steps = fields.pop("n_steps", 1)
        field = fields.pop("field", None)  # CMD_RESET's turbulence field; None: the seed's own
        c.field = self._sim_control_t.FIELD_OF_SEED if field is None else int(field)
        if "scenario_spec" in fields:  # a str: the message's fixed byte array and its length
            c.scenario_spec_len, c.scenario_spec = scenario_spec_field(fields.pop("scenario_spec"))
        for k, v in fields.items():
            setattr(c, k, v)
        data = c.encode()
        self.publish(self._channels.SIM_CTRL, data)
        if env >= 0:  # a CLOSE of the whole simulator is not answered by every env
            self._sent[c.header.seq] = (data, time.monotonic())
        return c.header.seq

    def retransmit_unanswered(self, seqs: Iterable[int], retransmit_s: float = RETRANSMIT_S) -> None:
        """Send again each of `seqs` unanswered for retransmit_s (the simulator answers a repeat with
        the same reply and never runs a command twice)."""
        now = time.monotonic()
        for q in seqs:
            if q in self._sent and q not in self.replies_by_seq and now - self._sent[q][1] > retransmit_s:
                self.n_retransmits += 1
                self.publish(self._channels.SIM_CTRL, self._sent[q][0])
                self._sent[q] = (self._sent[q][0], now)

    def reply_to(self, seq: int):
        """The reply to command `seq` if it came (it stays until replies() takes it)."""
        return self.replies_by_seq.get(seq)

    def replies(self, seqs: List[int], what: str = "the simulator's replies",
                retransmit_s: Optional[float] = RETRANSMIT_S) -> list:
        """The replies to the commands `seqs`, in their order. A command unanswered for
        retransmit_s is sent again (None: never; a paced step of many steps is answered only at its
        end and a repeat while it runs is refused)."""
        def answered():
            if retransmit_s is not None:
                self.retransmit_unanswered(seqs, retransmit_s)
            return all(q in self.replies_by_seq for q in seqs)
        self.pump(answered, what)
        for q in seqs:
            self._sent.pop(q, None)
        return [self.replies_by_seq.pop(q) for q in seqs]

    def wait_idle(self, n_envs: int) -> None:
        """Until the simulator (or its workers) announced n_envs envs."""
        self.pump(lambda: len(self.idle_envs) >= n_envs, "the simulator's start")

    def handshake(self, envs: Iterable[int], reset: Callable[[int, int], int], tries: int = HANDSHAKE_TRIES) -> dict:
        """Make sure the controller listens: reset(env, attempt) sends one env's reset of a new
        episode (self.episodes[env]) and returns its seq; the client waits for the controller's
        status of every env's new episode, longer each try. Returns env -> the reset's reply."""
        envs = list(envs)
        self.subscribe(self._channels.CTRL_STATUS, self._controller_status_t, self._on_status)
        try:
            for attempt in range(tries):
                seqs = {e: reset(e, attempt) for e in envs}
                replies = dict(zip(envs, self.replies([seqs[e] for e in envs], "the handshake's resets")))
                bad = [r for r in replies.values() if r.state != self._sim_state_t.STATE_READY]
                if bad:
                    raise RuntimeError(f"{self.what}: reset refused (state {bad[0].state}, error {bad[0].error})\n"
                                       + self.log_tail())
                answered = lambda: all((e, self.episodes[e]) in self.status_seen for e in envs)  # noqa: E731
                if self.pump(answered, "the controller", wait_s=min(RETRANSMIT_S, 0.5 + 0.5 * attempt)):
                    return replies
        finally:
            self.unsubscribe(self._channels.CTRL_STATUS, self._on_status)
        raise TimeoutError(f"{self.what}: no controller of run {self.run_id} answered on {self.url}\n" + self.log_tail())

    def close(self) -> None:
        """Let go of the LCM instance (its sockets and pipes). The subscriptions' handlers refer back
        to their owners, a cycle that lcm-python's objects keep out of the garbage collector's
        reach: without this, every client left 6 descriptors open, and past 1024 LCM's select()
        wrote beyond its fd_set (a benchmark of 250 runs died with SIGSEGV in handle_timeout)."""
        self._subs.clear()
        self.lc = None

    def close_simulator(self) -> None:
        """CMD_CLOSE to every env of the run (the controller exits with the simulator)."""
        self.control(self._header_t.ENV_ALL, self._sim_control_t.CMD_CLOSE, episode=0)

    def stop_processes(self, wait_s: float = 10.0) -> None:
        """Wait for the watched processes to exit (after close_simulator); terminate, then kill,
        the ones that do not."""
        for _, p, _ in self.watched:
            try:
                p.wait(timeout=wait_s)
            except subprocess.TimeoutExpired:
                p.terminate()
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
