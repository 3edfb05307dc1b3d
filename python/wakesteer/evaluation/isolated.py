"""One closed-loop run (wakesteer.envs.closed_loop.run_cases) in a child process with a private
network namespace of its own: loopback up, 224.0.0.0/4 routed to lo, LCM on ttl=0 — what
`tools/wakesteer netns` makes for a command, made here by unshare(1) for the child alone.

What a Ray task runs (wakesteer.evaluation.cluster): a Ray worker has to stay on the node's network to talk to
its raylet, so the run's LCM traffic, its simulator and its controller live in the child, never
in the worker, and no two runs on a node share a bus. Files the run reads (a yaw table, a policy)
travel with the run as bytes, so a node that lacks the driver's paths runs it the same.

    python -m wakesteer.evaluation.isolated RUN.json RESULT.json    # the child: reads RUN, writes RESULT
"""
from __future__ import annotations

import json
import pathlib
import subprocess
import sys
import tempfile
from typing import Mapping, Optional

FILE_ARGUMENTS = ("lut", "policy")  # run_cases' arguments that name a file the controller reads
PRIVATE_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
# the launcher's run_in_netns, for one command: nothing it sends can leave the namespace
_INNER = ('ip link set lo up && ip route add 224.0.0.0/4 dev lo && '
          f'export LCM_DEFAULT_URL="{PRIVATE_URL}" && exec "$@"')


class RunError(RuntimeError):
    """A run that failed in its child: the child's own last line (a SystemExit's message)."""


def bundle_files(kwargs: Mapping) -> dict:
    """{argument: the file's bytes} of the run's file arguments that are set."""
    return {k: pathlib.Path(kwargs[k]).read_bytes() for k in FILE_ARGUMENTS if kwargs.get(k)}


def in_private_namespace(argv) -> list:
    """argv run in a new network namespace of its own (a user namespace with it when not root)."""
    import os
    unshare = ["unshare", "--net"] if os.getuid() == 0 else ["unshare", "--user", "--map-root-user", "--net"]
    return [*unshare, "--", "bash", "-c", _INNER, "bash", *argv]


def _die_with_parent() -> None:
    # a worker killed with -9 takes its run with it (the run's own processes follow the child)
    from wakesteer.bus.simbus import die_with_parent
    die_with_parent()


def run_closed_loop(kwargs: Mapping, files: Optional[Mapping[str, bytes]] = None,
                    timeout_s: float = 3600.0) -> dict:
    """run_cases(**kwargs) in a child in its own network namespace; its result dict. `files`
    replaces the file arguments by these bytes, written next to the run. RunError on failure."""
    with tempfile.TemporaryDirectory(prefix="wakesteer-run-") as tmp:
        folder = pathlib.Path(tmp)
        run = dict(kwargs)
        for name, data in (files or {}).items():
            if name not in FILE_ARGUMENTS:
                raise ValueError(f"not a file argument of a run: {name!r}")
            path = folder / f"{name}.file"
            path.write_bytes(data)
            run[name] = str(path)
        (folder / "run.json").write_text(json.dumps(run))
        argv = in_private_namespace([sys.executable, "-m", "wakesteer.evaluation.isolated", str(folder / "run.json"),
                                     str(folder / "result.json")])
        try:
            proc = subprocess.run(argv, capture_output=True, text=True, timeout=timeout_s,
                                  preexec_fn=_die_with_parent, stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            raise RunError(f"the run did not end within {timeout_s:g} s") from None
        if proc.returncode != 0:
            lines = (proc.stderr or proc.stdout or "").strip().splitlines()
            raise RunError(lines[-1] if lines else f"the run's child exited with status {proc.returncode}")
        return json.loads((folder / "result.json").read_text())


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print("usage: python -m wakesteer.evaluation.isolated RUN.json RESULT.json", file=sys.stderr)
        return 2
    import os
    if os.environ.get("LCM_DEFAULT_URL") != PRIVATE_URL:
        print("wakesteer.evaluation.isolated: run it through run_closed_loop (a private namespace of its own)", file=sys.stderr)
        return 2
    run = json.loads(pathlib.Path(argv[0]).read_text())
    from wakesteer.envs import closed_loop
    result = closed_loop.run_cases(**run)  # a failure is a SystemExit with its one line
    pathlib.Path(argv[1]).write_text(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
