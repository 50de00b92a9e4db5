"""MuZero's three functions as MLPs, for vector observations: representation h, dynamics g and prediction f.

Latent states are min-max scaled to [0, 1] per sample, as in the MuZero paper, so that the dynamics
network's inputs stay in the same range however deep the unroll. Values and rewards are categorical
over the supports of `zenzero.models.support`. Discrete actions (one-hot into the dynamics). EfficientZero's
projection heads and value prefix are there when the config turns them on (`zenzero.models.parts`).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from zenzero.config import AlgorithmConfig
from zenzero.envs.spec import EnvSpec
from zenzero.models.parts import Heads, ValuePrefix, as_float, mlp, projection_heads, require_discrete, scale_latent
from zenzero.models.protocol import NetworkOutput


class MLPNetwork(Heads, nn.Module):
    """Implements `zenzero.models.protocol.Network` for vector (or flattened) observations."""

    def __init__(self, spec: EnvSpec, algo: AlgorithmConfig):
        super().__init__()
        self.num_actions = require_discrete(spec, "mlp")
        self.value_support = algo.value_support_size
        self.reward_support = algo.reward_support_size
        obs_size = int(math.prod(spec.obs_shape))
        hidden, latent = algo.hidden_size, algo.latent_size
        self.representation = mlp([obs_size, hidden, latent])
        self.dynamics = mlp([latent + self.num_actions, hidden, hidden, latent])
        self.prefix = ValuePrefix((latent,), nn.Identity(), latent, algo) if algo.value_prefix_horizon else None
        self.reward_head = mlp([latent, hidden, 2 * algo.reward_support_size + 1]) if self.prefix is None else None
        self.prediction_trunk = mlp([latent, hidden])
        self.policy_head = nn.Sequential(nn.ReLU(), nn.Linear(hidden, self.num_actions))
        self.value_head = nn.Sequential(nn.ReLU(), nn.Linear(hidden, 2 * algo.value_support_size + 1))
        self.projection = projection_heads(latent, algo)

    def _predict(self, state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        trunk = self.prediction_trunk(state)
        return self.policy_head(trunk), self.value_head(trunk)

    def initial(self, obs: torch.Tensor) -> NetworkOutput:
        """obs [B, *obs_shape] -> latent [B, D] (D + 2L with a value prefix), policy [B, A], value [B, 2n+1]."""
        state = scale_latent(self.representation(as_float(obs).flatten(1)))
        return NetworkOutput(self.latent_of(state), *self._predict(state))

    def recurrent(self, latent: torch.Tensor, action: torch.Tensor, reset: torch.Tensor | None = None) -> NetworkOutput:
        """latent, action [B] int64 (and with a value prefix reset [B] bool) -> next latent, policy, value and
        reward (or value prefix) [B, 2m+1]."""
        state, memory = self.split(latent)
        onehot = nn.functional.one_hot(action, self.num_actions).to(state.dtype)
        next_state = scale_latent(self.dynamics(torch.cat([state, onehot], dim=-1)))
        reward, next_latent = self.reward(next_state, memory, reset)
        return NetworkOutput(next_latent, *self._predict(next_state), reward_logits=reward)
