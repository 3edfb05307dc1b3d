"""Every Python LCM handler survives malformed input.

A fuzzer process (lcm_fuzzer.py) publishes >= 10^5 malformed messages spread over every channel
of one URL — truncated and extended copies of the real messages it hears, bits flipped, wrong
fingerprints, random bytes, real messages with a foreign run id — while, on that URL, closed-loop
evaluations (closed_loop.run_cases, as `eval --share-url`, one after the other until the fuzzer is
done) and a short SAC-MPC training (WakeFarmVecEnv, share_url) run. All must finish; each
client's bad-message counters must account for what the fuzzer sent it; no real message may be
lost (or, where a socket dropped one, the client must have recovered it and said so); each
evaluation's farm power must equal the same evaluation's without the fuzzer bit for bit (within
0.1 % where a real measurement was lost); the simulator and controller processes must survive.
"""
import json
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

import pytest

from conftest import REPO_ROOT

pytest.importorskip("torch")

FUZZER = pathlib.Path(__file__).resolve().parent / "lcm_fuzzer.py"
FUZZ_RATE_PER_S = 5000       # loopback multicast; about 10 us a message for each Python receiver
FUZZ_MESSAGES = 120_000
FUZZ_MIN_WHILE_EVALUATING = 100_000
WDS_DEG = (265.0, 270.0, 275.0)
EVAL = dict(burn_in_s=60.0, duration_s=1800.0, seed=3)
TRAIN_TRANSITIONS = 300
FUZZED_EVALUATION_MIN = 2000  # messages sent during an evaluation for its processes to have met some
COUNT_MARGIN_S = 1.0         # a client's first and last second: it may not be handling yet / any more
MIN_COUNTED_SHARE = 0.8      # of what the fuzzer sent a channel a client listened to (the rest: socket drops)


def _need_namespace():
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


def _evaluate(url: str, share_url: bool) -> dict:
    from wakesteer.envs import closed_loop
    return closed_loop.run_cases("greedy", WDS_DEG, url=url, share_url=share_url, timeout_s=300.0, **EVAL)


def _train(url: str, runs_dir: pathlib.Path, out: dict) -> None:
    """A few hundred SAC-MPC transitions on 2 farms on `url`; out gets the env, the summary, the window."""
    from wakesteer.rl import farm, training
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    cfg = farm.load_config(REPO_ROOT / "python" / "wakesteer" / "rl" / "configs" / "sac-mpc.toml",
                           ["run.num_envs=2", "farm.episode_s=600", "farm.burn_in_s=60", "sac.learning_starts=40",
                            "sac.batch_size=32", "sac.hidden=64", "sac.buffer_size=2000", "sac.checkpoint_every=0",
                            "sac.eval_every=0", f"run.total_steps={TRAIN_TRANSITIONS}", f"run.runs_dir={runs_dir}",
                            "run.name=fuzzed"])

    def make_env(c):
        f = c["farm"]
        # two training fields: each new one costs its box (about 1.5 s, more under the fuzzer's load)
        env = WakeFarmVecEnv(int(c["run"]["num_envs"]), "sac-mpc", episode_s=f["episode_s"], burn_in_s=f["burn_in_s"],
                             lcm_url=url, share_url=True, training_fields="1000-1001")
        out["env"] = env
        return env
    try:
        out["t_start"] = time.monotonic()
        out["summary"] = training.run_training(cfg, make_env)
    except BaseException as e:  # noqa: BLE001  reported by the test's thread
        out["error"] = e
    finally:
        out["t_end"] = time.monotonic()


def _sent_between(report: dict, channel: str, t0: float, t1: float) -> int:
    return sum(t0 + COUNT_MARGIN_S <= t <= t1 - COUNT_MARGIN_S for t in report["times"][channel])


def _check_accounting(who: str, counted: dict, report: dict, channels, t0: float, t1: float) -> dict:
    """The counters of one client against what the fuzzer sent: the malformed and wrong-fingerprint
    ones never more than the fuzzer sent of them on the channel (no real message of any run is
    one), and on every channel the client listened to all along at least MIN_COUNTED_SHARE of
    what it sent in the meantime (the last evaluation may begin as the fuzzer ends: nothing then)."""
    figures = {}
    for ch in channels:
        got, sent = counted.get(ch, {}), report["sent"][ch]
        for kind in ("malformed", "wrong_fingerprint"):
            assert got.get(kind, 0) <= sent[kind], f"{who} {ch}: {got} counted, the fuzzer sent {sent}"
        in_window = _sent_between(report, ch, t0, t1)
        total = sum(got.get(k, 0) for k in ("malformed", "wrong_fingerprint", "foreign_run"))
        assert total >= MIN_COUNTED_SHARE * in_window, \
            f"{who} {ch}: {total} bad messages counted, the fuzzer sent {in_window} while it listened"
        figures[ch] = {"counted": got, "sent_while_listening": in_window}
    return figures


