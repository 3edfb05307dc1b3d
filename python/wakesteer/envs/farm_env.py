"""WakeSteer farms as Gymnasium environments, driven over LCM in lockstep.

`WakeFarmVecEnv(num_envs, mode)` is a `gymnasium.vector.VectorEnv` of `num_envs` farms, all hosted
by ONE `wakesteer-sim --envs N` process and served by ONE `wakesteer-controller --envs N` process
(`--mode mpc-estimate` for mode "sac-mpc", `--mode rl-direct` for "sac-rl"), which the env starts
itself and stops on close() (also a context manager) — or, with attach_run_id, joins a simulator and
a controller already serving that run and leaves them running. Every action passes the controller's
safety layer. `WakeFarmEnv` is the single-env `gymnasium.Env` (one farm, the same processes with N = 1).
sim_workers=W splits the farms over W simulator processes (`wakesteer-sim --env-ids A-B`,
contiguous blocks: 30 over 2 are 0-14 and 15-29), still one controller; commands and messages name
global env ids, so nothing else changes and the results are those of one worker bit for bit.

LCM isolation: the env refuses to run unless LCM_DEFAULT_URL is a udpm URL with ttl=0 (set inside
the private namespace `tools/wakesteer test` / `netns` make) or `lcm_url` is given; it then uses
its own port (derived from the pid and an instance counter; share_url=True: lcm_url itself) and a
random run id, so envs in parallel never cross-talk, and passes that URL to the processes it starts.
The protocol (commands, replies, retransmission, handshake) is protocol.ProtocolClient's; a
malformed, wrong-fingerprint or other run's message is counted in env.bad_messages and dropped.
key_file (default WAKESTEER_KEY_FILE; wakesteer.bus.signing): every message of the env and of the
processes it starts is signed with it and verified first; what fails is counted there too.

One agent step (all envs batched: every env's input and STEP command first, then all replies):
  * the decision measurement is the last measurement of the previous step (after reset: the last
    one of the burn-in); the observation is built from it (obs.py);
  * sac-mpc: publish inflow_estimate_t (wd, ws, TI denormalised from a in [-1, 1]^3, obs.py) with
    meas_seq = its seq, then STEP 12 (60 s, the MPC period);
    sac-rl: publish yaw_rate_action_t (rates a * 0.5 deg/s, period 10 s), then STEP 2 (10 s);
  * wait for each env's sim_state_t (ack_seq) and the step's measurements (WAKESTEER_MEAS).
Reward = mean over the step's 5 s samples of sum_i P_i / (N_T * P(u_bar)) (minus reward_offset, 0 by
default); P_i is the measured
electrical power, P(u_bar) the turbine's power (libwake; DTU 10 MW unless `turbine`) at the episode's mean ambient wind speed,
which is the scenario's nominal ws (10 m/s: constant and wd-wander scenarios keep the mean ws).

Episodes (defaults, all constructor arguments): ws 10 m/s, TI 7 %, wind direction drawn uniformly
in [260, 280] deg per episode (scenario "constant", simulator scenario 0), or scenario "wander"
(simulator scenario 1: wd wanders 260-280 around 270; the draw is then unused), or a simulator spec,
or a weighted mix of these drawn per episode (scenarios.py); burn-in 300 s of
greedy control (the controller's --start-after is episode time; burn-in happens inside reset and
gives no transitions), then `episode_s` = 3600 s of agent control (60 SAC-MPC or 360 SAC-RL steps),
ended by truncation (never termination). Autoreset is Gymnasium's SAME_STEP: a finished env is
reset within the same step(); its last observation and info are in infos["final_obs"] /
infos["final_info"] (masks "_final_obs" / "_final_info"), as SyncVectorEnv does.

reset(options=...) accepts, for evaluation: "wd_deg" (scalar or one per env: fixed directions),
"sim_seed" (scalar or per env; its own turbulence field unless "field" is given), "field" (scalar or
per env: the turbulence field id, fields.py), "scenario" (as the constructor's, e.g. "constant"); the
constructor's reset_options are the defaults (autoresets use them too). Without them an episode
draws its field from `training_fields` (default 1000-1015; reserved validation and test ids are
refused); the simulator makes each field once (about 1.5 s, 48 MiB) and keeps 16 idle ones.

infos (arrays over envs, with Gymnasium's "_key" masks): t_s, meas_lost (5 s samples of the step the
LCM socket dropped under load: left out of the reward's mean; a lost decision measurement is
replaced by the latest one that came, counted in env.n_dropped_meas), v30_count (turbine 5 s samples of the
step with |gamma| > 30 deg), turbine_samples, power_w (N_T, mean per turbine over the step),
farm_power_w, yaw_deg (N_T, at the step's end), true_ws_mps / true_wd_deg / true_ti (the simulator's
inflow_truth_t at the decision measurement: what an estimate should match), episode_wd_deg and
scenario (the episode's draw and its scenario entry; reset's infos have them too), and for sac-mpc
est_wd_deg / est_ws_mps / est_ti (the estimate sent; with inflow_action "correction" the correction
dwd, dws, dti: the estimate it makes is the controller's), for sac-rl yaw_rate_deg_s (N_T).
"""
from __future__ import annotations

