"""What the commands start: a private LCM network namespace around a command, the project's
binaries, the demo's sequence and the test runners. Every function here runs or replaces the
process; nothing is imported that a command's --help would wait for."""
from __future__ import annotations

import contextlib
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

from wakesteer.common import paths

PRIVATE_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
# Inside the new namespace: loopback up, multicast routed to it, LCM on ttl 0, then the command.
_NAMESPACE_SCRIPT = ('ip link set lo up && ip route add 224.0.0.0/4 dev lo && '
                     f'export LCM_DEFAULT_URL="{PRIVATE_URL}" && exec "$@"')


def namespaced(argv: list) -> list:
    """argv run inside a private network namespace with only loopback — or argv as it is when
    LCM_DEFAULT_URL is set: then the caller chose the network."""
    if os.environ.get("LCM_DEFAULT_URL"):
        return list(argv)
    unshare = ["unshare", "--net"] if os.geteuid() == 0 else ["unshare", "--user", "--map-root-user", "--net"]
    return [*unshare, "--", "bash", "-c", _NAMESPACE_SCRIPT, "bash", *argv]


def exec_argv(argv: list) -> "None":
    """Replaces this process with argv (its exit status is the command's)."""
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        os.execvp(argv[0], argv)
    except FileNotFoundError:
        raise SystemExit(f"wakesteer: {argv[0]} not found")


def run_argv(argv: list) -> int:
    """Runs argv to its end; its exit status."""
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        return subprocess.run(argv).returncode
    except FileNotFoundError:
        raise SystemExit(f"wakesteer: {argv[0]} not found")


@contextlib.contextmanager
def run_key(args: list):
    """The demo, hil and the fault trials sign by default: unless args has --key or
    WAKESTEER_KEY_FILE is set, a key made for the run (a private temporary folder, removed after
    it) is WAKESTEER_KEY_FILE inside the block."""
    from wakesteer.bus import signing
    if "--key" in args or any(a.startswith("--key=") for a in args) or os.environ.get(signing.KEY_ENV):
        yield None
        return
    folder = tempfile.mkdtemp(prefix="wakesteer-key.")
    try:
        key = os.path.join(folder, "run.key")
        signing.keygen(key)
        os.environ[signing.KEY_ENV] = key
        yield key
    finally:
        os.environ.pop(signing.KEY_ENV, None)
        shutil.rmtree(folder, ignore_errors=True)


def module_argv(module: str, args: list) -> list:
    return [sys.executable, "-m", module, *args]


def binary_or_exit(name: str) -> pathlib.Path:
    try:
        return paths.binary(name)
    except FileNotFoundError as e:
        raise SystemExit(f"wakesteer: {e}")


def binary_help(command: str, name: str, summary: str) -> int:
    """The built binary's own --help, or what the command does and how to build it."""
    try:
        path = paths.binary(name)
    except FileNotFoundError as e:
        print(f"usage: wakesteer {command} [options]\n  {summary}\nIts options are listed here once it is built ({e}).")
        return 0
    return subprocess.run([str(path), "--help"]).returncode


def source_root() -> pathlib.Path:
    """The clone this package runs from (tests/, models/, docs/); a wheel has none."""
    root = paths.PACKAGE_DIR.parents[1]
    if not (root / "tests" / "python").is_dir():
        raise SystemExit("wakesteer: test runs from a clone of the repository (tests/ is not beside this package)")
    return root


def run_tests(pytest_args: list) -> int:
    """ctest (the build tree) and pytest (tests/python), each exit status kept, inside a private
    namespace; non-zero if either fails or pytest collects nothing."""
    if not os.environ.get("LCM_DEFAULT_URL"):
        exec_argv(namespaced(module_argv("wakesteer.cli", ["test", "--", *pytest_args])))
    tree = paths.build_dir()
    if tree is None:
        raise SystemExit("wakesteer: test needs the build tree (WAKESTEER_BUILD_DIR or an editable install)")
    print("=== ctest ===", flush=True)
    ctest_rc = subprocess.run(["ctest", "--test-dir", str(tree), "--output-on-failure", "--no-tests=error", "-j", "2"]).returncode
    print("=== pytest ===", flush=True)
    tests = source_root() / "tests" / "python"
    pytest_rc = subprocess.run(module_argv("pytest", [str(tests), "-q", "-p", "no:cacheprovider", *pytest_args])).returncode
    print(f"=== summary: ctest exit {ctest_rc}, pytest exit {pytest_rc} ===")
    if pytest_rc == 5:
        print("pytest collected no tests: that is a failure")
    return 0 if ctest_rc == 0 and pytest_rc == 0 else 1


def run_demo(farm_args: list, other_farm: bool) -> int:
    """The demo: the benchmark table over LCM in a namespace, libwake's benchmark, the steady yaw
    optimum of the paper's row (left out for another farm)."""
    if other_farm:
        print("== the benchmark on the farm given: simulator + controller over LCM (lockstep) ==", flush=True)
    else:
        print("== the paper's benchmark: simulator + controller over LCM (lockstep) ==", flush=True)
    rc = subprocess.run(namespaced(module_argv("wakesteer.evaluation.demo_table", farm_args))).returncode
    if rc != 0:
        return rc
    print("\n== libwake benchmark (one core) ==", flush=True)
    rc = subprocess.run([str(binary_or_exit("wakesteer-bench-wake")), "--repeats", "9"]).returncode
    if rc != 0:
        return rc
    print(flush=True)
    if other_farm:
        print("(the steady yaw optimum of the paper's row is left out: --layout / --turbine was given)")
        return 0
    print("== steady yaw optimum, 3 x DTU 10 MW at 5 D, 10 m/s, TI 0.07, model bastankhah-jimenez ==", flush=True)
    return subprocess.run([str(binary_or_exit("wakesteer-steady-yaw")), "--model", "bastankhah-jimenez",
                           "--wd", "260,265,270,275,280"]).returncode