def _check_evaluation(quiet: dict, loud: dict) -> None:
    """The fuzzed evaluation's power is the quiet one's: bit for bit where every measurement came."""
    n_samples = int(EVAL["duration_s"] / 5.0)
    for q, f in zip(quiet["cases"], loud["cases"]):
        if f["samples"] == n_samples:
            assert (f["mean_farm_power_w"], f["mean_turbine_power_w"]) == \
                (q["mean_farm_power_w"], q["mean_turbine_power_w"]), (f["wd_deg"], q, f)
        else:
            assert f["mean_farm_power_w"] == pytest.approx(q["mean_farm_power_w"], rel=1e-3)


def test_python_clients_survive_a_fuzzed_url(tmp_path):
    _need_namespace()
    from wakesteer.bus.simbus import private_lcm_url
    from wakesteer_msgs import channels
    baseline = _evaluate(private_lcm_url(), share_url=False)  # the same evaluation on a quiet URL of its own
    url = private_lcm_url()
    report_path = tmp_path / "fuzz.json"
    fuzzer = subprocess.Popen([sys.executable, str(FUZZER), url, str(FUZZ_RATE_PER_S), str(FUZZ_MESSAGES), "14",
                               str(report_path)], stdout=subprocess.PIPE, text=True)
    t_wall = time.monotonic()
    evaluations = []  # (result, monotonic start, end)
    try:
        assert fuzzer.stdout.readline().strip() == "ready"
        training: dict = {}
        trainer = threading.Thread(target=_train, args=(url, tmp_path / "runs", training))
        trainer.start()
        while not evaluations or fuzzer.poll() is None:
            t0 = time.monotonic()
            evaluations.append((_evaluate(url, share_url=True), t0, time.monotonic()))
        trainer.join(timeout=300)
        assert not trainer.is_alive(), "the training did not finish"
    finally:
        if fuzzer.poll() is None:
            fuzzer.send_signal(signal.SIGTERM)
        fuzzer.wait(timeout=30)
    report = json.loads(report_path.read_text())
    if "error" in training:
        raise training["error"]
    assert set(report["sent"]) == set(channels.BY_TYPE.values()) - {channels.FLOW}
    while_evaluating = sum(_sent_between(report, ch, evaluations[0][1], evaluations[-1][2]) for ch in report["times"])
    assert while_evaluating >= FUZZ_MIN_WHILE_EVALUATING

    # The training finished, every transition, its processes alive to the end and closed cleanly.
    env, summary = training["env"], training["summary"]
    assert summary["env_steps"] == TRAIN_TRANSITIONS
    assert [(name, p.returncode) for name, p, _ in env._procs] == [("sim", 0), ("controller", 0)]
    env_figures = _check_accounting("env", env.bad_messages.as_dict(), report,
                                    (channels.SIM_STATE, channels.MEAS, channels.TRUTH),
                                    training["t_start"], training["t_end"])

    # Every evaluation: its counters, its measurements, the quiet run's power.
    eval_figures = []
    fuzzed_evaluations = 0
    for result, t0, t1 in evaluations:
        eval_figures.append(_check_accounting("eval", result["lcm_bad_messages"], report,
                                              (channels.SIM_STATE, channels.MEAS, channels.CTRL_STATUS), t0, t1))
        _check_evaluation(baseline, result)
        # the simulator and the controller got the garbage too, counted what they refused and went on
        rejected = [c["rejected"] for c in result["cases"]]
        # (only where the fuzzer was still sending: the last evaluation may start as it stops). The
        # whole span, not less the margins: on a fast machine an evaluation lasts about 2 s, all margin
        if sum(t0 <= t <= t1 for ch in report["times"] for t in report["times"][ch]) >= FUZZED_EVALUATION_MIN:
            fuzzed_evaluations += 1
            assert sum(r["sim_cmds"] for r in rejected) > 0 and sum(r["ctrl_meas"] for r in rejected) > 0, rejected
    assert fuzzed_evaluations >= 1
    print(json.dumps({"fuzz_messages_sent": report["total"], "fuzz_wall_s": round(report["wall_s"], 1),
                      "sent_while_evaluating": while_evaluating,
                      "sent_while_training": sum(_sent_between(report, ch, training["t_start"], training["t_end"])
                                                 for ch in report["times"]),
                      "test_wall_s": round(time.monotonic() - t_wall, 1), "evaluations": len(evaluations),
                      "eval_retransmits": [r["lcm_retransmits"] for r, _, _ in evaluations],
                      "eval_samples": [[c["samples"] for c in r["cases"]] for r, _, _ in evaluations],
                      "env_retransmits": env.n_retransmits, "env_dropped_meas": env.n_dropped_meas,
                      "processes_rejected": [[c["rejected"] for c in r["cases"]] for r, _, _ in evaluations],
                      "eval": eval_figures, "env": env_figures}, indent=1))
