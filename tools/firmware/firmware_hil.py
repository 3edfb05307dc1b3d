#!/usr/bin/env python3
"""firmware hil: the aarch64 controller under qemu-aarch64 in the loop, against the native one.

For each mode (greedy, mpc-ideal, mpc-measured, mpc-policy with the shipped SAC-MPC policy) and the
paper's cases (wd 265/270/275, 10 m/s, TI 7 %, seed 1, 300 s burn-in + 1000 s):
  1. native: the native simulator and controller, closed loop (eval), recorded (--lcm-log);
  2. aarch64 in the loop: the native simulator and the aarch64 controller under qemu-aarch64 as
     the run's LCM controller process, the same evaluation driving both (eval --attach), recorded;
     every yaw_command_t of the run is compared with the native run's, byte for byte (run id and
     episode, which differ between runs by construction, set equal);
  3. replay: the native run's recording replayed into the aarch64 controller (replay.py
     --controller-command): every command and status identical to the native one's, byte for byte.
One JSON object: per mode both comparisons and the farm powers of both runs; bit_identical, and
within_bound (YAW_BOUND_DEG below: why there is one). Exit 1 when a mode is outside the bound. Must run in an LCM namespace (`tools/wakesteer firmware hil` makes one).
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import shlex
import struct
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from firmware_common import MODES, PAPER_WDS, mode_policy, provenance, under_qemu  # noqa: E402

from wakesteer.common.jsonreport import emit  # noqa: E402


# The aarch64 and the native controller compute the same numbers: every part of a decision is the
# project's own code built with -ffp-contract=off (the MPC's DIRECT included), and glibc's libm
# agreed on every input measured, so every mode is bit for bit (bit_identical). within_bound is
# the looser check for a target whose libm rounds otherwise: a set point within 1e-9 deg, 1e8
# below any yaw actuator's resolution; a decision that went another way (DIRECT choosing another
# rectangle) would differ by tenths of a degree or more and fail it.
YAW_BOUND_DEG = 1e-9
POWER_REL_BOUND = 1e-12  # the farm's mean power over a case, relative


def yaw_commands(log: str) -> dict:
    """(env, seq) -> the yaw_command_t's bytes with run id and episode zeroed, from an LCM log."""
    import lcm
    from wakesteer_msgs import channels, yaw_command_t
    out = {}
    for ev in lcm.EventLog(log, "r"):
        if ev.channel == channels.YAW_CMD:
            m = yaw_command_t.decode(ev.data)
            m.header.run_id, m.header.episode = 0, 0
            out[(m.header.env_id, m.header.seq)] = m.encode()
    return out


def ulps(a: float, b: float) -> int:
    """Doubles between a and b (0: the same bits; a and b of one sign here, or both zero)."""
    ia, ib = (struct.unpack("<q", struct.pack("<d", v))[0] for v in (a, b))
    return abs(ia - ib) if (ia < 0) == (ib < 0) else abs(ia) + abs(ib)


def compare(native: dict, target: dict) -> dict:
    """The two runs' commands: identical bytes, and where not, how far apart the set points are."""
    from wakesteer_msgs import yaw_command_t
    keys = sorted(set(native) | set(target))
    same = sum(1 for k in keys if native.get(k) is not None and native.get(k) == target.get(k))
    first = next(({"env": k[0], "seq": k[1], "in_native": k in native, "in_aarch64": k in target}
                  for k in keys if native.get(k) != target.get(k)), None)
    max_deg, max_ulps, other_fields = 0.0, 0, 0
    for k in keys:
        if k in native and k in target and native[k] != target[k]:
            a, b = yaw_command_t.decode(native[k]), yaw_command_t.decode(target[k])
            n = a.n_turbines
            if (a.mode, a.n_turbines, list(a.valid), a.meas_seq) != (b.mode, b.n_turbines, list(b.valid), b.meas_seq):
                other_fields += 1
            for x, y in zip(a.yaw_offset_deg[:n], b.yaw_offset_deg[:n]):
                max_deg, max_ulps = max(max_deg, abs(x - y)), max(max_ulps, ulps(x, y))
    return {"commands_native": len(native), "commands_aarch64": len(target), "identical": same,
            "first_difference": first, "max_abs_yaw_difference_deg": max_deg, "max_yaw_difference_ulps": max_ulps,
            "differing_in_other_fields": other_fields}


def start_aarch64_loop(url: str, run_id: int, mode: str, burn_in_s: float, n_envs: int, logs: pathlib.Path):
    """The native simulator and the aarch64 controller of run `run_id` on `url`."""
    from wakesteer.bus.simbus import binary, die_with_parent
    env = dict(os.environ, LCM_DEFAULT_URL=url)
    common = ["--envs", str(n_envs), "--run-id", str(run_id)]
    ctrl = [*under_qemu("wakesteer-controller"), *common, "--mode", mode, "--start-after", repr(burn_in_s),
            "--model", "niayifar-jimenez", *(["--policy", mode_policy(mode)] if mode_policy(mode) else [])]
    procs = []
    for name, argv in (("sim", [binary("wakesteer-sim"), *common]), ("controller", ctrl)):
        log = open(logs / f"{mode}-{name}.log", "w")
        procs.append(subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT, preexec_fn=die_with_parent))
    return procs, ctrl


