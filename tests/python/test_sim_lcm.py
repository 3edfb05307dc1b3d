"""wakesteer-sim over LCM against a scripted peer, inside the test run's private network namespace:
reset, lockstep steps answered by yaw commands, the actuator's rate limit seen in the measurements,
and bad input (garbage bytes, NaN, another run, unknown env, stale or out-of-range commands, an
impossible scenario, a step before reset) rejected with the simulator still serving."""
import os
import select
import subprocess
import time

import pytest

lcm = pytest.importorskip("lcm")
msgs = pytest.importorskip("wakesteer_msgs")
from wakesteer_msgs import (farm_measurements_t, flow_snapshot_t, header_t, inflow_truth_t,  # noqa: E402
                            sim_control_t, sim_state_t, yaw_command_t)
from wakesteer_msgs import channels  # noqa: E402

RUN_ID = 4242


def _url(port):
    return f"udpm://239.255.76.67:{port}?ttl=0"


@pytest.fixture
def peer(build_dir, request):
    base = os.environ.get("LCM_DEFAULT_URL", "")
    if "ttl=0" not in base:
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test` (LCM_DEFAULT_URL with ttl=0)")
    url = _url(7800 + os.getpid() % 100)
    lc = lcm.LCM(url)
    got = {"state": [], "meas": [], "truth": [], "flow": []}

    def on(kind, cls):
        return lambda ch, data: got[kind].append(cls.decode(data))

    lc.subscribe(channels.SIM_STATE, on("state", sim_state_t))
    lc.subscribe(channels.MEAS, on("meas", farm_measurements_t))
    lc.subscribe(channels.TRUTH, on("truth", inflow_truth_t))
    lc.subscribe(channels.FLOW, on("flow", flow_snapshot_t))
    extra = getattr(request, "param", [])
    proc = subprocess.Popen([str(build_dir / "simulator" / "process" / "wakesteer-sim"), "--envs", "2",
                             "--run-id", str(RUN_ID), *extra], env=dict(os.environ, LCM_DEFAULT_URL=url),
                            stderr=subprocess.PIPE, text=True)

    class Peer:
        seq = 0

        def pump(self, until, timeout=10.0):
            end = time.time() + timeout
            while time.time() < end:
                if until():
                    return True
                r, _, _ = select.select([lc.fileno()], [], [], 0.05)
                if r:
                    lc.handle()
            return until()

        def header(self, env_id=0, episode=1, run_id=RUN_ID):
            h = header_t()
            h.run_id, h.env_id, h.episode, h.seq, h.t_s = run_id, env_id, episode, Peer.seq, 0.0
            Peer.seq += 1
            return h

        def control(self, cmd, env_id=0, episode=1, **fields):
            c = sim_control_t()
            c.header = self.header(env_id, episode)
            c.cmd = cmd
            c.n_steps = fields.pop("n_steps", 1)
            c.ws_mps, c.wd_deg, c.ti = 10.0, 270.0, 0.07
            for k, v in fields.items():
                setattr(c, k, v)
            lc.publish(channels.SIM_CTRL, c.encode())
            return c.header.seq

        def reply_to(self, seq, timeout=10.0):
            ok = self.pump(lambda: any(s.ack_seq == seq for s in got["state"]), timeout)
            assert ok, f"no sim_state_t for command {seq}"
            return next(s for s in got["state"] if s.ack_seq == seq)

        def yaw(self, meas, offsets, run_id=RUN_ID, env_id=None, meas_seq=None, seq=None):
            y = yaw_command_t()
            y.header = self.header(meas.header.env_id if env_id is None else env_id, meas.header.episode, run_id)
            y.header.seq = y.header.seq if seq is None else seq
            y.header.t_s = meas.header.t_s
            y.meas_seq = meas.header.seq if meas_seq is None else meas_seq
            y.mode = yaw_command_t.MODE_FIXED
            y.n_turbines = meas.n_turbines
            y.yaw_offset_deg = list(offsets) + [0.0] * (128 - len(offsets))
            y.valid = [1] * len(offsets) + [0] * (128 - len(offsets))
            lc.publish(channels.YAW_CMD, y.encode())
            return y

        def raw(self, channel, data):
            lc.publish(channel, data)

        answered: set = set()

        def step_answering(self, n, offsets=(0.0, 0.0, 0.0), timeout=20.0):
            """STEP n of env 0 in lockstep, answering each new measurement with `offsets`; the reply."""
            seq = self.control(sim_control_t.CMD_STEP, n_steps=n)

            def answer_new():
                for m in list(got["meas"]):
                    if m.header.env_id == 0 and m.header.seq not in self.answered:
                        self.answered.add(m.header.seq)
                        self.yaw(m, list(offsets))
                return any(s.ack_seq == seq for s in got["state"])
            assert self.pump(answer_new, timeout)
            return self.reply_to(seq)

    p = Peer()
    p.got, p.proc = got, proc
    assert p.pump(lambda: len({s.header.env_id for s in got["state"] if s.state == sim_state_t.STATE_IDLE}) == 2, 30), \
        "simulator did not announce its envs"
    yield p
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=10)


def test_reset_step_and_yaw(peer):
    seq = peer.control(sim_control_t.CMD_RESET, seed=5, duration_s=60.0)
    state = peer.reply_to(seq)
    assert state.state == sim_state_t.STATE_READY and state.n_turbines == 3 and state.dt_s == 5.0
    assert peer.got["meas"][-1].header.t_s == 0.0 and peer.got["truth"][-1].wd_deg == 270.0
    # Lockstep: answer each measurement; the simulator advances only on the answer.
    seq = peer.control(sim_control_t.CMD_STEP, n_steps=4)
    answered = set()

    def answer_new():
        for m in list(peer.got["meas"]):
            if m.header.env_id == 0 and m.header.seq not in answered:
                answered.add(m.header.seq)
                peer.yaw(m, [10.0, 5.0, 0.0])
        return any(s.ack_seq == seq for s in peer.got["state"])

    assert peer.pump(answer_new, 20)
    state = peer.reply_to(seq)
    assert state.state == sim_state_t.STATE_READY and state.step == 4
    yaws = [m.yaw_offset_deg[0] for m in peer.got["meas"] if m.header.env_id == 0]
    assert yaws[0] == pytest.approx(0.0, abs=1e-9)
    steps = [b - a for a, b in zip(yaws, yaws[1:])]
    assert all(0 <= s <= 2.5 + 1e-6 for s in steps)           # <= 0.5 deg/s over 5 s steps
    assert yaws[-1] == pytest.approx(10.0, abs=0.1)            # 10 deg reached after 4 steps
    assert all(m.power_w[0] > 1e6 for m in peer.got["meas"])

    # Episode end at duration_s = 60 s: STATE_DONE.
    seq = peer.control(sim_control_t.CMD_STEP, n_steps=100)
    assert peer.pump(answer_new, 30)
    assert peer.reply_to(seq).state == sim_state_t.STATE_DONE
    assert peer.got["meas"][-1].header.t_s == pytest.approx(60.0)

    seq = peer.control(sim_control_t.CMD_CLOSE, env_id=-1)
    assert peer.reply_to(seq).state == sim_state_t.STATE_CLOSED
    assert peer.proc.wait(timeout=10) == 0


def test_bad_input_is_rejected_and_the_simulator_keeps_serving(peer):
    seq = peer.control(sim_control_t.CMD_RESET, seed=1)
    assert peer.reply_to(seq).state == sim_state_t.STATE_READY
    meas = peer.got["meas"][-1]
    # Garbage bytes, truncated messages.
    peer.raw(channels.YAW_CMD, b"\x00\x01garbage")
    peer.raw(channels.SIM_CTRL, b"\xff" * 7)
    good = yaw_command_t()
    peer.raw(channels.YAW_CMD, good.encode()[:40])
    # NaN, out of range, another run, unknown env, stale measurement.
    peer.yaw(meas, [float("nan"), 0.0, 0.0])
    peer.yaw(meas, [120.0, 0.0, 0.0])
    peer.yaw(meas, [5.0, 0.0, 0.0], run_id=RUN_ID + 1)
    peer.yaw(meas, [5.0, 0.0, 0.0], env_id=7)
    peer.yaw(meas, [5.0, 0.0, 0.0], meas_seq=meas.header.seq + 5)
    # A step of a never-reset env, an impossible scenario.
    seq_step1 = peer.control(sim_control_t.CMD_STEP, env_id=1)
    assert peer.reply_to(seq_step1).state == sim_state_t.STATE_ERROR
    seq_bad = peer.control(sim_control_t.CMD_RESET, env_id=1, scenario_id=99)
    bad = peer.reply_to(seq_bad)
    assert bad.state == sim_state_t.STATE_ERROR and bad.error == sim_state_t.ERR_BAD_SCENARIO
    seq_ti = peer.control(sim_control_t.CMD_RESET, env_id=1, ti=float("nan"))
    assert peer.reply_to(seq_ti).state == sim_state_t.STATE_ERROR
    # None of it was applied: a valid command still steps env 0 and the offsets are as commanded.
    peer.yaw(meas, [4.0, 0.0, 0.0])
    seq = peer.control(sim_control_t.CMD_STEP, n_steps=1)
    state = peer.reply_to(seq)
    assert state.state == sim_state_t.STATE_READY and state.step == 1
    assert state.n_rejected_cmds >= 3
    assert peer.got["meas"][-1].yaw_offset_deg[0] == pytest.approx(2.5, abs=1e-3)
    assert peer.proc.poll() is None
    peer.control(sim_control_t.CMD_CLOSE, env_id=-1)
    assert peer.proc.wait(timeout=10) == 0
    log = peer.proc.stderr.read()
    for reason in ("undecodable", "of run", "unknown env", "stale", "unknown scenario"):
        assert reason in log, f"no log line for {reason!r}:\n{log}"


@pytest.mark.parametrize("peer", [["--mode", "paced", "--pace", "100"]], indirect=True)
def test_paced_mode_counts_missing_commands(peer):
    """Paced (hardware-in-the-loop style): the simulator advances on the wall clock (here 100x real
    time) whether or not a command came; each step without a fresh one is a deadline miss."""
    seq = peer.control(sim_control_t.CMD_RESET, seed=3, scenario_id=1)  # wd wander 260-280
    assert peer.reply_to(seq).state == sim_state_t.STATE_READY
    t0 = time.time()
    seq = peer.control(sim_control_t.CMD_STEP, n_steps=6)
    # Answer only the first measurement: 5 of the 6 steps then run without a fresh command.
    peer.yaw(peer.got["meas"][-1], [6.0, 0.0, 0.0])
    state = peer.reply_to(seq, timeout=20)
    wall = time.time() - t0
    assert state.state == sim_state_t.STATE_READY and state.step == 6
    assert state.n_late_cmds == 5
    assert wall >= 6 * 5.0 / 100 * 0.9            # it kept the pace, it did not run ahead
    yaws = [m.yaw_offset_deg[0] for m in peer.got["meas"] if m.header.env_id == 0]
    assert max(yaws) > 2.0                          # the one command it got was applied
    wds = {round(t.wd_deg, 6) for t in peer.got["truth"]}
    assert len(wds) > 1 and all(255 <= w <= 285 for w in wds)   # the wander moved the inflow
    peer.control(sim_control_t.CMD_CLOSE, env_id=-1)
    assert peer.proc.wait(timeout=10) == 0


def test_flow_snapshot_on_request(peer):
    seq = peer.control(sim_control_t.CMD_SNAPSHOT)                 # before any reset: refused
    assert peer.reply_to(seq).state == sim_state_t.STATE_ERROR and not peer.got["flow"]
    seq = peer.control(sim_control_t.CMD_RESET, seed=2, yaw_offset_init_deg=[20.0, 0.0, 0.0] + [0.0] * 125,
                       n_turbines=3)
    assert peer.reply_to(seq).state == sim_state_t.STATE_READY
    seq = peer.control(sim_control_t.CMD_STEP, n_steps=40)           # 200 s: the wake reaches T1
    answered = set()

    def answer_new():
        for m in list(peer.got["meas"]):
            if m.header.seq not in answered:
                answered.add(m.header.seq)
                peer.yaw(m, [20.0, 0.0, 0.0])
        return any(s.ack_seq == seq for s in peer.got["state"])

    assert peer.pump(answer_new, 30)
    seq = peer.control(sim_control_t.CMD_SNAPSHOT)
    state = peer.reply_to(seq)
    assert state.state == sim_state_t.STATE_READY and state.step == 40   # a snapshot does not step
    assert peer.pump(lambda: peer.got["flow"], 5)
    f = peer.got["flow"][-1]
    assert f.ack_seq == seq and f.header.t_s == pytest.approx(200.0) and f.z_m == pytest.approx(119.0)
    import numpy as np
    ws = np.array(f.ws_mps[: f.nx * f.ny]).reshape(f.ny, f.nx)
    xs = f.x0_m + f.dx_m * np.arange(f.nx)
    ys = f.y0_m + f.dy_m * np.arange(f.ny)
    upstream = ws[:, xs < -178.3].mean()
    assert 8.5 < upstream < 11.5                                          # free stream with turbulence
    j = np.argmin(np.abs(ys))
    behind = ws[max(0, j - 3): j + 4, (xs > 2 * 178.3) & (xs < 4 * 178.3)].min()
    assert behind < 7.0                                                   # the wake of turbine 0
    peer.control(sim_control_t.CMD_CLOSE, env_id=-1)
    assert peer.proc.wait(timeout=10) == 0


def test_a_repeated_command_gets_its_reply_again_and_runs_once(peer):
    """A client that lost a reply sends the command again (same seq): the simulator answers with
    the same reply and does not run the command twice; an older seq is refused silently."""
    c = sim_control_t()
    c.header = peer.header()
    c.cmd, c.seed, c.duration_s = sim_control_t.CMD_RESET, 5, 60.0
    c.ws_mps, c.wd_deg, c.ti = 10.0, 270.0, 0.07
    reset_bytes, reset_seq = c.encode(), c.header.seq
    peer.raw(channels.SIM_CTRL, reset_bytes)
    assert peer.reply_to(reset_seq).state == sim_state_t.STATE_READY
    n_meas = len(peer.got["meas"])
    s = sim_control_t()
    s.header = peer.header()
    s.cmd, s.n_steps = sim_control_t.CMD_STEP, 2
    step_bytes, step_seq = s.encode(), s.header.seq
    peer.raw(channels.SIM_CTRL, step_bytes)
    answered = set()

    def answer_new():
        for m in list(peer.got["meas"]):
            if m.header.env_id == 0 and m.header.seq not in answered:
                answered.add(m.header.seq)
                peer.yaw(m, [0.0, 0.0, 0.0])
        return any(x.ack_seq == step_seq for x in peer.got["state"])

    assert peer.pump(answer_new, 20)
    first = peer.reply_to(step_seq)
    assert first.step == 2
    peer.raw(channels.SIM_CTRL, step_bytes)  # the retransmission
    assert peer.pump(lambda: sum(x.ack_seq == step_seq for x in peer.got["state"]) == 2, 10)
    again = [x for x in peer.got["state"] if x.ack_seq == step_seq][-1]
    assert (again.step, again.state, again.meas_seq) == (first.step, first.state, first.meas_seq)
    assert again.header.seq > first.header.seq
    peer.raw(channels.SIM_CTRL, reset_bytes)  # an older command: no reply, no second reset
    time.sleep(0.3)
    peer.pump(lambda: False, 0.3)
    assert not [x for x in peer.got["state"] if x.ack_seq == reset_seq][1:]
    assert len(peer.got["meas"]) == n_meas + 2  # two steps, nothing re-run


def test_repeated_second_stale_and_foreign_yaw_commands_are_dropped_and_counted(peer):
    """Only the first command that answers a measurement acts: its repeat, a second answer and
    another run's command for the same env are dropped and counted; an older seq that answers the
    newest measurement first is a restarted controller's, and acts."""
    seq = peer.control(sim_control_t.CMD_RESET, seed=1)
    assert peer.reply_to(seq).state == sim_state_t.STATE_READY
    meas = peer.got["meas"][-1]
    first = peer.yaw(meas, [4.0, 0.0, 0.0])
    peer.raw(channels.YAW_CMD, first.encode())             # the same message again
    peer.yaw(meas, [-4.0, 0.0, 0.0])                       # a second answer (newer seq)
    peer.yaw(meas, [-4.0, 0.0, 0.0], run_id=RUN_ID + 1)    # another experiment's env 0
    state = peer.reply_to(peer.control(sim_control_t.CMD_STEP, n_steps=1))
    assert state.step == 1 and state.n_rejected_cmds == 3
    meas = peer.got["meas"][-1]
    assert meas.yaw_offset_deg[0] == pytest.approx(2.5, abs=1e-3)   # towards the first's +4 at 0.5 deg/s
    # An old seq answering the new measurement is a restarted controller numbering from 0 again:
    # its answer is the first and acts; the newer one after it answers a measurement answered already.
    peer.yaw(meas, [0.0, 0.0, 0.0], seq=first.header.seq)
    peer.yaw(meas, [4.0, 0.0, 0.0])
    state = peer.reply_to(peer.control(sim_control_t.CMD_STEP, n_steps=1))
    assert state.step == 2 and state.n_rejected_cmds == 4
    assert peer.got["meas"][-1].yaw_offset_deg[0] == pytest.approx(0.0, abs=1e-3)   # back from 2.5 at 0.5 deg/s
    log = peer.proc.stderr
    peer.control(sim_control_t.CMD_CLOSE, env_id=-1)
    assert peer.proc.wait(timeout=10) == 0
    text = log.read()
    # the repeat and the second answer: "answered already"; the other run's: "of run"
    assert "answered already" in text and "of run" in text and "a restarted controller" in text


@pytest.mark.parametrize("peer", [["--truth", "replies"]], indirect=True)
def test_truth_only_with_the_measurements_replies_name(peer):
    """--truth replies: inflow_truth_t goes out with a reset's measurement and each STEP's last,
    just before its measurement, and not with the others (fewer messages a step)."""
    seq = peer.control(sim_control_t.CMD_RESET, seed=5, duration_s=60.0)
    peer.reply_to(seq)
    assert [t.header.t_s for t in peer.got["truth"] if t.header.env_id == 0] == [0.0]
    peer.step_answering(4)
    peer.step_answering(3)
    r = peer.step_answering(100)  # ends the episode at 60 s
    assert r.state == sim_state_t.STATE_DONE
    truth_t = [t.header.t_s for t in peer.got["truth"] if t.header.env_id == 0]
    assert truth_t == [0.0, 20.0, 35.0, 60.0]
    meas = [m for m in peer.got["meas"] if m.header.env_id == 0]
    assert len(meas) == 13 and meas[-1].header.t_s == 60.0


def test_a_reset_carries_a_scenario_spec(peer):
    """CMD_RESET with scenario_spec: the inflow follows it (a wd ramp of 20 deg over 60 s from its
    base, a ws step); a spec the simulator cannot parse, one with a scenario id beside it and one
    with bytes that are not printable are refused (ERR_BAD_SCENARIO / a failed check) and the log
    names the spec; the simulator keeps serving."""
    from wakesteer.bus.protocol import scenario_spec_field

    def spec(text):
        n, data = scenario_spec_field(text)
        return {"scenario_spec_len": n, "scenario_spec": data}
    seq = peer.control(sim_control_t.CMD_RESET, seed=3, **spec("wd-ramp:260:280:0:60,ws-step:10:8:30"))
    assert peer.reply_to(seq).state == sim_state_t.STATE_READY
    assert peer.step_answering(12).state == sim_state_t.STATE_READY  # 60 s
    truth = [t for t in peer.got["truth"] if t.header.env_id == 0]
    by_t = {round(t.header.t_s, 6): t for t in truth}
    assert by_t[0.0].wd_deg == pytest.approx(260.0) and by_t[60.0].wd_deg == pytest.approx(280.0)
    assert by_t[30.0].wd_deg == pytest.approx(270.0)
    assert by_t[25.0].ws_mps == pytest.approx(10.0) and by_t[30.0].ws_mps == pytest.approx(8.0)
    bad = peer.control(sim_control_t.CMD_RESET, env_id=1, **spec("wd-ramp:260"))
    assert peer.reply_to(bad).error == sim_state_t.ERR_BAD_SCENARIO
    both = peer.control(sim_control_t.CMD_RESET, env_id=1, scenario_id=1, **spec("wd-wander:260:280"))
    assert peer.reply_to(both).state == sim_state_t.STATE_ERROR
    garbage = spec("constant")
    garbage["scenario_spec"][2] = 7  # a control character inside the spec
    seq_g = peer.control(sim_control_t.CMD_RESET, env_id=1, **garbage)
    assert peer.reply_to(seq_g).state == sim_state_t.STATE_ERROR
    ok = peer.control(sim_control_t.CMD_RESET, env_id=1, episode=2, **spec("wd-wander:265:275"))
    assert peer.reply_to(ok).state == sim_state_t.STATE_READY
    with pytest.raises(ValueError, match="at most 512"):
        scenario_spec_field("constant," * 100)
    with pytest.raises(ValueError, match="printable"):
        scenario_spec_field("wd-ramp:260:280:0:60\n")
    peer.control(sim_control_t.CMD_CLOSE, env_id=-1)
    assert peer.proc.wait(timeout=10) == 0
    assert "scenario_spec 'wd-ramp:260'" in peer.proc.stderr.read()
