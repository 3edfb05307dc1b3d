"""Trainer SAC: config, replay buffer, agent, exact resume from a checkpoint, kill -9 and resume.

Small networks (hidden 64, batch 32) keep these fast. That SAC learns is test_sac_learning.py's
(a small task, in the default suite); the fuller check on Pendulum-v1 is python/wakesteer/bench/sac_pendulum.py."""
import json
import os
import random
import signal
import sys
import time

import numpy as np
import pytest

torch = pytest.importorskip("torch")
gym = pytest.importorskip("gymnasium")
torch.set_num_threads(1)

from wakesteer.rl import checkpoint, config, loop, sac, training  # noqa: E402

SMALL = ["sac.hidden=64", "sac.batch_size=32", "sac.learning_starts=100", "sac.log_every=50",
         "sac.eval_every=0", "sac.buffer_size=5000", "run.num_envs=2"]


def _objects(cfg):
    sc = cfg["sac"]
    sac.seed_everything(sc["seed"])
    envs = training.make_pendulum_vec_env(cfg)
    agent = sac.Agent(3, 1, envs.single_action_space.low, envs.single_action_space.high, sc)
    rb = sac.ReplayBuffer(3, 1, sc["buffer_size"], seed=sc["seed"])
    return envs, agent, rb, loop.TrainState(sc["seed"])


# ---- config ----