def run_mode(mode: str, wds, burn_in_s: float, duration_s: float, work: pathlib.Path, timeout_s: float) -> dict:
    from wakesteer.envs import closed_loop
    from wakesteer.bus.simbus import private_lcm_url
    policy = mode_policy(mode)
    native_log, target_log = str(work / f"native-{mode}.lcmlog"), str(work / f"aarch64-{mode}.lcmlog")
    t0 = time.time()
    native = closed_loop.run_cases(mode, wds, burn_in_s=burn_in_s, duration_s=duration_s, policy=policy,
                                   lcm_log=native_log, timeout_s=timeout_s, tool="wakesteer firmware hil")
    t_native = time.time() - t0
    url = private_lcm_url()
    run_id = int.from_bytes(os.urandom(4), "little")
    procs, ctrl = start_aarch64_loop(url, run_id, mode, burn_in_s, len(wds), work)
    t0 = time.time()
    try:
        target = closed_loop.run_cases(mode, wds, burn_in_s=burn_in_s, duration_s=duration_s, policy=policy,
                                       url=url, attach=run_id, lcm_log=target_log, timeout_s=timeout_s,
                                       tool="wakesteer firmware hil")
        for p in procs:
            p.wait(timeout=30)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    t_target = time.time() - t0
    replay = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.replay", native_log,
                             "--controller-command", shlex.join(under_qemu("wakesteer-controller"))],
                            capture_output=True, text=True, timeout=timeout_s)
    try:
        replayed = json.loads(replay.stdout.strip().splitlines()[-1])
    except (IndexError, ValueError):
        replayed = {"error": (replay.stderr.strip().splitlines() or ["no output"])[-1]}
    replayed = {k: replayed.get(k) for k in ("commands", "commands_identical", "statuses", "statuses_identical",
                                             "first_difference", "max_abs_yaw_difference_deg", "stuck_at", "note",
                                             "error", "wall_s")
                if k in replayed}
    in_loop = compare(yaw_commands(native_log), yaw_commands(target_log))
    powers = {"native_w": [c["mean_farm_power_w"] for c in native["cases"]],
              "aarch64_w": [c["mean_farm_power_w"] for c in target["cases"]]}
    bit_identical = (in_loop["identical"] == in_loop["commands_native"] == in_loop["commands_aarch64"] > 0
                     and replay.returncode == 0 and powers["native_w"] == powers["aarch64_w"])
    within = (in_loop["commands_native"] == in_loop["commands_aarch64"] > 0
              and in_loop["differing_in_other_fields"] == 0
              and in_loop["max_abs_yaw_difference_deg"] <= YAW_BOUND_DEG
              and replayed.get("commands") == in_loop["commands_native"]
              and replayed.get("statuses") == replayed.get("statuses_identical")
              and (replayed.get("max_abs_yaw_difference_deg") or 0.0) <= YAW_BOUND_DEG
              and all(abs(a - b) <= POWER_REL_BOUND * abs(a) for a, b in zip(powers["native_w"], powers["aarch64_w"])))
    return {"mode": mode, "policy": policy, "aarch64_controller": ctrl, "in_the_loop": in_loop,
            "replay_of_native_log": replayed, "mean_farm_power": powers,
            "wall_s": {"native": round(t_native, 1), "aarch64_in_loop": round(t_target, 1),
                       "replay": replayed.get("wall_s")}, "bit_identical": bit_identical, "within_bound": within}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer firmware hil", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--modes", default=",".join(MODES), help=f"comma list (default {','.join(MODES)})")
    ap.add_argument("--wd", default=",".join(f"{w:g}" for w in PAPER_WDS), help="wind directions [deg], comma list")
    ap.add_argument("--burn-in", type=float, default=300.0, help="greedy seconds before the controller acts (300)")
    ap.add_argument("--duration", type=float, default=1000.0, help="seconds evaluated after the burn-in (1000)")
    ap.add_argument("--timeout", type=float, default=900.0, help="wall seconds for one run")
    ap.add_argument("--keep", help="keep the recordings and process logs in this folder")
    ap.add_argument("--json", help="write the result here as well")
    args = ap.parse_args(argv)
    modes = [m for m in args.modes.split(",") if m]
    bad = [m for m in modes if m not in MODES]
    if bad:
        ap.error(f"--modes: unknown {', '.join(bad)} (known: {', '.join(MODES)})")
    try:
        wds = [float(w) for w in args.wd.split(",")]
    except ValueError:
        ap.error(f"--wd: not a comma list of numbers: {args.wd!r}")
    if not (args.burn_in >= 0 and args.duration > 0):
        ap.error("--burn-in >= 0 and --duration > 0")
    with tempfile.TemporaryDirectory(prefix="wakesteer-fw-hil-") as tmp:
        work = pathlib.Path(args.keep or tmp)
        work.mkdir(parents=True, exist_ok=True)
        results = [run_mode(m, wds, args.burn_in, args.duration, work, args.timeout) for m in modes]
    report = {"tool": "wakesteer firmware hil", **provenance([r["policy"] for r in results if r["policy"]]),
              "wd_deg": wds, "ws_mps": 10.0, "ti": 0.07, "seed": 1, "burn_in_s": args.burn_in,
              "duration_s": args.duration, "yaw_bound_deg": YAW_BOUND_DEG, "power_rel_bound": POWER_REL_BOUND,
              "modes": results, "all_bit_identical": all(r["bit_identical"] for r in results),
              "all_within_bound": all(r["within_bound"] for r in results)}
    emit(report, args.json)
    return 0 if report["all_within_bound"] else 1


if __name__ == "__main__":
    sys.exit(main())
