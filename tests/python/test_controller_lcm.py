"""wakesteer-controller over LCM: closed loop with the simulator (python/wakesteer/evaluation/eval.py), and its answers
to a scripted peer that plays the simulator with good and bad measurements."""
import json
import os
import pathlib
import select
import shutil
import subprocess
import sys
import time

import pytest

lcm = pytest.importorskip("lcm")
from wakesteer_msgs import (channels, controller_status_t, farm_measurements_t, header_t,  # noqa: E402
                            inflow_estimate_t, inflow_truth_t, yaw_command_t, yaw_rate_action_t)

from conftest import REPO_ROOT  # noqa: E402


FIRMWARE_DIR = pathlib.Path(os.environ.get("WAKESTEER_FIRMWARE_BUILD_DIR", REPO_ROOT / "build-aarch64")).resolve()


def _need_namespace():
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


def _eval(build_dir, port, *args):
    env = dict(os.environ, LCM_DEFAULT_URL=f"udpm://239.255.76.67:{port}?ttl=0", WAKESTEER_BUILD_DIR=str(build_dir))
    proc = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.eval", *args], capture_output=True,
                          text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_idealised_mpc_beats_greedy_in_closed_loop(build_dir):
    _need_namespace()
    common = ["--wd", "265", "--burn-in", "300", "--duration", "400", "--seed", "3"]
    greedy = _eval(build_dir, 7901, "--controller", "greedy", *common)["cases"][0]
    mpc = _eval(build_dir, 7902, "--controller", "mpc-ideal", *common)["cases"][0]
    gain = mpc["mean_farm_power_w"] / greedy["mean_farm_power_w"] - 1
    assert gain > 0.10, gain                      # the paper's case: about +20 %
    assert greedy["yaw_deg_max_abs"] == 0.0
    assert 5.0 < mpc["yaw_deg_max_abs"] <= 33.0 + 1e-9   # the safety limit holds
    assert mpc["deadline_misses"] == 0
    fixed = _eval(build_dir, 7903, "--controller", "fixed", "--yaw", "20,15,0", *common)["cases"][0]
    assert fixed["yaw_deg_max_abs"] == pytest.approx(20.0, abs=0.01)


def test_eval_follows_a_time_varying_scenario(build_dir):
    """eval --scenario: the simulator's inflow follows the spec (a wd ramp through the wake-aligned
    270 and a ws step), the idealised MPC follows the true inflow it is handed, greedy's yaw stays
    0; the result names the scenario and gives the yaw travel; a bad spec is one clear error."""
    _need_namespace()
    common = ["--wd", "265", "--burn-in", "120", "--duration", "360", "--seed", "2", "--traces",
              "--scenario", "wd-ramp:262:278:120:480,ws-step:10:9:300"]
    greedy = _eval(build_dir, 7905, "--controller", "greedy", *common)
    mpc = _eval(build_dir, 7906, "--controller", "mpc-ideal", *common)
    assert greedy["scenario"] == mpc["scenario"] == "wd-ramp:262:278:120:480,ws-step:10:9:300"
    truth = [t for t in mpc["cases"][0]["trace"]["true_inflow"] if t is not None]
    assert truth[0][1] == pytest.approx(262.0, abs=0.3) and truth[-1][1] == pytest.approx(278.0, abs=0.1)  # 125 s, 480 s
    assert {round(t[0], 6) for t in truth} == {10.0, 9.0}
    used = [s["wd_deg"] for s in mpc["cases"][0]["mpc_inflow"]]
    assert min(used) < 266 and max(used) > 274  # each solve took the inflow of its time
    # the nacelles' travel: greedy follows the 16 deg the wind turns in the 355 s measured (5 s to
    # 360 s after the burn-in; each turbine once), the MPC steers on top of it
    assert greedy["cases"][0]["yaw_travel_deg_per_h"] == pytest.approx(16.0 * 355 / 360 * 3600 / 355, rel=0.1)
    assert mpc["cases"][0]["yaw_travel_deg_per_h"] > 1.2 * greedy["cases"][0]["yaw_travel_deg_per_h"]
    env = dict(os.environ, LCM_DEFAULT_URL="udpm://239.255.76.67:7907?ttl=0", WAKESTEER_BUILD_DIR=str(build_dir))
    bad = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.eval", "--controller",
                          "greedy", "--duration", "60", "--scenario", "wd-ramp:260"], capture_output=True,
                         text=True, env=env, timeout=120)
    assert bad.returncode != 0 and "wd-ramp:260" in bad.stderr, bad.stderr


