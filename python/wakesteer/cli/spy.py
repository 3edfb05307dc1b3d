"""`wakesteer spy`: LCM's lcm-spy (Java) with the build's message types, joined to a running
experiment's private network namespace, or a JSON listing of its channels (--list)."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import time

from wakesteer.cli import processes
from wakesteer.common import paths

# Not Debian's /usr/bin/lcm-spy: it passes -Xincgc, which no JVM since Java 9 accepts.
LCM_JAR = os.environ.get("WAKESTEER_LCM_JAR", "/usr/share/java/lcm.jar")
JCHART2D_JAR = "/usr/share/java/jchart2d.jar"  # lcm-spy's charts; liblcm-java does not pull it in
JAVA_OPTS = ["-Djava.net.preferIPv4Stack=true", "-Xmx256m"]  # LCM's multicast is IPv4
SIM_POLL_S = 0.2  # how often a started command's process tree is searched for its simulator
USAGE = """usage: wakesteer spy [--list SECONDS] [--join PID | -- COMMAND [ARGS...]]
LCM's lcm-spy (Debian liblcm-java) with the build's WakeSteer types on its CLASSPATH
(build/lcm_types/java/wakesteer_msgs.jar), so every channel of a run shows decoded.
An experiment's processes talk inside a private network namespace, on a port of their own
(tools/wakesteer eval, train, ...): nothing outside it hears them, so spy joins it:
  --join PID       the namespace and LCM URL of process PID, a wakesteer-sim or -controller of
                   the run (e.g. a training in another terminal: --join "$(pgrep -n wakesteer-sim)")
  -- COMMAND...    run COMMAND (e.g. tools/wakesteer train --config ...) and join the first
                   simulator it starts; spy stops when COMMAND ends, with COMMAND's exit status
  (neither)        LCM_DEFAULT_URL as it is (runs that use it as given: sim, controller,
                   eval --share-url inside `tools/wakesteer netns`, --attach across hosts)
  --list SECONDS   no window: listen SECONDS, then one JSON line per channel (messages, type,
                   decoded = re-encodes to its own bytes, failed), the types found as lcm-spy does
The window needs an X display (DISPLAY): a local one (:0) works from inside the namespace, a TCP
one (ssh -X) does not: use --list there."""


def fail(message: str) -> "SystemExit":
    sys.stderr.write(f"wakesteer: spy: {message}\n")
    return SystemExit(2)


def parse(args: list) -> tuple:
    """(list seconds or None, join pid or None, command) from spy's arguments."""
    list_s, join, command = None, None, []
    k = 0
    while k < len(args):
        arg = args[k]
        if arg == "--":
            command = args[k + 1:]
            break
        if arg in ("--list", "--join"):
            value = args[k + 1] if k + 1 < len(args) else ""
            if arg == "--list" and not re.fullmatch(r"[0-9]+(\.[0-9]+)?", value):
                raise fail("--list needs SECONDS")
            if arg == "--join" and not re.fullmatch(r"[1-9][0-9]*", value):
                raise fail("--join needs a process id")
            list_s, join = (value, join) if arg == "--list" else (list_s, int(value))
            k += 2
            continue
        raise fail(f"unknown option '{arg}'")
    if join is not None and command:
        raise fail("--join and -- COMMAND exclude each other")
    return list_s, join, command


def descendant_sim(pid: int):
    """The first wakesteer-sim among the descendants of pid (the kernel's per-thread child lists)."""
    queue = [pid]
    while queue:
        p = queue.pop(0)
        try:
            with open(f"/proc/{p}/comm") as f:
                if f.read().strip() == "wakesteer-sim":
                    return p
            for task in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{task}/children") as f:
                    queue += [int(c) for c in f.read().split()]
        except OSError:  # it exited meanwhile
            pass
    return None


