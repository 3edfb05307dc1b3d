"""Hosts on a bridge, for tests that span machines without leaving this one: network namespaces
("hosts" 10.77.0.2, .3, ...), each with an eth0 on a veth link to a Linux bridge, all inside one
outer namespace made with `unshare -n` (nothing touches the host's network); LCM on ttl=1 so that
multicast crosses the bridge. Each host runs one command; the last one is the client, whose exit
code is the run's, and whose end (it closes the run) ends the others.

span_hosts() runs a spec in a fresh outer namespace (this file as a script is the outer part):
    spec = {"hosts": [[name, argv], ...]}   argv with {build} for the build directory
"""
import json
import os
import subprocess
import sys
import time

SKIP = 77  # the script's exit code when the kernel or the tools cannot make the network
URL = "udpm://239.255.76.67:7667?ttl=1&recv_buf_size=4194304"  # ttl=1: one hop, across the bridge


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


def _outer(build_dir: str, spec: dict) -> int:
    """In the outer namespace: the bridge, one host per command, the commands; the client's code."""
    _sh("ip link set lo up")
    try:
        _sh("ip link add wsbr0 type bridge mcast_snooping 0 && ip link set wsbr0 up")
    except subprocess.CalledProcessError:
        print("no Linux bridge in this kernel", file=sys.stderr)
        return SKIP
    holders, procs = [], []
    try:
        hosts = []
        for i, (name, _) in enumerate(spec["hosts"]):
            holder, ns = _host(name, f"10.77.0.{2 + i}")
            holders.append(holder)
            hosts.append(ns)
        env = dict(os.environ, LCM_DEFAULT_URL=URL, WAKESTEER_BUILD_DIR=build_dir)
        argvs = [[a.replace("{build}", build_dir) for a in argv] for _, argv in spec["hosts"]]
        for ns, argv in zip(hosts[:-1], argvs[:-1]):
            procs.append(subprocess.Popen(["nsenter", f"--net={ns}", *argv], env=env))
        client = subprocess.run(["nsenter", f"--net={hosts[-1]}", *argvs[-1]], env=env, stdout=subprocess.DEVNULL)
        for p in procs if client.returncode == 0 else []:  # the client's CLOSE ends them
            p.wait(timeout=30)
        return client.returncode
    finally:
        for p in procs + holders:
            if p.poll() is None:
                p.kill()
                p.wait()


def span_hosts(build_dir, spec: dict, timeout_s: float = 300) -> subprocess.CompletedProcess:
    """Run spec's hosts in a fresh outer namespace; returncode SKIP when no bridge can be made."""
    return subprocess.run(["unshare", "-n", sys.executable, __file__, str(build_dir), json.dumps(spec)],
                          capture_output=True, text=True, timeout=timeout_s)


if __name__ == "__main__":
    sys.exit(_outer(sys.argv[1], json.loads(sys.argv[2])))
