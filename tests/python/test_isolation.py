"""Two experiments on one LCM URL at the same time (two simulators and two controllers, run ids
apart, the same env ids) give exactly what each gives alone; the rejection counters show that the
other's messages arrived and were dropped."""
import concurrent.futures
import os
import threading

import pytest

pytest.importorskip("lcm")

# Different controllers, directions and seeds, so any message taken from the other would show.
RUNS = [dict(controller="mpc-ideal", wds_deg=[265.0, 275.0], seed=3),
        dict(controller="greedy", wds_deg=[270.0, 260.0], seed=4)]
COMMON = dict(burn_in_s=100.0, duration_s=400.0, traces=True, timeout_s=300)


def _results(res):
    return [{k: v for k, v in c.items() if k != "rejected"} for c in res["cases"]]


def test_two_experiments_on_one_url_do_not_cross_talk(build_dir):
    url = os.environ.get("LCM_DEFAULT_URL", "")
    if "ttl=0" not in url:
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")
    from wakesteer.envs import closed_loop
    alone = [closed_loop.run_cases(**r, **COMMON) for r in RUNS]  # each on a port of its own
    shared = url.split("?")[0].rsplit(":", 1)[0] + f":{7700 + os.getpid() % 100}?ttl=0&recv_buf_size=4194304"
    both_ready = threading.Barrier(len(RUNS), timeout=120)  # step at the same time, not one after the other
    with concurrent.futures.ThreadPoolExecutor(len(RUNS)) as pool:
        futures = [pool.submit(closed_loop.run_cases, **r, **COMMON, url=shared, share_url=True,
                               on_ready=both_ready.wait) for r in RUNS]
        together = [f.result() for f in futures]
    for a, t in zip(alone, together):
        assert a["run_id"] != t["run_id"]
        assert _results(t) == _results(a)  # powers, yaw, every 5 s trace sample, the MPC's inflow
        assert all(c["rejected"] == {"sim_cmds": 0, "ctrl_meas": 0, "ctrl_truth": 0} for c in a["cases"])
    # The other experiment's traffic reached each process and was counted as rejected.
    for t in together:
        assert all(c["rejected"]["sim_cmds"] > 0 and c["rejected"]["ctrl_meas"] > 0 for c in t["cases"]), t["cases"]