def test_eval_on_another_farm(build_dir):
    """eval --layout grid4x4: 16 turbines in both processes, the idealised MPC ahead of greedy at
    270 deg (four aligned rows); a policy made for the 3-turbine row is refused by name."""
    _need_namespace()
    common = ["--wd", "270", "--burn-in", "300", "--duration", "600", "--layout", "grid4x4"]
    greedy = _eval(build_dir, 7908, "--controller", "greedy", *common)
    mpc = _eval(build_dir, 7909, "--controller", "mpc-ideal", *common)
    assert greedy["layout"] == "grid4x4" and greedy["turbine"] == "dtu10mw"
    assert len(mpc["cases"][0]["mean_turbine_power_w"]) == 16
    assert mpc["cases"][0]["mean_farm_power_w"] > 1.10 * greedy["cases"][0]["mean_farm_power_w"]  # 1000 s: +25 %
    assert mpc["cases"][0]["deadline_misses"] == 0
    env = dict(os.environ, LCM_DEFAULT_URL="udpm://239.255.76.67:7910?ttl=0", WAKESTEER_BUILD_DIR=str(build_dir))
    policy = REPO_ROOT / "models" / "sac-mpc" / "policy.bin"
    bad = subprocess.run([sys.executable, "-m", "wakesteer.evaluation.eval", "--controller",
                          "mpc-policy", "--policy", str(policy), *common], capture_output=True, text=True,
                         env=env, timeout=120)
    assert bad.returncode != 0 and "16 turbines" in bad.stderr, bad.stderr[-2000:]


def test_eval_solve_budget_reaches_the_controller(build_dir):
    """eval --solve-budget-ms MS is the controller's: at 0.01 ms every solve of the row overruns
    (the solver fallback is flagged), at 10 s none does; the budget is in the result."""
    _need_namespace()
    common = ["--controller", "mpc-ideal", "--wd", "270", "--burn-in", "60", "--duration", "120"]
    tight = _eval(build_dir, 7914, *common, "--solve-budget-ms", "0.01")
    ample = _eval(build_dir, 7915, *common, "--solve-budget-ms", "10000")
    assert (tight["solve_budget_ms"], ample["solve_budget_ms"]) == (0.01, 10000.0)
    assert "solver" in tight["cases"][0]["fallbacks"]
    assert "solver" not in ample["cases"][0]["fallbacks"]


def _controller_command(build_dir, target):
    """The native controller, or the aarch64 firmware build's under qemu-aarch64 (docs/firmware.md)."""
    if target == "native":
        return [str(build_dir / "controller" / "process" / "wakesteer-controller")]
    program, qemu = FIRMWARE_DIR / "controller" / "process" / "wakesteer-controller", shutil.which("qemu-aarch64")
    if not (qemu and program.is_file()):
        pytest.skip("the aarch64 cross build is absent: `tools/wakesteer firmware build` makes it "
                    "(with CI=true `tools/wakesteer test` does)")
    return [qemu, "-L", "/", str(program)]


@pytest.fixture(params=["native", "aarch64"])
def target(request):
    """Every scripted-peer test runs against the native controller and against the firmware."""
    return request.param


