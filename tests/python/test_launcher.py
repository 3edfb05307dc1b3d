"""tools/wakesteer as a user meets it: help on every command, one clear line for a wrong command or
flag, an idempotent setup, and the LCM namespace rule (own namespace unless LCM_DEFAULT_URL is set)."""
import os
import subprocess

import pytest

from conftest import REPO_ROOT

LAUNCHER = str(REPO_ROOT / "tools" / "wakesteer")


def _dispatched_commands():
    """The commands the launcher's main() dispatches (lines `name) cmd_name "$@" ;;`), from its source."""
    lines = (REPO_ROOT / "tools" / "wakesteer").read_text().splitlines()
    return [line.strip().split(")")[0] for line in lines if ") cmd_" in line and "|" not in line.split(")")[0]]


COMMANDS = _dispatched_commands()
BENCHMARKS = ["wake", "sim", "mpc", "train"]


def run(*args, env=None, timeout=300):
    return subprocess.run([LAUNCHER, *args], capture_output=True, text=True, env=env, timeout=timeout)


def test_help_lists_every_command():
    assert len(COMMANDS) >= 24 and {"train", "estimate-sweep", "ablation", "bench"} <= set(COMMANDS), COMMANDS
    proc = run("help")
    assert proc.returncode == 0
    for cmd in COMMANDS:
        assert f"\n  {cmd} " in proc.stdout, cmd


@pytest.mark.parametrize("cmd", COMMANDS + ["help"])
def test_every_command_has_help(cmd):
    proc = run(cmd, "--help")
    assert proc.returncode == 0, proc.stderr
    assert "usage" in proc.stdout.lower()


@pytest.mark.parametrize("benchmark", BENCHMARKS)
def test_every_benchmark_has_help(benchmark):
    proc = run("bench", benchmark, "--help")
    assert proc.returncode == 0, proc.stderr
    assert "usage" in proc.stdout.lower() and benchmark in proc.stdout


@pytest.mark.parametrize("args", [["frobnicate"], ["build", "--bogus"], ["bench", "nothing"],
                                  ["demo", "--nope"], ["test", "--nope"], ["fuzz", "--nope"],
                                  ["fuzz", "--handler", "nothing"], ["spy", "--nope"]])
def test_wrong_command_or_flag_is_one_clear_error(args):
    proc = run(*args)
    assert proc.returncode == 2
    errors = [line for line in proc.stderr.splitlines() if line.startswith("wakesteer:")]
    assert len(errors) == 1 and ("unknown" in errors[0]), proc.stderr


def test_setup_is_idempotent():
    proc = run("setup")
    assert proc.returncode == 0, proc.stderr
    assert "installing" not in proc.stderr  # everything is there already: nothing to do


def test_setup_judges_packages_by_what_is_found_not_by_dpkg(tmp_path):
    # With a foreign architecture (arm64, `firmware`), dpkg-query prints a line per architecture;
    # the launcher asks the files, commands and pkg-config modules instead, so neither dpkg-query
    # nor apt-get is run when everything is there.
    trap = tmp_path / "bin"
    trap.mkdir()
    for tool in ("dpkg-query", "apt-get"):
        (trap / tool).write_text(f"#!/bin/sh\necho 'setup ran {tool}' >&2\nexit 1\n")
        (trap / tool).chmod(0o755)
    env = dict(os.environ, PATH=f"{trap}:{os.environ['PATH']}")
    proc = run("setup", env=env)
    assert proc.returncode == 0, proc.stderr
    assert "setup ran" not in proc.stderr and "installing" not in proc.stderr, proc.stderr


def _netns_inode():
    return os.stat("/proc/self/ns/net").st_ino


def test_netns_creates_a_private_namespace_when_no_url_is_set():
    env = {k: v for k, v in os.environ.items() if k != "LCM_DEFAULT_URL"}
    proc = run("netns", "bash", "-c",
               'echo "$LCM_DEFAULT_URL"; stat -L -c %i /proc/self/ns/net; ip -o link show | wc -l', env=env)
    assert proc.returncode == 0, proc.stderr
    url, inode, n_links = proc.stdout.split()
    assert url.startswith("udpm://") and "ttl=0" in url.split("?", 1)[1].split("&")
    assert int(inode) != _netns_inode()
    assert n_links == "1"  # loopback only


def test_netns_joins_the_given_url_and_creates_none():
    env = dict(os.environ, LCM_DEFAULT_URL="udpm://239.255.76.67:7799?ttl=0")
    proc = run("netns", "bash", "-c", 'echo "$LCM_DEFAULT_URL"; stat -L -c %i /proc/self/ns/net', env=env)
    assert proc.returncode == 0, proc.stderr
    url, inode = proc.stdout.split()
    assert url == "udpm://239.255.76.67:7799?ttl=0"
    assert int(inode) == _netns_inode()
