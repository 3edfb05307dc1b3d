"""Past one machine: the simulator, the controller and the evaluating client each in a network
namespace of its own ("hosts" 10.77.0.2-4), joined by veth links to a Linux bridge, all inside one
outer namespace made with `unshare -n` (nothing touches the host's network), LCM on ttl=1 so that
multicast crosses the bridge. The client drives the other two (eval --attach); the run gives the
same result as on one host. Run as a script, this file is the outer namespace's part."""
import json
import os
import pathlib
import shutil
import subprocess
import sys
import time

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
SKIP = 77  # the script's exit code when the kernel or the tools cannot make the network
URL = "udpm://239.255.76.67:7667?ttl=1&recv_buf_size=4194304"  # ttl=1: one hop, across the bridge
RUN_ID = 4711
CASE = dict(controller="mpc-ideal", wd_deg=265.0, burn_in_s=100.0, duration_s=300.0, seed=5)


def _sh(cmd: str) -> None:
    subprocess.run(["sh", "-c", cmd], check=True)


def _host(name: str, address: str):
    """A namespace held open by a sleeping process, its eth0 on the bridge; returns (holder, ns)."""
    holder = subprocess.Popen(["unshare", "-n", "sleep", "600"])
    ours = os.readlink("/proc/self/ns/net")
    while os.readlink(f"/proc/{holder.pid}/ns/net") == ours:  # until unshare has run
        time.sleep(0.01)
    ns = f"/proc/{holder.pid}/ns/net"
    _sh(f"ip link add ws-{name} type veth peer name eth0 netns {holder.pid} && ip link set ws-{name} master wsbr0 up")
    _sh(f"nsenter --net={ns} sh -c 'ip link set lo up && ip addr add {address}/24 dev eth0 && "
        f"ip link set eth0 up && ip route add 224.0.0.0/4 dev eth0'")
    return holder, ns


def span(build_dir: str, out_json: str) -> int:
    """In the outer namespace: the bridge, three hosts, the simulator, the controller, the client."""
    _sh("ip link set lo up")
    try:
        _sh("ip link add wsbr0 type bridge mcast_snooping 0 && ip link set wsbr0 up")
    except subprocess.CalledProcessError:
        print("no Linux bridge in this kernel", file=sys.stderr)
        return SKIP
    holders, procs = [], []
    try:
        hosts = {}
        for i, name in enumerate(("sim", "ctrl", "client")):
            holder, hosts[name] = _host(name, f"10.77.0.{2 + i}")
            holders.append(holder)
        env = dict(os.environ, LCM_DEFAULT_URL=URL, WAKESTEER_BUILD_DIR=build_dir)
        common = ["--envs", "1", "--run-id", str(RUN_ID)]
        procs.append(subprocess.Popen(["nsenter", f"--net={hosts['sim']}",
                                       f"{build_dir}/simulator/process/wakesteer-sim", *common], env=env))
        procs.append(subprocess.Popen(["nsenter", f"--net={hosts['ctrl']}", f"{build_dir}/controller/process/wakesteer-controller",
                                       *common, "--mode", CASE["controller"], "--start-after", repr(CASE["burn_in_s"]),
                                       "--model", "niayifar-jimenez"], env=env))
        client = subprocess.run(["nsenter", f"--net={hosts['client']}", sys.executable, str(REPO / "tools" / "eval.py"),
                                 "--attach", str(RUN_ID), "--controller", CASE["controller"], "--wd", str(CASE["wd_deg"]),
                                 "--burn-in", str(CASE["burn_in_s"]), "--duration", str(CASE["duration_s"]),
                                 "--seed", str(CASE["seed"]), "--traces", "--timeout", "120", "--json", out_json], env=env,
                                stdout=subprocess.DEVNULL)
        for p in procs if client.returncode == 0 else []:  # the client's CLOSE ends both
            p.wait(timeout=30)
        return client.returncode
    finally:
        for p in procs + holders:
            if p.poll() is None:
                p.kill()
                p.wait()


def _cases(res):  # through JSON, as the client's result came (tuples become lists)
    return [{k: v for k, v in c.items() if k != "rejected"} for c in json.loads(json.dumps(res))["cases"]]


def test_three_hosts_on_a_bridge_give_the_one_host_result(build_dir, tmp_path):
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")
    missing = [t for t in ("ip", "unshare", "nsenter") if not shutil.which(t)]
    if missing:
        pytest.skip(f"needs {', '.join(missing)}")
    from wakesteer_trainer import closed_loop
    c = CASE
    one_host = closed_loop.run_cases(c["controller"], [c["wd_deg"]], burn_in_s=c["burn_in_s"], duration_s=c["duration_s"],
                                     seed=c["seed"], traces=True, timeout_s=120)
    out = tmp_path / "three_hosts.json"
    proc = subprocess.run(["unshare", "-n", sys.executable, __file__, str(build_dir), str(out)],
                          capture_output=True, text=True, timeout=300)
    if proc.returncode == SKIP:
        pytest.skip(proc.stderr.strip().splitlines()[-1])
    assert proc.returncode == 0, proc.stderr[-3000:]
    three_hosts = json.loads(out.read_text())
    assert three_hosts["run_id"] == RUN_ID and three_hosts["cases"][0]["samples"] == 60
    assert _cases(three_hosts) == _cases(one_host)  # every trace sample and MPC inflow, bit for bit


if __name__ == "__main__":
    sys.exit(span(sys.argv[1], sys.argv[2]))
