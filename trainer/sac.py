"""Soft Actor-Critic (continuous actions), after CleanRL's sac_continuous_action.py.

Parts, each usable alone:
  * `Actor`, `TwinSoftQNetwork`: CleanRL's networks (2 x 256 ReLU; tanh-squashed Gaussian actor;
    the twin critics as one network of stacked weights).
  * `ReplayBuffer`: preallocated numpy arrays; `nbytes` is its whole memory (allocated up front).
  * `Agent`: actor, twin critics + targets, optimisers, automatic entropy tuning;
    `act(obs, deterministic)` and `update(batch) -> losses`, no environment inside.
  * `train(...)`: a generic loop over any Gymnasium vector env (NEXT_STEP or SAME_STEP autoreset),
    with random warm-up, ``updates_per_step`` gradient updates per vector step, optionally run while
    the envs step (``update_lag`` 1), JSON-line logs and checkpoints (see checkpoint.py).

Defaults are CleanRL's except q_lr (3e-4, the paper's) — see config.SAC_DEFAULTS.
"""
from __future__ import annotations

import json
import random
import time
from typing import Any, Callable, Optional

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from .loop import WALL_EVERY_STEPS, JsonLogger, _progress_bar, _run_updates, _Stepper, _store_step  # noqa: F401

LOG_STD_MAX = 2.0
LOG_STD_MIN = -5.0


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % (2**32))
    torch.manual_seed(seed)