@pytest.fixture
def controller(build_dir, request, target):
    _need_namespace()
    mode = getattr(request, "param", ["--mode", "mpc-ideal"])
    url = "udpm://239.255.76.67:7904?ttl=0"
    lc = lcm.LCM(url)
    got = {"cmd": [], "status": []}
    lc.subscribe(channels.YAW_CMD, lambda c, d: got["cmd"].append(yaw_command_t.decode(d)))
    lc.subscribe(channels.CTRL_STATUS, lambda c, d: got["status"].append(controller_status_t.decode(d)))
    proc = subprocess.Popen([*_controller_command(build_dir, target), *mode, "--run-id", "77"],
                            env=dict(os.environ, LCM_DEFAULT_URL=url), stderr=subprocess.PIPE, text=True)
    time.sleep(0.5 if target == "native" else 3.0)  # subscribed before the first message (QEMU starts slowly)

    def pump(until, timeout=10.0):
        end = time.time() + timeout
        while time.time() < end and not until():
            r, _, _ = select.select([lc.fileno()], [], [], 0.05)
            if r:
                lc.handle()
        return until()

    yield lc, got, pump, proc
    proc.terminate()
    proc.wait(timeout=10)


def _meas(seq, run_id=77, ws=10.0, yaw=(0.0, 0.0, 0.0)):
    m = farm_measurements_t()
    m.header = header_t()
    m.header.run_id, m.header.env_id, m.header.episode, m.header.seq, m.header.t_s = run_id, 0, 1, seq, 5.0 * seq
    m.n_turbines = 3
    m.ws_mps = [ws] * 3 + [0.0] * 125
    m.wd_deg = [270.0] * 3 + [0.0] * 125
    m.yaw_offset_deg = list(yaw) + [0.0] * 125
    m.nacelle_heading_deg = [(270.0 + y) % 360.0 for y in yaw] + [0.0] * 125  # the nacelles where the offsets say
    m.power_w = [5e6] * 3 + [0.0] * 125
    m.status = [0] * 128
    return m


def _truth(seq, run_id=77):
    t = inflow_truth_t()
    t.header = header_t()
    t.header.run_id, t.header.env_id, t.header.episode, t.header.seq, t.header.t_s = run_id, 0, 1, seq, 5.0 * seq
    t.ws_mps, t.wd_deg, t.ti = 10.0, 265.0, 0.07
    return t


def test_repeated_stale_and_foreign_messages_are_dropped_and_counted(controller):
    """A measurement steps the control law once. Its repeat (the simulator's, when the answer was
    lost) gets the same command message again; an older one and another run's are dropped
    unanswered and counted, as is a repeated truth message; the next new one is answered. The
    truth that precedes an episode's first measurement is used by it (a solve, not a fallback)."""
    lc, got, pump, proc = controller
    lc.publish(channels.TRUTH, _truth(1).encode())
    lc.publish(channels.MEAS, _meas(1).encode())
    assert pump(lambda: len(got["cmd"]) == 1 and len(got["status"]) == 1)
    first = got["status"][0]
    assert first.n_solves == 1 and not first.fallback_flags & controller_status_t.FALLBACK_INFLOW_STALE
    lc.publish(channels.MEAS, _meas(1).encode())            # the same measurement again
    assert pump(lambda: len(got["cmd"]) == 2)
    assert got["cmd"][1].encode() == got["cmd"][0].encode()  # the same message: the simulator takes it once
    lc.publish(channels.MEAS, _meas(0).encode())            # an older one
    lc.publish(channels.MEAS, _meas(2, run_id=5).encode())  # another experiment's env 0
    lc.publish(channels.TRUTH, _truth(1).encode())          # truth again
    lc.publish(channels.TRUTH, _truth(2).encode())
    lc.publish(channels.MEAS, _meas(2).encode())
    assert pump(lambda: len(got["cmd"]) == 3 and len(got["status"]) == 2)
    pump(lambda: False, timeout=0.3)
    assert [c.meas_seq for c in got["cmd"]] == [1, 1, 2]
    s = got["status"][-1]
    assert (s.n_solves, s.n_rejected_meas, s.n_rejected_truth) == (1, 2, 1)  # the repeat solved nothing
    assert proc.poll() is None
    proc.terminate()
    proc.wait(timeout=10)
    assert "measurement 1 came again (its answer was lost)" in proc.stderr.read()