import collections
import itertools
import os
import pathlib
import subprocess
import sys
import tempfile
import time
from typing import Optional

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from wakesteer.envs import closed_loop
from wakesteer.envs import fields as fieldsmod
from wakesteer.envs import obs as obsmod
from wakesteer.envs import scenarios
from wakesteer.bus.protocol import ProtocolClient
from wakesteer.bus.wire import MEAS_HEAD, TRUTH, Meas, Truth, meas_dtype
from wakesteer.bus.simbus import private_lcm_url, start_sim_and_controller, worker_env_ids

DT_S = 5.0
STEP_RESUMES = 2   # resumptions of an env's STEP that lost a datagram (ERR_TIMEOUT) before the env gives up
MODES = {"sac-mpc": ("mpc-estimate", 60.0), "sac-rl": ("rl-direct", 10.0)}
SCENARIOS = scenarios.SIM_SCENARIO_IDS  # the named ones; [farm] scenario may mix them with specs
_instances = itertools.count()


class _EnvSlot:
    """Per-env bookkeeping."""

    def __init__(self, window_steps: int = 1):
        self.episode = 0
        self.window = collections.deque(maxlen=window_steps)  # (ws, wd, yaw) of the last measurements
        self.prev_action = np.zeros(0, np.float32)            # sized once the action's size is known
        self.raw_obs = None                                   # the decision's raw observation (float32)
        self.meas: list = []          # (farm_measurements_t, truth at that time) of the current step
        self.truth = None             # latest inflow_truth_t of the episode
        self.decision = None          # (meas seq, t_s, measurement, truth): the decision measurement
        self.rng = np.random.default_rng()
        self.ws_nominal = 10.0
        self.p_ref_w = 1.0
        self.scenario = "constant"    # the episode's scenario entry (scenarios.py)
        self.sim_seed, self.field = 0, 0  # the episode's seed and turbulence field
        self.newest_meas_seq = -1     # of the episode's measurements taken (a repeat is dropped)


