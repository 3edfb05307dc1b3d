#!/usr/bin/env python3
"""soak: a long paced hardware-in-the-loop run. hil's set-up (the simulator paced at
K x real time, one farm, the controller in its own process) for --cycles controller cycles (5 s
steps: one measurement and its yaw command each), checked for what a long run shows and a short one
hides: deadline misses, growing memory (VmRSS of the simulator and the controller from /proc,
every --rss-every-s), latency that drifts (median and p99 of the first tenth of the cycles against
the last tenth) and a simulated clock that drifts from the wall clock (each measurement's arrival
behind its paced time t_s / K, first tenth against last tenth).
Without --pace it first finds the highest pace without a miss (hil's doubling from 60x, then two
bisections; each probe about --probe-s of wall time) and soaks at --pace-fraction of it. Prints one
JSON report; exit code 1 when a check fails.

RSS: the first tenth of the run is warm-up (pages touched for the first time); growth is the median
of the last tenth's samples over the median of the second tenth's, for each process.

Must run inside an LCM namespace (tools/wakesteer soak makes one) or with LCM_DEFAULT_URL set.
"""
from __future__ import annotations

import argparse
import math
import os
import pathlib
import statistics
import sys
import threading
import time


from wakesteer.reliability import hil

from wakesteer.common.jsonreport import emit
from wakesteer.bus import signing

DEFAULT_BOUNDS = {"max_rss_growth_kb": 1024.0, "max_latency_drift_ms": 1.0, "max_p99_drift_ms": 2.0,
                  "max_clock_drift_ms": 5.0}


def rss_kb(pid: int):
    """VmRSS [kB] of a process, None once it is gone."""
    try:
        for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return None