class TwinSoftQNetwork(nn.Module):
    """SAC's twin critics Q1, Q2 as one network: each is CleanRL's SoftQNetwork ((obs, a) -> 256 ->
    256 -> 1, ReLU), their weights stacked on a leading axis of 2 so that a layer of both is one
    batched matmul (torch.baddbmm). The arithmetic is that of two networks; what it saves is half
    the operator calls, the Python between them and their intermediate tensors.
    Each critic starts from nn.Linear's own initialisation, drawn in the order two SoftQNetworks
    would draw it. forward(obs, a) -> (2, B, 1): Q1 and Q2."""

    N_CRITICS = 2

    def __init__(self, obs_dim: int, act_dim: int, hidden: int = 256):
        super().__init__()
        sizes = [obs_dim + act_dim, hidden, hidden, 1]
        nets = [[nn.Linear(i, o) for i, o in zip(sizes[:-1], sizes[1:])] for _ in range(self.N_CRITICS)]
        self.weights = nn.ParameterList()  # layer l: (2, in, out), i.e. each critic's weight transposed
        self.biases = nn.ParameterList()   # layer l: (2, 1, out)
        for layer in range(len(sizes) - 1):
            self.weights.append(nn.Parameter(torch.stack([n[layer].weight.detach().t() for n in nets]).contiguous()))
            self.biases.append(nn.Parameter(torch.stack([n[layer].bias.detach()[None] for n in nets]).contiguous()))

    def forward(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        h = torch.cat([x, a], 1).unsqueeze(0).expand(self.N_CRITICS, -1, -1)
        last = len(self.weights) - 1
        for layer, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = torch.baddbmm(b, h, w)
            if layer < last:
                h = F.relu(h)
        return h

    def q_min(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """min(Q1, Q2), (B, 1): the clipped double-Q value."""
        q = self(x, a)
        return torch.min(q[0], q[1])


class Actor(nn.Module):
    """CleanRL's actor. Layer names (fc1, fc2, fc_mean, fc_logstd) are what export.py reads."""

    def __init__(self, obs_dim: int, act_dim: int, action_low, action_high, hidden: int = 256):
        super().__init__()
        self.fc1 = nn.Linear(obs_dim, hidden)
        self.fc2 = nn.Linear(hidden, hidden)
        self.fc_mean = nn.Linear(hidden, act_dim)
        self.fc_logstd = nn.Linear(hidden, act_dim)
        low = torch.as_tensor(np.asarray(action_low, dtype=np.float32).reshape(act_dim))
        high = torch.as_tensor(np.asarray(action_high, dtype=np.float32).reshape(act_dim))
        self.register_buffer("action_scale", (high - low) / 2.0)
        self.register_buffer("action_bias", (high + low) / 2.0)

    def forward(self, x: torch.Tensor):
        x = F.relu(self.fc1(x))
        x = F.relu(self.fc2(x))
        mean = self.fc_mean(x)
        log_std = torch.tanh(self.fc_logstd(x))
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1)
        return mean, log_std

    def get_action(self, x: torch.Tensor):
        """(sampled action, its log-prob, deterministic mean action), all scaled to the bounds."""
        mean, log_std = self(x)
        std = log_std.exp()
        normal = torch.distributions.Normal(mean, std)
        x_t = normal.rsample()
        y_t = torch.tanh(x_t)
        action = y_t * self.action_scale + self.action_bias
        log_prob = normal.log_prob(x_t)
        log_prob = log_prob - torch.log(self.action_scale * (1 - y_t.pow(2)) + 1e-6)
        log_prob = log_prob.sum(1, keepdim=True)
        mean_action = torch.tanh(mean) * self.action_scale + self.action_bias
        return action, log_prob, mean_action

    def deterministic(self, x: torch.Tensor) -> torch.Tensor:
        mean, _ = self(x)
        return torch.tanh(mean) * self.action_scale + self.action_bias


class ReplayBuffer:
    """Circular buffer of transitions in preallocated float32 arrays.

    Memory: capacity x (2 obs_dim + act_dim + 2) x 4 bytes (`nbytes`), allocated at construction
    (np.zeros: the OS commits pages as they are first written). 1e6 transitions of the 3-turbine
    farm (obs 9, act 3) is 92 MB; of Pendulum (obs 3, act 1) 36 MB.
    `done` stores terminations only (a truncation is not an end of the MDP)."""

    def __init__(self, obs_dim: int, act_dim: int, capacity: int, seed: int = 0):
        self.obs_dim, self.act_dim, self.capacity = int(obs_dim), int(act_dim), int(capacity)
        self.obs = np.zeros((self.capacity, self.obs_dim), np.float32)
        self.next_obs = np.zeros((self.capacity, self.obs_dim), np.float32)
        self.actions = np.zeros((self.capacity, self.act_dim), np.float32)
        self.rewards = np.zeros((self.capacity, 1), np.float32)
        self.dones = np.zeros((self.capacity, 1), np.float32)
        self.pos = 0
        self.full = False
        self.rng = np.random.Generator(np.random.PCG64(seed))

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.obs, self.next_obs, self.actions, self.rewards, self.dones))

    def __len__(self) -> int:
        return self.capacity if self.full else self.pos

    def add(self, obs, next_obs, actions, rewards, dones) -> None:
        obs = np.asarray(obs, np.float32).reshape(-1, self.obs_dim)
        n = obs.shape[0]
        idx = (self.pos + np.arange(n)) % self.capacity
        self.obs[idx] = obs
        self.next_obs[idx] = np.asarray(next_obs, np.float32).reshape(n, self.obs_dim)
        self.actions[idx] = np.asarray(actions, np.float32).reshape(n, self.act_dim)
        self.rewards[idx, 0] = np.asarray(rewards, np.float32).reshape(n)
        self.dones[idx, 0] = np.asarray(dones, np.float32).reshape(n)
        if self.pos + n >= self.capacity:
            self.full = True
        self.pos = int((self.pos + n) % self.capacity)

    def sample(self, batch_size: int, device="cpu") -> dict:
        idx = self.rng.integers(0, len(self), size=batch_size)
        def t(a):
            return torch.from_numpy(a[idx]).to(device)
        return {"obs": t(self.obs), "next_obs": t(self.next_obs), "actions": t(self.actions),
                "rewards": t(self.rewards), "dones": t(self.dones)}

    def state_dict(self) -> dict:
        n = len(self)
        return {"obs_dim": self.obs_dim, "act_dim": self.act_dim, "capacity": self.capacity,
                "pos": self.pos, "full": self.full, "rng": self.rng.bit_generator.state,
                "obs": self.obs[:n].copy(), "next_obs": self.next_obs[:n].copy(),
                "actions": self.actions[:n].copy(), "rewards": self.rewards[:n].copy(),
                "dones": self.dones[:n].copy()}

    def load_state_dict(self, s: dict) -> None:
        if (s["obs_dim"], s["act_dim"]) != (self.obs_dim, self.act_dim):
            raise ValueError("replay buffer: checkpoint dims differ from the agent's")
        if s["capacity"] != self.capacity:
            raise ValueError(f"replay buffer: checkpoint capacity {s['capacity']} != {self.capacity}")
        n = s["obs"].shape[0]
        for k in ("obs", "next_obs", "actions", "rewards", "dones"):
            getattr(self, k)[:n] = s[k]
        self.pos, self.full = int(s["pos"]), bool(s["full"])
        self.rng.bit_generator.state = s["rng"]


