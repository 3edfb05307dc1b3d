"""An attacker on a signed WakeSteer LCM URL (tests/python/test_signing_attack.py runs it as a process).

    python lcm_attacker.py URL RECORDED_LOG MESSAGES RATE_PER_S REPORT_JSON

It listens until it hears the run's controller (a controller_status_t), then publishes MESSAGES
well-formed messages of the run at RATE_PER_S, over every channel but the flow snapshots, in turn:
  * "wrong_key": the newest real message of the channel (a default one of the run where none was
    heard; on WAKESTEER_SIM_CTRL every other one a CMD_CLOSE of every env) signed with another key
    (each one made is sent Attack.REFRESH times);
  * "unsigned": the same, without a signature;
  * "replay_log": the recorded, correctly signed messages of an earlier run (RECORDED_LOG, an
    `eval --lcm-log` made with the run's key), one after the other;
  * "replay_live": the newest real signed message of the channel, sent again as it was heard.
Then it waits a second for the receivers to drain their sockets, reads the kernel's drop counts
of the URL's port (/proc/net/udp: datagrams no receiver got, so none could count them) and writes
REPORT_JSON: what it sent per channel and kind, the drops, and whether the run closed before it
was done (it stops then).
"""
import json
import secrets
import struct
import sys
import threading
import time
import urllib.parse

from wakesteer.bus import signing

KINDS = ("wrong_key", "unsigned", "replay_log", "replay_live")


def default_message(msg_type, run_id: int) -> bytes:
    m = msg_type()
    m.header.run_id = run_id
    return m.encode()


def close_command(run_id: int) -> bytes:
    from wakesteer_msgs import header_t, sim_control_t
    c = sim_control_t()
    c.header.run_id, c.header.env_id = run_id, header_t.ENV_ALL
    c.cmd = sim_control_t.CMD_CLOSE
    return c.encode()


def sender_of(data: bytes):
    """The sender id of a signed-looking message (None: no trailer)."""
    n = len(data)
    if n < signing.TRAILER_BYTES + 16 or data[n - signing.TRAILER_BYTES:n - signing.TRAILER_BYTES + 4] != signing.MAGIC:
        return None
    return struct.unpack_from(">I", data, n - signing.TRAILER_BYTES + 4)[0]


class Listener:
    """The run's newest real message a channel (signed as heard, and its payload), the run id from
    the first controller status, and whether the simulator announced its close. Real: signed by
    none of the senders in `not_real` (the attacker's own, the recording's)."""

    def __init__(self, lc, channels: list, not_real: set):
        from wakesteer_msgs import channels as names, sim_state_t
        self.lock, self.heard, self.run_id, self.closed, self.not_real = threading.Lock(), {}, None, False, not_real
        self._status_channel, self._state_channel, self._sim_state_t = names.CTRL_STATUS, names.SIM_STATE, sim_state_t
        for ch in channels:
            lc.subscribe(ch, self._keep)

    def _keep(self, channel, data):
        sender = sender_of(data)
        if sender is None or sender in self.not_real:
            return
        payload = data[:-signing.TRAILER_BYTES]
        run_id = struct.unpack_from(">q", payload, 8)[0]
        with self.lock:
            if self.run_id is None and channel == self._status_channel:
                self.run_id = run_id
            if self.run_id is not None and run_id == self.run_id:
                self.heard[channel] = (data, payload)
                if channel == self._state_channel and payload[:8] == self._sim_state_t._get_packed_fingerprint() \
                        and self._sim_state_t.decode(payload).state == self._sim_state_t.STATE_CLOSED:
                    self.closed = True

    def newest(self, channel):
        with self.lock:
            return self.heard.get(channel)


def recorded_messages(path: str, channels: list) -> dict:
    import lcm
    out = {ch: [] for ch in channels}
    for ev in lcm.EventLog(path, "r"):
        if ev.channel in out:
            out[ev.channel].append(ev.data)
    return out


