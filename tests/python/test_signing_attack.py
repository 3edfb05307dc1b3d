"""Nobody commands the farm without the key.

An evaluation of the idealised MPC signed with the run's key is made twice: quietly, recorded
(`eval --lcm-log`), and with an attacker process (lcm_attacker.py) on its URL publishing 10^5
well-formed messages of the run on every channel: signed with another key, unsigned, the earlier
run's recorded messages replayed, and the run's own messages sent again as heard, forged
CMD_CLOSE commands among them. The attacked evaluation's farm power and yaw commands must equal
the quiet one's bit for bit, and every attacker message must be counted as rejected by every
receiver of its channel (the simulator, the controller and the evaluation's client), less at most
what the kernel dropped before any receiver saw it. The recording verifies with the key in
`replay`, and a signed log without its key is refused.
"""
import json
import os
import pathlib
import re
import subprocess
import sys
import time

import pytest


ATTACKER = pathlib.Path(__file__).resolve().parent / "lcm_attacker.py"
EVAL_PY = ["-m", "wakesteer.evaluation.eval"]
REPLAY_PY = ["-m", "wakesteer.evaluation.replay"]
ATTACK_MESSAGES = 100_000
ATTACK_RATE_PER_S = 10000
# Longer than the attack (10 s at its rate): a simulated 40 000 s took 30 s on 2 busy cores but 7 s
# on idle ones, less than the attack; 160 000 s leaves a margin of four there.
EVAL_ARGS = ["--controller", "mpc-ideal", "--wd", "270", "--burn-in", "60", "--duration", "160000", "--traces"]
# who listens on which channel in an mpc-ideal evaluation
RECEIVERS = {
    "sim": ("WAKESTEER_SIM_CTRL", "WAKESTEER_YAW_CMD"),
    "controller": ("WAKESTEER_MEAS", "WAKESTEER_TRUTH", "WAKESTEER_INFLOW_EST", "WAKESTEER_YAW_RATE",
                   "WAKESTEER_SIM_STATE"),
    "eval": ("WAKESTEER_SIM_STATE", "WAKESTEER_MEAS", "WAKESTEER_CTRL_STATUS", "WAKESTEER_TRUTH"),
}
VERDICT_OF_KIND = {"wrong_key": ("bad_mac",), "unsigned": ("no_signature",),
                   "replay_log": ("unknown_sender", "replayed"), "replay_live": ("replayed", "unknown_sender")}


def _need_namespace():
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


def _keygen(path: pathlib.Path) -> pathlib.Path:
    from wakesteer.bus import signing
    signing.keygen(str(path))
    return path


def _eval(url: str, key: pathlib.Path, out: pathlib.Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, *EVAL_PY, *EVAL_ARGS, "--key", str(key), "--share-url",
                             "--json", str(out), "--timeout", "300", *extra],
                            env=dict(os.environ, LCM_DEFAULT_URL=url), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def _process_counts(stderr: str) -> dict:
    """{"sim": {channel: {verdict: n}}, "controller": ...} from the processes' last lines."""
    out = {}
    for who in ("sim", "controller"):
        found = re.findall(rf"^wakesteer-{who}: signature checks (\{{.*\}})$", stderr, re.M)
        assert len(found) == 1, f"wakesteer-{who} reported no signature checks:\n{stderr[-3000:]}"
        out[who] = json.loads(found[0])
    return out


def _samples(result: dict) -> list:
    """Per case: the farm's power, the turbines' yaw every 5 s (they follow the commands), the inflow
    of every MPC solve, and what the processes' own checks refused (nothing forged may get there)."""
    return [(c["wd_deg"], c["mean_farm_power_w"], c["mean_turbine_power_w"], c["trace"]["yaw_deg"],
             c["trace"]["power_w"], c["mpc_inflow"], c["rejected"]) for c in result["cases"]]