def _adam(params, lr: float) -> torch.optim.Optimizer:
    """Adam, fused (one kernel for all parameters) where this torch has it on the CPU."""
    params = list(params)
    try:
        return torch.optim.Adam(params, lr=lr, fused=True)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(params, lr=lr)


class Agent:
    """SAC's learner. `cfg` is the [sac] section (config.SAC_DEFAULTS)."""

    def __init__(self, obs_dim: int, act_dim: int, action_low, action_high, cfg: dict,
                 device: str = "cpu"):
        self.cfg = dict(cfg)
        lr_scale(self.cfg, 0, 1)  # a bad schedule is refused here, not mid-run
        if not 0.0 <= float(self.cfg.get("action_prior_l2", 0.0)) < float("inf"):
            raise ValueError(f"sac.action_prior_l2 = {self.cfg['action_prior_l2']!r}: a finite value >= 0")
        self.device = torch.device(device)
        self.obs_dim, self.act_dim = int(obs_dim), int(act_dim)
        h = int(cfg["hidden"])
        self.actor = Actor(obs_dim, act_dim, action_low, action_high, h).to(self.device)
        self.qf = TwinSoftQNetwork(obs_dim, act_dim, h).to(self.device)
        self.qf_target = TwinSoftQNetwork(obs_dim, act_dim, h).to(self.device)
        self.qf_target.load_state_dict(self.qf.state_dict())
        self.qf_target.requires_grad_(False)
        self.q_optimizer = _adam(self.qf.parameters(), cfg["q_lr"])
        self.actor_optimizer = _adam(self.actor.parameters(), cfg["policy_lr"])
        self.autotune = bool(cfg["autotune"])
        self.target_entropy = -float(act_dim)
        self.log_alpha = torch.zeros(1, requires_grad=True, device=self.device)
        if self.autotune:
            with torch.no_grad():
                self.log_alpha.fill_(float(np.log(float(cfg.get("alpha_init", 1.0)))))
            self.alpha = float(self.log_alpha.exp().item())
        else:
            self.alpha = float(cfg["alpha"])
            with torch.no_grad():
                self.log_alpha.fill_(float(np.log(self.alpha)))
        self.a_optimizer = _adam([self.log_alpha], cfg["q_lr"])
        self.n_updates = 0  # gradient steps of the critics so far

    def set_lr_scale(self, scale: float) -> None:
        """Every optimiser's rate = its configured rate x scale (the [sac] lr_schedule)."""
        for opt, key in ((self.q_optimizer, "q_lr"), (self.actor_optimizer, "policy_lr"),
                         (self.a_optimizer, "q_lr")):
            for group in opt.param_groups:
                group["lr"] = float(self.cfg[key]) * float(scale)

    @torch.no_grad()
    def act(self, obs, deterministic: bool = False) -> np.ndarray:
        """Actions for a batch (or a single) observation, in the env's action bounds."""
        x = torch.as_tensor(np.asarray(obs, np.float32), device=self.device)
        single = x.dim() == 1
        if single:
            x = x.unsqueeze(0)
        if deterministic:
            a = self.actor.deterministic(x)
        else:
            a, _, _ = self.actor.get_action(x)
        a = a.cpu().numpy()
        return a[0] if single else a

    def update(self, batch: dict) -> dict:
        """One CleanRL SAC step on a batch (dict of tensors: obs, actions, rewards, next_obs,
        dones). The actor (and alpha) update every `policy_frequency` critic updates, that many
        times (TD3-style delayed, compensated); targets every `target_network_frequency`."""
        cfg = self.cfg
        gamma, tau = float(cfg["gamma"]), float(cfg["tau"])
        obs, actions = batch["obs"], batch["actions"]
        rewards, next_obs, dones = batch["rewards"].view(-1), batch["next_obs"], batch["dones"].view(-1)
        with torch.no_grad():
            next_a, next_logp, _ = self.actor.get_action(next_obs)
            min_q_next = self.qf_target.q_min(next_obs, next_a) - self.alpha * next_logp
            next_q = rewards + (1 - dones) * gamma * min_q_next.view(-1)
        q = self.qf(obs, actions).view(TwinSoftQNetwork.N_CRITICS, -1)
        qf1_loss = F.mse_loss(q[0], next_q)
        qf2_loss = F.mse_loss(q[1], next_q)
        qf_loss = qf1_loss + qf2_loss
        self.q_optimizer.zero_grad()
        qf_loss.backward()
        self.q_optimizer.step()
        self.n_updates += 1
        q_mean = q.detach().mean(dim=1)
        stats = [qf1_loss.detach(), qf2_loss.detach(), q_mean[0], q_mean[1]]

        pf = int(cfg["policy_frequency"])
        prior_l2 = float(cfg.get("action_prior_l2", 0.0))
        actor_stats = []
        if self.n_updates % pf == 0:
            # The actor's loss needs dQ/da, not dQ/dtheta_Q: the critics' weights are left out of
            # its backward pass (the same actor gradient, a third less work through the critics).
            self.qf.requires_grad_(False)
            try:
                for _ in range(pf):
                    pi, logp, mean_pi = self.actor.get_action(obs)
                    actor_loss = ((self.alpha * logp) - self.qf.q_min(obs, pi)).mean()
                    if prior_l2 > 0.0:
                        # Where Q is flat in an action direction the critic's noise moves the policy
                        # at random; this term's gradient is exact and holds it at the range's middle
                        # unless Q pays more (without it the correction action drifted by 2 m/s, 2 deg)
                        unit = (mean_pi - self.actor.action_bias) / self.actor.action_scale
                        actor_loss = actor_loss + prior_l2 * unit.pow(2).sum(1).mean()
                    self.actor_optimizer.zero_grad()
                    actor_loss.backward()
                    self.actor_optimizer.step()
                    actor_stats = [actor_loss.detach()]
                    if self.autotune:
                        with torch.no_grad():
                            _, logp, _ = self.actor.get_action(obs)
                        alpha_loss = (-self.log_alpha.exp() * (logp + self.target_entropy)).mean()
                        self.a_optimizer.zero_grad()
                        alpha_loss.backward()
                        self.a_optimizer.step()
                        self.alpha = float(self.log_alpha.exp().item())
                        actor_stats.append(alpha_loss.detach())
            finally:
                self.qf.requires_grad_(True)
        if self.n_updates % int(cfg["target_network_frequency"]) == 0:
            with torch.no_grad():
                for p, tp in zip(self.qf.parameters(), self.qf_target.parameters()):
                    tp.copy_(tau * p + (1 - tau) * tp)
        values = torch.stack(stats + actor_stats).tolist()  # one conversion, not one .item() a value
        out = dict(zip(("qf1_loss", "qf2_loss", "qf1_values", "qf2_values", "actor_loss", "alpha_loss"), values))
        out["alpha"] = self.alpha
        return out

    # ---- state for checkpoints ----
    def state_dict(self) -> dict:
        return {"actor": self.actor.state_dict(), "qf": self.qf.state_dict(),
                "qf_target": self.qf_target.state_dict(),
                "q_optimizer": self.q_optimizer.state_dict(),
                "actor_optimizer": self.actor_optimizer.state_dict(),
                "log_alpha": self.log_alpha.detach().clone(),
                "a_optimizer": self.a_optimizer.state_dict(), "alpha": self.alpha,
                "n_updates": self.n_updates,
                "dims": [self.obs_dim, self.act_dim], "cfg": self.cfg}

    def load_state_dict(self, s: dict) -> None:
        if "qf" not in s:
            raise ValueError("checkpoint: its critics are two networks (qf1, qf2), from before the twin "
                             "critic network; this trainer cannot resume it: start the run anew")
        for k in ("actor", "qf", "qf_target"):
            getattr(self, k).load_state_dict(s[k])
        self.q_optimizer.load_state_dict(s["q_optimizer"])
        self.actor_optimizer.load_state_dict(s["actor_optimizer"])
        with torch.no_grad():
            self.log_alpha.copy_(s["log_alpha"])
        self.a_optimizer.load_state_dict(s["a_optimizer"])
        self.alpha = float(s["alpha"])
        self.n_updates = int(s["n_updates"])


