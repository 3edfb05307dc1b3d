#!/usr/bin/env python3
"""fault-trials: kill -9 (or stop) the simulator, the controller or the trainer at seeded random
moments, restart them, and check what the others do. Each trial runs in its own
private network namespace; one JSON line a trial with --one, a JSON summary otherwise.

Kinds (trial i has kind KINDS[i % 3]; its variant and moments come from the seed):
  sim         paced simulator + mpc-ideal controller. kill: SIGKILL the simulator; the controller
              must report the silence (a MODE_HOLD status, FALLBACK_MEAS_STALE) within
              --meas-timeout; a restarted simulator, reset with a higher episode, must be answered
              from its first measurement (seq 0). stop: SIGSTOP the simulator past --meas-timeout,
              then SIGCONT: the first measurement after the silence is answered with a hold and the
              MPC solves again.
  controller  paced: SIGKILL the controller mid-STEP, restart it: the farm holds the last valid
              command (headings keep moving to it, never away), the steps without a command are
              counted in sim_state_t.n_late_cmds, the restarted controller's commands are taken.
              lockstep: the STEP waiting for the dead controller is refused with ERR_TIMEOUT
              within --lockstep-timeout; after the restart a STEP sent again goes on.
  trainer     env-client: SIGKILL a trainer (WakeFarmVecEnv attached to the run, sac-mpc): the
              controller decides without its estimate within --input-timeout (FALLBACK_INFLOW_STALE),
              or, killed between an estimate and its next STEP, reports the stopped lockstep farm
              (a hold, FALLBACK_MEAS_STALE); a restarted client rejoins the run.
              training: SIGKILL a SAC training (wakesteer.rl.training, as tests/python/test_trainer_sac.py does) after a checkpoint:
              every checkpoint written before the kill keeps its sha256 and loads, the log written
              before is a byte prefix of the log after, every line parses (a torn last line only
              where the kill cut it), and the run resumes from its newest checkpoint.
Every trial: every yaw command |yaw| <= the limit, and at most 0.5 deg/s x 5 s from the previous
command of the same controller process and episode (from the measured yaw after a reset or hold).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import pathlib
import random
import shlex
import signal
import subprocess
import sys
import tempfile
import threading
import time

from wakesteer.common import paths
from wakesteer_msgs import controller_status_t, yaw_command_t
from wakesteer.bus import signing

HOLD = yaw_command_t.MODE_HOLD                          # the controller's safe hold (all valid = 0)
INFLOW_STALE = controller_status_t.FALLBACK_INFLOW_STALE  # decided without a fresh inflow estimate
MEAS_STALE = controller_status_t.FALLBACK_MEAS_STALE      # no fresh measurement: the command held

REPO = pathlib.Path(__file__).resolve().parents[3]
KINDS = ("sim", "controller", "trainer")
YAW_LIMIT_DEG = 33.0
DT_S = 5.0
RATE_STEP_DEG = 0.5 * DT_S      # the safety layer's 0.5 deg/s over one 5 s step
# paced trials: 100 simulated s a wall second (a step every 50 ms); $WAKESTEER_FAULT_TRIALS_PACE
# sets another (`firmware fault-trials`: QEMU translates a restarted controller's code afresh,
# which makes its first answers later than 50 ms on a loaded host)
PACE = float(os.environ.get("WAKESTEER_FAULT_TRIALS_PACE", "100"))
MEAS_TIMEOUT_S = 1.0            # the controller's --meas-timeout in these trials
INPUT_TIMEOUT_S = 2.0           # its --input-timeout (a live trainer, on 2 loaded cores, must beat it)
LOCKSTEP_TIMEOUT_S = 1.0        # the simulator's --lockstep-timeout
SLACK_S = 0.5                   # scheduling on a loaded 2-core machine, added to every bound
TRIAL_TIMEOUT_S = 150.0


class TrialError(AssertionError):
    pass


def need(cond, what: str):
    if not cond:
        raise TrialError(what)


# ------------------------------------------------------------------------------ the bus and processes
class Bus:
    """The run's protocol client (wakesteer.bus.protocol) listening on a thread: every message
    of the run with its monotonic receive time, kept per channel; commands sent with its sequence
    numbers, and sent again while their reply does not come."""

    def __init__(self, url: str, run_id: int):
        from wakesteer.bus.protocol import ProtocolClient
        from wakesteer_msgs import channels, farm_measurements_t, sim_control_t, sim_state_t
        self.ch, self.sim_control_t, self.sim_state_t = channels, sim_control_t, sim_state_t
        self.client = ProtocolClient(url, run_id, what="fault-trials")
        self.run_id = run_id
        self.lock = threading.Lock()
        self.cmds, self.status, self.meas, self.states = [], [], [], []
        for name, typ, box in ((channels.YAW_CMD, yaw_command_t, self.cmds),
                               (channels.CTRL_STATUS, controller_status_t, self.status),
                               (channels.MEAS, farm_measurements_t, self.meas),
                               (channels.SIM_STATE, sim_state_t, self.states)):
            self.client.subscribe(name, typ, self._keeper(box))
        self._stop = False
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _keeper(self, box):
        def keep(m):
            with self.lock:
                box.append((time.monotonic(), m))
        return keep

    def _loop(self):
        while not self._stop:
            self.client.handle(20)

    def close(self):
        self._stop = True
        self._thread.join(timeout=2)
        if not self._thread.is_alive():  # its LCM instance's descriptors (protocol.ProtocolClient.close)
            self.client.close()

    def snapshot(self, box):
        with self.lock:
            return list(box)

    def wait(self, what: str, box, pred, timeout_s: float, after: float = 0.0, resend=()):
        """The first (t, msg) of box received after `after` with pred(msg), or TrialError. The
        commands `resend` are sent again while unanswered (protocol.RETRANSMIT_S)."""
        t_end = time.monotonic() + timeout_s
        while True:
            for t, m in self.snapshot(box):
                if t >= after and pred(m):
                    return t, m
            if time.monotonic() > t_end:
                raise TrialError(f"no {what} within {timeout_s:.1f} s")
            self.client.retransmit_unanswered(resend)
            time.sleep(0.005)

    def control(self, cmd: int, episode: int, env: int = 0, **fields) -> int:
        return self.client.control(env, cmd, episode=episode, **fields)

    def reply(self, seq: int, timeout_s: float, after: float = 0.0, resend: bool = True):
        """The reply to command `seq`; resend=False for a paced STEP, answered only at its end (a
        repeat while it runs is refused)."""
        return self.wait(f"reply to command {seq}", self.states, lambda s: s.ack_seq == seq, timeout_s, after,
                         resend=(seq,) if resend else ())[1]

    def reset(self, episode: int, yaw0_deg, timeout_s: float = 20.0):
        y = [0.0] * 128
        y[:len(yaw0_deg)] = list(yaw0_deg)
        q = self.control(self.sim_control_t.CMD_RESET, episode, seed=1, scenario_id=0, ws_mps=10.0, wd_deg=270.0,
                         ti=0.07, duration_s=0.0, n_turbines=len(yaw0_deg), yaw_offset_init_deg=y)
        r = self.reply(q, timeout_s)
        need(r.state == self.sim_state_t.STATE_READY, f"reset refused: state {r.state} error {r.error}")
        return r

    def close_run(self):
        self.client.close_simulator()


def _die_with_parent():
    """preexec_fn: a trial's processes end with it, also when the trial itself is killed
    (PR_SET_PDEATHSIG; imported here in the parent, not after the fork)."""
    from wakesteer.bus.simbus import die_with_parent
    return die_with_parent


class Procs:
    def __init__(self, work: pathlib.Path, url: str):
        self.work, self.url, self.all, self.n = work, url, [], 0

    def start(self, name: str, argv: list) -> subprocess.Popen:
        self.n += 1
        log = open(self.work / f"{self.n:02d}-{name}.log", "wb")
        p = subprocess.Popen(argv, env=dict(os.environ, LCM_DEFAULT_URL=self.url), stdout=subprocess.DEVNULL,
                             stderr=log, preexec_fn=_die_with_parent())
        p.log_path = log.name
        self.all.append(p)
        return p

    def stop_all(self):
        for p in self.all:
            if p.poll() is None:
                try:
                    os.kill(p.pid, signal.SIGCONT)
                except ProcessLookupError:
                    pass
                p.kill()
            p.wait()


def sim_argv(run_id: int, *extra) -> list:
    return [str(paths.binary("wakesteer-sim")), "--envs", "1", "--run-id", str(run_id),
            "--no-turbulence", *extra]


def controller_command() -> list:
    """The controller under trial: the build's, or $WAKESTEER_CONTROLLER_COMMAND (a command line:
    `tools/wakesteer firmware fault-trials` puts the aarch64 firmware under qemu-aarch64 there)."""
    command = os.environ.get("WAKESTEER_CONTROLLER_COMMAND", "")
    return shlex.split(command) if command else [str(paths.binary("wakesteer-controller"))]


def ctrl_argv(run_id: int, mode: str, *extra) -> list:
    return [*controller_command(), "--envs", "1", "--run-id",
            str(run_id), "--mode", mode, "--yaw-limit", str(YAW_LIMIT_DEG), "--meas-timeout", str(MEAS_TIMEOUT_S),
            "--input-timeout", str(INPUT_TIMEOUT_S), *extra]


def wait_idle(bus: Bus, after: float, timeout_s: float = 10.0):
    bus.wait("the simulator's start", bus.states, lambda s: s.ack_seq < 0 and s.state == bus.sim_state_t.STATE_IDLE,
             timeout_s, after)


# ------------------------------------------------------------------------------------- the limits
def check_limits(bus: Bus) -> dict:
    """Every yaw command within the yaw limit and the rate limit (see the module docstring).
    Controller processes are told apart by header.seq going back (a restarted one counts from 0)."""
    meas = {(m.header.episode, m.header.seq): m for _, m in bus.snapshot(bus.meas)}
    prev, last_seq, gen = None, None, 0
    max_yaw = max_step = 0.0
    n = 0
    for _, c in bus.snapshot(bus.cmds):
        n += 1
        if last_seq is not None and c.header.seq <= last_seq:
            gen += 1
        last_seq = c.header.seq
        if c.mode == HOLD or not any(c.valid[:c.n_turbines]):  # a hold: the next starts from the measured yaw
            prev = None
            continue
        key = (gen, c.header.episode)
        if prev is not None and prev[0] == key:
            ref = prev[1]
        else:
            m = meas.get((c.header.episode, c.meas_seq))
            need(m is not None, f"command answers measurement {c.meas_seq} of episode {c.header.episode}, never seen")
            ref = m.yaw_offset_deg
        for i in range(c.n_turbines):
            if not c.valid[i]:
                continue
            y = c.yaw_offset_deg[i]
            need(abs(y) <= YAW_LIMIT_DEG + 1e-9, f"command {c.header.seq}: |yaw| {abs(y):.6f} deg beyond the limit")
            step = abs(y - ref[i])
            need(step <= RATE_STEP_DEG + 1e-6, f"command {c.header.seq} turbine {i}: {step:.6f} deg in one step")
            max_yaw, max_step = max(max_yaw, abs(y)), max(max_step, step)
        prev = (key, list(c.yaw_offset_deg[:c.n_turbines]))
    need(n > 0, "no yaw command at all")
    return {"commands": n, "max_abs_yaw_deg": round(max_yaw, 6), "max_step_deg": round(max_step, 6)}


# ------------------------------------------------------------------------------------------ trials
def close_run(bus, procs, out: dict):
    """The end of a trial that went well: the command limits checked, the run closed, every
    process waited for (each exits on the close)."""
    out.update(check_limits(bus))
    bus.close_run()
    for p in procs.all:
        if p.poll() is None:
            p.wait(timeout=10)


def trial_sim(rng: random.Random, work: pathlib.Path, url: str, run_id: int) -> dict:
    variant = rng.choice(["kill", "stop"])
    procs, bus = Procs(work, url), Bus(url, run_id)
    out = {"variant": variant}
    try:
        t0 = time.monotonic()
        sim = procs.start("sim", sim_argv(run_id, "--mode", "paced", "--pace", str(PACE)))
        wait_idle(bus, t0)
        procs.start("controller", ctrl_argv(run_id, "mpc-ideal"))
        time.sleep(0.3)  # the controller subscribes
        yaw0 = [rng.uniform(-20, 20) for _ in range(3)]
        bus.reset(1, yaw0)
        bus.control(bus.sim_control_t.CMD_STEP, 1, n_steps=1_000_000)
        bus.wait("a command", bus.cmds, lambda c: c.header.episode == 1, 5.0)
        time.sleep(rng.uniform(0.5, 2.0))
        gap_s = rng.uniform(MEAS_TIMEOUT_S + 0.3, MEAS_TIMEOUT_S + 1.5)
        solves_before = max(s.n_solves for _, s in bus.snapshot(bus.status))
        t_fault = time.monotonic()
        os.kill(sim.pid, signal.SIGKILL if variant == "kill" else signal.SIGSTOP)
        is_silence = lambda s: s.mode == HOLD and s.fallback_flags & MEAS_STALE and s.header.episode == 1  # noqa: E731
        t_det, _ = bus.wait("silence report", bus.status, is_silence, MEAS_TIMEOUT_S + 5.0, t_fault)
        last_meas_t = max(t for t, m in bus.snapshot(bus.meas) if t < t_det)
        out["detect_s"] = round(t_det - t_fault, 3)
        out["detect_after_last_meas_s"] = round(t_det - last_meas_t, 3)
        need(t_det - last_meas_t <= MEAS_TIMEOUT_S + 0.02 + SLACK_S,
             f"silence reported {t_det - last_meas_t:.3f} s after the last measurement")
        need(not [1 for t, c in bus.snapshot(bus.cmds) if t > last_meas_t + 0.2],
             "commands without measurements while the simulator is silent")
        if variant == "kill":
            sim.wait()
            time.sleep(rng.uniform(0.0, 1.0))
            t1 = time.monotonic()
            procs.start("sim", sim_argv(run_id, "--mode", "paced", "--pace", str(PACE)))
            wait_idle(bus, t1)
            bus.reset(2, yaw0)  # a higher episode: its measurements count from seq 0 again
            t_r = time.monotonic()
            bus.control(bus.sim_control_t.CMD_STEP, 2, n_steps=1_000_000)
            _, c = bus.wait("an answer to the restarted simulator's first measurement", bus.cmds,
                            lambda c: c.header.episode == 2 and c.meas_seq == 0, 5.0)
            bus.wait("commands of the new episode", bus.cmds, lambda c: c.header.episode == 2 and c.meas_seq >= 10, 5.0,
                     t_r)
            out["rejoined"] = True
        else:
            time.sleep(max(0.0, gap_s - (time.monotonic() - t_fault)))
            t_cont = time.monotonic()
            os.kill(sim.pid, signal.SIGCONT)
            before = [m.header.t_s for t, m in bus.snapshot(bus.meas) if t < t_fault]
            t_last = max(before)
            _, first = bus.wait("the first command after the silence", bus.cmds,
                                lambda c: c.header.episode == 1 and c.header.t_s > t_last + 1e-9, 5.0, t_cont)
            need(first.mode == HOLD and not any(first.valid[:first.n_turbines]),
                 f"the first command after the silence is mode {first.mode}, not a hold")
            bus.wait("a new MPC solve after the silence", bus.status,
                     lambda s: s.header.t_s > first.header.t_s and s.n_solves > solves_before, 5.0, t_cont)
            out["gap_s"] = round(gap_s, 3)
        time.sleep(0.3)
        close_run(bus, procs, out)
    finally:
        procs.stop_all()
        bus.close()
    return out


def trial_controller(rng: random.Random, work: pathlib.Path, url: str, run_id: int) -> dict:
    variant = rng.choice(["paced", "lockstep"])
    procs, bus = Procs(work, url), Bus(url, run_id)
    out = {"variant": variant}
    mode_args = ["--mode", "paced", "--pace", str(PACE)] if variant == "paced" else \
        ["--lockstep-timeout", str(LOCKSTEP_TIMEOUT_S)]
    try:
        t0 = time.monotonic()
        sim = procs.start("sim", sim_argv(run_id, *mode_args))
        wait_idle(bus, t0)
        ctrl = procs.start("controller", ctrl_argv(run_id, "mpc-ideal"))
        time.sleep(0.3)
        yaw0 = [rng.uniform(-20, 20) for _ in range(3)]
        bus.reset(1, yaw0)
        kill_after_s, down_s = rng.uniform(0.5, 1.5), rng.uniform(0.3, 1.5)
        if variant == "paced":
            n_steps = int((kill_after_s + down_s + 1.5) * PACE / DT_S)
            q = bus.control(bus.sim_control_t.CMD_STEP, 1, n_steps=n_steps)
            time.sleep(kill_after_s)
            t_kill = time.monotonic()
            ctrl.kill()
            ctrl.wait()
            last = [c for t, c in bus.snapshot(bus.cmds) if c.mode != HOLD]
            need(last, "no command before the kill")
            last_cmd = last[-1]
            time.sleep(down_s)
            procs.start("controller", ctrl_argv(run_id, "mpc-ideal"))
            r = bus.reply(q, 30.0, resend=False)
            need(r.state == bus.sim_state_t.STATE_READY, f"the STEP ended in state {r.state} error {r.error}")
            answered = {c.meas_seq for _, c in bus.snapshot(bus.cmds)}
            # The held stretch ends where the restarted controller's first command reaches the bus:
            # a measurement after it may already show the farm turning to the new command.
            t_resumed = min((t for t, c in bus.snapshot(bus.cmds) if t > t_kill), default=float("inf"))
            gap = [m for t, m in bus.snapshot(bus.meas)
                   if t_kill < t < t_resumed and m.header.seq not in answered]
            need(len(gap) >= 2, f"only {len(gap)} unanswered steps while the controller was down")
            need(r.n_late_cmds >= len(gap) - 1, f"n_late_cmds {r.n_late_cmds} for {len(gap)} unanswered steps")
            # The farm holds the last valid command: headings move towards it, never away.
            dist = [max(abs(m.yaw_offset_deg[i] - last_cmd.yaw_offset_deg[i]) for i in range(3)) for m in gap]
            need(all(b <= a + 1e-6 for a, b in zip(dist, dist[1:])), f"headings moved away from the held command {dist}")
            new = [c for t, c in bus.snapshot(bus.cmds) if t > t_kill + down_s]
            need(len(new) >= 5, "the restarted controller sent fewer than 5 commands")
            need(r.n_rejected_cmds <= 2, f"the simulator rejected {r.n_rejected_cmds} commands")
            out.update(unanswered_steps=len(gap), n_late_cmds=int(r.n_late_cmds),
                       n_rejected_cmds=int(r.n_rejected_cmds))
        else:
            t_end_kill = time.monotonic() + kill_after_s
            killed_at, restarted, n_timeouts, t_det = None, False, 0, None
            last_t_s, steps_after = None, 0
            while steps_after < 20:
                now = time.monotonic()
                if killed_at is None and now >= t_end_kill:
                    ctrl.kill()
                    ctrl.wait()
                    killed_at = now
                if killed_at is not None and not restarted and now >= killed_at + down_s:
                    procs.start("controller", ctrl_argv(run_id, "mpc-ideal"))
                    restarted = True
                t_sent = time.monotonic()
                q = bus.control(bus.sim_control_t.CMD_STEP, 1, n_steps=1)
                r = bus.reply(q, LOCKSTEP_TIMEOUT_S + 5.0)
                if r.state == bus.sim_state_t.STATE_ERROR:
                    need(r.error == bus.sim_state_t.ERR_TIMEOUT, f"STEP refused with error {r.error}")
                    need(killed_at is not None, "a STEP timed out with the controller alive")
                    need(last_t_s is None or abs(r.header.t_s - last_t_s) < 1e-9, "the farm advanced without a command")
                    n_timeouts += 1
                    need(r.n_late_cmds == n_timeouts, f"n_late_cmds {r.n_late_cmds} after {n_timeouts} timeouts")
                    t_det = max(t_det or 0.0, time.monotonic() - t_sent)
                    need(n_timeouts <= 8, "the restarted controller never took over")
                    continue
                need(r.state == bus.sim_state_t.STATE_READY, f"STEP ended in state {r.state}")
                last_t_s = r.header.t_s
                if restarted:
                    steps_after += 1
            need(n_timeouts >= 1, "the dead controller never made a STEP time out")
            out.update(timeouts=n_timeouts, detect_s=round(t_det, 3))
            need(t_det <= LOCKSTEP_TIMEOUT_S + 0.05 + SLACK_S, f"a STEP timed out after {t_det:.3f} s")
        close_run(bus, procs, out)
        need(sim.returncode == 0, f"the simulator exited with {sim.returncode}")
    finally:
        procs.stop_all()
        bus.close()
    return out


def env_client(run_id: int, steps: int, seed: int) -> int:
    """A trainer that joins the run (WakeFarmVecEnv attached) and steps it with random estimates;
    one line a step on stdout."""
    import numpy as np
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    env = WakeFarmVecEnv(1, "sac-mpc", attach_run_id=run_id, episode_s=3600.0, timeout_s=30.0)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    print("reset", flush=True)
    for k in range(steps):
        _, r, *_ = env.step(rng.uniform(-1, 1, (1, 3)).astype(np.float32))
        print(f"step {k} {float(r[0]):.4f}", flush=True)
    env.close()
    print("done", flush=True)
    return 0


def trial_trainer(rng: random.Random, work: pathlib.Path, url: str, run_id: int) -> dict:
    variant = rng.choice(["env-client", "training"])
    if variant == "training":
        return {"variant": variant, **trial_training(rng, work)}
    procs, bus = Procs(work, url), Bus(url, run_id)
    out = {"variant": variant}
    me = [sys.executable, "-m", "wakesteer.reliability.fault_trials"]
    client_env = dict(os.environ, LCM_DEFAULT_URL=url)
    try:
        t0 = time.monotonic()
        procs.start("sim", sim_argv(run_id))
        wait_idle(bus, t0)
        procs.start("controller", ctrl_argv(run_id, "mpc-estimate", "--start-after", "300"))
        time.sleep(0.3)
        client = subprocess.Popen([*me, "--env-client", str(run_id), "--steps", "1000", "--trial-seed", "1"],
                                  env=client_env, stdout=subprocess.PIPE,
                                  stderr=open(work / "client1.log", "wb"), text=True, preexec_fn=_die_with_parent())
        procs.all.append(client)
        n_before = rng.randint(1, 4)
        got = 0
        while got < n_before:
            line = client.stdout.readline()
            if not line:  # (the message's wait() only once it has ended: an f-string runs at once)
                need(False, f"the trainer exited ({client.wait()}) before {n_before} steps")
            got += line.startswith("step")
        time.sleep(rng.uniform(0.0, 0.3))
        t_kill = time.monotonic()
        client.kill()
        client.wait()
        # Killed with a decision waiting for its estimate: decided without it (FALLBACK_INFLOW_STALE).
        # Killed between its estimate and its next STEP: nothing waits, the lockstep farm stops, and
        # the controller reports the silent simulator (a hold, FALLBACK_MEAS_STALE).
        stale = lambda s: s.fallback_flags & INFLOW_STALE and s.mode != HOLD  # noqa: E731
        silent = lambda s: s.fallback_flags & MEAS_STALE and s.mode == HOLD  # noqa: E731
        t_det, s_det = bus.wait("decision without the dead trainer's estimate, or a hold for the stopped farm",
                                bus.status, lambda s: stale(s) or silent(s), INPUT_TIMEOUT_S + 5.0, t_kill)
        out["detect_s"] = round(t_det - t_kill, 3)
        out["reaction"] = "decided without the estimate" if stale(s_det) else "hold: the farm stopped"
        need(t_det - t_kill <= INPUT_TIMEOUT_S + 0.05 + SLACK_S, f"fallback {t_det - t_kill:.3f} s after the kill")
        # A restarted trainer rejoins the run: a reset of a newer episode and steps.
        again = subprocess.run([*me, "--env-client", str(run_id), "--steps", "2", "--trial-seed", "2"],
                               env=client_env, capture_output=True, text=True, timeout=60)
        need(again.returncode == 0 and again.stdout.strip().endswith("done"),
             f"the restarted trainer failed ({again.returncode}): {again.stderr[-400:]}")
        out["rejoined"] = True
        close_run(bus, procs, out)
    finally:
        procs.stop_all()
        bus.close()
    return out


def sha256(path: pathlib.Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def trial_training(rng: random.Random, work: pathlib.Path) -> dict:
    import torch
    torch.set_num_threads(1)
    from wakesteer.rl import checkpoint, config, training
    from wakesteer.rl.loop import read_log
    runs = work / "runs"
    small = ["sac.hidden=64", "sac.batch_size=32", "sac.learning_starts=100", "sac.log_every=10",
             "sac.eval_every=0", "sac.buffer_size=5000", "run.num_envs=2", "sac.checkpoint_every=20",
             "run.keep_checkpoints=1000", "run.total_steps=100000", f"run.runs_dir={runs}", "run.name=k"]
    argv = [sys.executable, "-m", "wakesteer.rl.training", "--no-progress", *[x for s in small for x in ("--set", s)]]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=open(work / "train.log", "wb"),
                            preexec_fn=_die_with_parent())
    folder, log_path = runs / "k" / "checkpoints", runs / "k" / "log.jsonl"
    try:
        t_end = time.monotonic() + 90
        past = rng.randint(120, 400)  # transitions: past the warm-up, the networks updated
        while not [p for p in checkpoint.list_checkpoints(folder) if int(p.stem[5:]) > past]:
            need(proc.poll() is None, f"the training exited with {proc.returncode}")
            need(time.monotonic() < t_end, "no checkpoint written")
            time.sleep(0.01)
        time.sleep(rng.uniform(0.0, 1.0))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    need(proc.returncode == -signal.SIGKILL, f"the training ended with {proc.returncode}, not by the kill")
    before = {p.name: sha256(p) for p in checkpoint.list_checkpoints(folder)}
    log_before = log_path.read_bytes()
    torn = not log_before.endswith(b"\n")
    path, ck = checkpoint.load_latest(folder)
    need(path is not None and path.name == sorted(before)[-1], f"the newest checkpoint does not load ({path})")
    done = ck["train"]["env_steps"]
    for name in before:  # every checkpoint written before the kill loads
        torch.load(folder / name, map_location="cpu", weights_only=False)
    cfg = config.load_config(runs / "k" / "config.toml", [f"run.total_steps={done + 40}"])
    s = training.run_training(cfg, training.make_pendulum_vec_env)
    need(s["resumed_from"] == str(path) and s["env_steps"] == done + 40, f"resume: {s}")
    after = {name: sha256(folder / name) for name in before if (folder / name).exists()}
    need(after == before, "a checkpoint written before the kill changed or vanished")
    log_after = log_path.read_bytes()
    need(log_after.startswith(log_before), "the log written before the kill was changed")
    lines = log_after.split(b"\n")
    bad = [i for i, line in enumerate(lines[:-1]) if not _parses(line)]
    cut = log_before.count(b"\n")  # index of the torn line, if the kill cut one
    need(bad == ([cut] if torn else []), f"unparsable log lines {bad} (torn at kill: {torn}, line {cut})")
    recs = read_log(log_path)  # the readers skip a torn line and keep the rest
    need(len(recs) == len(lines) - 1 - len(bad), "read_log lost a record")
    need(any(r.get("type") == "resume" for r in recs), "no resume record")
    _, ck2 = checkpoint.load_latest(folder)
    need(ck2["train"]["env_steps"] == done + 40, "the resumed run's checkpoint")
    return {"killed_at_steps": int(done), "checkpoints_checked": len(before), "torn_line": torn,
            "log_lines": len(recs)}


def _parses(line: bytes) -> bool:
    try:
        json.loads(line)
        return True
    except ValueError:
        return False


TRIALS = {"sim": trial_sim, "controller": trial_controller, "trainer": trial_trainer}


def one_trial(kind: str, trial_seed: int) -> dict:
    """One trial in this process (already in its own namespace): a JSON-able dict, ok or not."""
    url = os.environ.get("LCM_DEFAULT_URL", "")
    if "ttl=0" not in url:
        raise SystemExit("fault-trials: a trial needs its private namespace (LCM_DEFAULT_URL with ttl=0)")
    rng = random.Random(trial_seed)
    run_id = rng.randint(1, 2**31)
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="wakesteer-fault-") as d:
        work = pathlib.Path(d)
        try:
            res = {"ok": True, **TRIALS[kind](rng, work, url, run_id)}
        except Exception as e:  # noqa: BLE001  a failed trial is reported with its processes' logs
            logs = {p.name: p.read_text(errors="replace")[-600:] for p in sorted(work.glob("*.log"))}
            res = {"ok": False, "error": f"{type(e).__name__}: {e}", "logs": logs}
    return {"kind": kind, "trial_seed": trial_seed, "wall_s": round(time.monotonic() - t0, 2), **res}


def run_isolated(kind: str, trial_seed: int) -> dict:
    """One trial in a fresh private network namespace (the launcher's `netns`)."""
    env = {k: v for k, v in os.environ.items() if k != "LCM_DEFAULT_URL"}
    argv = [str(REPO / "tools" / "wakesteer"), "netns", sys.executable, "-m", "wakesteer.reliability.fault_trials",
            "--one", kind, "--trial-seed", str(trial_seed)]
    try:
        p = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=TRIAL_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return {"kind": kind, "trial_seed": trial_seed, "ok": False, "error": f"trial ran past {TRIAL_TIMEOUT_S} s"}
    lines = [line for line in p.stdout.splitlines() if line.startswith("{")]
    if p.returncode not in (0, 1) or not lines:
        return {"kind": kind, "trial_seed": trial_seed, "ok": False,
                "error": f"trial exited {p.returncode}: {p.stderr[-600:]}"}
    return json.loads(lines[-1])


def summarise(results: list, wall_s: float) -> dict:
    per_kind = {}
    for r in results:
        k = per_kind.setdefault(r["kind"], {"trials": 0, "failed": 0, "variants": {}})
        k["trials"] += 1
        k["failed"] += not r["ok"]
        if r.get("variant"):
            k["variants"][r["variant"]] = k["variants"].get(r["variant"], 0) + 1

    def most(key, pred=lambda r: True):
        v = [r[key] for r in results if r["ok"] and key in r and pred(r)]
        return max(v) if v else None
    return {
        "trials": len(results), "failed": sum(not r["ok"] for r in results), "per_kind": per_kind,
        "failures": [{k: r.get(k) for k in ("kind", "trial_seed", "variant", "error")} for r in results if not r["ok"]],
        "max_detect_s": {
            "controller_sim_silent": most("detect_s", lambda r: r["kind"] == "sim"),
            "controller_sim_silent_after_last_meas": most("detect_after_last_meas_s"),
            "controller_trainer_dead": most("detect_s", lambda r: r["kind"] == "trainer"),
            "sim_lockstep_controller_dead": most("detect_s", lambda r: r["kind"] == "controller"),
        },
        "bounds_s": {"meas_timeout": MEAS_TIMEOUT_S, "input_timeout": INPUT_TIMEOUT_S,
                     "lockstep_timeout": LOCKSTEP_TIMEOUT_S, "slack": SLACK_S},
        "trainer_dead_reactions": {x: sum(r.get("reaction") == x for r in results)
                                   for x in sorted({r["reaction"] for r in results if "reaction" in r})},
        "commands_checked": sum(r.get("commands", 0) for r in results),
        "max_abs_yaw_deg": most("max_abs_yaw_deg"), "yaw_limit_deg": YAW_LIMIT_DEG,
        "max_step_deg": most("max_step_deg"), "step_limit_deg": RATE_STEP_DEG,
        "wall_s": round(wall_s, 1),
    }


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{v} is not positive")
    return v


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer fault-trials", description=__doc__.split("\n\n")[0],
                                 epilog="Prints one JSON summary (trials, per-kind counts, failures, max detection "
                                        "times, max |yaw|, wall time); non-zero when a trial fails.")
    ap.add_argument("--trials", type=positive_int, default=100, help="number of trials (default 100)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the trials' variants and moments (default 1)")
    ap.add_argument("--kinds", default=",".join(KINDS), help="comma-separated subset of " + ",".join(KINDS))
    ap.add_argument("--json-out", help="also write every trial's result (JSON lines) here")
    ap.add_argument("--one", choices=KINDS, help=argparse.SUPPRESS)
    ap.add_argument("--trial-seed", type=int, default=1, help=argparse.SUPPRESS)
    ap.add_argument("--env-client", type=int, metavar="RUN_ID", help=argparse.SUPPRESS)
    ap.add_argument("--steps", type=int, default=1, help=argparse.SUPPRESS)
    signing.add_key_argument(ap)
    a = ap.parse_args(argv)
    signing.use_key_argument(ap, a)
    if a.env_client is not None:
        return env_client(a.env_client, a.steps, a.trial_seed)
    if a.one:
        r = one_trial(a.one, a.trial_seed)
        print(json.dumps(r))
        return 0 if r["ok"] else 1
    kinds = [k.strip() for k in a.kinds.split(",") if k.strip()]
    unknown = [k for k in kinds if k not in KINDS]
    if unknown or not kinds:
        ap.error(f"--kinds: unknown kind(s) {unknown or a.kinds!r} (known: {', '.join(KINDS)})")
    t0 = time.monotonic()
    results = []
    out = open(a.json_out, "w") if a.json_out else None
    for i in range(a.trials):
        kind = kinds[i % len(kinds)]
        r = run_isolated(kind, a.seed * 100003 + i)
        results.append(r)
        if out:
            out.write(json.dumps(r) + "\n")
            out.flush()
        print(f"fault-trials: {i + 1}/{a.trials} {kind} {r.get('variant', '')} {'ok' if r['ok'] else 'FAILED: ' + r['error']}"
              f" ({r.get('wall_s', '?')} s)", file=sys.stderr, flush=True)
    print(json.dumps({**summarise(results, time.monotonic() - t0), "controller": controller_command(), "pace": PACE}))
    return 0 if all(r["ok"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