def spy_argv(list_s, url: str, pid=None) -> list:
    """lcm-spy (or the JSON listing) on url, inside the network namespace of pid when given (and in
    its user namespace when that is not ours: an unprivileged run's)."""
    ns = []
    if pid is not None:
        ns = ["nsenter", "--target", str(pid), "--net"]
        if os.readlink(f"/proc/{pid}/ns/user") != os.readlink("/proc/self/ns/user"):
            ns += ["--user", "--preserve-credentials"]
    if list_s is not None:
        return [*ns, "java", *JAVA_OPTS, "wakesteer_spy.ChannelList", url, list_s]
    return [*ns, "java", *JAVA_OPTS, "lcm.spy.Spy", f"--lcm-url={url}"]


def join_argv(list_s, pid: int) -> list:
    try:
        with open(f"/proc/{pid}/environ", "rb") as f:
            env = dict(v.split(b"=", 1) for v in f.read().split(b"\0") if b"=" in v)
    except OSError:
        raise fail(f"--join {pid}: no such process of yours")
    url = env.get(b"LCM_DEFAULT_URL", b"").decode()
    if not url:
        raise fail(f"--join {pid}: it has no LCM_DEFAULT_URL (give a wakesteer-sim or -controller of the run)")
    sys.stderr.write(f"wakesteer: spy: process {pid}'s namespace, {url}\n")
    return spy_argv(list_s, url, pid)


def check_java(list_s, jar) -> None:
    if not os.path.isfile(LCM_JAR):
        raise fail(f"{LCM_JAR} missing: install the Debian package liblcm-java (tools/wakesteer setup)")
    if list_s is None and not os.path.isfile(JCHART2D_JAR):
        raise fail(f"{JCHART2D_JAR} missing: install the Debian package libjchart2d-java")
    if not jar.is_file():
        raise fail(f"{jar} was not built (needs a JDK and lcm.jar; see the CMake configure output)")
    if not any(os.access(os.path.join(d, "java"), os.X_OK) for d in os.environ.get("PATH", "").split(os.pathsep)):
        raise fail("no java: install the Debian package default-jdk")


def run_alongside(list_s, command: list) -> int:
    """COMMAND, and spy joined to the first simulator it starts; COMMAND's exit status."""
    cmd = subprocess.Popen(command)
    sim = None
    while sim is None and cmd.poll() is None:
        sim = descendant_sim(cmd.pid)
        if sim is None:
            time.sleep(SIM_POLL_S)
    spy = None
    if sim is not None:
        try:
            spy = subprocess.Popen(join_argv(list_s, sim))
        except SystemExit:
            spy = None
    else:
        sys.stderr.write(f"wakesteer: spy: {command[0]} started no wakesteer-sim: nothing to spy on\n")
    rc = cmd.wait()
    if spy is not None:  # a listing ends by itself; the window goes with the experiment
        if list_s is None and spy.poll() is None:
            spy.kill()
        spy.wait()
    return rc


def main(args: list) -> int:
    own = args[:args.index("--")] if "--" in args else args
    if any(a in ("-h", "--help") for a in own):
        print(USAGE)
        return 0
    list_s, join, command = parse(args)
    tree = paths.build_dir()
    if tree is None:
        raise fail("needs the build tree (WAKESTEER_BUILD_DIR or an editable install): lcm_types/java")
    jar = tree / "lcm_types" / "java" / "wakesteer_msgs.jar"
    check_java(list_s, jar)
    classpath = os.environ.get("CLASSPATH")
    os.environ["CLASSPATH"] = ":".join([LCM_JAR, JCHART2D_JAR, str(jar)] + ([classpath] if classpath else []))
    if join is not None:
        processes.exec_argv(join_argv(list_s, join))
    if not command:
        url = os.environ.get("LCM_DEFAULT_URL")
        if not url:
            raise fail("no experiment to join: give --join PID, -- COMMAND, or set LCM_DEFAULT_URL (see spy --help)")
        processes.exec_argv(spy_argv(list_s, url))
    return run_alongside(list_s, command)