def _rng_state() -> dict:
    return {"python": random.getstate(), "numpy": np.random.get_state(),
            "torch": torch.get_rng_state()}


def _set_rng_state(s: dict) -> None:
    random.setstate(s["python"])
    np.random.set_state(s["numpy"])
    torch.set_rng_state(s["torch"])


def evaluate(agent: Agent, make_env: Callable, episodes: int, seed: int) -> float:
    """Mean undiscounted return of the deterministic policy over `episodes` (one env, seeded)."""
    env = make_env()
    total = 0.0
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed + ep)
        done = False
        while not done:
            obs, r, term, trunc, _ = env.step(agent.act(obs, deterministic=True))
            total += float(r)
            done = term or trunc
    env.close()
    return total / episodes


class TrainState:
    """Everything of the loop besides the agent and buffer: counters, the current observations,
    the RNG streams, episode statistics. Saved in every checkpoint."""

    def __init__(self, seed: int):
        self.global_step = 0        # vector steps taken
        self.env_steps = 0          # transitions (global_step x num_envs)
        self.obs: Optional[np.ndarray] = None
        self.autoreset: Optional[np.ndarray] = None  # NEXT_STEP: envs whose next step is a reset
        self.ep_return: Optional[np.ndarray] = None
        self.ep_length: Optional[np.ndarray] = None
        self.episodes = 0
        self.last_eval: Optional[float] = None
        self.rng = np.random.Generator(np.random.PCG64(seed + 7919))  # warm-up actions
        self.pending_updates = 0    # update_lag 1: the last step's updates, run during the next step
        self.wall_s = 0.0           # training wall time so far, over resumes (evaluations included)
        self.wall_mark_steps = 0    # env_steps of the last "wall" log line

    def state_dict(self) -> dict:
        return {"global_step": self.global_step, "env_steps": self.env_steps, "obs": self.obs,
                "autoreset": self.autoreset, "ep_return": self.ep_return,
                "ep_length": self.ep_length, "episodes": self.episodes,
                "last_eval": self.last_eval, "rng": self.rng.bit_generator.state,
                "pending_updates": self.pending_updates, "wall_s": self.wall_s,
                "wall_mark_steps": self.wall_mark_steps}

    def load_state_dict(self, s: dict) -> None:
        for k in ("global_step", "env_steps", "obs", "autoreset", "ep_return", "ep_length",
                  "episodes", "last_eval"):
            setattr(self, k, s[k])
        self.rng.bit_generator.state = s["rng"]
        # Older checkpoints have none of these: lockstep, no wall time recorded.
        self.pending_updates = int(s.get("pending_updates", 0))
        self.wall_s = float(s.get("wall_s", 0.0))
        self.wall_mark_steps = int(s.get("wall_mark_steps", s["env_steps"]))