def kernel_drops(url: str) -> int:
    """Datagrams the kernel dropped on the URL's port, over every socket of this namespace."""
    port = f"{urllib.parse.urlsplit(url).port:04X}"
    drops = 0
    with open("/proc/net/udp") as f:
        for line in f.readlines()[1:]:
            cols = line.split()
            if cols[1].endswith(":" + port):
                drops += int(cols[-1])
    return drops


class Attack:
    """The attacker's messages: (channel, kind, bytes). Each forged one is made once and sent
    REFRESH times (the receivers refuse them on their MAC or missing trailer either way), so that
    the attacker's rate is its sockets', not its signing's."""

    REFRESH = 64

    def __init__(self, listener: Listener, recorded: dict, types: dict, forger: signing.Signer):
        self.listener, self.recorded, self.types, self.forger = listener, recorded, types, forger
        self.next_recorded = {ch: 0 for ch in recorded}
        self.made: dict = {}   # (channel, kind) -> (bytes, times sent)
        self.n_close = 0

    def payload(self, channel: str) -> bytes:
        from wakesteer_msgs import channels
        run_id = self.listener.run_id
        if channel == channels.SIM_CTRL:
            self.n_close += 1
            if self.n_close % 2:
                return close_command(run_id)
        heard = self.listener.newest(channel)
        return heard[1] if heard else default_message(self.types[channel], run_id)

    def forged(self, channel: str, kind: str) -> bytes:
        data, uses = self.made.get((channel, kind), (None, self.REFRESH))
        if uses >= self.REFRESH:
            data, uses = self.payload(channel), 0
            if kind == "wrong_key":
                data = self.forger.sign(channel, data)
        self.made[(channel, kind)] = (data, uses + 1)
        return data

    def message(self, channel: str, kind: str) -> tuple:
        if kind == "replay_live":
            heard = self.listener.newest(channel)
            if heard:
                return kind, heard[0]
            kind = "replay_log"  # nothing real on the channel (e.g. no trainer): the recording
        if kind == "replay_log":
            log = self.recorded[channel]
            if log:
                self.next_recorded[channel] += 1
                return kind, log[self.next_recorded[channel] % len(log)]
            kind = "wrong_key"
        return kind, self.forged(channel, kind)


def main(url: str, log_path: str, n_messages: int, rate_per_s: float, report_path: str) -> int:
    import lcm
    import wakesteer_msgs as msgs
    from wakesteer_msgs import channels as names
    types = {ch: getattr(msgs, name) for name, ch in names.BY_TYPE.items() if ch != names.FLOW}
    channels = sorted(types)
    recorded = recorded_messages(log_path, channels)
    forger = signing.Signer(secrets.token_bytes(signing.KEY_BYTES))
    not_real = {forger.sender_id} | {sender_of(d) for msgs_ in recorded.values() for d in msgs_}
    listen = lcm.LCM(url)
    listener = Listener(listen, channels, not_real)
    stop = threading.Event()
    threading.Thread(target=lambda: [listen.handle_timeout(50) for _ in iter(stop.is_set, True)], daemon=True).start()
    print("ready", flush=True)
    while listener.run_id is None:
        time.sleep(0.01)
    lc, attack = lcm.LCM(url), Attack(listener, recorded, types, forger)
    sent = {ch: {k: 0 for k in KINDS} for ch in channels}
    t0 = time.monotonic()
    for n in range(n_messages):
        if listener.closed:
            break
        ch = channels[n % len(channels)]
        kind, data = attack.message(ch, KINDS[(n // len(channels)) % len(KINDS)])
        lc.publish(ch, data)
        sent[ch][kind] += 1
        ahead_s = (n + 1) / rate_per_s - (time.monotonic() - t0)
        if ahead_s > 0.002:
            time.sleep(ahead_s)
    wall_s = time.monotonic() - t0
    time.sleep(1.0)  # the receivers drain their sockets
    report = {"sent": sent, "total": sum(sum(k.values()) for k in sent.values()), "wall_s": round(wall_s, 2), "kernel_drops": kernel_drops(url),
              "closed_before_done": listener.closed, "run_id": listener.run_id}
    stop.set()
    with open(report_path, "w") as f:
        json.dump(report, f)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), sys.argv[5]))
