"""Several simulator workers (to scale past one machine): wakesteer-sim --env-ids A-B serves
one block of a vector's env ids and ignores the others' (not answered, not counted as rejected); the
trainer's vector env split over 2 workers gives the 1-worker run bit for bit (same seeds, same
actions); and the workers, the controller and the client on four hosts of a bridge give the one-host
evaluation."""
import json
import os
import re
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

import netbridge
from conftest import REPO_ROOT


from wakesteer.bus.simbus import worker_env_ids  # noqa: E402


def _need_private_url():
    if "ttl=0" not in os.environ.get("LCM_DEFAULT_URL", ""):
        pytest.skip("needs the private LCM namespace of `tools/wakesteer test`")


def test_worker_blocks_are_contiguous_and_even():
    assert worker_env_ids(30, 2) == [(0, 14), (15, 29)]
    assert worker_env_ids(7, 3) == [(0, 2), (3, 4), (5, 6)]
    assert worker_env_ids(1, 1) == [(0, 0)]
    for bad in (0, 8):
        with pytest.raises(ValueError):
            worker_env_ids(7, bad)


def test_a_worker_answers_only_its_env_ids(build_dir):
    """Two workers (envs 0-1 and 2-3) on one bus: every reset is answered once, by its env, with
    nothing rejected; each worker says at its end how many of the other's messages it ignored."""
    _need_private_url()
    from wakesteer_msgs import sim_control_t, sim_state_t
    from wakesteer.bus.simbus import SimBus, private_lcm_url
    url, run_id = private_lcm_url(), 31337
    bus = SimBus(url, run_id, 60.0, "test")
    sim = str(build_dir / "simulator" / "process" / "wakesteer-sim")
    logs = []
    for ids in ("0-1", "2-3"):
        p = subprocess.Popen([sim, "--env-ids", ids, "--run-id", str(run_id), "--no-turbulence"], stderr=subprocess.PIPE,
                             text=True, env=dict(os.environ, LCM_DEFAULT_URL=url))
        bus.watch(p, f"sim {ids}")
    try:
        bus.wait_idle(4)
        seqs = [bus.control(e, sim_control_t.CMD_RESET, seed=4, ws_mps=10.0, wd_deg=270.0, ti=0.07) for e in range(4)]
        replies = bus.replies(seqs)
        assert [r.header.env_id for r in replies] == [0, 1, 2, 3]
        assert all(r.state == sim_state_t.STATE_READY and r.n_rejected_cmds == 0 for r in replies)
        t_end = time.time() + 0.5  # a second answer (an error from the worker that is not the env's) would come now
        bus.pump(lambda: time.time() > t_end)
        assert [s for s in bus.extra_replies if s.ack_seq in seqs] == []
    finally:
        bus.close()
    for p in bus.processes:
        logs.append(p.stderr.read())
        assert p.returncode == 0, logs[-1]
    # each got the other's 2 resets (and nothing else of another env: the CLOSE addresses all)
    for ids, log in zip(("0-1", "2-3"), logs):
        assert re.search(rf"envs {ids}: ignored 2 messages for other workers' envs", log), log
        assert "rejected" not in log, log


