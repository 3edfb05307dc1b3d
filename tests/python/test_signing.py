"""wakesteer.signing and the key options: a message passes once, on its channel, with its key; each
failure has its verdict; the key file rules and keygen; a refused key is one line and exit 2 for
the tools and the processes; without a key a process says once that it is unsigned."""
import os
import stat
import subprocess
import sys

import pytest

from conftest import BUILD_DIR, REPO_ROOT
from wakesteer import signing


def _key(tmp_path, name="run.key"):
    path = tmp_path / name
    signing.keygen(str(path))
    return path


def test_a_signed_message_passes_once_on_its_channel_with_its_key(tmp_path):
    key = signing.load_key(str(_key(tmp_path)))
    signer, forger = signing.Signer(key), signing.Signer(os.urandom(32))
    guard = signing.Guard("WAKESTEER_MEAS")
    data = bytes(range(100))
    first, second = signer.sign("WAKESTEER_MEAS", data), signer.sign("WAKESTEER_MEAS", data)
    assert len(first) == len(data) + signing.TRAILER_BYTES
    assert signing.Guard("WAKESTEER_YAW_CMD").judge(key, first) == "bad_mac"  # another channel
    assert guard.judge(key, first) is None
    assert guard.judge(key, first) == "replayed"
    flipped = bytearray(second)
    flipped[5] ^= 1
    assert guard.judge(key, bytes(flipped)) == "bad_mac"
    assert guard.judge(key, second) is None
    assert guard.judge(key, forger.sign("WAKESTEER_MEAS", data)) == "bad_mac"
    assert guard.judge(key, data) == "no_signature" and guard.judge(key, b"x") == "no_signature"
    fresh = signing.Guard("WAKESTEER_MEAS")
    assert fresh.judge(key, signer.sign("WAKESTEER_MEAS", data)) is None  # a new receiver takes a stamp of now...
    later = signing.Guard("WAKESTEER_MEAS", start_us=signing.now_us() + 2 * signing.SLACK_US)
    assert later.judge(key, first) == "unknown_sender"  # ...not a recording from before it started


def test_forgotten_senders_old_messages_stay_refused():
    key = os.urandom(32)
    guard = signing.Guard("C")
    firsts = []
    for _ in range(3 * signing.MAX_SENDERS):
        msg = signing.Signer(key).sign("C", b"payload")
        assert guard.judge(key, msg) is None
        firsts.append(msg)
    assert len(guard.senders) == signing.MAX_SENDERS
    assert all(guard.judge(key, m) is not None for m in firsts)


def test_signing_verify_strips_the_signature_and_counts_nothing_unsigned(tmp_path):
    s = signing.Signing(str(_key(tmp_path)))
    payload, verdict = s.verify("CH", s.sign("CH", b"hello"))
    assert (payload, verdict) == (b"hello", None)
    assert s.verify("CH", b"hello") == (None, "no_signature")
    assert s.check_recorded("CH", s.sign("CH", b"again")) == (b"again", None)
    unsigned = signing.Signing(None)
    assert unsigned.sign("CH", b"x") == b"x" and unsigned.verify("CH", b"x") == (b"x", None)


def test_key_file_rules(tmp_path):
    path = _key(tmp_path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600 and path.stat().st_size == 32
    with pytest.raises(FileExistsError):
        signing.keygen(str(path))
    os.chmod(path, 0o644)
    with pytest.raises(signing.KeyFileError, match="mode 0644"):
        signing.load_key(str(path))
    bad = tmp_path / "short.key"
    bad.write_bytes(b"x" * 31)
    os.chmod(bad, 0o600)
    with pytest.raises(signing.KeyFileError, match="holds 31 bytes"):
        signing.load_key(str(bad))
    bad.write_bytes(b"\0" * 32)
    with pytest.raises(signing.KeyFileError, match="not a random key"):
        signing.load_key(str(bad))
    with pytest.raises(signing.KeyFileError, match="No such file"):
        signing.load_key(str(tmp_path / "none"))
    with pytest.raises(signing.KeyFileError, match="not a regular file"):
        signing.load_key(str(tmp_path))


def test_launcher_keygen(tmp_path):
    path = tmp_path / "k"
    made = subprocess.run([str(REPO_ROOT / "tools" / "wakesteer"), "keygen", str(path)], capture_output=True,
                          text=True, timeout=60)
    assert made.returncode == 0, made.stderr
    assert signing.load_key(str(path)) and stat.S_IMODE(path.stat().st_mode) == 0o600
    again = subprocess.run([str(REPO_ROOT / "tools" / "wakesteer"), "keygen", str(path)], capture_output=True,
                           text=True, timeout=60)
    assert again.returncode == 2 and "not overwritten" in again.stderr


@pytest.mark.parametrize("binary", ["simulator/process/wakesteer-sim", "controller/process/wakesteer-controller"])
def test_a_process_refuses_a_readable_key(tmp_path, binary):
    path = _key(tmp_path)
    os.chmod(path, 0o640)
    proc = subprocess.run([str(BUILD_DIR / binary), "--key", str(path)], capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, LCM_DEFAULT_URL="memq://"))
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines()[-1].endswith(f"--key: key file {path} has mode 0640: others may read it "
                                                         f"(chmod 600 it)")


def test_a_tool_refuses_a_bad_key_in_one_line(tmp_path):
    bad = tmp_path / "bad.key"
    bad.write_bytes(os.urandom(16))
    os.chmod(bad, 0o600)
    proc = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "experiments" / "eval.py"), "--controller",
                           "greedy", "--key", str(bad)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.strip().splitlines() == [f"wakesteer eval: --key: key file {bad} holds 16 bytes, not 32 "
                                                f"(tools/wakesteer keygen FILE writes one)"]


def test_unsigned_is_said_once():
    code = ("from wakesteer import signing\n"
            "signing.Signing(None, 'a'); signing.Signing(None, 'b')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                          env={k: v for k, v in os.environ.items() if k != signing.KEY_ENV})
    assert proc.stderr.strip().splitlines() == [
        "a: unsigned: no --key or WAKESTEER_KEY_FILE, messages are neither signed nor verified"]