def env_get_state(envs) -> Any:
    """A vector env's state for an exact resume, when it offers one (`get_state()`); else None."""
    f = getattr(envs, "get_state", None)
    return f() if callable(f) else None


def lr_scale(cfg: dict, env_steps: int, total_steps: int) -> float:
    """The learning rates' factor at env_steps of total_steps: 1 (constant) or linear to
    lr_final_frac at total_steps."""
    schedule = str(cfg.get("lr_schedule", "constant"))
    if schedule == "constant":
        return 1.0
    if schedule != "linear":
        raise ValueError(f"sac.lr_schedule = {schedule!r}: \"constant\" or \"linear\"")
    final = float(cfg.get("lr_final_frac", 0.0))
    if not 0.0 <= final <= 1.0:
        raise ValueError(f"sac.lr_final_frac = {final}: expected 0 ... 1")
    progress = min(max(env_steps / max(total_steps, 1), 0.0), 1.0)
    return 1.0 - (1.0 - final) * progress


def train(envs, agent: Agent, rb: ReplayBuffer, cfg: dict, total_steps: int,
          state: Optional[TrainState] = None, log: Optional[Callable[[dict], None]] = None,
          checkpoint: Optional[Callable[[TrainState], None]] = None,
          evaluate_fn: Optional[Callable[[Agent, "TrainState"], float]] = None,
          progress: bool = False, step_hook: Optional[Callable[[dict], dict]] = None,
          postfix: str = "eval", wall_hook: Optional[Callable[[], dict]] = None) -> TrainState:
    """Run until `state.env_steps >= total_steps` transitions (summed over envs).

    envs: a Gymnasium vector env with Box spaces. When `state.obs` is None the envs are reset
    with seed cfg["seed"]; otherwise (resume) the loop continues from state.obs — the caller has
    restored the envs (their `set_state`) or reset them and set state.obs (episode restarted).
    cfg: the [sac] section. log: called with one dict per log line. checkpoint: called with the
    state every cfg["checkpoint_every"] vector steps (after the step's update). evaluate_fn:
    called (agent, state) every cfg["eval_every"] transitions, its value logged as "eval_return"
    and shown in the progress bar as `postfix`. step_hook: called with every step's infos; the
    dict it returns is added to the "train" log lines (e.g. the farm's rolling V30). Every
    WALL_EVERY_STEPS transitions a "wall" line records the run's wall time so far (over resumes,
    evaluations included) and what wall_hook() returns (e.g. the processes' peak memory).

    Schedule (cfg["update_lag"]): with 0, vector step k acts with the weights after the updates
    of step k-1, then steps, then runs its own updates (CleanRL). With 1, step k acts with the
    weights after the updates of step k-2 and runs step k-1's updates while the envs step; the
    pending updates are part of the TrainState, so a resumed run continues exactly. The last
    step's updates run before train() returns."""
    state = state or TrainState(int(cfg["seed"]))
    n = envs.num_envs
    mode = envs.metadata.get("autoreset_mode", None)
    same_step = getattr(mode, "name", str(mode)).upper().endswith("SAME_STEP")
    low = envs.single_action_space.low.astype(np.float32)
    high = envs.single_action_space.high.astype(np.float32)
    if state.obs is None:
        state.obs, _ = envs.reset(seed=int(cfg["seed"]) + state.env_steps)
        state.autoreset = np.zeros(n, bool)
        state.ep_return = np.zeros(n)
        state.ep_length = np.zeros(n, np.int64)
    learning_starts = int(cfg["learning_starts"])
    ups, bs = int(cfg["updates_per_step"]), int(cfg["batch_size"])
    log_every, ck_every, eval_every = int(cfg["log_every"]), int(cfg["checkpoint_every"]), int(cfg["eval_every"])
    stepper = _Stepper(envs, int(cfg.get("update_lag", 0)))
    t0, steps0, upd0 = time.perf_counter(), state.env_steps, agent.n_updates
    t_wall = t0
    bar = _progress_bar(total_steps, state) if progress else None
    losses: dict = {}

    def pending_updates():
        _run_updates(agent, rb, state.pending_updates, bs, losses)
        state.pending_updates = 0

    try:
        while state.env_steps < total_steps:
            if state.env_steps < learning_starts:
                actions = state.rng.uniform(low, high, size=(n,) + low.shape).astype(np.float32)
            else:
                actions = agent.act(state.obs).astype(np.float32)
            step_out = stepper.step(actions, pending_updates)
            extra = step_hook(step_out[4]) if step_hook else {}
            prev_steps = state.env_steps
            state.env_steps += _store_step(state, rb, actions, step_out, same_step, log)
            state.pending_updates = ups if state.env_steps > learning_starts else 0
            if state.pending_updates:
                # set before the updates are pending, so the rates travel in a checkpoint with them
                agent.set_lr_scale(lr_scale(cfg, state.env_steps, total_steps))
            if stepper.lag == 0:
                pending_updates()
            now = time.perf_counter()
            state.wall_s += now - t_wall
            t_wall = now
            if log and log_every > 0 and state.global_step % log_every == 0:
                dt = now - t0
                log({"type": "train", "env_steps": state.env_steps, "global_step": state.global_step,
                     "updates": agent.n_updates, "steps_per_s": (state.env_steps - steps0) / max(dt, 1e-9),
                     "updates_per_s": (agent.n_updates - upd0) / max(dt, 1e-9), **losses, **extra})
            if evaluate_fn and eval_every > 0 and state.env_steps // eval_every > prev_steps // eval_every:
                state.last_eval = float(evaluate_fn(agent, state))
                if log:
                    log({"type": "eval", "env_steps": state.env_steps, "eval_return": state.last_eval})
            now = time.perf_counter()
            state.wall_s += now - t_wall  # the evaluation counts: it is part of the run's time
            t_wall = now
            if log and state.env_steps // WALL_EVERY_STEPS > state.wall_mark_steps // WALL_EVERY_STEPS:
                log({"type": "wall", "env_steps": state.env_steps, "wall_s_total": round(state.wall_s, 3),
                     **(wall_hook() if wall_hook else {})})
                state.wall_mark_steps = state.env_steps
            if bar is not None:
                bar.update(state.env_steps - prev_steps)
                if state.global_step % 10 == 0 or state.env_steps >= total_steps:
                    bar.set_postfix({postfix: None if state.last_eval is None else round(state.last_eval, 2),
                                     "alpha": round(agent.alpha, 4)}, refresh=False)
            if checkpoint and ck_every > 0 and state.global_step % ck_every == 0:
                checkpoint(state)
        pending_updates()  # the last step's updates (update_lag 1): the returned agent has them all
    finally:
        stepper.close()
        if bar is not None:
            bar.close()
    return state