def test_controller_answers_every_measurement_safely(controller):
    lc, got, pump, proc = controller
    # No truth channel: the idealised MPC cannot solve → flagged, greedy, still answered.
    lc.publish(channels.MEAS, _meas(0).encode())
    assert pump(lambda: len(got["cmd"]) == 1)
    c = got["cmd"][0]
    assert c.meas_seq == 0 and list(c.valid[:3]) == [1, 1, 1] and list(c.yaw_offset_deg[:3]) == [0, 0, 0]
    assert pump(lambda: got["status"]) and got["status"][-1].fallback_flags & controller_status_t.FALLBACK_INFLOW_STALE
    # A measurement that fails its check (NaN wind speed): answered with HOLD, nothing valid.
    lc.publish(channels.MEAS, _meas(1, ws=float("nan")).encode())
    assert pump(lambda: len(got["cmd"]) == 2)
    assert got["cmd"][1].mode == yaw_command_t.MODE_HOLD and not any(got["cmd"][1].valid[:3])
    # Another run's measurement and garbage bytes: ignored.
    lc.publish(channels.MEAS, _meas(2, run_id=5).encode())
    lc.publish(channels.MEAS, b"\x01\x02garbage")
    pump(lambda: False, timeout=0.5)
    assert len(got["cmd"]) == 2 and proc.poll() is None
    log = ""
    proc.terminate()
    proc.wait(timeout=10)
    log = proc.stderr.read()
    assert "of run 5" in log and "undecodable" in log


@pytest.mark.parametrize("controller", [["--mode", "mpc-ideal", "--solve-budget-ms", "0.01"]], indirect=True)
def test_a_solve_over_its_budget_is_flagged_and_answered_safely(controller):
    """A solve that overruns its budget (0.01 ms: every one does) is flagged, and the measurement
    is still answered, within the yaw limits; the controller lives on."""
    lc, got, pump, proc = controller
    lc.publish(channels.TRUTH, _truth(1).encode())
    lc.publish(channels.MEAS, _meas(1).encode())
    assert pump(lambda: len(got["cmd"]) == 1 and len(got["status"]) == 1)
    s, c = got["status"][0], got["cmd"][0]
    assert s.fallback_flags & controller_status_t.FALLBACK_SOLVER
    # the turbines the solve reached before its budget ran out, the rest at their hold plan
    assert c.meas_seq == 1 and c.mode == yaw_command_t.MODE_MPC and list(c.valid[:3]) == [1, 1, 1]
    assert all(abs(y) <= 33.0 for y in c.yaw_offset_deg[:3]) and proc.poll() is None


@pytest.mark.parametrize("controller", [["--mode", "mpc-estimate", "--input-timeout", "0.5"]], indirect=True)
def test_mpc_estimate_waits_for_the_trainer_then_falls_back(controller):
    lc, got, pump, proc = controller
    lc.publish(channels.MEAS, _meas(0).encode())        # an MPC decision point: it waits
    pump(lambda: False, timeout=0.2)
    assert not got["cmd"]
    est = inflow_estimate_t()
    est.header = header_t()
    est.header.run_id, est.header.env_id, est.header.episode, est.header.seq = 77, 0, 1, 0
    est.meas_seq, est.source, est.ws_mps, est.wd_deg, est.ti = 0, inflow_estimate_t.SOURCE_TRAINER, 10.0, 265.0, 0.07
    lc.publish(channels.MEAS, _meas(0).encode())        # the simulator's repeat while it waits: still waiting
    pump(lambda: False, timeout=0.2)
    assert not got["cmd"]
    lc.publish(channels.INFLOW_EST, est.encode())
    assert pump(lambda: len(got["cmd"]) == 1)
    assert got["cmd"][0].mode == yaw_command_t.MODE_MPC and got["cmd"][0].yaw_offset_deg[0] < 0   # steering
    pump(lambda: False, timeout=0.2)
    assert len(got["cmd"]) == 1                          # one answer, one solve
    assert pump(lambda: got["status"] and got["status"][-1].n_solves == 1)
    # Between solves the plan streams without an estimate.
    lc.publish(channels.MEAS, _meas(1, yaw=tuple(got["cmd"][0].yaw_offset_deg[:3])).encode())
    assert pump(lambda: len(got["cmd"]) == 2)
    for k in range(2, 12):  # the plan streams to the next decision point (a jump would restart it)
        lc.publish(channels.MEAS, _meas(k, yaw=tuple(got["cmd"][-1].yaw_offset_deg[:3])).encode())
        assert pump(lambda: len(got["cmd"]) == k + 1)
    # The next decision point without an estimate: after the input timeout it goes ahead, flagged.
    t0 = time.time()
    lc.publish(channels.MEAS, _meas(12, yaw=tuple(got["cmd"][-1].yaw_offset_deg[:3])).encode())
    assert pump(lambda: len(got["cmd"]) == 13, timeout=5)
    assert time.time() - t0 >= 0.4
    assert pump(lambda: got["status"][-1].fallback_flags & controller_status_t.FALLBACK_INFLOW_STALE)
    assert got["status"][-1].n_deadline_misses == 1