def _check_every_attacker_message_rejected(report: dict, counts: dict) -> dict:
    missing, figures = 0, {}
    for who, channels in RECEIVERS.items():
        for ch in channels:
            sent, got = report["sent"][ch], counts[who].get(ch, {})
            rejected = sum(got.get(v, 0) for v in ("no_signature", "bad_mac", "replayed", "unknown_sender"))
            assert rejected <= sum(sent.values()), f"{who} {ch}: {got} rejected, the attacker sent {sent}"
            for kind, verdicts in VERDICT_OF_KIND.items():
                if kind in ("wrong_key", "unsigned"):  # one verdict each: at most what was sent of it
                    assert got.get(verdicts[0], 0) <= sent[kind], f"{who} {ch}: {got} for {sent}"
            if report["kernel_drops"] == 0:  # every receiver judged every message: each by its kind
                assert (got.get("bad_mac", 0), got.get("no_signature", 0),
                        got.get("replayed", 0) + got.get("unknown_sender", 0)) == \
                    (sent["wrong_key"], sent["unsigned"], sent["replay_log"] + sent["replay_live"]), (who, ch, got, sent)
            missing += sum(sent.values()) - rejected
            figures[f"{who} {ch}"] = {k: v for k, v in got.items() if k != "ok"}
    assert missing <= report["kernel_drops"], \
        f"{missing} attacker messages not counted as rejected, the kernel dropped {report['kernel_drops']}: {counts} {report}"
    return figures


def test_an_attacker_with_no_key_changes_nothing(tmp_path):
    _need_namespace()
    from wakesteer.bus.simbus import private_lcm_url
    key = _keygen(tmp_path / "run.key")
    log = tmp_path / "quiet.lcmlog"
    quiet = _eval(private_lcm_url(), key, tmp_path / "quiet.json", "--lcm-log", str(log))
    _, quiet_err = quiet.communicate(timeout=400)
    assert quiet.returncode == 0, quiet_err[-3000:]
    time.sleep(1.5)  # the recording is older than the attacked run's receivers by more than the slack

    url = private_lcm_url()
    attacker = subprocess.Popen([sys.executable, str(ATTACKER), url, str(log), str(ATTACK_MESSAGES),
                                 str(ATTACK_RATE_PER_S), str(tmp_path / "attack.json")],
                                stdout=subprocess.PIPE, text=True)
    try:
        assert attacker.stdout.readline().strip() == "ready"
        loud = _eval(url, key, tmp_path / "loud.json")
        _, loud_err = loud.communicate(timeout=400)
        attacker.wait(timeout=60)
    finally:
        if attacker.poll() is None:
            attacker.kill()
    assert loud.returncode == 0, loud_err[-3000:]
    report = json.loads((tmp_path / "attack.json").read_text())
    assert not report["closed_before_done"], f"the evaluation ended before the attack did: {report}"
    assert report["total"] == ATTACK_MESSAGES

    quiet_result, loud_result = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("quiet", "loud"))
    assert quiet_result["signed"] and loud_result["signed"]
    assert _samples(loud_result) == _samples(quiet_result)  # power and yaw, bit for bit
    counts = _process_counts(loud_err)
    counts["eval"] = loud_result["lcm_bad_messages"]
    figures = _check_every_attacker_message_rejected(report, counts)
    print(json.dumps({"attacker": report, "rejected": figures}, indent=1))

    # the recording holds signed messages, and replay verifies them with the key
    replay = subprocess.run([sys.executable, *REPLAY_PY, str(log), "--key", str(key)],
                            capture_output=True, text=True, timeout=300)
    assert replay.returncode == 0, replay.stderr[-3000:]
    verified = json.loads(replay.stdout)["log_verification"]
    assert verified["ok"] > 0 and verified["bad_mac"] == verified["no_signature"] == 0, verified
    unkeyed = subprocess.run([sys.executable, *REPLAY_PY, str(log)], capture_output=True, text=True, timeout=120,
                             env={k: v for k, v in os.environ.items() if k != "WAKESTEER_KEY_FILE"})
    assert unkeyed.returncode == 2 and "its messages are signed" in unkeyed.stderr, unkeyed.stderr[-2000:]
