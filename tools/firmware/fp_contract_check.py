#!/usr/bin/env python3
"""fp_contract_check: does -ffp-contract=off change the native build's code?

Every translation unit of the numerical parts (libwake/src, controller/core, controller/policy,
simulator/core) is compiled to assembly twice with the native build's own command lines
(build/compile_commands.json): as built (with -ffp-contract=off) and without the flag. Identical
assembly means identical numbers. One JSON object: per file whether the two are the same.

    .venv/bin/python tools/firmware/fp_contract_check.py [--build build] [--json OUT]
"""
from __future__ import annotations

import argparse
import json
import pathlib
import re
import shlex
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[2]
NUMERICAL = re.compile(r"/(libwake/src|controller/core|controller/policy|simulator/core)/")
FLAG = "-ffp-contract=off"


def to_assembly(args, directory, out: pathlib.Path, drop_flag: bool) -> str:
    keep, skip = [], False
    for a in args:
        if skip:
            skip = False
        elif a in ("-o", "-MF", "-MT", "-MQ"):
            skip = True
        elif a not in ("-c", "-MD", "-MMD") and not (drop_flag and a == FLAG):
            keep.append(a)
    subprocess.run([*keep, "-S", "-o", str(out)], cwd=directory, check=True)
    return out.read_text()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=str(REPO / "build"), help="the native build tree whose compile commands are checked")
    ap.add_argument("--json", help="write the report here (it is printed as well)")
    args = ap.parse_args(argv)
    commands = json.loads((pathlib.Path(args.build) / "compile_commands.json").read_text())
    files = {}
    with tempfile.TemporaryDirectory() as tmp:
        for i, entry in enumerate(e for e in commands if NUMERICAL.search(e["file"])):
            cmd = shlex.split(entry["command"])
            if FLAG not in cmd:
                raise SystemExit(f"{entry['file']}: built without {FLAG}")
            on = to_assembly(cmd, entry["directory"], pathlib.Path(tmp) / f"{i}.on.s", False)
            off = to_assembly(cmd, entry["directory"], pathlib.Path(tmp) / f"{i}.off.s", True)
            files[str(pathlib.Path(entry["file"]).resolve().relative_to(REPO))] = on == off
    compiler = subprocess.run([shlex.split(commands[0]["command"])[0], "--version"], capture_output=True,
                              text=True).stdout.splitlines()[0]
    revision = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    report = {"tool": "tools/firmware/fp_contract_check.py", "git_revision": revision,
              "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "compiler": compiler, "flag": FLAG,
              "files": files, "all_identical": all(files.values())}
    text = json.dumps(report)
    if args.json:
        pathlib.Path(args.json).write_text(text + "\n")
    print(text)
    return 0 if report["all_identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