@pytest.mark.parametrize("controller", [["--mode", "mpc-estimate", "--estimate-correction", "--input-timeout", "10",
                                         "--start-after", "10"]], indirect=True)
def test_estimate_correction_takes_corrections_only(controller):
    """--estimate-correction: an estimate where a correction is due is rejected with a
    logged reason (it would be read as a correction of -260 deg); the correction is applied to the
    classical estimate of the measurements so far (two greedy ones, then the decision's)."""
    lc, got, pump, proc = controller
    for k in range(2):
        lc.publish(channels.MEAS, _meas(k).encode())
        assert pump(lambda: len(got["cmd"]) == k + 1)
    lc.publish(channels.MEAS, _meas(2).encode())
    pump(lambda: False, timeout=0.2)
    assert len(got["cmd"]) == 2

    def est(seq, source, ws, wd, ti):
        e = inflow_estimate_t()
        e.header = header_t()
        e.header.run_id, e.header.env_id, e.header.episode, e.header.seq = 77, 0, 1, seq
        e.meas_seq, e.source, e.ws_mps, e.wd_deg, e.ti = 2, source, ws, wd, ti
        return e.encode()
    lc.publish(channels.INFLOW_EST, est(0, inflow_estimate_t.SOURCE_TRAINER, 10.0, 265.0, 0.07))
    lc.publish(channels.INFLOW_EST, est(1, inflow_estimate_t.SOURCE_CORRECTION, 30.0, 0.0, 0.0))  # |dws| > 20
    pump(lambda: False, timeout=0.3)
    assert len(got["cmd"]) == 2
    lc.publish(channels.INFLOW_EST, est(2, inflow_estimate_t.SOURCE_CORRECTION, 1.0, -2.0, 0.01))
    assert pump(lambda: len(got["cmd"]) == 3)
    assert got["cmd"][2].mode == yaw_command_t.MODE_MPC
    assert pump(lambda: got["status"] and got["status"][-1].n_solves == 1)
    proc.terminate()
    proc.wait(timeout=10)
    log = proc.stderr.read()
    assert "an estimate, but this controller takes corrections" in log and "OUT_OF_RANGE" in log.upper()


