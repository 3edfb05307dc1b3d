"""What the firmware tools share: where the aarch64 build is, how its programs are run under
qemu-aarch64, the shipped policy, and the provenance every results JSON records."""
from __future__ import annotations

import hashlib
import os
import pathlib
import shutil
import subprocess
import sys
import time

from wakesteer.common.jsonreport import cpu_model

REPO = pathlib.Path(__file__).resolve().parents[2]
PAPER_WDS = (265.0, 270.0, 275.0)
MODES = ("greedy", "mpc-ideal", "mpc-measured", "mpc-policy")
SHIPPED_POLICY = REPO / "models" / "sac-mpc" / "policy.bin"
# The loader and libc of Debian's libc6:arm64 are installed under / (multi-arch): qemu-aarch64
# finds the program's interpreter there (-L /); LCM's library comes by the build's RPATH.
QEMU_ARGS = ("-L", "/")


def firmware_build_dir() -> pathlib.Path:
    return pathlib.Path(os.environ.get("WAKESTEER_FIRMWARE_BUILD_DIR", REPO / "build-aarch64")).resolve()


def aarch64_program(name: str) -> pathlib.Path:
    """An aarch64 executable of the firmware build (controller/process/..., controller/firmware/...)."""
    rel = {"wakesteer-controller": "controller/process/wakesteer-controller",
           "wakesteer-controller-monitor": "controller/firmware/wakesteer-controller-monitor"}[name]
    path = firmware_build_dir() / rel
    if not path.is_file():
        raise SystemExit(f"{path} missing: build it with `tools/wakesteer firmware build`")
    return path


def qemu() -> str:
    q = shutil.which("qemu-aarch64")
    if not q:
        raise SystemExit("qemu-aarch64 not found: `tools/wakesteer firmware build` installs qemu-user")
    return q


def under_qemu(name: str, plugin: str = "") -> list:
    """The command line that runs the aarch64 program `name` under qemu-aarch64 (with a TCG plugin)."""
    return [qemu(), *QEMU_ARGS, *(["-plugin", plugin] if plugin else []), str(aarch64_program(name))]


def mode_policy(mode: str):
    return str(SHIPPED_POLICY) if mode in ("mpc-policy", "rl-policy") else None


def _first_line(cmd) -> str:
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=20).stdout.splitlines()[0].strip()
    except (OSError, IndexError, subprocess.SubprocessError):
        return "unknown"




def sha256(path) -> str:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


def provenance(policies=()) -> dict:
    """command, git revision, CPU model, date, the toolchain and the sha256 of every policy used."""
    from wakesteer.rl.config import git_revision
    return {"command": " ".join(["tools/wakesteer", "firmware", pathlib.Path(sys.argv[0]).stem.removeprefix("firmware_"), *sys.argv[1:]]),
            "git_revision": git_revision(REPO), "cpu_model": cpu_model(), "host_cores": os.cpu_count(),
            "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "qemu": _first_line([qemu(), "--version"]),
            "cross_compiler": _first_line(["aarch64-linux-gnu-g++", "--version"]),
            "policy_sha256": {str(pathlib.Path(p).relative_to(REPO) if pathlib.Path(p).is_relative_to(REPO) else p):
                              sha256(p) for p in sorted(set(policies))}}