def make_stateful_sync_vector_env(env_fns):
    """A gymnasium SyncVectorEnv whose sub-envs are picklable (e.g. Pendulum) with
    get_state()/set_state() for an exact resume from a checkpoint."""
    import pickle

    import gymnasium as gym

    class StatefulSyncVectorEnv(gym.vector.SyncVectorEnv):
        def get_state(self) -> bytes:
            return pickle.dumps((self.envs, self._autoreset_envs))

        def set_state(self, blob: bytes) -> None:
            self.envs, autoreset = pickle.loads(blob)
            self._autoreset_envs = np.array(autoreset)

    return StatefulSyncVectorEnv(env_fns)


def pendulum_env_fn(seed_offset: int = 0):
    import gymnasium as gym
    return lambda: gym.make("Pendulum-v1")


def run_training(cfg: dict, make_vec_env: Callable[[dict], Any], make_eval_env: Callable | None = None,
                 progress: bool = False, resume: bool = True, make_evaluate: Callable | None = None,
                 step_hook: Optional[Callable[[dict], dict]] = None, postfix: str = "eval",
                 wall_hook: Optional[Callable[[Any], dict]] = None) -> dict:
    """A whole run in its folder (config.run_dir): resumes from the folder's newest checkpoint
    when there is one (and `resume`), logs to log.jsonl, checkpoints to checkpoints/, evaluates
    with `make_eval_env` (a single env: mean return) or with the function
    `make_evaluate(cfg, run_dir, logger)` returns (called (agent, state) -> score; with
    run.eval_at_start also once before the first step of a new run). Returns a summary dict."""
    from . import checkpoint as ckpt
    from . import config as config_mod

    run, sc = cfg["run"], cfg["sac"]
    torch.set_num_threads(int(run["torch_threads"]))
    d = config_mod.run_dir(cfg)
    seed_everything(int(sc["seed"]))
    envs = make_vec_env(cfg)
    obs_dim = int(np.prod(envs.single_observation_space.shape))
    act_dim = int(np.prod(envs.single_action_space.shape))
    agent = Agent(obs_dim, act_dim, envs.single_action_space.low, envs.single_action_space.high,
                  sc, run["device"])
    rb = ReplayBuffer(obs_dim, act_dim, int(sc["buffer_size"]), seed=int(sc["seed"]))
    state = TrainState(int(sc["seed"]))
    logger = JsonLogger(d / "log.jsonl")
    resumed_from = None
    if resume:
        path, ck = ckpt.load_latest(d / "checkpoints")
        if ck is not None:
            exact = ckpt.restore(ck, agent, rb, state, envs)
            resumed_from = str(path)
            logger({"type": "resume", "checkpoint": path.name, "env_steps": state.env_steps,
                    "exact_env_state": exact})
    if resumed_from is None:
        logger({"type": "start", "replay_buffer_bytes": rb.nbytes, "obs_dim": obs_dim,
                "act_dim": act_dim})
    try:
        evaluate_fn = None
        if make_evaluate is not None:
            evaluate_fn = make_evaluate(cfg, d, logger)
        elif make_eval_env is not None:
            evaluate_fn = lambda ag, _st: evaluate(ag, make_eval_env, int(run["eval_episodes"]),  # noqa: E731
                                                   seed=int(sc["seed"]) + 10_000)
        if evaluate_fn is not None and resumed_from is None and run.get("eval_at_start") and state.env_steps == 0:
            state.last_eval = float(evaluate_fn(agent, state))
            logger({"type": "eval", "env_steps": state.env_steps, "eval_return": state.last_eval})
        def save(st):
            return ckpt.save_checkpoint(d / "checkpoints", agent, rb, st, envs, cfg, keep=int(run["keep_checkpoints"]))
        t0 = time.perf_counter()
        steps0, upd0 = state.env_steps, agent.n_updates
        state = train(envs, agent, rb, sc, int(run["total_steps"]), state, logger, save,
                      evaluate_fn, progress, step_hook, postfix,
                      wall_hook=(lambda: wall_hook(envs)) if wall_hook else None)
    except BaseException:
        envs.close()
        logger.close()
        raise
    wall = time.perf_counter() - t0
    if int(sc["checkpoint_every"]) > 0:
        save(state)
    summary = {"type": "end", "env_steps": state.env_steps, "updates": agent.n_updates,
               "wall_s": wall, "wall_s_total": round(state.wall_s, 3),
               **(wall_hook(envs) if wall_hook else {}), "steps_per_s": (state.env_steps - steps0) / max(wall, 1e-9),
               "updates_per_s": (agent.n_updates - upd0) / max(wall, 1e-9),
               "last_eval": state.last_eval, "run_dir": str(d), "resumed_from": resumed_from}
    logger(summary)
    logger.close()
    envs.close()
    summary["agent"] = agent
    return summary


def make_pendulum_vec_env(cfg: dict):
    return make_stateful_sync_vector_env([pendulum_env_fn() for _ in range(int(cfg["run"]["num_envs"]))])


def main(argv=None) -> int:
    """python -m wakesteer.trainer.sac [--config F.toml] [--set k=v ...]: SAC on Pendulum-v1
    (the algorithm check; the farm has its own entry point)."""
    import argparse
    import sys

    from . import config as config_mod
    ap = argparse.ArgumentParser(prog="wakesteer.trainer.sac", description=main.__doc__)
    ap.add_argument("--config", help="TOML file (run.env = \"pendulum\")")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override, e.g. run.total_steps=5000")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    a = ap.parse_args(argv)
    try:
        cfg = config_mod.load_config(a.config, a.set)
    except config_mod.ConfigError as e:
        print(str(e), file=sys.stderr)
        return 2
    if cfg["run"]["env"] != "pendulum":
        print(f"config: run.env = {cfg['run']['env']!r}: this entry point trains 'pendulum' only",
              file=sys.stderr)
        return 2
    s = run_training(cfg, make_pendulum_vec_env, pendulum_env_fn(), progress=not a.no_progress)
    s.pop("agent")
    print(json.dumps(s))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
