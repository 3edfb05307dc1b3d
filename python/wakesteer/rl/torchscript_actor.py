"""The exported TorchScript network (export.py writes it as actor.pt): the SAC actor's deterministic
action with the policy file's observation step, x = (obs - offset) * scale; ReLU MLP;
tanh(mean) * scale + bias — the arithmetic of controller/policy/policy.h."""
from __future__ import annotations

import numpy as np
import torch
import torch.nn as nn


class DeterministicActor(nn.Module):
    """The exported network: x = (obs - offset) * scale; ReLU MLP; tanh(mean) * scale + bias."""

    def __init__(self, actor, obs_offset, obs_scale):
        super().__init__()
        self.fc1 = actor.fc1
        self.fc2 = actor.fc2
        self.fc_mean = actor.fc_mean
        self.register_buffer("obs_offset", torch.as_tensor(np.asarray(obs_offset, np.float32)))
        self.register_buffer("obs_scale", torch.as_tensor(np.asarray(obs_scale, np.float32)))
        self.register_buffer("action_scale", actor.action_scale.detach().clone().float())
        self.register_buffer("action_bias", actor.action_bias.detach().clone().float())

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = (obs - self.obs_offset) * self.obs_scale
        x = torch.relu(self.fc1(x))
        x = torch.relu(self.fc2(x))
        return torch.tanh(self.fc_mean(x)) * self.action_scale + self.action_bias
