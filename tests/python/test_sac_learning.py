"""SAC learns: the trainer's own Agent and train loop (python/wakesteer/rl/sac.py), on a task small enough for the
default suite.

The task is a one-dimensional steering problem, s' = clip(s + 0.3 a, -1.5, 1.5), s0 ~ U(-1, 1), ten
steps, reward -|s| of the state a step starts from. The reward a step pays does not depend on its action:
an action pays only through the next state, so only the critic's bootstrapped target (r + gamma (min Q' -
alpha log pi')) can tell the actions apart, and only an actor that follows dQ/da can use that. Holding
a = 0 returns about -5.0, the untrained policy about -5.6, the optimum (straight to 0 at full rate) -0.83.
Pendulum-v1 (python/wakesteer/bench/sac_pendulum.py) is the fuller check; it needs about 15 k updates of the
256-unit networks, minutes on this 2-core machine, and stays a benchmark.

Two checks:
  * end to end (loop.train, autotuned alpha, 3200 transitions, 769 updates): the deterministic policy's
    mean return passes -1.5 (measured -0.98 / -1.07 / -1.10 on seeds 1 / 2 / 3);
  * the critic alone (the actor held, alpha fixed at 0.5 so that the entropy term weighs, 1500 updates on
    random play): Q(s, mu(s)) is the policy's soft value by Monte Carlo within 0.8 for s in [-1, 1]
    (measured worst 0.32 / 0.45 / 0.50 on seeds 1 / 2 / 3; the values are -0.3 ... -13).

Shown to fail, each with python/wakesteer/rl/sac.py broken on purpose (seed 1, not committed):
  * the target from the online critic, its gradient flowing (no no_grad): critic worst 5.4 (return -1.60);
  * the target's entropy term with the wrong sign (+ alpha log pi'): critic worst 2.6;
  * the target without its bootstrap (r only): critic worst 11.7, return -4.76;
  * the actor's action detached from the critic (Q(s, pi.detach())): return -5.42;
  * the actor's entropy term with the wrong sign (- alpha log pi): return -2.26 (alpha runs to 10).
Wall time: 15-40 s for the file on this 2-core machine under load.
"""
import time

import numpy as np
import pytest

torch = pytest.importorskip("torch")
gym = pytest.importorskip("gymnasium")

from wakesteer.rl import config, loop, sac  # noqa: E402

STEP_GAIN = 0.3
HORIZON = 10
OPTIMUM_RETURN = -0.83      # E over s0 of sum_k max(|s0| - 0.3 k, 0), k = 0 .. 9
HOLD_RETURN = -5.0          # a = 0: ten times E|s0|
LEARNED_RETURN = -1.5       # the bar of a working SAC (measured -0.98 ... -1.10 on seeds 1-3)
SETTINGS = ["sac.hidden=32", "sac.batch_size=64", "sac.learning_starts=400", "sac.buffer_size=10000",
            "sac.policy_lr=3e-3", "sac.q_lr=3e-3", "sac.gamma=0.9", "sac.alpha_init=0.1", "run.num_envs=4",
            "sac.checkpoint_every=0", "sac.eval_every=0", "sac.log_every=0"]
TRANSITIONS = 3200
CRITIC_UPDATES = 1500
CRITIC_BOUND = 0.8          # max |Q - Q_mc| over s in [-1, 1] (measured 0.32 ... 0.50)


