"""Past one machine: the simulator, the controller and the evaluating client each in a network
namespace of its own ("hosts" 10.77.0.2-4), joined by veth links to a Linux bridge, all inside one
outer namespace made with `unshare -n` (nothing touches the host's network), LCM on ttl=1 so that
multicast crosses the bridge. The client drives the other two (eval --attach); the run gives the
same result as on one host (the network: netbridge.py)."""
import json
import os
import pathlib
import shutil
import sys

import pytest

import netbridge

REPO = pathlib.Path(__file__).resolve().parents[2]
RUN_ID = 4711
CASE = dict(controller="mpc-ideal", wd_deg=265.0, burn_in_s=100.0, duration_s=300.0, seed=5)


def spec(out_json: str) -> dict:
    """The three hosts: the simulator, the controller, the client (eval --attach) last."""
    common = ["--envs", "1", "--run-id", str(RUN_ID)]
    return {"hosts": [
        ["sim", ["{build}/simulator/process/wakesteer-sim", *common]],
        ["ctrl", ["{build}/controller/process/wakesteer-controller", *common, "--mode", CASE["controller"],
                  "--start-after", repr(CASE["burn_in_s"]), "--model", "niayifar-jimenez"]],
        ["client", [sys.executable, "-m", "wakesteer.evaluation.eval", "--attach", str(RUN_ID),
                    "--controller", CASE["controller"], "--wd", str(CASE["wd_deg"]), "--burn-in", str(CASE["burn_in_s"]),
                    "--duration", str(CASE["duration_s"]), "--seed", str(CASE["seed"]), "--traces", "--timeout", "120",
                    "--json", out_json]]]}


def _cases(res):  # through JSON, as the client's result came (tuples become lists)
    return [{k: v for k, v in c.items() if k != "rejected"} for c in json.loads(json.dumps(res))["cases"]]


def test_three_hosts_on_a_bridge_give_the_one_host_result(build_dir, tmp_path):
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")
    missing = [t for t in ("ip", "unshare", "nsenter") if not shutil.which(t)]
    if missing:
        pytest.skip(f"needs {', '.join(missing)}")
    from wakesteer.envs import closed_loop
    c = CASE
    one_host = closed_loop.run_cases(c["controller"], [c["wd_deg"]], burn_in_s=c["burn_in_s"], duration_s=c["duration_s"],
                                     seed=c["seed"], traces=True, timeout_s=120)
    out = tmp_path / "three_hosts.json"
    proc = netbridge.span_hosts(build_dir, spec(str(out)))
    if proc.returncode == netbridge.SKIP:
        pytest.skip(proc.stderr.strip().splitlines()[-1])
    assert proc.returncode == 0, proc.stderr[-3000:]
    three_hosts = json.loads(out.read_text())
    assert three_hosts["run_id"] == RUN_ID and three_hosts["cases"][0]["samples"] == 60
    assert _cases(three_hosts) == _cases(one_host)  # every trace sample and MPC inflow, bit for bit

