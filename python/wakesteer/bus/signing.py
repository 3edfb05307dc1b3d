"""Message signatures of the LCM bus, the Python side of common/include/wakesteer/signing.h.

A signed message is the encoded LCM message followed by a 32-byte trailer:
    magic b"WSG1" | sender id (u32, big-endian) | stamp (u64 microseconds, big-endian) | MAC (16 bytes)
The MAC is HMAC-SHA-256 (the standard library's hmac), truncated to 128 bits, over the channel
name's length (u32), the channel name, the encoded message and the trailer up to the MAC. The
stamp is the sender's wall clock, forced strictly increasing: a receiver takes a sender's messages
on a channel only newer than the last it took, and a sender it never heard from only if the stamp
is not older than the receiver itself (less WS_SIGN_SLACK_US), so a recording of an earlier run
is refused even though it carries the right key.

Keys: 32 random bytes in a file of this user's, mode 0600 (or 0400): `tools/wakesteer keygen FILE`
(`python -m wakesteer.bus.signing keygen FILE`) writes one. A process takes `--key FILE`, else
WAKESTEER_KEY_FILE; with neither it runs unsigned, as before, and says so once on stderr.
"""
from __future__ import annotations

import hmac
import os
import secrets
import stat
import struct
import sys
import time
from typing import Dict, Optional, Tuple

KEY_ENV = "WAKESTEER_KEY_FILE"
KEY_BYTES, MAC_BYTES, TRAILER_BYTES = 32, 16, 32
MAGIC = b"WSG1"
SLACK_US = 1_000_000   # a new sender's first message may be this much older than the receiver
MAX_SENDERS = 32       # senders remembered a channel (then the quietest is forgotten, safely)
VERDICTS = ("no_signature", "bad_mac", "replayed", "unknown_sender")
_SENDER_STAMP = struct.Struct(">IQ")
_said_unsigned = False


class KeyFileError(ValueError):
    """A key file that is refused, with the reason in words."""


def now_us() -> int:
    return time.time_ns() // 1000


def load_key(path: str) -> bytes:
    """The key in `path`, or KeyFileError: 32 bytes, a regular file of this user's, no access for
    group or others, not one byte value repeated."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except OSError as e:
        raise KeyFileError(f"key file {path}: {e.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise KeyFileError(f"key file {path} is not a regular file")
        if st.st_uid != os.geteuid():
            raise KeyFileError(f"key file {path} is not owned by this user")
        if st.st_mode & 0o077:
            raise KeyFileError(f"key file {path} has mode {stat.S_IMODE(st.st_mode):04o}: others may read it "
                               f"(chmod 600 it)")
        if st.st_size != KEY_BYTES:
            raise KeyFileError(f"key file {path} holds {st.st_size} bytes, not {KEY_BYTES} "
                               f"(tools/wakesteer keygen FILE writes one)")
        key = os.read(fd, KEY_BYTES)
    finally:
        os.close(fd)
    if len(key) != KEY_BYTES:
        raise KeyFileError(f"key file {path} cannot be read")
    if key == key[:1] * KEY_BYTES:
        raise KeyFileError(f"key file {path} is one byte value repeated, not a random key")
    return key


def keygen(path: str) -> None:
    """Write a new key (32 bytes from the OS's random source) to `path`, mode 0600; an existing
    file is left alone (FileExistsError)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o600)
    try:
        os.fchmod(fd, 0o600)  # whatever the umask
        os.write(fd, secrets.token_bytes(KEY_BYTES))
    finally:
        os.close(fd)


def key_path(explicit: Optional[str] = None) -> Optional[str]:
    """The key file a process uses: `explicit`, else WAKESTEER_KEY_FILE, else None (unsigned)."""
    return explicit or os.environ.get(KEY_ENV) or None


def _mac(key: bytes, prefix: bytes, signed_part) -> bytes:
    return hmac.digest(key, prefix + signed_part, "sha256")[:MAC_BYTES]


def channel_prefix(channel: str) -> bytes:
    raw = channel.encode()
    return struct.pack(">I", len(raw)) + raw


class Signer:
    """Signs a process's messages: one random sender id, stamps strictly increasing."""

    def __init__(self, key: bytes):
        self.key = key
        self.sender_id = 0
        while self.sender_id == 0:
            self.sender_id = secrets.randbits(32)
        self.last_stamp_us = 0
        self._prefixes: Dict[str, bytes] = {}

    def sign(self, channel: str, data: bytes) -> bytes:
        prefix = self._prefixes.get(channel)
        if prefix is None:
            prefix = self._prefixes[channel] = channel_prefix(channel)
        now = now_us()
        self.last_stamp_us = now if now > self.last_stamp_us else self.last_stamp_us + 1
        body = data + MAGIC + _SENDER_STAMP.pack(self.sender_id, self.last_stamp_us)
        return body + _mac(self.key, prefix, body)


