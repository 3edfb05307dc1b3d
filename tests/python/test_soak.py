"""python/wakesteer/reliability/soak.py: a short real soak passes its checks and reports every figure;
the checks fail on what they are there to catch (growing RSS, a miss, drifting latency and clock,
a lost command); find_max bisects to the highest clean pace."""
import copy
import json
import os
import subprocess
import sys

import pytest


from wakesteer.reliability import hil
from wakesteer.reliability import soak  # noqa: E402

CYCLES = 2000


def _need_private_url():
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


@pytest.fixture(scope="module")
def short_soak(build_dir):
    """2000 cycles at 300x (33 s): under half of the highest zero-miss pace found on the 2-core VM (720x)."""
    _need_private_url()
    env = dict(os.environ, WAKESTEER_BUILD_DIR=str(build_dir))
    proc = subprocess.run([sys.executable, "-m", "wakesteer.reliability.soak", "--pace", "300",
                           "--cycles", str(CYCLES), "--rss-every-s", "0.2"],
                          capture_output=True, text=True, env=env, timeout=120)
    return proc, json.loads(proc.stdout.strip().splitlines()[-1])


def test_a_short_soak_passes_and_reports_its_figures(short_soak):
    proc, r = short_soak
    assert proc.returncode == 0, (r["checks"], proc.stderr)
    assert r["ok"] and all(r["checks"].values())
    assert r["deadline_misses"] == 0 and r["measurements_seen"] == r["commands_seen"] == CYCLES
    assert r["sim_s"] == pytest.approx(CYCLES * 5.0)
    assert r["wall_per_paced_s"] == pytest.approx(1.0, abs=0.02)   # paced: the wall clock, not faster
    for tenth in ("first_tenth", "last_tenth"):
        assert r["latency_ms"][tenth]["n"] == CYCLES // 10
        assert 0 < r["latency_ms"][tenth]["median"] <= r["latency_ms"][tenth]["p99"]
    assert set(r["clock_lag_ms"]) == {"first_tenth_median", "last_tenth_median", "drift", "max"}
    for proc_name in ("sim", "controller"):
        rss = r["rss"][proc_name]
        assert rss["samples"] >= 100 and 1000 < rss["start_kb"] <= rss["max_kb"]
        assert rss["growth_kb"] == rss["end_kb"] - rss["start_kb"]


def _report(**changes):
    """A passing report, as summarise() writes it, with `changes` applied."""
    flat = {"sim": 70000, "controller": 6000}
    r = {"cycles": 1000, "deadline_misses": 0, "measurements_seen": 1000, "commands_seen": 1000,
         "latency_ms": {"first_tenth": {"median": 0.07, "p99": 0.8}, "last_tenth": {"median": 0.08, "p99": 0.9}},
         "clock_lag_ms": {"drift": 0.1},
         "rss": {name: soak.rss_summary([kb] * 100, 1000) for name, kb in flat.items()}}
    for path, value in changes.items():
        *keys, last = path.split(".")
        d = r
        for k in keys:
            d = d[k]
        d[last] = value
    return r


def test_the_checks_pass_a_clean_report():
    assert all(soak.check(_report()).values())


def test_growing_rss_fails_after_warm_up_but_warm_up_does_not():
    # a leak of ~2 kB a cycle: 20 kB a sample, 100 samples over a 1000-cycle run
    leaking = soak.rss_summary([6000 + 20 * i for i in range(100)], 1000)
    assert leaking["growth_kb"] == pytest.approx(20 * 80, abs=20) and leaking["growth_bytes_per_cycle"] > 1000
    checks = soak.check(_report(**{"rss.controller": leaking}))
    assert checks["rss_flat"] is False and sum(not v for v in checks.values()) == 1
    # a steep first tenth (pages touched once) and flat after: not growth
    warm = soak.rss_summary([3000 + 300 * i for i in range(10)] + [6000] * 90, 1000)
    assert warm["growth_kb"] == 0 and soak.check(_report(**{"rss.sim": warm}))["rss_flat"]
    # too few samples to tell: a failure, not a pass
    assert not soak.check(_report(**{"rss.sim": soak.rss_summary([6000] * 5, 1000)}))["rss_flat"]


@pytest.mark.parametrize("path, value, name", [
    ("deadline_misses", 1, "no_deadline_miss"),
    ("commands_seen", 999, "every_cycle_answered"),
    ("latency_ms.last_tenth", {"median": 1.2, "p99": 1.5}, "latency_no_drift"),
    ("latency_ms.last_tenth", {"median": 0.07, "p99": 3.0}, "latency_no_drift"),
    ("clock_lag_ms.drift", -6.0, "clock_no_drift"),
    ("clock_lag_ms.drift", float("nan"), "clock_no_drift"),
])
def test_each_check_fails_on_its_fault(path, value, name):
    checks = soak.check(_report(**{path: copy.deepcopy(value)}))
    assert [k for k, v in checks.items() if not v] == [name]


def test_find_max_doubles_then_bisects_to_the_highest_clean_pace():
    limit = 700.0   # a fake rig: misses above 700x
    runs = hil.find_max(60.0, lambda p: {"pace": p, "deadline_misses": int(p > limit)}, refine=2)
    assert [r["pace"] for r in runs] == [60, 120, 240, 480, 960, 720, 600]
    assert hil.highest_clean(runs) == 600
    assert hil.highest_clean([{"pace": 60.0, "deadline_misses": 3}]) is None
    # a clean probe above a missing one (noise) does not count
    assert hil.highest_clean([{"pace": 100, "deadline_misses": 0}, {"pace": 200, "deadline_misses": 1},
                              {"pace": 300, "deadline_misses": 0}]) == 100