class WakeFarmVecEnv(VectorEnv):
    """N WakeSteer farms (one simulator and one controller process) as a Gymnasium vector env."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, mode: str = "sac-mpc", *, ws_mps: float = 10.0, ti: float = 0.07,
                 wd_range_deg: tuple = (260.0, 280.0), scenario: str = "constant", episode_s: float = 3600.0,
                 burn_in_s: float = 300.0, model: str = "niayifar-jimenez", yaw_limit_deg: float = 33.0,
                 input_timeout_s: float = 30.0, timeout_s: float = 120.0, lcm_url: Optional[str] = None,
                 build_dir: Optional[str] = None, autoreset: bool = True, extra_sim_args: tuple = (),
                 extra_controller_args: tuple = (), reset_options: Optional[dict] = None,
                 attach_run_id: Optional[int] = None, sim_workers: int = 1,
                 obs_window_s: Optional[float] = None, obs_prev_action: bool = False,
                 inflow_ranges: Optional[dict] = None, wd_action: str = "absolute", wd_relative_deg: float = 5.0,
                 inflow_action: str = "estimate", correction_ranges: Optional[dict] = None,
                 reward_offset: float = 0.0, share_url: bool = False, layout: str = "", turbine: str = "",
                 training_fields=fieldsmod.DEFAULT_TRAINING, estimator: str = "", key_file: Optional[str] = None):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {sorted(MODES)}")
        self.scenario_mix = scenarios.parse_mix(scenario)  # ValueError: a clear one-line reason
        # The turbulence fields an episode draws from (without a "field" reset option): training
        # ids only (fields.py); the simulator keeps 16 idle fields in memory, so a set of up to 16
        # costs each field's making (about 1.5 s) once per process.
        self.training_fields = fieldsmod.check_training(fieldsmod.parse(training_fields), "training_fields")
        self.scenario_p = scenarios.probabilities(self.scenario_mix)
        if not 1 <= num_envs <= 256:
            raise ValueError("num_envs must be in 1 .. 256")
        worker_env_ids(num_envs, sim_workers)  # ValueError unless 1 <= sim_workers <= num_envs
        self.sim_workers = int(sim_workers)
        ctrl_mode, period_s = MODES[mode]
        self.mode, self.period_s = mode, period_s
        self.steps_per_action = int(round(period_s / DT_S))
        self.burn_in_steps = int(round(burn_in_s / DT_S))
        if self.burn_in_steps < 1 or abs(self.burn_in_steps * DT_S - burn_in_s) > 1e-9:
            raise ValueError("burn_in_s must be a positive multiple of 5 s")
        # The observation: rolling means over obs_window_s (default: the decision period), obs.py.
        self.obs_window_steps = obsmod.window_steps_of(period_s if obs_window_s is None else float(obs_window_s), DT_S)
        self.obs_prev_action = bool(obs_prev_action)
        # SAC-MPC: the action's denormalisation ranges (obs.INFLOW_RANGES, which the policy file records)
        self.inflow_ranges = dict(inflow_ranges or obsmod.INFLOW_RANGES)
        # A constant taken off every reward (0: the paper's). With bootstrapping at truncations it
        # changes every Q by the same offset / (1 - gamma): the same optimal policy, a critic whose
        # targets are not dominated by the ~0.65 / (1 - gamma) of the absolute power.
        self.reward_offset = float(reward_offset)
        # "relative": the wd component is a correction in [-wd_relative_deg, +wd_relative_deg] to the
        # farm's measured wd (obs.farm_wd_reference of the decision's observation), as mpc-policy does
        # with a POLICY_TAG_MPC_ESTIMATE_DWD file; "absolute": the estimate itself (the paper's)
        if wd_action not in ("absolute", "relative"):
            raise ValueError("wd_action must be 'absolute' or 'relative'")
        self.wd_relative = wd_action == "relative"
        if self.wd_relative:
            if not 0.0 < wd_relative_deg <= 45.0:
                raise ValueError("wd_relative_deg must be in (0, 45]")
            self.inflow_ranges["wd_deg"] = (-float(wd_relative_deg), float(wd_relative_deg))
        # "correction": the action is (dwd, dws, dti) on correction_ranges (obs.
        # CORRECTION_RANGES), which the controller (--estimate-correction) adds to its classical
        # estimate from the measurements, as mpc-policy does with a POLICY_TAG_MPC_CORRECTION file;
        # a zero correction is mpc-measured. "estimate": the action is the estimate (wd per wd_action).
        if inflow_action not in ("estimate", "correction"):
            raise ValueError("inflow_action must be 'estimate' or 'correction'")
        self.correction = mode == "sac-mpc" and inflow_action == "correction"
        if self.correction:
            self.wd_relative = False
            self.inflow_ranges = obsmod.check_correction_ranges(correction_ranges or obsmod.CORRECTION_RANGES)
            extra_controller_args = ("--estimate-correction", *extra_controller_args)
        # The controller's classical estimator and re-plan period (closed_loop.ESTIMATOR_FLAGS), e.g.
        # "--estimate-ema 1" or "--estimate-filter adaptive --estimate-wd all": what a correction
        # corrects, and the estimate mpc-measured / lut use; "" the controller's defaults.
        extra_controller_args = (*closed_loop.estimator_args_from_text(estimator), *extra_controller_args)
        self.actions_per_episode = int(round(episode_s / period_s))
        if self.actions_per_episode < 1 or abs(self.actions_per_episode * period_s - episode_s) > 1e-9:
            raise ValueError(f"episode_s must be a positive multiple of {period_s:g} s in {mode}")
        self.ws_mps, self.ti, self.wd_range_deg, self.scenario = float(ws_mps), float(ti), tuple(wd_range_deg), scenario
        self.episode_s, self.burn_in_s = float(episode_s), float(burn_in_s)
        self.duration_s = self.burn_in_s + self.episode_s
        self.timeout_s = float(timeout_s)
        # The simulator publishes a step's measurement before its reply, on the same socket: a
        # measurement missing once the reply is here is lost, so it is waited for only briefly.
        self.meas_grace_s = 0.02
        self.n_step_resumes = 0  # steps resumed after a lost datagram (_await_steps)
        self.n_dropped_meas = 0  # decision measurements lost by the socket (the env used the latest it had)
        self.autoreset = autoreset
        self.reset_options = dict(reset_options or {})  # defaults under every reset's options
        self.num_envs = int(num_envs)
        self._closed = False
        self._logs: list = []   # the processes' stderr files
        self._bdir = pathlib.Path(build_dir).resolve() if build_dir else None  # None: wakesteer.common.paths decides
        from wakesteer.libwake import WakeModel
        from wakesteer_msgs import (channels, farm_measurements_t, header_t, inflow_estimate_t, inflow_truth_t,
                                    sim_control_t, sim_state_t, yaw_rate_action_t, controller_status_t)
        self._m = dict(channels=channels, farm_measurements_t=farm_measurements_t, header_t=header_t,
                       inflow_estimate_t=inflow_estimate_t, inflow_truth_t=inflow_truth_t,
                       sim_control_t=sim_control_t, sim_state_t=sim_state_t, yaw_rate_action_t=yaw_rate_action_t,
                       controller_status_t=controller_status_t)
        # The farm: both processes get the same --layout / --turbine ("": the paper's row of DTU
        # 10 MW); the turbine count comes from the simulator, the reward's P(u) from this turbine.
        farm_args = [*(["--layout", layout] if layout else []), *(["--turbine", turbine] if turbine else [])]
        self.layout, self.turbine = layout or "row3", turbine or "dtu10mw"
        self._wake = WakeModel(turbine=turbine or None)
        # attach_run_id: join a simulator (--envs >= num_envs) and a controller (the mode's, with
        # --start-after = burn_in_s) already serving that run id on lcm_url / LCM_DEFAULT_URL;
        # nothing is started or closed, and episodes are numbered from the clock so that a
        # restarted trainer's episodes are newer than the ones before it.
        self.attached = attach_run_id is not None
        if self.attached:
            self.url = lcm_url or os.environ.get("LCM_DEFAULT_URL", "")
            private_lcm_url(self.url)  # the same check: udpm with ttl=0
            self.run_id = int(attach_run_id)
        else:
            # share_url: lcm_url itself (several runs on one bus on purpose; run ids keep them apart)
            self.url = private_lcm_url(lcm_url, own_port=not share_url, make_namespace=True)
            self.run_id = int.from_bytes(os.urandom(4), "little") + 1
        # The protocol: commands, replies, retransmission, the handshake, bad messages (protocol.py)
        # key_file (default WAKESTEER_KEY_FILE): every message signed and verified (wakesteer.bus.signing)
        self._bus = ProtocolClient(self.url, self.run_id, self.timeout_s, "wakesteer env", key_file)
        self._slots = [_EnvSlot(self.obs_window_steps) for _ in range(self.num_envs)]
        if self.attached:
            for slot in self._slots:
                slot.episode = int(time.time() * 1000.0)
        self._meas_dt = meas_dtype()
        self._meas_fp_bytes = farm_measurements_t._get_packed_fingerprint()
        self._truth_fp_bytes = inflow_truth_t._get_packed_fingerprint()
        self._meas_fp = int.from_bytes(self._meas_fp_bytes, "big")
        self._truth_fp = int.from_bytes(self._truth_fp_bytes, "big")
        self._bus.subscribe_raw(channels.MEAS, self._on_meas)
        self._bus.subscribe_raw(channels.TRUTH, self._on_truth)

        self._logdir = tempfile.TemporaryDirectory(prefix="wakesteer-env-")
        penv = dict(os.environ, LCM_DEFAULT_URL=self.url)
        if self._bus.signing.key_file:  # the processes sign with the env's key
            penv["WAKESTEER_KEY_FILE"] = os.path.abspath(self._bus.signing.key_file)
        if not self.attached:
            # The env reads the truth at its decisions only and the controller's status only in
            # the handshake: the processes leave the other 5 s samples' out.
            start_sim_and_controller(
                lambda argv, name: self._start(argv, penv, name), self.num_envs, self.run_id,
                ["--truth", "replies", *farm_args, *extra_sim_args],
                ["--mode", ctrl_mode, "--status", "events", "--start-after", repr(self.burn_in_s), "--model", model,
                 "--yaw-limit", repr(float(yaw_limit_deg)), "--input-timeout", repr(float(input_timeout_s)),
                 *farm_args, *extra_controller_args], sim_workers=self.sim_workers, build=self._bdir)
        try:
            if not self.attached:  # a running simulator announced its envs long ago: the handshake tells
                self._bus.wait_idle(self.num_envs)
            self.n_turbines = int(self._handshake())
        except BaseException:
            self.close()
            raise
        n = self.n_turbines
        act_dim = 3 if mode == "sac-mpc" else n
        self.prev_action_dim = act_dim if self.obs_prev_action else 0
        self.obs_tag = obsmod.obs_tag(self.obs_window_steps, self.obs_prev_action, DT_S)
        self.single_observation_space = gym.spaces.Box(-1.0, 1.0, (3 * n + self.prev_action_dim,), np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (act_dim,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._obs = np.zeros((self.num_envs, 3 * n + self.prev_action_dim), np.float32)
        for slot in self._slots:
            slot.prev_action = np.zeros(self.prev_action_dim, np.float32)
        self._needs_reset = np.ones(self.num_envs, bool)

    # ------------------------------------------------------------------ processes and LCM
    @property
    def n_retransmits(self) -> int:
        """Commands sent again because their reply did not come."""
        return self._bus.n_retransmits

    @property
    def bad_messages(self):
        """The bad messages the env's LCM handlers counted and dropped (protocol.BadMessages)."""
        return self._bus.bad

    @property
    def _procs(self) -> list:
        return self._bus.watched  # (name, Popen, log path)

    def _start(self, argv, penv, name):
        log = open(pathlib.Path(self._logdir.name) / f"{name}.log", "wb")
        from wakesteer.bus.simbus import die_with_parent  # a killed trainer takes its processes with it
        self._logs.append(log)
        self._bus.watch(subprocess.Popen(argv, env=penv, stdout=subprocess.DEVNULL, stderr=log,
                                         preexec_fn=die_with_parent), name, log.name)

    def _log_tail(self) -> str:
        return self._bus.log_tail()

    # The two hot handlers (24 messages an agent step a farm): the header with one struct call,
    # after the length and the fingerprint; they return why a message was dropped, or None.
    def _on_meas(self, data):
        if len(data) != self._meas_dt.itemsize:
            return "malformed" if len(data) < 8 or data[:8] == self._meas_fp_bytes else "wrong_fingerprint"
        head = MEAS_HEAD.unpack_from(data)
        if head[0] != self._meas_fp:
            return "wrong_fingerprint"
        if head[1] != self.run_id:
            return "foreign_run"
        m = Meas(data, head)
        e = m.env_id
        slot = self._slots[e] if 0 <= e < self.num_envs else None
        # the episode's, and newer than any taken: the simulator sends its latest measurement again
        # when a yaw command for it was lost (_await_steps), and a sample must count once
        if slot is not None and m.episode == slot.episode and m.seq > slot.newest_meas_seq:
            slot.newest_meas_seq = m.seq
            slot.meas.append((m, slot.truth))
        return None

    def _on_truth(self, data):
        if len(data) != TRUTH.size:
            return "malformed" if len(data) < 8 or data[:8] == self._truth_fp_bytes else "wrong_fingerprint"
        fields = TRUTH.unpack_from(data)
        if fields[0] != self._truth_fp:
            return "wrong_fingerprint"
        t = Truth(fields)
        if t.run_id != self.run_id:
            return "foreign_run"
        e = t.env_id
        if 0 <= e < self.num_envs and t.episode == self._slots[e].episode:
            self._slots[e].truth = t
        return None

    def _pump(self, until, what: str, wait_s: Optional[float] = None) -> bool:
        """Handle LCM messages until until() holds (True). After wait_s (default timeout_s) wall
        seconds: False when wait_s was given, else TimeoutError; RuntimeError when a process exited."""
        self._bus.timeout_s = self.timeout_s
        return self._bus.pump(until, what, wait_s)

    def _header(self, env: int, t_s: float):
        return self._bus.header(env, self._slots[env].episode, t_s)

    def _control(self, env: int, cmd: int, **fields) -> int:
        return self._bus.control(env, cmd, episode=self._slots[env].episode, **fields)

    def _await(self, seqs: dict, what: str, timed_out: Optional[dict] = None) -> dict:
        """seqs: env -> command seq. Waits for all replies (the client sends a command again when
        its reply does not come), checks them; env -> sim_state_t. With timed_out, an env whose
        step the simulator refused for a yaw command that never came (ERR_TIMEOUT: a datagram the
        bus lost) goes into it (env -> its reply) instead of raising."""
        self._bus.timeout_s = self.timeout_s
        replies = self._bus.replies(list(seqs.values()), what)
        st = self._m["sim_state_t"]
        out = {}
        for e, r in zip(seqs, replies):
            if timed_out is not None and r.state == st.STATE_ERROR and r.error == st.ERR_TIMEOUT:
                timed_out[e] = r
                continue
            if r.state not in (st.STATE_READY, st.STATE_DONE):
                raise RuntimeError(f"wakesteer env: {what} of env {e} failed (state {r.state}, error {r.error})\n"
                                   + self._log_tail())
            out[e] = r
        # The measurement the reply names was published before the reply; on loopback it is here
        # unless the socket dropped it (a burst while this process was descheduled): then it is
        # waited for briefly and the env goes on with what came (counted in n_dropped_meas).
        have = lambda e, r: bool(self._slots[e].meas) and self._slots[e].meas[-1][0].seq >= r.meas_seq  # noqa
        if not self._pump(lambda: all(have(e, r) for e, r in out.items()), "", wait_s=self.meas_grace_s):
            for e, r in out.items():
                if not have(e, r):
                    self.n_dropped_meas += 1
        return out

    def _await_steps(self, seqs: dict, what: str, t_end_s: dict, inputs: Optional[dict] = None) -> dict:
        """Replies to STEPs (env -> command seq) that end at t_end_s[env]. A STEP the simulator
        refused with ERR_TIMEOUT lost a datagram: the controller's yaw command (the simulator
        sends its measurement again, and the controller its command) or, at a decision, the env's
        input (inputs: env -> (channel, bytes)). Lockstep never advances without an answer, so the
        STEP is resumed where it stopped, the input published again if it stopped at the
        decision: the episode goes on as if nothing was lost (logged, counted in n_step_resumes)."""
        replies: dict = {}
        for attempt in range(STEP_RESUMES + 1):
            timed_out: dict = {}
            replies.update(self._await(seqs, what, timed_out if attempt < STEP_RESUMES else None))
            if not timed_out:
                return replies
            seqs = {}
            for e, r in sorted(timed_out.items()):
                left = int(round((t_end_s[e] - float(r.header.t_s)) / DT_S))
                if left < 1:
                    raise RuntimeError(f"wakesteer env: {what} of env {e} refused at t = {r.header.t_s} s, "
                                       f"after its last step\n" + self._log_tail())
                decision = self._slots[e].decision
                if inputs and e in inputs and decision and int(r.meas_seq) == decision[0]:
                    self._bus.publish(*inputs[e])
                self.n_step_resumes += 1
                print(f"wakesteer env: {what} of env {e} refused by the simulator at t = {r.header.t_s:.0f} s (a "
                      f"lost datagram: no yaw command came); resuming its {left} steps left "
                      f"({attempt + 1}/{STEP_RESUMES})", file=sys.stderr)
                seqs[e] = self._control(e, self._m["sim_control_t"].CMD_STEP, n_steps=left)
        return replies

    def _handshake(self) -> int:
        """Make sure the controller listens: reset every env and wait for its status answer to the
        t = 0 measurement (not a decision point, as burn-in > 0); repeat with a new episode if not.
        Returns the farm's turbines."""
        constant = scenarios.SIM_SCENARIO_IDS["constant"]
        replies = self._bus.handshake(range(self.num_envs), lambda e, _attempt: self._reset_cmd(e, 0, self.training_fields[0], 270.0, constant))
        return replies[0].n_turbines

    def _draw_scenario(self, slot, override: Optional[str]) -> "scenarios.Entry":
        """The episode's scenario: reset(options={"scenario": ...})'s, else one of the mix, drawn
        from the env's own stream only when the mix has more than one entry."""
        mix, p = (scenarios.parse_mix(override), None) if override else (self.scenario_mix, self.scenario_p)
        if len(mix) == 1:
            return mix[0]
        p = p or scenarios.probabilities(mix)
        return mix[int(slot.rng.choice(len(mix), p=p))]

    def _reset_cmd(self, e: int, seed: int, field: int, wd: float, scenario_id: int, spec: str = "") -> int:
        s = self._slots[e]
        s.episode += 1
        s.meas, s.truth, s.decision = [], None, None
        s.newest_meas_seq = -1
        s.window.clear()
        s.prev_action[:] = 0.0
        self._bus.episodes[e] = s.episode
        sc = self._m["sim_control_t"]
        return self._control(e, sc.CMD_RESET, seed=int(seed), field=int(field), scenario_id=int(scenario_id),
                             ws_mps=self.ws_mps,
                             wd_deg=float(wd), ti=self.ti, duration_s=self.duration_s, n_turbines=0,
                             **({"scenario_spec": spec} if spec else {}))

    def close_extras(self, **kwargs):
        self.close()

    def close(self, **kwargs) -> None:
        if self._closed:
            return
        self._closed = True
        self.closed = True
        try:
            if hasattr(self, "_bus") and self._bus.watched:
                self._bus.close_simulator()
                self._bus.stop_processes()
        finally:
            watched = self._bus.watched if hasattr(self, "_bus") else []
            for _, p, _ in watched:  # kept: their exit codes say how they ended
                if p.poll() is None:
                    p.kill()
                    p.wait()
            for log in self._logs:
                log.close()
            if hasattr(self, "_bus"):
                self._bus.close()
            if hasattr(self, "_logdir"):
                self._logdir.cleanup()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ episodes
    def _reset_envs(self, envs, options: Optional[dict] = None) -> dict:
        """Reset the given envs (batched) through their burn-in; returns env -> info. A burn-in
        that lost a datagram is resumed (_await_steps): the episode is the one drawn."""
        options = {**self.reset_options, **(options or {})}
        per = lambda key, e: (options[key][e] if np.ndim(options[key]) else options[key]) if key in options else None  # noqa
        seqs = {}
        for e in envs:
            s = self._slots[e]
            wd = float(s.rng.uniform(*self.wd_range_deg))
            sim_seed = int(s.rng.integers(0, 2**31 - 1))
            field = self.training_fields[int(s.rng.integers(len(self.training_fields)))]
            entry = self._draw_scenario(s, options.get("scenario"))
            wd = float(per("wd_deg", e)) if per("wd_deg", e) is not None else (270.0 if entry.name == "wander" else wd)
            if per("sim_seed", e) is not None:  # an evaluation's seed: its own field unless one is given
                sim_seed, field = int(per("sim_seed", e)), None
            if per("field", e) is not None:
                field = int(per("field", e))
            s.ws_nominal = self.ws_mps
            s.p_ref_w = self._wake.turbine_power_ct(self.ws_mps)[0]
            s.wd_episode, s.sim_seed, s.field = wd, sim_seed, (sim_seed if field is None else field)
            s.scenario = entry.name
            seqs[e] = self._reset_cmd(e, sim_seed, s.field, wd, entry.scenario_id, entry.spec)
        self._await(seqs, "reset")  # the reset's t = 0 measurement stays: the controller steps it too
        sc = self._m["sim_control_t"]
        done = 0
        envs = list(envs)
        while done < self.burn_in_steps and envs:  # in pieces of 12 steps: bounded bursts of LCM traffic
            k = min(12, self.burn_in_steps - done)
            t_end = {e: (done + k) * DT_S for e in envs}
            replies = self._await_steps({e: self._control(e, sc.CMD_STEP, n_steps=k) for e in envs}, "burn-in", t_end)
            done += k
        infos = {}
        for e in envs:
            s = self._slots[e]
            self._take_decision(e, replies[e])
            self._obs[e] = self._observe(s)
            self._needs_reset[e] = False
            infos[e] = {"t_s": s.decision[1], "episode_wd_deg": s.wd_episode, "sim_seed": s.sim_seed,
                        "field": s.field, "scenario": s.scenario}
        return infos

    def _take_decision(self, e: int, reply) -> None:
        """The step's last measurement (seq and time from the simulator's reply) becomes the next
        decision measurement; if the socket lost it, its values are the latest one that came."""
        s = self._slots[e]
        got = [x for x in s.meas if x[0].seq <= reply.meas_seq]
        m, truth = got[-1] if got else (s.decision[2], s.decision[3])
        s.decision = (int(reply.meas_seq), float(reply.header.t_s), m, truth)
        s.meas = [x for x in s.meas if x[0].seq > reply.meas_seq]
        n = self.n_turbines
        for x, _ in sorted(got, key=lambda g: g[0].seq):  # the observation's window, oldest first
            s.window.append((x.ws_mps[:n], x.wd_deg[:n], x.yaw_offset_deg[:n]))

    def _observe(self, s: "_EnvSlot") -> np.ndarray:
        """The decision's observation: the window's means (the decision measurement alone if
        the socket lost the window), then the previous action; normalised as the C policy does."""
        if s.window:
            rows = list(s.window)
            raw = obsmod.window_mean([r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows])
        else:
            m, n = s.decision[2], self.n_turbines
            raw = obsmod.raw_observation(m.ws_mps[:n], m.wd_deg[:n], m.yaw_offset_deg[:n])
        s.raw_obs = np.concatenate([raw, s.prev_action])  # float32: what the C policy is given
        return obsmod.normalise_raw(s.raw_obs, prev_action_dim=self.prev_action_dim)

    def reset(self, *, seed=None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if seed is not None:
            seeds = seed if isinstance(seed, (list, tuple, np.ndarray)) else [seed + i for i in range(self.num_envs)]
            for s, sd in zip(self._slots, seeds):
                s.rng = np.random.default_rng(sd)
        infos: dict = {}
        for e, info in self._reset_envs(range(self.num_envs), options).items():
            infos = self._add_info(infos, info, e)
        return self._obs.copy(), infos

    def step(self, actions):
        actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)
        if actions.shape[1] != self.single_action_space.shape[0]:
            raise ValueError(f"actions must have shape {self.action_space.shape}")
        if self._needs_reset.any():
            raise RuntimeError("wakesteer env: step() before reset() (or after a finished episode with autoreset off)")
        n = self.n_turbines
        M = self._m
        sent = {}
        seqs = {}
        inputs = {}  # env -> (channel, bytes) of its estimate or rates, for a step resumed after a loss
        for e in range(self.num_envs):
            s = self._slots[e]
            d_seq, d_t = s.decision[0], s.decision[1]
            if self.mode == "sac-mpc":
                wd, ws, ti = obsmod.denormalise_inflow(actions[e], self.inflow_ranges)
                if self.wd_relative:
                    wd = obsmod.wrap360_deg(obsmod.farm_wd_reference(s.raw_obs, n) + wd)
                est = M["inflow_estimate_t"]()
                est.header = self._header(e, d_t)
                est.meas_seq, est.source = d_seq, est.SOURCE_CORRECTION if self.correction else est.SOURCE_TRAINER
                est.ws_mps, est.wd_deg, est.ti = ws, wd, ti
                inputs[e] = (M["channels"].INFLOW_EST, est.encode())
                sent[e] = {"est_wd_deg": wd, "est_ws_mps": ws, "est_ti": ti}
            else:
                rates = obsmod.denormalise_rates(actions[e])
                a = M["yaw_rate_action_t"]()
                a.header = self._header(e, d_t)
                a.meas_seq, a.period_s, a.n_turbines = d_seq, self.period_s, n
                a.yaw_rate_deg_per_s = list(rates) + [0.0] * (128 - n)
                inputs[e] = (M["channels"].YAW_RATE, a.encode())
                sent[e] = {"yaw_rate_deg_s": rates}
            self._bus.publish(*inputs[e])
            seqs[e] = self._control(e, M["sim_control_t"].CMD_STEP, n_steps=self.steps_per_action)
        t_end = {e: self._slots[e].decision[1] + self.steps_per_action * DT_S for e in seqs}
        replies = self._await_steps(seqs, "step", t_end, inputs)
        st = M["sim_state_t"]
        rewards = np.zeros(self.num_envs, np.float64)
        truncs = np.zeros(self.num_envs, bool)
        terms = np.zeros(self.num_envs, bool)
        infos: dict = {}
        step_infos = {}
        for e in range(self.num_envs):
            s = self._slots[e]
            d_seq, dtruth = s.decision[0], s.decision[3]
            got = [m for m, _ in s.meas if d_seq < m.seq <= replies[e].meas_seq]
            lost = self.steps_per_action - len(got)  # samples the socket lost (normally 0)
            samples = got or [s.decision[2]]
            p = np.array([m.power_w[:n] for m in samples], np.float64)          # [k][i]
            yaw = np.array([m.yaw_offset_deg[:n] for m in samples], np.float64)
            rewards[e] = float(np.mean(p.sum(axis=1) / (n * s.p_ref_w))) - self.reward_offset
            if self.obs_prev_action:
                s.prev_action[:] = np.clip(actions[e], -1.0, 1.0)
            self._take_decision(e, replies[e])
            self._obs[e] = self._observe(s)
            info = {"t_s": s.decision[1], "meas_lost": lost, "v30_count": int(np.sum(np.abs(yaw) > 30.0)),
                    "turbine_samples": int(yaw.size), "power_w": p.mean(axis=0), "farm_power_w": float(p.mean(axis=0).sum()),
                    "yaw_deg": yaw[-1].copy(),
                    "true_ws_mps": dtruth.ws_mps if dtruth else np.nan, "true_wd_deg": dtruth.wd_deg if dtruth else np.nan,
                    "true_ti": dtruth.ti if dtruth else np.nan, "episode_wd_deg": s.wd_episode,
                    "scenario": s.scenario, **sent[e]}
            step_infos[e] = info
            truncs[e] = replies[e].state == st.STATE_DONE
            if truncs[e]:
                self._needs_reset[e] = True
        done_envs = [e for e in range(self.num_envs) if truncs[e]]
        final_obs = {e: self._obs[e].copy() for e in done_envs}
        reset_infos = self._reset_envs(done_envs) if (done_envs and self.autoreset) else {}
        for e in range(self.num_envs):
            if e in final_obs and self.autoreset:
                infos = self._add_info(infos, {"final_obs": final_obs[e], "final_info": step_infos[e]}, e)
                infos = self._add_info(infos, reset_infos[e], e)
            else:
                infos = self._add_info(infos, step_infos[e], e)
        return self._obs.copy(), rewards, terms, truncs, infos


class WakeFarmEnv(gym.Env):
    """One WakeSteer farm (its own simulator and controller processes) as a gymnasium.Env.
    Arguments as WakeFarmVecEnv's (without num_envs); the episode ends by truncation."""

    metadata = {"render_modes": []}

    def __init__(self, mode: str = "sac-mpc", **kwargs):
        kwargs.pop("autoreset", None)
        self._vec = WakeFarmVecEnv(1, mode, autoreset=False, **kwargs)
        self.observation_space = self._vec.single_observation_space
        self.action_space = self._vec.single_action_space
        self.n_turbines = self._vec.n_turbines

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self._vec._slots[0].rng = np.random.default_rng(seed)
        opts = dict(options or {})
        info = self._vec._reset_envs([0], opts)[0]
        return self._vec._obs[0].copy(), info

    def step(self, action):
        obs, r, term, trunc, infos = self._vec.step(np.asarray(action, np.float32).reshape(1, -1))
        info = {k: v[0] for k, v in infos.items() if not k.startswith("_")}
        return obs[0], float(r[0]), bool(term[0]), bool(trunc[0]), info

    def close(self):
        self._vec.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
