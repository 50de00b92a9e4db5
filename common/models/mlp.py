"""MuZero's three functions as MLPs, for vector observations: representation h, dynamics g and prediction f.

Latent states are min-max scaled to [0, 1] per sample, as in the MuZero paper, so that the dynamics
network's inputs stay in the same range however deep the unroll. Values and rewards are categorical
over the supports of `zenzero.models.support`. Discrete actions (one-hot into the dynamics). With
`algorithm.consistency_loss_weight` above 0 a network also has EfficientZero's projection heads
(`ProjectionHeads`), which the consistency loss reads through `project`.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from zenzero.config import AlgorithmConfig
from zenzero.envs.spec import EnvSpec
from zenzero.models.protocol import NetworkOutput


def mlp(sizes: list[int]) -> nn.Sequential:
    """Returns Linear layers of the given sizes, with LayerNorm and ReLU between them (none after the last)."""
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers += [nn.LayerNorm(sizes[i + 1]), nn.ReLU()]
    return nn.Sequential(*layers)


def scale_latent(latent: torch.Tensor) -> torch.Tensor:
    """Returns each sample's latent min-max scaled to [0, 1] over all its features."""
    flat = latent.flatten(1)
    low = flat.min(dim=1).values.view(-1, *([1] * (latent.dim() - 1)))
    high = flat.max(dim=1).values.view(-1, *([1] * (latent.dim() - 1)))
    return (latent - low) / (high - low).clamp(min=1e-5)


def as_float(obs: torch.Tensor) -> torch.Tensor:
    """Returns observations as float32; uint8 images are scaled to [0, 1]."""
    return obs.float() / 255.0 if obs.dtype == torch.uint8 else obs.float()


def require_discrete(spec: EnvSpec, network: str) -> int:
    """Returns the number of actions; raises ValueError for action spaces the network cannot take."""
    if not spec.action.is_discrete:
        raise ValueError(f"algorithm.network {network!r}: takes discrete actions only, the environment's are "
                         f"{spec.action.kind} {spec.action.shape}")
    return spec.num_actions


class ProjectionHeads(nn.Module):
    """EfficientZero's SimSiam-style heads for the consistency loss: a projection of the (flattened) latent,
    and a prediction head on top of it that only the dynamics' branch goes through."""

    def __init__(self, latent_size: int, hidden: int):
        super().__init__()
        self.projection = mlp([latent_size, hidden, hidden])
        self.prediction = mlp([hidden, max(1, hidden // 2), hidden])

    def forward(self, latent: torch.Tensor, with_prediction: bool) -> torch.Tensor:
        projected = self.projection(latent.flatten(1))
        return self.prediction(projected) if with_prediction else projected


def projection_heads(latent_size: int, algo: AlgorithmConfig) -> ProjectionHeads | None:
    """Returns the projection heads when the consistency loss is on (else None: no parameters for it)."""
    return ProjectionHeads(latent_size, algo.projection_size) if algo.consistency_loss_weight > 0 else None


class Projects:
    """What a network with `self.projection = projection_heads(...)` gets: `project` for the consistency loss."""

    projection: ProjectionHeads | None

    def project(self, latent: torch.Tensor, with_prediction: bool) -> torch.Tensor:
        """latent [B, ...] -> [B, projection_size]: the consistency loss's projection (and prediction head)."""
        if self.projection is None:
            raise RuntimeError("this network has no projection heads (algorithm.consistency_loss_weight is 0)")
        return self.projection(latent, with_prediction)


class MLPNetwork(Projects, nn.Module):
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
        self.reward_head = mlp([latent, hidden, 2 * algo.reward_support_size + 1])
        self.prediction_trunk = mlp([latent, hidden])
        self.policy_head = nn.Sequential(nn.ReLU(), nn.Linear(hidden, self.num_actions))
        self.value_head = nn.Sequential(nn.ReLU(), nn.Linear(hidden, 2 * algo.value_support_size + 1))
        self.projection = projection_heads(latent, algo)

    def _predict(self, latent: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        trunk = self.prediction_trunk(latent)
        return self.policy_head(trunk), self.value_head(trunk)

    def initial(self, obs: torch.Tensor) -> NetworkOutput:
        """obs [B, *obs_shape] -> latent [B, D], policy [B, A], value [B, 2n+1]."""
        latent = scale_latent(self.representation(as_float(obs).flatten(1)))
        return NetworkOutput(latent, *self._predict(latent))

    def recurrent(self, latent: torch.Tensor, action: torch.Tensor) -> NetworkOutput:
        """latent [B, D], action [B] int64 -> next latent [B, D], policy, value and reward [B, 2m+1]."""
        onehot = nn.functional.one_hot(action, self.num_actions).to(latent.dtype)
        next_latent = scale_latent(self.dynamics(torch.cat([latent, onehot], dim=-1)))
        return NetworkOutput(next_latent, *self._predict(next_latent), reward_logits=self.reward_head(next_latent))
