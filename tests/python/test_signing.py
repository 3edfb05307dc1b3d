"""wakesteer.bus.signing and the key options: a message passes once, on its channel, with its key; each
failure has its verdict; the key file rules and keygen; a refused key is one line and exit 2 for
the tools and the processes; without a key a process says once that it is unsigned."""
import os
import stat
import subprocess
import sys
import time

import pytest

from conftest import BUILD_DIR, REPO_ROOT
from wakesteer.bus import signing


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
    proc = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.eval", "--controller",
                           "greedy", "--key", str(bad)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.strip().splitlines() == [f"wakesteer eval: --key: key file {bad} holds 16 bytes, not 32 "
                                                f"(tools/wakesteer keygen FILE writes one)"]


def test_unsigned_is_said_once():
    code = ("from wakesteer.bus import signing\n"
            "signing.Signing(None, 'a'); signing.Signing(None, 'b')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                          env={k: v for k, v in os.environ.items() if k != signing.KEY_ENV})
    assert proc.stderr.strip().splitlines() == [
        "a: unsigned: no --key or WAKESTEER_KEY_FILE, messages are neither signed nor verified"]


def _estimate(meas_seq: int, wd_deg: float, seq: int):
    from wakesteer_msgs import header_t, inflow_estimate_t
    e = inflow_estimate_t()
    e.header = header_t()
    e.header.run_id, e.header.env_id, e.header.episode, e.header.seq, e.header.t_s = 77, 0, 1, seq, 5.0 * meas_seq
    e.meas_seq, e.source, e.ws_mps, e.wd_deg, e.ti = meas_seq, inflow_estimate_t.SOURCE_TRAINER, 10.0, wd_deg, 0.07
    return e.encode()


def test_a_signed_controller_never_acts_on_a_forged_estimate(tmp_path):
    """mpc-estimate waits for the trainer's estimate of a decision's measurement. Estimates signed
    with another key, unsigned ones and a replay of a real one are dropped before decoding: the
    decision goes ahead without them after --input-timeout (flagged, as for a dead trainer), and the
    real estimate of the next decision is taken."""
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")
    import select

    import lcm
    from test_controller_lcm import _meas
    from wakesteer_msgs import channels, controller_status_t
    key = _key(tmp_path)
    url = "udpm://239.255.76.67:7931?ttl=0"
    ours, forger = signing.Signing(str(key)), signing.Signer(os.urandom(32))
    lc, statuses = lcm.LCM(url), []

    def on_status(_channel, data):
        payload, verdict = ours.verify(channels.CTRL_STATUS, data)
        if verdict is None:
            statuses.append(controller_status_t.decode(payload))
    lc.subscribe(channels.CTRL_STATUS, on_status)
    proc = subprocess.Popen([str(BUILD_DIR / "controller" / "process" / "wakesteer-controller"), "--mode",
                             "mpc-estimate", "--run-id", "77", "--input-timeout", "0.5", "--key", str(key)],
                            env=dict(os.environ, LCM_DEFAULT_URL=url), stderr=subprocess.PIPE, text=True)

    def pump(until, timeout_s=10.0):
        end = time.time() + timeout_s
        while time.time() < end and not until():
            if select.select([lc.fileno()], [], [], 0.05)[0]:
                lc.handle()
        return until()
    try:
        time.sleep(0.5)
        lc.publish(channels.MEAS, ours.sign(channels.MEAS, _meas(1).encode()))
        real = ours.sign(channels.INFLOW_EST, _estimate(1, 250.0, 1))
        lc.publish(channels.INFLOW_EST, forger.sign(channels.INFLOW_EST, _estimate(1, 200.0, 1)))
        lc.publish(channels.INFLOW_EST, _estimate(1, 210.0, 2))
        assert pump(lambda: statuses)  # decided without them, after the input timeout
        first = statuses[-1]
        assert first.fallback_flags & controller_status_t.FALLBACK_INFLOW_STALE and first.n_rejected_inflow == 0
        assert first.mpc_wd_deg not in (200.0, 210.0)
        for seq in range(2, 13):  # no decision due: answered without an estimate
            lc.publish(channels.MEAS, ours.sign(channels.MEAS, _meas(seq).encode()))
        lc.publish(channels.INFLOW_EST, ours.sign(channels.INFLOW_EST, _estimate(13, 262.0, 3)))
        lc.publish(channels.INFLOW_EST, real)  # signed with the key before that one: a replay now
        lc.publish(channels.MEAS, ours.sign(channels.MEAS, _meas(13).encode()))  # t = 65 s: the next decision
        assert pump(lambda: any(s.mpc_wd_deg == 262.0 for s in statuses))
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=10)
    checks = [ln for ln in err.splitlines() if "signature checks" in ln]
    assert checks and '"WAKESTEER_INFLOW_EST": {"ok": 1, "no_signature": 1, "bad_mac": 1, "replayed": 1' in checks[-1], \
        err[-2000:]


def test_the_env_signs_with_its_key_file(tmp_path):
    """WakeFarmVecEnv(key_file=...): the env's client and the processes it starts sign and verify
    with it; the same random agent's steps give the unsigned env's rewards bit for bit."""
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")
    import numpy as np

    from wakesteer.envs.farm_env import WakeFarmVecEnv
    key = _key(tmp_path)
    rewards = {}
    for name, key_file in (("unsigned", None), ("signed", str(key))):
        env = WakeFarmVecEnv(1, "sac-mpc", reset_options={"sim_seed": 4}, input_timeout_s=3.0, timeout_s=60.0,
                             key_file=key_file)
        try:
            assert env._bus.signing.signing == (key_file is not None)
            env.reset(seed=7)
            env.action_space.seed(3)
            rewards[name] = [env.step(env.action_space.sample())[1].tolist() for _ in range(2)]
            # nothing the processes sent failed the client's check: they signed with the env's key
            assert not env.bad_messages.dropped(), env.bad_messages.as_dict()
            for _, proc, _ in env._procs:
                environ = open(f"/proc/{proc.pid}/environ", "rb").read().split(b"\0")
                assert (f"WAKESTEER_KEY_FILE={key}".encode() in environ) == (key_file is not None)
        finally:
            env.close()
    assert np.array_equal(rewards["signed"], rewards["unsigned"])
