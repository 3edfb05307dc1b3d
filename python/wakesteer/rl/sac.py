"""Soft Actor-Critic (continuous actions), after CleanRL's sac_continuous_action.py.

Parts, each usable alone:
  * `Actor`, `TwinSoftQNetwork`: CleanRL's networks (2 x 256 ReLU; tanh-squashed Gaussian actor;
    the twin critics as one network of stacked weights).
  * `ReplayBuffer`: preallocated numpy arrays; `nbytes` is its whole memory (allocated up front).
  * `Agent`: actor, twin critics + targets, optimisers, automatic entropy tuning;
    `act(obs, deterministic)` and `update(batch) -> losses`, no environment inside.
The loop that trains it over a vector env is loop.py (`train`), checkpoints checkpoint.py, a
whole run in its folder run.py (`run_training`; `python -m wakesteer.rl.training`: Pendulum).

Defaults are CleanRL's except q_lr (3e-4, the paper's) — see config.SAC_DEFAULTS.
"""
from __future__ import annotations

import random
from typing import Callable

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from wakesteer.rl import config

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
        config.lr_scale(self.cfg, 0, 1)  # a bad schedule is refused here, not mid-run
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
