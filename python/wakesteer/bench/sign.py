#!/usr/bin/env python3
"""bench sign: what signing the messages costs (one JSON line).

  * mac: microseconds to sign and to verify one message of each type at its encoded size, in C
    (wakesteer-bench-sign: libsodium, what the simulator and the controller run) and in Python
    (wakesteer.bus.signing: the trainer's and the tools' client), and per control cycle of one env
    (a measurement, a truth, a command and a status, each signed once and verified once; the
    controller's own share: two verified, two signed);
  * paced controller: hil's response latency (measurement published -> its command seen, the
    simulator paced on the wall clock) median / p99 / max, unsigned and signed in turn, --rounds
    times each in one run (load from elsewhere falls on both alike), and the signed p99's cost;
  * trainer: bench train's env steps per second (stepping, and with updates) unsigned and signed
    in turn, and the signed throughput's cost.
Runs inside an LCM namespace (tools/wakesteer bench sign makes one); the signed runs use a key made
for the run.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time



def python_mac_costs(n: int) -> dict:
    """Per type: the mean microseconds of wakesteer.bus.signing's sign and verify."""
    import secrets

    import wakesteer_msgs as msgs
    from wakesteer.bus import signing
    from wakesteer_msgs import channels
    out = {}
    for name in ("farm_measurements_t", "inflow_truth_t", "yaw_command_t", "controller_status_t", "sim_control_t"):
        channel = channels.BY_TYPE[name]
        data = getattr(msgs, name)().encode()
        signer, guard = signing.Signer(secrets.token_bytes(signing.KEY_BYTES)), signing.Guard(channel)
        signed = [None] * n
        t0 = time.perf_counter()
        for i in range(n):
            signed[i] = signer.sign(channel, data)
        t1 = time.perf_counter()
        for s in signed:
            if guard.judge(signer.key, s) is not None:
                raise SystemExit(f"wakesteer bench sign: a {name} signed here did not verify")
        t2 = time.perf_counter()
        out[name] = {"bytes": len(data), "sign_us": round(1e6 * (t1 - t0) / n, 3),
                     "verify_us": round(1e6 * (t2 - t1) / n, 3)}
    cycle = ("farm_measurements_t", "inflow_truth_t", "yaw_command_t", "controller_status_t")
    return {"types": out, "cycle_us": round(sum(out[t]["sign_us"] + out[t]["verify_us"] for t in cycle), 3)}


def c_mac_costs(n: int) -> dict:
    from wakesteer.common import paths
    proc = subprocess.run([str(paths.binary("wakesteer-bench-sign")), "--messages", str(n)], capture_output=True,
                          text=True, timeout=600)
    if proc.returncode != 0:
        raise SystemExit(f"wakesteer bench sign: wakesteer-bench-sign failed: {proc.stderr.strip()}")
    return json.loads(proc.stdout)


def signed_or_not(key: str, signed: bool) -> None:
    from wakesteer.bus import signing
    if signed:
        os.environ[signing.KEY_ENV] = key
    else:
        os.environ.pop(signing.KEY_ENV, None)


def ratio_cost(unsigned: float, signed: float, higher_is_worse: bool) -> float:
    """The signed run's cost in percent of the unsigned's (positive: signing is slower)."""
    change = (signed - unsigned) / unsigned if higher_is_worse else (unsigned - signed) / unsigned
    return round(100.0 * change, 2)


def paced_controller(key: str, a) -> dict:
    from wakesteer.reliability import hil
    url = os.environ["LCM_DEFAULT_URL"]
    runs = {"unsigned": [], "signed": []}
    for _ in range(a.rounds):
        for variant in ("unsigned", "signed"):
            signed_or_not(key, variant == "signed")
            runs[variant].append(hil.one_run(a.pace, a.steps, a.controller, 270.0, url))
    med = {v: {k: statistics.median(r[k] for r in rs)
               for k in ("latency_ms_median", "latency_ms_p99", "latency_ms_max", "deadline_misses")}
           for v, rs in runs.items()}
    return {"pace": a.pace, "steps": a.steps, "controller": a.controller, "rounds": a.rounds, **med,
            "p99_cost_pct": ratio_cost(med["unsigned"]["latency_ms_p99"], med["signed"]["latency_ms_p99"], True),
            "runs": runs}


