"""Recording a run's LCM traffic into an LCM log file (lcm-logger's format), for python/wakesteer/evaluation/replay.py.

Not lcm-logger itself: it subscribes with LCM's default queue of 30 messages and, measured here
(liblcm-bin 1.3.1 and the pip package's 1.5.3 alike), lost a burst of 4-15 % of a 2-env run's
messages in 4 of 21 recordings. This recorder is a process of its own with a queue of
LCM_QUEUE_CAPACITY. It says "ready" once subscribed (everything published after that is
recorded), and stops when it has written the end mark LOG_END, so nothing before the mark is lost.

The log starts with an annotation on channel LOG_INFO (JSON, not an LCM type): the run id and the
controller's arguments, so that a replay can start the same controller.

    python -m wakesteer.bus.lcmlog URL FILE      (what Recorder runs)
"""
from __future__ import annotations

import json
import subprocess
import sys
import time

from wakesteer.bus.protocol import LCM_QUEUE_CAPACITY
from wakesteer.bus.simbus import die_with_parent

LOG_INFO = "WAKESTEER_LOG_INFO"
LOG_END = "WAKESTEER_LOG_END"


class Recorder:
    """Starts the recorder on `url`; start(info) writes the annotation, stop() ends the log."""

    def __init__(self, path: str, url: str, tool: str, timeout_s: float = 30.0):
        import lcm
        self.tool, self.timeout_s = tool, timeout_s
        self.lc = lcm.LCM(url)
        self.proc = subprocess.Popen([sys.executable, "-m", "wakesteer.bus.lcmlog", url, str(path)],
                                     stdout=subprocess.PIPE, text=True, preexec_fn=die_with_parent)
        if self.proc.stdout.readline().strip() != "ready":
            self.proc.kill()
            raise SystemExit(f"{tool}: the LCM recorder did not start (exit {self.proc.wait()})")

    def start(self, info: dict) -> None:
        self.lc.publish(LOG_INFO, json.dumps(info).encode())

    def stop(self) -> None:
        """The end mark, published until the recorder has written it and exited."""
        end = time.time() + self.timeout_s
        while self.proc.poll() is None and time.time() < end:
            self.lc.publish(LOG_END, b"{}")
            try:
                self.proc.wait(timeout=0.2)
            except subprocess.TimeoutExpired:
                pass
        if self.proc.poll() is None:
            self.proc.kill()
            raise SystemExit(f"{self.tool}: the LCM recorder did not finish its log")


def record(url: str, path: str) -> int:
    import lcm
    lc = lcm.LCM(url)
    log = lcm.EventLog(path, "w", overwrite=True)
    done = []

    def on_any(channel, data):
        log.write_event(int(time.time() * 1e6), channel, data)
        if channel == LOG_END:
            done.append(True)

    lc.subscribe(".*", on_any).set_queue_capacity(LCM_QUEUE_CAPACITY)
    print("ready", flush=True)
    while not done:
        lc.handle_timeout(200)
    log.close()
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: python -m wakesteer.bus.lcmlog URL FILE")
    sys.exit(record(sys.argv[1], sys.argv[2]))
