"""The tools' one way to hand over a report: one JSON line on stdout, and the same line in a file
when --json FILE was given."""
from __future__ import annotations

import json
import pathlib
from typing import Optional


def emit(report, json_path: Optional[str] = None) -> None:
    text = json.dumps(report)
    if json_path:
        pathlib.Path(json_path).write_text(text + "\n")
    print(text)


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo), or the platform's processor string."""
    import platform
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def git_revision(cwd=None) -> str:
    """HEAD of the clone `cwd` (default: this package's), with "+dirty" when the tree has changes;
    "unknown" outside a clone."""
    import subprocess
    cwd = cwd or pathlib.Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, timeout=10)
        if rev.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=cwd,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return rev.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def sha256_of(path) -> str:
    import hashlib
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def provenance(command: str, policies: Optional[dict] = None, cwd=None) -> dict:
    """What every published results JSON records: the command, the git revision, the CPU model, the
    date (UTC) and the sha256 of each policy file used ({name: path})."""
    import datetime
    return {"command": command, "git_revision": git_revision(cwd), "cpu_model": cpu_model(),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "policies": {name: {"path": str(p), "sha256": sha256_of(p)} for name, p in (policies or {}).items()}}
