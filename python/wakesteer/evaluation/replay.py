#!/usr/bin/env python3
"""replay: feed a recorded run's simulator messages to a fresh controller and compare its answers.

Reads an LCM log (`tools/wakesteer eval --lcm-log FILE`, or any LCM log of a run), starts
wakesteer-controller with the recorded arguments (the log's WAKESTEER_LOG_INFO annotation; CONTROLLER
ARGS after the log replace them), publishes every recorded input of the run in the recorded order
(measurements, truth, sim states, the trainer's estimates and rates), and before going past a
recorded yaw command waits for the controller's own answer to that measurement, so nothing queues
up or is dropped. Then every yaw_command_t must equal the recorded one byte for byte, and every
controller_status_t too apart from its wall-clock solve times. Prints one JSON line; exit 0 when all
are identical, 1 when some differ, 2 when the log cannot be replayed (lost messages, no run).
With a key (--key FILE or WAKESTEER_KEY_FILE) the log's messages are verified with it first: what
fails (no signature, a bad MAC) is not replayed, and the JSON counts it (log_verification); the
replay's own messages to the controller are signed with it. A signed log needs its key.
Must run in an LCM namespace (`tools/wakesteer replay` makes one).
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import shlex
import subprocess
import sys
import threading
import time

from wakesteer.bus import signing
from wakesteer.common.jsonreport import emit

REPO = pathlib.Path(__file__).resolve().parents[3]
WALL_CLOCK_FIELDS = ("last_solve_time_ms", "max_solve_time_ms")  # controller_status_t, diagnostic only


class UnverifiedLog(ValueError):
    """A signed log without its key."""


def looks_signed(data: bytes) -> bool:
    n = len(data)
    return n >= signing.TRAILER_BYTES and data[n - signing.TRAILER_BYTES:n - signing.TRAILER_BYTES + 4] == signing.MAGIC


def load(path, lcm, msgs, sig=None):
    """(channel, data, decoded or None) of the log's events, the LOG_INFO annotation and the
    verification's counts. With sig (signing.Signing) every message's MAC is checked and its
    signature taken off; one that fails is left out, as a controller would have dropped it."""
    from wakesteer.bus.lcmlog import LOG_INFO
    from wakesteer.bus.protocol import MessageCheck
    checks = {ch: MessageCheck(getattr(msgs, name)) for name, ch in msgs.channels.BY_TYPE.items()}
    events, info, verdicts = [], None, {"ok": 0, "no_signature": 0, "bad_mac": 0}
    for ev in lcm.EventLog(str(path), "r"):
        data = ev.data
        if ev.channel == LOG_INFO and info is None:
            info = json.loads(data)
            continue
        if ev.channel not in checks:
            continue
        if sig is not None and sig.signing:
            data, verdict = sig.check_recorded(ev.channel, data)
            verdicts[verdict or "ok"] += 1
            if data is None:
                continue
        elif looks_signed(data) and len(data) == checks[ev.channel].size + signing.TRAILER_BYTES:
            raise UnverifiedLog(f"{path}: its messages are signed: give its key (--key FILE or {signing.KEY_ENV})")
        check = checks[ev.channel]  # a malformed message (None) is still sent, as the controller got it
        events.append((ev.channel, data, check.decode(data) if check.check(data, None) is None else None))
    return events, info, verdicts


def gaps(events, channel, run_id):
    """Messages of the run lost by the recording: holes in each env's seq of `channel`."""
    last, lost = {}, 0
    for ch, _, m in events:
        if ch == channel and m is not None and m.header.run_id == run_id:
            e = m.header.env_id
            if e in last and m.header.seq > last[e] + 1:
                lost += m.header.seq - last[e] - 1
            last[e] = max(last.get(e, -1), m.header.seq)
    return lost


def diff_fields(a, b):
    return [f for f in a.__slots__ if getattr(a, f) != getattr(b, f) and
            not (f == "header" and a.header.encode() == b.header.encode())]