class Guard:
    """One receiving channel's memory of its senders (signing.h's ws_sign_guard_t)."""

    def __init__(self, channel: str, start_us: Optional[int] = None):
        self.prefix = channel_prefix(channel)
        self.floor_us = (now_us() if start_us is None else start_us) - SLACK_US
        self.senders: Dict[int, int] = {}   # sender id -> last stamp taken

    def judge(self, key: bytes, data: bytes) -> Optional[str]:
        """None when data passes (its sender's stamp is then remembered), else its verdict."""
        n = len(data)
        if n < TRAILER_BYTES or data[n - TRAILER_BYTES:n - TRAILER_BYTES + 4] != MAGIC:
            return "no_signature"
        view = memoryview(data)
        if not hmac.compare_digest(_mac(key, self.prefix, view[:n - MAC_BYTES]), view[n - MAC_BYTES:]):
            return "bad_mac"
        sender, stamp = _SENDER_STAMP.unpack_from(data, n - TRAILER_BYTES + 4)
        if sender == 0:
            return "unknown_sender"
        last = self.senders.get(sender)
        if last is not None:
            if stamp <= last:
                return "replayed"
        elif stamp < self.floor_us:
            return "unknown_sender"
        elif len(self.senders) >= MAX_SENDERS:  # forget the quietest; none of its old messages passes again
            quietest = min(self.senders, key=self.senders.get)
            self.floor_us = max(self.floor_us, self.senders.pop(quietest) + 1)
        self.senders[sender] = stamp
        return None


class Signing:
    """What a process's LCM client holds: the key (None: unsigned), its signer and a guard a
    channel. sign() and verify() are identities when unsigned."""

    def __init__(self, key_file: Optional[str] = None, who: str = "wakesteer"):
        global _said_unsigned
        self.key_file = key_path(key_file)
        self.key = load_key(self.key_file) if self.key_file else None
        self.signer = Signer(self.key) if self.key else None
        self._guards: Dict[str, Guard] = {}
        if self.key is None and not _said_unsigned:
            _said_unsigned = True
            print(f"{who}: unsigned: no --key or {KEY_ENV}, messages are neither signed nor verified",
                  file=sys.stderr)

    @property
    def signing(self) -> bool:
        return self.key is not None

    def sign(self, channel: str, data: bytes) -> bytes:
        return self.signer.sign(channel, data) if self.signer else data

    def verify(self, channel: str, data: bytes) -> Tuple[Optional[bytes], Optional[str]]:
        """(the message without its trailer, None) when it passes, else (None, its verdict)."""
        if self.key is None:
            return data, None
        guard = self._guards.get(channel)
        if guard is None:
            guard = self._guards[channel] = Guard(channel)
        verdict = guard.judge(self.key, data)
        return (None, verdict) if verdict else (data[:len(data) - TRAILER_BYTES], None)

    def check_recorded(self, channel: str, data: bytes) -> Tuple[Optional[bytes], Optional[str]]:
        """A recorded message's MAC only (a log is verified, not judged fresh): (the message, None)
        or (None, "no_signature" | "bad_mac")."""
        if self.key is None:
            return data, None
        n = len(data)
        if n < TRAILER_BYTES or data[n - TRAILER_BYTES:n - TRAILER_BYTES + 4] != MAGIC:
            return None, "no_signature"
        if not hmac.compare_digest(_mac(self.key, channel_prefix(channel), data[:n - MAC_BYTES]), data[n - MAC_BYTES:]):
            return None, "bad_mac"
        return data[:n - TRAILER_BYTES], None


def add_key_argument(parser) -> None:
    """--key FILE: the run's key (default WAKESTEER_KEY_FILE; neither: unsigned)."""
    parser.add_argument("--key", metavar="FILE",
                        help=f"sign every message of the run and take only those signed with this key (32 random "
                             f"bytes, mode 0600: tools/wakesteer keygen FILE); default {KEY_ENV}, unset: unsigned")


def use_key_argument(parser, args) -> Optional[str]:
    """Check add_key_argument's key (a refused one: one line, exit 2) and make it the run's:
    WAKESTEER_KEY_FILE for this process's clients and every process it starts. The path, or None."""
    path = key_path(getattr(args, "key", None))
    if path is None:
        return None
    try:
        load_key(path)
    except KeyFileError as e:
        parser.exit(2, f"{parser.prog}: --key: {e}\n")
    os.environ[KEY_ENV] = os.path.abspath(path)
    return os.environ[KEY_ENV]


def main(argv=None) -> int:
    import argparse
    ap = argparse.ArgumentParser(prog="wakesteer keygen", description="Write a new signing key (32 random "
                                 "bytes, mode 0600) to FILE; an existing FILE is left alone.")
    ap.add_argument("command", choices=["keygen"], help="keygen: write a new key")
    ap.add_argument("file", help="the key file to write (mode 0600)")
    a = ap.parse_args(argv)
    try:
        keygen(a.file)
    except FileExistsError:
        ap.exit(2, f"{ap.prog}: {a.file} exists: not overwritten\n")
    except OSError as e:
        ap.exit(2, f"{ap.prog}: {a.file}: {e.strerror}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
