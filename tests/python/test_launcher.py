"""tools/wakesteer as a user meets it: help on every command, one clear line for a wrong command or
flag, an idempotent setup, and the LCM namespace rule (own namespace unless LCM_DEFAULT_URL is set)."""
import os
import subprocess
import time

import pytest

from conftest import REPO_ROOT

LAUNCHER = str(REPO_ROOT / "tools" / "wakesteer")


def _table_commands():
    """The commands of the command line (python/wakesteer/cli/commands.txt: NAME|NEEDS|SUMMARY), the
    table both the launcher and `wakesteer` read."""
    lines = (REPO_ROOT / "python" / "wakesteer" / "cli" / "commands.txt").read_text().splitlines()
    return [line.split("|")[0] for line in lines if line.strip() and not line.startswith("#")]


COMMANDS = _table_commands()
BENCHMARKS = ["wake", "sim", "mpc", "train", "sign", "aep-ray"]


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


# What setting up, building or installing would run: recording stand-ins, first on PATH.
BUILD_AND_INSTALL_TOOLS = ("apt-get", "dpkg-query", "sudo", "cmake", "ninja", "pip", "pip3", "python3", "ctest")


@pytest.fixture
def no_build_or_install(tmp_path):
    """An environment with no venv and no build tree (both named, both absent) and the tools that
    would make them replaced by stand-ins that record the call and fail."""
    shims, log = tmp_path / "shims", tmp_path / "called.log"
    shims.mkdir()
    for name in BUILD_AND_INSTALL_TOOLS:
        (shims / name).write_text(f'#!/bin/sh\necho "{name} $*" >> "{log}"\nexit 1\n')
        (shims / name).chmod(0o755)
    env = dict(os.environ, WAKESTEER_BUILD_DIR=str(tmp_path / "absent-build"), WAKESTEER_VENV=str(tmp_path / "absent-venv"),
               PATH=f"{shims}:{os.environ['PATH']}")
    return env, log, tmp_path


@pytest.mark.parametrize("cmd", COMMANDS + [f"bench {b}" for b in BENCHMARKS])
def test_help_answers_at_once_with_nothing_built_or_installed(cmd, no_build_or_install):
    """`CMD --help` on a fresh clone: answers in under 2 s, sets up, builds and installs nothing
    (no stand-in called, no venv or build folder made), and says what the command does."""
    env, log, tmp_path = no_build_or_install
    t0 = time.monotonic()
    proc = run(*cmd.split(), "--help", env=env, timeout=30)
    elapsed_s = time.monotonic() - t0
    assert proc.returncode == 0, proc.stderr
    assert "usage" in proc.stdout.lower() and cmd.split()[0] in proc.stdout, proc.stdout
    assert not log.exists(), f"{cmd} --help ran: {log.read_text()}"
    assert not (tmp_path / "absent-build").exists() and not (tmp_path / "absent-venv").exists()
    assert elapsed_s < 2.0, f"{cmd} --help took {elapsed_s:.2f} s"


def test_the_stand_ins_catch_a_command_that_sets_up(no_build_or_install):
    """The check above can fail: a command that sets up (here `setup` itself) calls a stand-in."""
    env, log, _ = no_build_or_install
    proc = run("setup", env=env, timeout=60)
    assert proc.returncode != 0 and log.exists() and log.read_text().strip()


@pytest.mark.parametrize("cmd", ["eval", "train", "export", "reproduce", "sim", "controller", "mpc-cost"])
def test_help_with_the_venv_and_build_lists_the_options(cmd, tmp_path):
    """With the venv and the build there, --help is the script's or binary's own (its options),
    still without the set-up check (dpkg-query) or a build (cmake)."""
    shims, log = tmp_path / "shims", tmp_path / "called.log"
    shims.mkdir()
    for name in ("dpkg-query", "apt-get", "cmake", "ninja"):
        (shims / name).write_text(f'#!/bin/sh\necho "{name} $*" >> "{log}"\nexit 1\n')
        (shims / name).chmod(0o755)
    proc = run(cmd, "--help", env=dict(os.environ, PATH=f"{shims}:{os.environ['PATH']}"), timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "usage" in proc.stdout.lower() and len(proc.stdout.splitlines()) >= 3
    assert "once the venv is set up" not in proc.stdout and "once it is built" not in proc.stdout
    assert not log.exists(), log.read_text()


def test_the_python_command_line_has_every_command():
    """`wakesteer` (the console script, python -m wakesteer.cli) lists every command of the table and
    answers each one's --help itself; the launcher's own commands it names as the launcher's."""
    import sys
    proc = subprocess.run([sys.executable, "-m", "wakesteer.cli", "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    for cmd in COMMANDS:
        assert cmd in proc.stdout, cmd
    for cmd in COMMANDS:
        t0 = time.monotonic()
        proc = subprocess.run([sys.executable, "-m", "wakesteer.cli", cmd, "--help"], capture_output=True, text=True,
                              timeout=60)
        assert proc.returncode == 0 and "usage" in proc.stdout.lower(), (cmd, proc.stdout, proc.stderr)
        assert time.monotonic() - t0 < 2.0, f"wakesteer {cmd} --help took {time.monotonic() - t0:.2f} s"


def test_the_launcher_keeps_only_what_precedes_python():
    """tools/wakesteer sets up, builds and hands every other command to `wakesteer`: none of the
    Python modules' commands is named in it or its sourced parts."""
    launcher = "\n".join(p.read_text() for p in [REPO_ROOT / "tools" / "wakesteer", *(REPO_ROOT / "tools" / "launcher").glob("*.bash")])
    assert "-m wakesteer." not in launcher
    assert len((REPO_ROOT / "tools" / "wakesteer").read_text().splitlines()) < 200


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