class RssSampler:
    """A context manager for hil.paced_run's while_stepping: a thread samples the VmRSS of the
    simulator and the controller (the run's processes, in that order) every `every_s`;
    samples = [(s since the steps began, sim kB, controller kB)]."""

    def __init__(self, every_s: float):
        self.every_s, self.samples = every_s, []
        self._stop = threading.Event()

    def __call__(self, processes):
        self._pids = [p.pid for p in processes[:2]]
        return self

    def __enter__(self):
        t0 = time.perf_counter()

        def loop():
            while not self._stop.is_set():
                self.samples.append((time.perf_counter() - t0, *(rss_kb(pid) for pid in self._pids)))
                self._stop.wait(self.every_s)
        self._thread = threading.Thread(target=loop, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def pcts(xs: list) -> dict:
    s = sorted(xs)
    if not s:
        return {"n": 0, "median": None, "p99": None, "max": None}
    return {"n": len(s), "median": statistics.median(s), "p99": s[min(len(s) - 1, int(0.99 * len(s)))], "max": s[-1]}


def tenths(xs: list) -> tuple:
    """The first and the last tenth of xs (at least one element each)."""
    k = max(1, len(xs) // 10)
    return xs[:k], xs[-k:]


def rss_summary(kb: list, cycles: int) -> dict:
    """kB samples in time order: warm-up is the first tenth; start = median of the second tenth,
    end = median of the last tenth."""
    kb = [x for x in kb if x is not None]
    if len(kb) < 10:
        return {"samples": len(kb), "first_kb": kb[0] if kb else None, "start_kb": None, "end_kb": None,
                "max_kb": max(kb) if kb else None, "growth_kb": None, "growth_bytes_per_cycle": None}
    k = len(kb) // 10
    start, end = statistics.median(kb[k:2 * k]), statistics.median(kb[-k:])
    return {"samples": len(kb), "first_kb": kb[0], "start_kb": start, "end_kb": end, "max_kb": max(kb),
            "growth_kb": end - start, "growth_bytes_per_cycle": round(1024 * (end - start) / (0.8 * cycles), 3)}


def summarise(raw: dict, pace: float, cycles: int, samples: list) -> dict:
    meas, latency, final = raw["meas"], raw["latency_ms"], raw["final"]
    seqs = sorted(q for q in meas if q >= 1)  # the steps' cycles (seq 0: the reset's measurement)
    lat = [latency[q] for q in seqs if q in latency]
    first_lat, last_lat = tenths(lat)
    # lag of each measurement's arrival behind its paced time, from the steps' first measurement
    a0, s0 = meas[seqs[0]] if seqs else (0.0, 0.0)
    lag_ms = [1e3 * ((meas[q][0] - a0) - (meas[q][1] - s0) / pace) for q in seqs]
    first_lag, last_lag = tenths(lag_ms) if lag_ms else ([math.nan], [math.nan])
    return {"pace": pace, "cycles": cycles,
            "deadline_misses": int(final.n_late_cmds), "rejected_cmds": int(final.n_rejected_cmds),
            "measurements_seen": len(seqs), "commands_seen": len(lat),
            "sim_s": float(final.header.t_s), "wall_s": round(raw["wall_s"], 3),
            "wall_per_paced_s": raw["wall_s"] / (cycles * hil.DT_S / pace),  # 1: the sim kept the wall clock
            "latency_ms": {"all": pcts(lat), "first_tenth": pcts(first_lat), "last_tenth": pcts(last_lat)},
            "clock_lag_ms": {"first_tenth_median": statistics.median(first_lag),
                             "last_tenth_median": statistics.median(last_lag),
                             "drift": statistics.median(last_lag) - statistics.median(first_lag),
                             "max": max(lag_ms, default=math.nan)},
            "rss": {name: rss_summary([s[i] for s in samples], cycles) for i, name in ((1, "sim"), (2, "controller"))},
            "rss_samples": len(samples)}


def check(r: dict, bounds: dict = DEFAULT_BOUNDS) -> dict:
    """The soak's verdicts on a report (summarise's dict), True = passed."""
    lf, ll = r["latency_ms"]["first_tenth"], r["latency_ms"]["last_tenth"]
    return {
        "no_deadline_miss": r["deadline_misses"] == 0,
        "every_cycle_answered": r["measurements_seen"] == r["cycles"] and r["commands_seen"] == r["cycles"],
        "rss_flat": all(v["growth_kb"] is not None and v["growth_kb"] <= bounds["max_rss_growth_kb"]
                        for v in r["rss"].values()),
        "latency_no_drift": ll["median"] is not None and lf["median"] is not None and
        ll["median"] - lf["median"] <= bounds["max_latency_drift_ms"] and
        ll["p99"] - lf["p99"] <= bounds["max_p99_drift_ms"],
        "clock_no_drift": abs(r["clock_lag_ms"]["drift"]) <= bounds["max_clock_drift_ms"],  # NaN fails
    }


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, not argparse's usage + error
        self.exit(2, f"wakesteer soak: {message}\n")


def main(argv=None) -> int:
    ap = _Parser(prog="wakesteer soak", description=__doc__.split("\n\n")[0],
                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cycles", type=int, default=100_000, help="controller cycles (5 s steps; default 100000)")
    ap.add_argument("--pace", type=float, help="simulated seconds per wall second (default: found, see --pace-fraction)")
    ap.add_argument("--pace-fraction", type=float, default=0.5,
                    help="without --pace: this fraction of the highest pace without a miss (default 0.5)")
    ap.add_argument("--probe-s", type=float, default=15.0, help="wall seconds of each probe run (default 15)")
    ap.add_argument("--controller", default="mpc-ideal", choices=["greedy", "mpc-ideal"], help="the controller mode (default mpc-ideal)")
    ap.add_argument("--wd", type=float, default=270.0, help="wind direction [deg] (default 270)")
    ap.add_argument("--rss-every-s", type=float, default=1.0, help="VmRSS sampling period [s] (default 1)")
    for key, what in (("max_rss_growth_kb", "RSS growth after warm-up, each process [kB]"),
                      ("max_latency_drift_ms", "latency median, last tenth over first tenth [ms]"),
                      ("max_p99_drift_ms", "latency p99, last tenth over first tenth [ms]"),
                      ("max_clock_drift_ms", "arrival lag behind the paced clock, last tenth over first [ms]")):
        ap.add_argument("--" + key.replace("_", "-"), type=float, default=DEFAULT_BOUNDS[key],
                        help=f"{what} (default {DEFAULT_BOUNDS[key]:g})")
    ap.add_argument("--json", help="write the report here (it is printed as well)")
    signing.add_key_argument(ap)
    a = ap.parse_args(argv)
    signing.use_key_argument(ap, a)
    if not 10 <= a.cycles <= 10 ** 7:
        ap.error("--cycles must be in [10, 1e7]")
    if a.pace is not None and not 0.1 <= a.pace <= 1e5:
        ap.error("--pace must be in [0.1, 1e5]")
    if not 0 < a.pace_fraction <= 1:
        ap.error("--pace-fraction must be in (0, 1]")
    if not 1 <= a.probe_s <= 600:
        ap.error("--probe-s must be in [1, 600]")
    if not 0.05 <= a.rss_every_s <= 60:
        ap.error("--rss-every-s must be in [0.05, 60]")
    url = os.environ.get("LCM_DEFAULT_URL", "")
    if "ttl=0" not in url:
        ap.error("no private LCM URL: run it as `tools/wakesteer soak`")
    bounds = {k: getattr(a, k) for k in DEFAULT_BOUNDS}
    report = {"tool": "soak", "controller": a.controller, "wd_deg": a.wd, "rss_every_s": a.rss_every_s}
    pace = a.pace
    if pace is None:
        def probe(p):
            return hil.one_run(p, max(20, round(a.probe_s * p / hil.DT_S)), a.controller, a.wd, url)
        runs = hil.find_max(60.0, probe, refine=2)
        highest = hil.highest_clean(runs)
        if highest is None:
            raise SystemExit("wakesteer soak: even 60x missed a deadline; give --pace")
        pace = a.pace_fraction * highest
        report["find_max"] = {"runs": [{k: r[k] for k in ("pace", "steps", "deadline_misses", "latency_ms_p99")}
                                       for r in runs],
                              "highest_pace_without_miss": highest, "fraction": a.pace_fraction}
    t0 = time.time()
    sampler = RssSampler(a.rss_every_s)
    raw = hil.paced_run(pace, a.cycles, a.controller, a.wd, url, "wakesteer soak", while_stepping=sampler)
    report.update(summarise(raw, pace, a.cycles, sampler.samples))
    report["soak_wall_s"] = round(time.time() - t0, 1)
    report["checks"] = check(report, bounds)
    report["bounds"] = bounds
    report["ok"] = all(report["checks"].values())
    emit(report, a.json)
    return 0 if report["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