class Steer(gym.Env):
    """s' = clip(s + 0.3 a, -1.5, 1.5); reward -|s| of the state the step starts from."""

    observation_space = gym.spaces.Box(-1.5, 1.5, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.s, self.t = float(self.np_random.uniform(-1.0, 1.0)), 0
        return np.array([self.s], np.float32), {}

    def step(self, action):
        reward = -abs(self.s)
        a = float(np.clip(action[0], -1.0, 1.0))
        self.s = float(np.clip(self.s + STEP_GAIN * a, -1.5, 1.5))
        self.t += 1
        return np.array([self.s], np.float32), reward, False, self.t >= HORIZON, {}


def _mean_return(policy, episodes=50):
    env, total = Steer(), 0.0
    for ep in range(episodes):
        obs, _ = env.reset(seed=1000 + ep)
        done = False
        while not done:
            obs, r, term, trunc, _ = env.step(policy(obs))
            total += r
            done = term or trunc
    return total / episodes


def _soft_q_monte_carlo(agent, states, rollouts=32, steps=60):
    """The soft value the critic should hold, by Monte Carlo: Q(s, mu(s)) = sum_t gamma^t r_t - alpha
    sum_{t>=1} gamma^t log pi(a_t | s_t) with a_0 = mu(s) (the deterministic action) and pi after it, the
    episodes continued past the time limit (a truncation is not an end: the target bootstraps over it).
    steps 60: gamma^60 < 2e-3 of the tail is left out."""
    gamma = float(agent.cfg["gamma"])
    s = np.repeat(np.asarray(states, np.float64), rollouts)
    with torch.no_grad():
        a = agent.actor.deterministic(torch.as_tensor(s[:, None], dtype=torch.float32)).numpy()[:, 0]
        total = np.zeros_like(s)
        for t in range(steps):
            total += gamma ** t * -np.abs(s)
            s = np.clip(s + STEP_GAIN * np.clip(a, -1.0, 1.0), -1.5, 1.5)
            pi, logp, _ = agent.actor.get_action(torch.as_tensor(s[:, None], dtype=torch.float32))
            a = pi.numpy()[:, 0]
            total -= gamma ** (t + 1) * agent.alpha * logp.numpy()[:, 0]
    return total.reshape(len(states), rollouts).mean(axis=1)


def _critic_q(agent, states):
    x = torch.as_tensor(np.asarray(states, np.float32)[:, None])
    with torch.no_grad():
        return agent.qf.q_min(x, agent.actor.deterministic(x)).numpy()[:, 0]


def test_the_task_needs_learning():
    """The thresholds sit where they should: holding and random play are far below the bar, the
    optimal controller above it."""
    rng = np.random.default_rng(0)
    assert _mean_return(lambda o: np.zeros(1)) == pytest.approx(HOLD_RETURN, abs=0.75)  # 50 starts
    assert _mean_return(lambda o: rng.uniform(-1, 1, 1)) < LEARNED_RETURN - 3.0
    optimal = _mean_return(lambda o: np.array([np.clip(-o[0] / STEP_GAIN, -1.0, 1.0)]))
    assert optimal == pytest.approx(OPTIMUM_RETURN, abs=0.15) and optimal > LEARNED_RETURN + 0.4


def test_sac_learns_to_steer():
    seed = 1
    torch.set_num_threads(1)
    cfg = config.load_config(None, [f"sac.seed={seed}", f"run.total_steps={TRANSITIONS}", *SETTINGS])
    sc = cfg["sac"]
    sac.seed_everything(sc["seed"])
    envs = gym.vector.SyncVectorEnv([Steer for _ in range(cfg["run"]["num_envs"])])
    agent = sac.Agent(1, 1, envs.single_action_space.low, envs.single_action_space.high, sc)
    rb = sac.ReplayBuffer(1, 1, sc["buffer_size"], seed=sc["seed"])
    before = _mean_return(lambda o: agent.act(o, deterministic=True))
    t0 = time.perf_counter()
    loop.train(envs, agent, rb, sc, TRANSITIONS)
    wall_s = time.perf_counter() - t0
    after = _mean_return(lambda o: agent.act(o, deterministic=True))
    print(f"SAC on the steering task, seed {seed}: mean return {before:.3f} untrained, {after:.3f} after "
          f"{agent.n_updates} updates ({wall_s:.1f} s; hold {HOLD_RETURN}, optimum {OPTIMUM_RETURN}); "
          f"alpha {agent.alpha:.4f}")
    assert before < LEARNED_RETURN - 2.0
    assert after > LEARNED_RETURN, f"SAC did not learn: mean return {after:.3f} (bar {LEARNED_RETURN})"


def test_critic_learns_the_soft_value():
    """The critic alone (the actor held: policy_frequency beyond the run), alpha fixed at 0.2 so that
    the entropy term weighs: after its updates on uniformly random play, Q(s, mu(s)) is the policy's soft
    value by Monte Carlo. This is what tells a wrong target (its sign of the entropy term, its gradient,
    its bootstrap) apart from a right one."""
    torch.set_num_threads(1)
    cfg = config.load_config(None, [*SETTINGS, "sac.autotune=false", "sac.alpha=0.5", "sac.tau=0.2",
                                    f"sac.policy_frequency={10**9}"])
    sc = cfg["sac"]
    sac.seed_everything(sc["seed"])
    agent = sac.Agent(1, 1, Steer.action_space.low, Steer.action_space.high, sc)
    rb = sac.ReplayBuffer(1, 1, sc["buffer_size"], seed=sc["seed"])
    env, rng = Steer(), np.random.default_rng(5)
    obs, _ = env.reset(seed=5)
    for _ in range(4000):
        a = rng.uniform(-1.0, 1.0, 1).astype(np.float32)
        nxt, r, term, trunc, _ = env.step(a)
        rb.add(obs, nxt, a, r, term)
        obs = env.reset()[0] if term or trunc else nxt
    actor_before = [p.detach().clone() for p in agent.actor.parameters()]
    t0 = time.perf_counter()
    for _ in range(CRITIC_UPDATES):
        agent.update(rb.sample(int(sc["batch_size"])))
    wall_s = time.perf_counter() - t0
    assert all(torch.equal(a, b) for a, b in zip(actor_before, agent.actor.parameters()))
    states = np.linspace(-1.0, 1.0, 11)
    q_mc, q_critic = _soft_q_monte_carlo(agent, states, rollouts=256), _critic_q(agent, states)
    err = np.abs(q_critic - q_mc)
    print(f"critic after {CRITIC_UPDATES} updates ({wall_s:.1f} s): soft Q by Monte Carlo",
          np.round(q_mc, 2).tolist(), "critic", np.round(q_critic, 2).tolist(),
          f"max |diff| {err.max():.3f}, mean diff {np.mean(q_critic - q_mc):+.3f}")
    assert err.max() <= CRITIC_BOUND, f"the critic is not the soft value: max |Q - Q_mc| {err.max():.3f}"
