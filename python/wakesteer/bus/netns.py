"""A private network namespace for the calling thread, so that an env made from a plain Python
program (`gymnasium.make("WakeSteer/Farm-v0")`, no launcher) keeps LCM's multicast on this machine.

What `tools/wakesteer netns` does for a whole command (unshare -n, loopback up, 224.0.0.0/4 routed
to lo, ttl=0), done here with unshare(2) on the calling thread: as root a new network namespace
(allowed in a threaded process: it moves the calling thread only, and the sockets and processes it
then makes); otherwise a user namespace with it, which Linux allows only while the process has one
thread. The thread loses the machine's other networks: what it sends can reach nothing outside.
"""
from __future__ import annotations

import ctypes
import os
import subprocess
import threading

CLONE_NEWNET = 0x40000000
CLONE_NEWUSER = 0x10000000
PRIVATE_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"

_entered_by = None  # the thread id that entered a namespace here (one per process)
_lock = threading.Lock()


class NamespaceError(RuntimeError):
    pass


def _unshare(flags: int) -> None:
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.unshare(ctypes.c_int(flags)) != 0:
        err = ctypes.get_errno()
        raise OSError(err, os.strerror(err))


def _map_root(uid: int, gid: int) -> None:
    with open("/proc/self/setgroups", "w") as f:
        f.write("deny")
    with open("/proc/self/uid_map", "w") as f:
        f.write(f"0 {uid} 1")
    with open("/proc/self/gid_map", "w") as f:
        f.write(f"0 {gid} 1")


def _loopback_multicast() -> None:
    """lo up and multicast routed to it, inside the new namespace (the child inherits it)."""
    for argv in (["ip", "link", "set", "lo", "up"], ["ip", "route", "add", "224.0.0.0/4", "dev", "lo"]):
        r = subprocess.run(argv, capture_output=True, text=True, timeout=10)
        if r.returncode != 0:
            raise NamespaceError(f"{' '.join(argv)} failed in the private namespace: {r.stderr.strip()}")


def enter_private() -> str:
    """Moves the calling thread into a new network namespace with loopback multicast and returns
    the LCM URL to use there (also set as LCM_DEFAULT_URL for the processes started from now on).
    Raises NamespaceError with what to do instead when Linux refuses."""
    global _entered_by
    with _lock:
        if _entered_by is not None:
            if _entered_by != threading.get_ident():
                raise NamespaceError("a private LCM namespace was made by another thread of this process; "
                                     "make every WakeSteer env from that thread")
            return os.environ["LCM_DEFAULT_URL"]
        uid, gid = os.getuid(), os.getgid()
        try:
            if uid == 0:
                _unshare(CLONE_NEWNET)
            else:
                _unshare(CLONE_NEWUSER | CLONE_NEWNET)
                _map_root(uid, gid)
            _loopback_multicast()
        except (OSError, FileNotFoundError) as e:
            raise NamespaceError(
                f"cannot make a private network namespace ({e}); run the program under "
                "`tools/wakesteer netns python ...`, or set LCM_DEFAULT_URL to a udpm URL with ttl=0 "
                "inside a namespace of your own (as root a threaded process can; otherwise make the "
                "env before anything starts threads, e.g. before importing torch)") from e
        _entered_by = threading.get_ident()
        os.environ["LCM_DEFAULT_URL"] = PRIVATE_URL
        return PRIVATE_URL