def _trajectory(workers: int, n_envs: int = 4, steps: int = 4) -> list:
    """SAC-MPC over n_envs farms with fixed seeds and seeded random actions; 2 actions an episode,
    so the run goes through a same-step autoreset. Everything the trainer sees, in order."""
    from wakesteer.envs.farm_env import WakeFarmVecEnv
    seeds = [4 * (e + 1) for e in range(n_envs)]  # one pooled turbulence box (seed mod 4), distinct draws
    out, n_ended = [], 0
    with WakeFarmVecEnv(n_envs, "sac-mpc", episode_s=120.0, burn_in_s=60.0, sim_workers=workers,
                        reset_options={"sim_seed": seeds}, timeout_s=120.0) as env:
        assert len([name for name, _, _ in env._procs if name.startswith("sim")]) == workers
        obs, info = env.reset(seed=11)
        out += [obs, info["episode_wd_deg"], info["t_s"]]
        rng = np.random.default_rng(5)
        for _ in range(steps):
            obs, rew, term, trunc, info = env.step(rng.uniform(-1, 1, (n_envs, 3)).astype(np.float32))
            out += [obs, rew, term, trunc]
            for k in ("power_w", "farm_power_w", "yaw_deg", "true_wd_deg", "true_ws_mps", "meas_lost"):
                if k in info:
                    out.append(np.stack(info[k]) if info[k].dtype == object else info[k])
            n_ended += int(trunc.sum())
            if "final_obs" in info:
                out += [np.stack([o for o, m in zip(info["final_obs"], info["_final_obs"]) if m])]
        assert env.n_dropped_meas == 0
    assert n_ended == n_envs * (steps // 2)  # the autoresets happened
    return out


def test_two_workers_give_the_one_worker_run_bit_for_bit(build_dir):
    _need_private_url()
    one, two = _trajectory(1), _trajectory(2)
    assert len(one) == len(two)
    for a, b in zip(one, two):
        np.testing.assert_array_equal(a, b)  # exact: not a tolerance


RUN_ID = 4712
CASE = dict(controller="mpc-ideal", wds_deg=[265.0, 275.0], burn_in_s=100.0, duration_s=200.0, seed=5)


def _cases(res):
    return [{k: v for k, v in c.items() if k != "rejected"} for c in json.loads(json.dumps(res))["cases"]]


def test_two_workers_on_their_own_hosts_give_the_one_host_result(build_dir, tmp_path):
    """Hosts sim0 (env 0), sim1 (env 1), ctrl (both envs), client (eval --attach) on a bridge."""
    _need_private_url()
    missing = [t for t in ("ip", "unshare", "nsenter") if not shutil.which(t)]
    if missing:
        pytest.skip(f"needs {', '.join(missing)}")
    from wakesteer.envs import closed_loop
    c = CASE
    one_host = closed_loop.run_cases(c["controller"], c["wds_deg"], burn_in_s=c["burn_in_s"], duration_s=c["duration_s"],
                                     seed=c["seed"], traces=True, timeout_s=120)
    out = tmp_path / "four_hosts.json"
    sim = "{build}/simulator/process/wakesteer-sim"
    rid = ["--run-id", str(RUN_ID)]
    wd_args = [a for w in c["wds_deg"] for a in ("--wd", str(w))]
    spec = {"hosts": [
        ["sim0", [sim, "--env-ids", "0-0", *rid]],
        ["sim1", [sim, "--env-ids", "1-1", *rid]],
        ["ctrl", ["{build}/controller/process/wakesteer-controller", "--envs", "2", *rid, "--mode", c["controller"],
                  "--start-after", repr(c["burn_in_s"]), "--model", "niayifar-jimenez"]],
        ["client", [sys.executable, "-m", "wakesteer.evaluation.eval", "--attach", str(RUN_ID),
                    "--controller", c["controller"], *wd_args, "--burn-in", str(c["burn_in_s"]),
                    "--duration", str(c["duration_s"]), "--seed", str(c["seed"]), "--traces", "--timeout", "120",
                    "--json", str(out)]]]}
    proc = netbridge.span_hosts(build_dir, spec)
    if proc.returncode == netbridge.SKIP:
        pytest.skip(proc.stderr.strip().splitlines()[-1])
    assert proc.returncode == 0, proc.stderr[-3000:]
    four_hosts = json.loads(out.read_text())
    assert [x["samples"] for x in four_hosts["cases"]] == [40, 40]
    assert _cases(four_hosts) == _cases(one_host)  # every trace sample and MPC inflow, bit for bit


def test_sim_workers_config_key_is_checked():
    from wakesteer.rl import config, farm
    cfg = farm.load_config(REPO_ROOT / "python" / "wakesteer" / "rl" / "configs" / "sac-mpc.toml", ["farm.sim_workers=2"])
    assert cfg["farm"]["sim_workers"] == 2
    for bad in ("0", "31", "1.5"):
        with pytest.raises(config.ConfigError, match="sim_workers"):
            farm.load_config(REPO_ROOT / "python" / "wakesteer" / "rl" / "configs" / "sac-mpc.toml", [f"farm.sim_workers={bad}"])
