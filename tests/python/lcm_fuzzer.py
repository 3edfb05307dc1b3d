"""A black-box fuzzer of a WakeSteer LCM URL (tests/python/test_python_fuzz.py runs it as a process).

    python lcm_fuzzer.py URL RATE_PER_S MAX_MESSAGES SEED REPORT_JSON

Publishes malformed messages on every WakeSteer channel at RATE_PER_S until MAX_MESSAGES are sent
(or it gets SIGTERM), then writes REPORT_JSON and exits: per channel the messages sent of each kind the
receivers count them as (wakesteer.bus.protocol.BAD_KINDS) and the monotonic send times.
It copies the real messages it hears (the newest well-formed one a channel) and garbles them:
  * "malformed": truncated (and bits flipped in what is left), or extended by random bytes;
  * "wrong_fingerprint": a bit flipped in the fingerprint, another type's message, random bytes;
  * "foreign_run": the real message with another run id (a bit flipped in it, or a random one).
Nothing it sends is a well-formed message of a real run, so no receiver may act on any of it.
"""
import json
import random
import signal
import struct
import sys
import threading
import time

from wakesteer.bus.protocol import BAD_KINDS, FINGERPRINT_AND_RUN_ID, MessageCheck

RUN_ID_AT = 8  # header_t.run_id: the 8 bytes after the fingerprint
# Truncations and random bytes stay under this: every process's socket gets every message on the
# port, and a socket whose buffer garbage filled would drop the real traffic too.
SHORT_BYTES = 300


class Templates:
    """The newest real message of each channel (a default-encoded one until one is heard)."""

    def __init__(self, lc, checks: dict, foreign_ids: set):
        self.checks, self.foreign_ids, self.lock = checks, foreign_ids, threading.Lock()
        self.latest = {ch: c.type().encode() for ch, c in checks.items()}
        for ch in checks:
            lc.subscribe(ch, self._keep)

    def _keep(self, channel, data):
        check = self.checks[channel]
        if check.check(data, None) is None and FINGERPRINT_AND_RUN_ID.unpack_from(data)[1] not in self.foreign_ids:
            with self.lock:
                self.latest[channel] = data

    def get(self, channel) -> bytes:
        with self.lock:
            return self.latest[channel]


def flip_bit(data: bytes, lo: int, hi: int, rng: random.Random) -> bytes:
    b = bytearray(data)
    i = rng.randrange(lo, hi)
    b[i] ^= 1 << rng.randrange(8)
    return bytes(b)


def garble(real: bytes, other_type: bytes, rng: random.Random, foreign_ids: set) -> tuple:
    """(kind, bytes) of one malformed copy of `real`."""
    k = rng.randrange(8)
    if k == 0:  # truncated (short: the sockets' buffers are for the real traffic)
        return "malformed", real[:rng.randrange(0, min(len(real), SHORT_BYTES))]
    if k == 1:  # truncated past the header, a bit flipped in what is left
        cut = real[:rng.randrange(FINGERPRINT_AND_RUN_ID.size + 1, min(len(real), SHORT_BYTES))]
        return "malformed", flip_bit(cut, FINGERPRINT_AND_RUN_ID.size, len(cut), rng)
    if k == 2:  # extended
        return "malformed", real + rng.randbytes(rng.randrange(1, 64))
    if k == 3:
        return "wrong_fingerprint", flip_bit(real, 0, 8, rng)
    if k == 4:
        return "wrong_fingerprint", other_type
    if k == 5:  # random bytes, at least a fingerprint and a run id long
        return "wrong_fingerprint", rng.randbytes(rng.randrange(FINGERPRINT_AND_RUN_ID.size, SHORT_BYTES))
    if k == 6:
        forged = flip_bit(real, RUN_ID_AT, RUN_ID_AT + 8, rng)
    else:
        forged = real[:RUN_ID_AT] + struct.pack(">q", rng.randrange(1, 2**62)) + real[RUN_ID_AT + 8:]
    foreign_ids.add(FINGERPRINT_AND_RUN_ID.unpack_from(forged)[1])
    return "foreign_run", forged


def main(url: str, rate_per_s: float, max_messages: int, seed: int, report_path: str) -> int:
    import lcm
    import wakesteer_msgs as msgs
    import wakesteer_msgs.channels  # noqa: F401  (msgs.channels)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    checks = {ch: MessageCheck(getattr(msgs, name)) for name, ch in msgs.channels.BY_TYPE.items()
              if ch != msgs.channels.FLOW}  # the 33 kB flow snapshots: nobody listens to them in a run
    channels = sorted(checks)
    rng = random.Random(seed)
    foreign_ids: set = set()
    listener = lcm.LCM(url)
    templates = Templates(listener, checks, foreign_ids)
    threading.Thread(target=lambda: [listener.handle_timeout(50) for _ in iter(stop.is_set, True)],
                     daemon=True).start()
    lc = lcm.LCM(url)
    sent = {ch: {k: 0 for k in BAD_KINDS} for ch in channels}
    times = {ch: [] for ch in channels}
    print("ready", flush=True)
    t0, n = time.monotonic(), 0
    while n < max_messages and not stop.is_set():
        ch = channels[n % len(channels)]
        other = templates.get(channels[(n + 1 + rng.randrange(len(channels) - 1)) % len(channels)])
        kind, data = garble(templates.get(ch), other, rng, foreign_ids)
        lc.publish(ch, data)
        sent[ch][kind] += 1
        times[ch].append(round(time.monotonic(), 4))
        n += 1
        ahead_s = n / rate_per_s - (time.monotonic() - t0)
        if ahead_s > 0.002:
            time.sleep(ahead_s)
    stop.set()
    with open(report_path, "w") as f:
        json.dump({"sent": sent, "times": times, "total": n, "wall_s": time.monotonic() - t0}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]))