def main(argv=None) -> int:
    import lcm
    import wakesteer_msgs as msgs
    from wakesteer_msgs import channels, controller_status_t, yaw_command_t
    from wakesteer.bus.protocol import ProtocolClient
    from wakesteer.bus.simbus import binary, die_with_parent, private_lcm_url
    ap = argparse.ArgumentParser(prog="wakesteer replay", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("log", help="LCM log file of the run")
    ap.add_argument("--run-id", type=int, help="the run to replay (default: the log's)")
    ap.add_argument("--answer-timeout", type=float, default=10.0, help="wall seconds to wait for one answer")
    ap.add_argument("--json", help="write the result here as well")
    ap.add_argument("--controller-command", metavar="CMD",
                    help="the controller to replay into, as a command line (default: the build's wakesteer-controller), "
                         "e.g. 'qemu-aarch64 -L / build-aarch64/controller/process/wakesteer-controller'")
    signing.add_key_argument(ap)
    args, ctrl_args = ap.parse_known_args(argv)
    signing.use_key_argument(ap, args)
    ctrl_args = [a for a in ctrl_args if a != "--"]
    sig = signing.Signing(None, "wakesteer replay")
    try:
        events, info, verdicts = load(args.log, lcm, msgs, sig)
    except UnverifiedLog as e:
        print(f"wakesteer replay: {e}", file=sys.stderr)
        return 2
    if sig.signing and not verdicts["ok"]:
        print(f"wakesteer replay: no message of {args.log} verifies with the key {sig.key_file} {verdicts}",
              file=sys.stderr)
        return 2
    run_id = args.run_id if args.run_id is not None else (info or {}).get("run_id")
    if run_id is None:
        runs = {m.header.run_id for ch, _, m in events if ch == channels.YAW_CMD and m is not None}
        if len(runs) != 1:
            print(f"wakesteer replay: the log holds runs {sorted(runs)}: choose one with --run-id", file=sys.stderr)
            return 2
        run_id = runs.pop()
    mine = lambda m: m is not None and m.header.run_id == run_id  # noqa: E731
    inputs = (channels.MEAS, channels.TRUTH, channels.SIM_STATE, channels.INFLOW_EST, channels.YAW_RATE)
    recorded = {ch: {(m.header.env_id, m.header.seq): (d, m) for c, d, m in events if c == ch and mine(m)}
                for ch in (channels.YAW_CMD, channels.CTRL_STATUS)}
    lost = {ch: gaps(events, ch, run_id) for ch in (channels.MEAS, channels.TRUTH, channels.YAW_CMD, channels.CTRL_STATUS)}
    if not recorded[channels.YAW_CMD] or any(lost.values()):
        print(f"wakesteer replay: run {run_id} in {args.log}: {len(recorded[channels.YAW_CMD])} yaw commands, "
              f"messages lost by the recording {lost}: nothing to compare", file=sys.stderr)
        return 2
    if not ctrl_args:
        if not info:
            print("wakesteer replay: the log has no controller arguments (WAKESTEER_LOG_INFO): give them", file=sys.stderr)
            return 2
        ctrl_args = list(info["controller_args"])
    n_envs = 1 + max(m.header.env_id for c, _, m in events if c == channels.MEAS and mine(m))
    if "--run-id" not in ctrl_args:
        ctrl_args += ["--run-id", str(run_id)]
    if "--envs" not in ctrl_args:
        ctrl_args += ["--envs", str(n_envs)]

    url = private_lcm_url()
    bus = ProtocolClient(url, run_id, what="wakesteer replay")  # the replayed controller's answers, bad ones dropped
    got = {channels.YAW_CMD: {}, channels.CTRL_STATUS: {}}
    answered = set()  # (env, meas_seq) the controller answered

    def keep(ch, t):
        def on(m):  # well formed and of the run: its bytes are its encoding
            got[ch][(m.header.env_id, m.header.seq)] = (m.encode(), m)
            if ch == channels.YAW_CMD:
                answered.add((m.header.env_id, m.meas_seq))
        bus.subscribe(ch, t, on)
    keep(channels.YAW_CMD, yaw_command_t)
    keep(channels.CTRL_STATUS, controller_status_t)
    t_wall = time.time()
    controller = shlex.split(args.controller_command) if args.controller_command else [binary("wakesteer-controller")]
    proc = subprocess.Popen([*controller, *ctrl_args], preexec_fn=die_with_parent,
                            env=dict(os.environ, LCM_DEFAULT_URL=url), stderr=subprocess.PIPE, text=True)
    subscribed = threading.Event()

    def forward_stderr():  # the controller logs undecodable bytes and changes no state: our probe
        for line in proc.stderr:
            if "undecodable farm_measurements_t" in line and not subscribed.is_set():
                subscribed.set()
                continue
            sys.stderr.write(line)
    threading.Thread(target=forward_stderr, daemon=True).start()

    def pump(until, timeout_s):
        end = time.monotonic() + timeout_s
        while not until() and time.monotonic() < end:
            bus.handle(10)
        return until()
    try:
        for _ in range(80):  # until the controller is subscribed to everything
            bus.publish(channels.MEAS, b"wakesteer replay probe")
            if subscribed.wait(0.25) or proc.poll() is not None:
                break
        if not subscribed.is_set():
            print(f"wakesteer replay: the controller did not start (exit {proc.poll()})", file=sys.stderr)
            return 2
        stuck = None
        for ch, data, m in events:
            if ch in inputs and (m is None or mine(m)):
                bus.publish(ch, data)
            elif ch == channels.YAW_CMD and mine(m):
                key = (m.header.env_id, m.meas_seq)
                if not pump(lambda: key in answered, args.answer_timeout):
                    stuck = {"env": key[0], "meas_seq": key[1]}
                    break
        n_want = {ch: len(v) for ch, v in recorded.items()}
        pump(lambda: all(len(got[ch]) >= n for ch, n in n_want.items()), 2.0)  # the last status trails
        try:
            proc.wait(timeout=10)  # the recorded CLOSED state ends it
        except subprocess.TimeoutExpired:
            proc.terminate()
            proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()

    def normalised(d, m, ch):
        if ch != channels.CTRL_STATUS:
            return d
        for f in WALL_CLOCK_FIELDS:
            setattr(m, f, 0.0)
        return m.encode()
    result = {"log": str(args.log), "run_id": run_id, "controller": controller, "controller_args": ctrl_args,
              "stuck_at": stuck, "signed": sig.signing, "log_verification": verdicts if sig.signing else None}
    first = None
    for ch, key in ((channels.YAW_CMD, "commands"), (channels.CTRL_STATUS, "statuses")):
        want, have = recorded[ch], got[ch]
        same = 0
        for k in sorted(set(want) | set(have)):
            if k in want and k in have and normalised(*want[k], ch) == normalised(*have[k], ch):
                same += 1
            elif first is None:
                first = {"channel": ch, "env": k[0], "seq": k[1],
                         "fields": diff_fields(want[k][1], have[k][1]) if k in want and k in have
                         else ("missing in the replay" if k in want else "not in the log")}
        result.update({key: len(want), f"{key}_replayed": len(have), f"{key}_identical": same})
    result["first_difference"] = first
    # how far apart the set points of differing commands are (another build of the controller,
    # e.g. the aarch64 firmware's: round-off shows here, a different decision as degrees)
    yaw_gaps = [abs(a - b) for k, (_, w) in recorded[channels.YAW_CMD].items() if k in got[channels.YAW_CMD]
                for a, b in zip(w.yaw_offset_deg[:w.n_turbines], got[channels.YAW_CMD][k][1].yaw_offset_deg[:w.n_turbines])]
    result["max_abs_yaw_difference_deg"] = max(yaw_gaps, default=0.0)
    solver = [s for _, s in recorded[channels.CTRL_STATUS].values() if s.fallback_flags & controller_status_t.FALLBACK_SOLVER]
    if solver:  # the one wall-clock input of these modes: a solve over --solve-budget-ms
        result["note"] = f"{len(solver)} recorded steps kept the old plan after a solve over its wall-clock budget"
    result["wall_s"] = round(time.time() - t_wall, 2)
    emit(result, args.json)
    ok = first is None and result["commands"] == result["commands_identical"] > 0 and \
        result["statuses"] == result["statuses_identical"]
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