def test_hil_paced_run_has_no_deadline_miss(build_dir):
    """Paced at a conservative 10x real time (a loaded CI machine must not make it flaky): the
    controller answers every step in time, MPC solves included."""
    _need_namespace()
    env = dict(os.environ, LCM_DEFAULT_URL="udpm://239.255.76.67:7905?ttl=0", WAKESTEER_BUILD_DIR=str(build_dir))
    proc = subprocess.run([sys.executable, "-m", "wakesteer.reliability.hil", "--pace", "10", "--steps", "24"],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    run = json.loads(proc.stdout.strip().splitlines()[-1])["runs"][0]
    assert run["deadline_misses"] == 0
    assert run["commands_seen"] >= 24
    assert run["latency_ms_max"] < 500.0   # a step lasts 500 ms at 10x


@pytest.mark.parametrize("controller", [["--mode", "rl-direct", "--yaw-limit", "45", "--input-timeout", "0.5"]],
                         indirect=True)
def test_rl_direct_applies_the_trainers_rates(controller):
    lc, got, pump, proc = controller
    lc.publish(channels.MEAS, _meas(0).encode())        # an RL decision point: it waits
    pump(lambda: False, timeout=0.2)
    assert not got["cmd"]
    a = yaw_rate_action_t()
    a.header = header_t()
    a.header.run_id, a.header.env_id, a.header.episode, a.header.seq = 77, 0, 1, 0
    a.meas_seq, a.period_s, a.n_turbines = 0, 10.0, 3
    a.yaw_rate_deg_per_s = [0.5, -0.5, 9.0] + [0.0] * 125   # 9 deg/s is beyond r_max
    lc.publish(channels.YAW_RATE, a.encode())
    assert pump(lambda: len(got["cmd"]) == 1)
    c = got["cmd"][0]
    assert c.mode == yaw_command_t.MODE_RL
    assert list(c.yaw_offset_deg[:3]) == pytest.approx([2.5, -2.5, 2.5])   # rate-limited steps
    # At the next decision a NaN rate is refused with its message (counted); the decision goes
    # ahead without rates after the input timeout, flagged, the previous target held.
    a.header.seq, a.meas_seq = 1, 2
    a.yaw_rate_deg_per_s = [float("nan"), 0.0, 0.0] + [0.0] * 125
    lc.publish(channels.MEAS, _meas(2, yaw=(2.5, -2.5, 2.5)).encode())
    lc.publish(channels.YAW_RATE, a.encode())
    assert pump(lambda: len(got["cmd"]) == 2 and len(got["status"]) == 2, timeout=5)
    status = got["status"][-1]
    assert status.n_rejected_action == 1 and status.fallback_flags & controller_status_t.FALLBACK_INFLOW_STALE
    assert list(got["cmd"][1].yaw_offset_deg[:3]) == pytest.approx([5.0, -5.0, 5.0])  # the old target


@pytest.mark.parametrize("controller", [["--mode", "mpc-ideal", "--status", "events", "--period", "20"]], indirect=True)
def test_status_events_only(controller):
    """--status events: every measurement is answered with a command, but a status goes out only
    for an episode's first measurement, a solve (every 20 s here), a hold or a change of the command
    mode or of the fallback flags (this fake plant's nacelles never turn: a rate clip at 20 s, then
    the yaw actuators flagged at 30 s; the same flags after that are not sent again)."""
    lc, got, pump, proc = controller
    for seq in range(1, 9):  # t = 5 .. 40 s; solves at 5 s (the first), 25 s
        lc.publish(channels.TRUTH, _truth(seq).encode())
        lc.publish(channels.MEAS, _meas(seq).encode())
        assert pump(lambda: len(got["cmd"]) == seq)
    pump(lambda: False, timeout=0.3)
    assert [c.meas_seq for c in got["cmd"]] == list(range(1, 9))
    assert [s.header.t_s for s in got["status"]] == [5.0, 20.0, 25.0, 30.0]
    assert [s.n_solves for s in got["status"]] == [1, 1, 2, 2]
    assert got["status"][1].fallback_flags != got["status"][0].fallback_flags
    lc.publish(channels.MEAS, _meas(9).encode())  # 45 s: a solve is due, no truth for it: a fallback
    lc.publish(channels.MEAS, _meas(10, ws=float("nan")).encode())  # a hold: always a status
    assert pump(lambda: len(got["cmd"]) == 10 and len(got["status"]) == 6)
    assert got["status"][4].header.t_s == 45.0
    assert got["status"][4].fallback_flags & controller_status_t.FALLBACK_INFLOW_STALE
    assert got["status"][5].mode == yaw_command_t.MODE_HOLD