def trainer(key: str, a) -> dict:
    from wakesteer.bench import train as bench_train
    runs = {"unsigned": [], "signed": []}
    for _ in range(a.rounds):
        for variant in ("unsigned", "signed"):
            signed_or_not(key, variant == "signed")
            runs[variant].append(bench_train.bench_mode(a.train_mode, a.train_warmup, a.train_learn, a.train_envs,
                                                        500_000, evaluate=False))
    med = {v: {"env_steps_per_s_stepping": statistics.median(r["env_steps_per_s_warmup"] for r in rs),
               "env_steps_per_s_with_updates": statistics.median(r["env_steps_per_s"] for r in rs)}
           for v, rs in runs.items()}
    u, s = med["unsigned"], med["signed"]
    return {"mode": a.train_mode, "envs": a.train_envs, "warmup": a.train_warmup, "learn": a.train_learn,
            "rounds": a.rounds, **med,
            "stepping_cost_pct": ratio_cost(u["env_steps_per_s_stepping"], s["env_steps_per_s_stepping"], False),
            "with_updates_cost_pct": ratio_cost(u["env_steps_per_s_with_updates"], s["env_steps_per_s_with_updates"],
                                                False),
            "runs": [{"variant": v, "env_steps_per_s": r["env_steps_per_s"],
                      "env_steps_per_s_stepping": r["env_steps_per_s_warmup"]} for v, rs in runs.items() for r in rs]}


def main(argv=None) -> int:
    from wakesteer.bus import signing
    from wakesteer.common.jsonreport import emit, provenance
    ap = argparse.ArgumentParser(prog="wakesteer bench sign", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--messages", type=int, default=100_000, help="messages a type for the MAC timings (100000)")
    ap.add_argument("--pace", type=float, default=60.0, help="the paced runs' simulated s per wall s (60)")
    ap.add_argument("--steps", type=int, default=240, help="5 s steps of each paced run (240)")
    ap.add_argument("--controller", default="mpc-ideal", choices=["greedy", "mpc-ideal"],
                    help="the paced runs' controller mode (mpc-ideal)")
    ap.add_argument("--rounds", type=int, default=2, help="unsigned/signed pairs of the paced and training runs (2)")
    ap.add_argument("--train-mode", default="sac-mpc", choices=["sac-mpc", "sac-rl"],
                    help="the training runs' algorithm (sac-mpc)")
    ap.add_argument("--train-envs", type=int, default=8, help="farms of the training runs (8)")
    ap.add_argument("--train-warmup", type=int, default=400, help="transitions of random actions (400)")
    ap.add_argument("--train-learn", type=int, default=400, help="transitions with updates (400)")
    ap.add_argument("--skip", action="append", default=[], choices=["paced", "train"], help="leave a part out")
    ap.add_argument("--json", help="write the report here (it is printed as well)")
    a = ap.parse_args(argv)
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        ap.error("no private LCM URL: run it as `tools/wakesteer bench sign`")
    if not (1 <= a.messages <= 10 ** 7 and 1 <= a.rounds <= 20 and 1 <= a.steps <= 10 ** 5):
        ap.error("--messages in 1 .. 1e7, --rounds in 1 .. 20, --steps in 1 .. 1e5")
    if a.train_warmup < a.train_envs or a.train_learn < a.train_envs:
        ap.error("--train-warmup and --train-learn must each be at least --train-envs transitions")
    report = {"benchmark": "sign", **provenance("tools/wakesteer bench sign " + " ".join(argv or sys.argv[1:])),
              "machine_cpus": os.cpu_count(),
              "mac": {"c": c_mac_costs(a.messages), "python": python_mac_costs(a.messages)}}
    with tempfile.TemporaryDirectory(prefix="wakesteer-bench-sign-") as d:
        key = str(pathlib.Path(d) / "run.key")
        signing.keygen(key)
        if "paced" not in a.skip:
            report["paced_controller"] = paced_controller(key, a)
        if "train" not in a.skip:
            report["trainer"] = trainer(key, a)
    emit(report, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