def test_config_file_and_overrides(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('[run]\nname = "x"\ntotal_steps = 1000\n[sac]\ngamma = 0.98\nautotune = false\n')
    cfg = config.load_config(f, ["sac.batch_size=64", "tau=0.01", "buffer_size=1e5",
                                 "run.device=cpu", "sac.autotune=true"])
    assert cfg["run"]["name"] == "x" and cfg["run"]["total_steps"] == 1000
    assert cfg["sac"]["gamma"] == 0.98 and cfg["sac"]["batch_size"] == 64
    assert cfg["sac"]["tau"] == 0.01 and cfg["sac"]["buffer_size"] == 100000
    assert cfg["sac"]["autotune"] is True and cfg["sac"]["q_lr"] == 3e-4
    assert config.DEFAULTS["sac"]["batch_size"] == 256  # defaults untouched


@pytest.mark.parametrize("overrides,msg", [
    (["sac.nope=1"], "unknown key 'sac.nope'"),
    (["nope=1"], "unknown key 'nope'"),
    (["sac.batch_size=abc"], "sac.batch_size = 'abc': expected int"),
    (["sac.batch_size=2.5"], "expected int"),
    (["sac.autotune=maybe"], "expected bool"),
    (["gamma"], "expected key=value"),
])
def test_config_errors_one_line(overrides, msg):
    with pytest.raises(config.ConfigError) as e:
        config.load_config(None, overrides)
    assert msg in str(e.value) and "\n" not in str(e.value)


def test_config_file_errors(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[sac]\ngamma = 'high'\n")
    with pytest.raises(config.ConfigError, match="sac.gamma"):
        config.load_config(f)
    f.write_text("[other]\nx = 1\n")
    with pytest.raises(config.ConfigError, match="unknown section"):
        config.load_config(f)
    f.write_text("[sac\n")
    with pytest.raises(config.ConfigError) as e:
        config.load_config(f)
    assert "\n" not in str(e.value)


def test_run_dir(tmp_path):
    cfg = config.load_config(None, [f"run.runs_dir={tmp_path}", "run.name=r1", "sac.seed=3"])
    d = config.run_dir(cfg)
    assert d == tmp_path / "r1" and (d / "checkpoints").is_dir()
    assert config.load_config(d / "config.toml") == cfg  # the resolved config reads back
    rev = json.loads((d / "run.json").read_text())["git_revision"]
    assert rev == "unknown" or len(rev) == 40
    cfg2 = config.load_config(None, [f"run.runs_dir={tmp_path}"])
    assert config.run_dir(cfg2, create=False).name.startswith("pendulum-s1-")


# ---- replay buffer, agent ----

def test_replay_buffer_wraps_and_roundtrips():
    rb = sac.ReplayBuffer(2, 1, 5, seed=1)
    assert rb.nbytes == 5 * (2 * 2 + 1 + 2) * 4
    for i in range(7):
        rb.add([[i, i]], [[i + 1, i + 1]], [[i / 10]], [float(i)], [i == 3])
    assert len(rb) == 5 and rb.pos == 2 and rb.full
    assert sorted(rb.rewards[:, 0]) == [2, 3, 4, 5, 6] and rb.dones[3, 0] == 1
    rb2 = sac.ReplayBuffer(2, 1, 5, seed=9)
    rb2.load_state_dict(rb.state_dict())
    a, b = rb.sample(16), rb2.sample(16)
    assert all(torch.equal(a[k], b[k]) for k in a)
    with pytest.raises(ValueError, match="capacity"):
        sac.ReplayBuffer(2, 1, 6).load_state_dict(rb.state_dict())


def test_agent_act_and_update():
    torch.manual_seed(0)
    cfg = dict(config.SAC_DEFAULTS, hidden=32)
    low, high = np.array([-2.0, 0.0]), np.array([2.0, 1.0])
    agent = sac.Agent(4, 2, low, high, cfg)
    obs = np.random.default_rng(0).normal(size=(100, 4)).astype(np.float32)
    for det in (False, True):
        a = agent.act(obs, deterministic=det)
        assert a.shape == (100, 2) and np.all(a >= low) and np.all(a <= high)
    assert agent.act(obs[0], deterministic=True).shape == (2,)
    assert np.array_equal(agent.act(obs, True), agent.act(obs, True))
    assert agent.target_entropy == -2.0
    batch = {"obs": torch.from_numpy(obs[:32]), "next_obs": torch.from_numpy(obs[32:64]),
             "actions": torch.zeros(32, 2), "rewards": torch.ones(32, 1), "dones": torch.zeros(32, 1)}
    q_before = agent.qf_target.weights[2].clone()
    l1 = agent.update(batch)
    assert "qf1_loss" in l1 and "actor_loss" not in l1  # policy_frequency 2: actor on even updates
    l2 = agent.update(batch)
    assert {"qf1_loss", "qf2_loss", "actor_loss", "alpha_loss", "alpha"} <= set(l2)
    assert agent.alpha != 1.0 and agent.n_updates == 2
    assert not torch.equal(q_before, agent.qf_target.weights[2])  # soft target update


def test_train_loop_skips_autoreset_transitions(tmp_path):
    """NEXT_STEP autoreset: the step after an episode's end only resets; no transition stored."""
    cfg = config.load_config(None, SMALL + ["sac.learning_starts=10000"])
    envs, agent, rb, st = _objects(cfg)
    episodes = []
    st = loop.train(envs, agent, rb, cfg["sac"], 420, st,
                   log=lambda r: episodes.append(r) if r["type"] == "episode" else None)
    assert st.env_steps == 420 and len(rb) == 420 and st.global_step == 211  # one reset step
    assert [e["length"] for e in episodes] == [200] * 2
    # stored transitions are consecutive: next_obs of one is obs of the next (same env)
    o, n = rb.obs[:420].reshape(-1, 2, 3), rb.next_obs[:420].reshape(-1, 2, 3)
    assert np.array_equal(n[:199], o[1:200]) and not np.array_equal(n[199], o[200])
    assert np.array_equal(n[200:209], o[201:210])
    envs.close()


# ---- checkpoints ----

def _all_tensors(agent, rb):
    sd = agent.state_dict()
    out = {}
    for k in ("actor", "qf", "qf_target"):
        out.update({f"{k}.{n}": v for n, v in sd[k].items()})
    for k in ("q_optimizer", "actor_optimizer", "a_optimizer"):
        for pid, s in sd[k]["state"].items():
            out.update({f"{k}.{pid}.{n}": v for n, v in s.items() if torch.is_tensor(v)})
    out["log_alpha"] = sd["log_alpha"]
    out["rb"] = torch.from_numpy(rb.obs[:len(rb)].copy())
    return out


@pytest.mark.parametrize("lag,schedule", [(0, "constant"), (1, "constant"), (1, "linear")])
def test_resume_is_bit_identical(tmp_path, lag, schedule):
    """Train 300 transitions, checkpoint, continue 200 more; a fresh process-like start that
    resumes from the checkpoint for the same 200 ends with the same bits everywhere (lockstep, and
    with the updates overlapping the env step: the checkpoint carries the pending updates and, with
    a decaying learning rate, the rates they run with)."""
    cfg = config.load_config(None, SMALL + ["sac.checkpoint_every=150", f"sac.update_lag={lag}",
                                            f"sac.lr_schedule={schedule}"])
    folder = tmp_path / "ck"
    envs, agent, rb, st = _objects(cfg)
    saved = []

    def save(s):
        if not saved:
            saved.append(checkpoint.save_checkpoint(folder, agent, rb, s, envs, cfg))
    st = loop.train(envs, agent, rb, cfg["sac"], 500, st, checkpoint=save)
    path, ck = checkpoint.load_latest(folder)
    assert path == saved[0] and ck["train"]["env_steps"] == 300
    assert ck["agent"]["n_updates"] == 100 - lag  # lag 1: step 150's update still pending
    assert ck["train"]["pending_updates"] == lag

    sac.seed_everything(12345)  # disturb every RNG: the checkpoint must restore them
    envs2 = training.make_pendulum_vec_env(cfg)
    agent2 = sac.Agent(3, 1, envs2.single_action_space.low, envs2.single_action_space.high, cfg["sac"])
    rb2 = sac.ReplayBuffer(3, 1, cfg["sac"]["buffer_size"], seed=77)
    st2 = loop.TrainState(99)
    assert checkpoint.restore(ck, agent2, rb2, st2, envs2) is True
    st2 = loop.train(envs2, agent2, rb2, cfg["sac"], 500, st2)
    assert st2.env_steps == st.env_steps == 500 and agent2.n_updates == agent.n_updates
    a, b = _all_tensors(agent, rb), _all_tensors(agent2, rb2)
    assert a.keys() == b.keys()
    diff = [k for k in a if not torch.equal(a[k], b[k])]
    assert diff == [], f"differ after resume: {diff[:5]}"
    assert agent.alpha == agent2.alpha
    assert np.array_equal(st.obs, st2.obs)
    envs.close()
    envs2.close()


def test_linear_lr_schedule():
    """linear: every rate falls from its configured value to lr_final_frac of it at total_steps;
    a bad schedule is refused when the agent is made."""
    cfg = config.load_config(None, SMALL + ["sac.lr_schedule=linear", "sac.lr_final_frac=0.1",
                                            "sac.policy_lr=2e-3", "sac.q_lr=1e-3"])
    sc = cfg["sac"]
    assert config.lr_scale(sc, 0, 400) == 1.0
    assert config.lr_scale(sc, 200, 400) == pytest.approx(0.55)
    assert config.lr_scale(sc, 400, 400) == pytest.approx(0.1)
    assert config.lr_scale(sc, 900, 400) == pytest.approx(0.1)  # past the end: held
    assert config.lr_scale({"lr_schedule": "constant"}, 300, 400) == 1.0
    envs, agent, rb, st = _objects(cfg)
    loop.train(envs, agent, rb, sc, 400, st)
    envs.close()
    rates = [g["lr"] for o in (agent.actor_optimizer, agent.q_optimizer, agent.a_optimizer)
             for g in o.param_groups]
    assert rates == pytest.approx([2e-4, 1e-4, 1e-4])  # the last step's updates: 400 of 400
    for bad in (["sac.lr_schedule=cosine"], ["sac.lr_schedule=linear", "sac.lr_final_frac=2"]):
        bad_cfg = config.load_config(None, SMALL + bad)
        with pytest.raises(ValueError, match="lr_"):
            sac.Agent(3, 1, -np.ones(1), np.ones(1), bad_cfg["sac"])


def test_action_prior_l2_pulls_the_actor_to_the_middle():
    """sac.action_prior_l2: with a critic that is indifferent to the action (a constant
    reward, the same batch), the actor's deterministic action, off the middle at the start, goes
    to the middle of the range with the pull and stays off it without; a negative one is refused."""
    low, high = np.array([-3.0, 0.0]), np.array([1.0, 1.0])   # middle -1 and 0.5
    obs = np.random.default_rng(0).normal(size=(64, 4)).astype(np.float32)
    batch = {"obs": torch.from_numpy(obs), "next_obs": torch.from_numpy(obs), "actions": torch.zeros(64, 2),
             "rewards": torch.ones(64, 1), "dones": torch.zeros(64, 1)}
    off = {}
    for coef in (0.0, 1.0):
        torch.manual_seed(3)
        agent = sac.Agent(4, 2, low, high, dict(config.SAC_DEFAULTS, hidden=32, action_prior_l2=coef, policy_lr=1e-3,
                                                autotune=False, alpha=1e-4))  # the entropy's own pull: off
        with torch.no_grad():
            agent.actor.fc_mean.bias.copy_(torch.tensor([1.0, -1.0]))  # tanh(+-1): 76 % of the way out
        for _ in range(400):
            agent.update(batch)
        a = agent.act(obs, deterministic=True)
        off[coef] = float(np.abs((a - (high + low) / 2) / ((high - low) / 2)).mean())
    assert off[1.0] < 0.1 < 0.5 < off[0.0], off
    with pytest.raises(ValueError, match="action_prior_l2"):
        sac.Agent(4, 2, low, high, dict(config.SAC_DEFAULTS, action_prior_l2=-1.0))


def _updates_seen_by_actor(lag: int, ups: int = 2):
    """Train Pendulum (2 envs) and record, at every action the actor chooses, how many updates its
    weights have had; also the final tensors."""
    cfg = config.load_config(None, SMALL + [f"sac.update_lag={lag}", f"sac.updates_per_step={ups}"])
    envs, agent, rb, st = _objects(cfg)
    seen, act = [], agent.act
    agent.act = lambda o, deterministic=False: (seen.append(agent.n_updates), act(o, deterministic))[1]
    st = loop.train(envs, agent, rb, cfg["sac"], 300, st)
    envs.close()
    return seen, agent, rb, st


def test_update_lag_schedule_and_determinism():
    """update_lag 0: the actor at vector step k has the updates of steps < k; 1: of steps < k - 1
    (one vector step behind), the same number of updates in all; each schedule is deterministic."""
    ups, warm_steps = 2, 100 // 2  # learning_starts 100 transitions = 50 vector steps of 2 envs
    seen0, a0, rb0, st0 = _updates_seen_by_actor(0, ups)
    seen1, a1, rb1, st1 = _updates_seen_by_actor(1, ups)
    # the actor's first action is at vector step 50 (the warm-up's 100 transitions are random);
    # the updates start after that step's transitions
    assert seen0 == [ups * k for k in range(len(seen0))]
    assert seen1 == [0] + [ups * k for k in range(len(seen1) - 1)]
    assert len(seen0) == len(seen1) == 150 - warm_steps
    assert a0.n_updates == a1.n_updates == ups * (150 - warm_steps)  # lag 1 runs its last updates at the end
    assert st0.pending_updates == st1.pending_updates == 0
    _, a1b, rb1b, _ = _updates_seen_by_actor(1, ups)
    x, y = _all_tensors(a1, rb1), _all_tensors(a1b, rb1b)
    assert all(torch.equal(x[k], y[k]) for k in x)  # bit for bit from the seed
    z = _all_tensors(a0, rb0)
    assert not torch.equal(x["actor.fc1.weight"], z["actor.fc1.weight"])  # a different schedule


def test_old_checkpoint_refused_clearly():
    cfg = config.load_config(None, SMALL)
    agent = sac.Agent(3, 1, -np.ones(1), np.ones(1), cfg["sac"])
    sd = agent.state_dict()
    old = {k: v for k, v in sd.items() if k not in ("qf", "qf_target")}
    with pytest.raises(ValueError, match="before the twin critic network"):
        agent.load_state_dict({**old, "qf1": {}, "qf2": {}})


def test_checkpoint_rotation_and_fallback(tmp_path):
    cfg = config.load_config(None, SMALL)
    envs, agent, rb, st = _objects(cfg)
    for steps in (10, 20, 30):
        st.env_steps = steps
        checkpoint.save_checkpoint(tmp_path, agent, rb, st, keep=2)
    names = [p.name for p in checkpoint.list_checkpoints(tmp_path)]
    assert names == ["ckpt_000000000020.pt", "ckpt_000000000030.pt"]
    (tmp_path / ".ckpt_000000000040.pt.tmp.1").write_bytes(b"partial")  # a killed writer's
    (tmp_path / "ckpt_000000000030.pt").write_bytes(b"garbage")  # damage the newest
    path, ck = checkpoint.load_latest(tmp_path)
    assert path.name == "ckpt_000000000020.pt" and ck["train"]["env_steps"] == 20
    st.env_steps = 50
    checkpoint.save_checkpoint(tmp_path, agent, rb, st, keep=2)
    assert not list(tmp_path.glob(".ckpt_*"))  # the stray temp file is cleaned up
    envs.close()


def _train_child(args):
    os.environ["OMP_NUM_THREADS"] = "1"
    sys.stdout = open(os.devnull, "w")
    os._exit(training.main(args))


def test_kill9_then_resume(tmp_path):
    """A training process (forked from this one: torch is already imported) checkpointing every
    20 vector steps is SIGKILLed at a random moment; the run folder's newest checkpoint loads and
    the run continues from it (resumed in this process)."""
    import multiprocessing
    torch.optim.Adam([torch.zeros(1, requires_grad=True)])  # its one-off import, before the fork
    runs = tmp_path / "runs"
    args = ["--no-progress", "--set", f"run.runs_dir={runs}", "--set", "run.name=k",
            "--set", "run.total_steps=100000", "--set", "sac.checkpoint_every=20",
            "--set", "run.keep_checkpoints=2", *[x for s in SMALL for x in ("--set", s)]]
    proc = multiprocessing.get_context("fork").Process(target=_train_child, args=(args,))
    proc.start()
    folder = runs / "k" / "checkpoints"
    t_end = time.time() + 60
    try:
        # wait for a checkpoint past the warm-up (names carry the transition count)
        while not [p for p in checkpoint.list_checkpoints(folder) if int(p.stem[5:]) > 120]:
            assert proc.exitcode is None, f"training exited with {proc.exitcode}"
            assert time.time() < t_end, "no checkpoint written"
            time.sleep(0.01)
        time.sleep(random.uniform(0.0, 1.0))
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.join()
    assert proc.exitcode == -signal.SIGKILL
    path, ck = checkpoint.load_latest(folder)
    assert path is not None and path == checkpoint.list_checkpoints(folder)[-1]
    done = ck["train"]["env_steps"]
    assert done > 100  # past the warm-up: the networks have been updated
    cfg = config.load_config(runs / "k" / "config.toml", [f"run.total_steps={done + 60}"])
    s = training.run_training(cfg, training.make_pendulum_vec_env)
    assert s["resumed_from"] == str(path) and s["env_steps"] == done + 60
    log = [json.loads(line) for line in open(runs / "k" / "log.jsonl")]  # every line parses
    assert any(r["type"] == "resume" and r["exact_env_state"] for r in log)
    _, ck2 = checkpoint.load_latest(folder)
    assert ck2["train"]["env_steps"] == done + 60


def test_kill9_resume_ends_identical_to_an_uninterrupted_run_with_overlap(tmp_path):
    """update_lag 1 (the updates overlapping the env step): a training SIGKILLed after a checkpoint
    and resumed from it ends with exactly the tensors of the same run never interrupted."""
    import multiprocessing
    torch.optim.Adam([torch.zeros(1, requires_grad=True)])
    runs, total = tmp_path / "runs", 900
    sets = [*SMALL, "sac.update_lag=1", "sac.checkpoint_every=20", "run.keep_checkpoints=2", f"run.runs_dir={runs}"]
    args = ["--no-progress", "--set", "run.name=killed", "--set", f"run.total_steps={total}",
            *[x for s in sets for x in ("--set", s)]]
    proc = multiprocessing.get_context("fork").Process(target=_train_child, args=(args,))
    proc.start()
    folder = runs / "killed" / "checkpoints"
    t_end = time.time() + 60
    try:
        while not [p for p in checkpoint.list_checkpoints(folder) if 200 < int(p.stem[5:]) < total]:
            assert proc.exitcode is None, f"training exited with {proc.exitcode} before the kill"
            assert time.time() < t_end, "no checkpoint written"
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.join()
    _, ck = checkpoint.load_latest(folder)
    assert 200 < ck["train"]["env_steps"] < total
    cfg = config.load_config(runs / "killed" / "config.toml")
    resumed = training.run_training(cfg, training.make_pendulum_vec_env)
    assert resumed["resumed_from"] and resumed["env_steps"] == total
    whole = training.run_training(config.load_config(None, [*sets, "run.name=whole", f"run.total_steps={total}"]),
                             training.make_pendulum_vec_env)
    assert whole["resumed_from"] is None and whole["updates"] == resumed["updates"]
    a = {k: v for k, v in whole["agent"].state_dict().items() if k in ("actor", "qf", "qf_target")}
    b = {k: v for k, v in resumed["agent"].state_dict().items() if k in ("actor", "qf", "qf_target")}
    for k in a:
        for name in a[k]:
            assert torch.equal(a[k][name], b[k][name]), f"{k}.{name} differs after kill -9 and resume"


def test_train_loop_same_step_autoreset():
    """SAME_STEP autoreset: every step is a transition; at an episode's end next_obs is the final
    observation (infos["final_obs"]), not the reset one."""
    cfg = config.load_config(None, SMALL + ["sac.learning_starts=10000"])
    envs = gym.vector.SyncVectorEnv([training.pendulum_env_fn() for _ in range(2)],
                                    autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    agent = sac.Agent(3, 1, envs.single_action_space.low, envs.single_action_space.high, cfg["sac"])
    rb = sac.ReplayBuffer(3, 1, 1000)
    st = loop.train(envs, agent, rb, cfg["sac"], 420, loop.TrainState(1))
    assert st.env_steps == 420 and st.global_step == 210 and len(rb) == 420
    o, n = rb.obs[:420].reshape(-1, 2, 3), rb.next_obs[:420].reshape(-1, 2, 3)
    assert np.array_equal(n[:199], o[1:200]) and not np.array_equal(n[199], o[200])
    # a valid Pendulum observation (cos, sin, theta_dot)
    assert np.allclose(n[199][:, 0] ** 2 + n[199][:, 1] ** 2, 1.0, atol=1e-5)
    envs.close()
