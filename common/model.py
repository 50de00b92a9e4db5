"""MuZero networks for vector observations: representation h, dynamics g and prediction f.

Latent states are min-max scaled to [0, 1] per sample, as in the MuZero paper, so that the dynamics
network's inputs stay in the same range however deep the unroll. Values and rewards are categorical
over the supports of `zenzero.support`.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from zenzero.config import AlgorithmConfig
from zenzero.messages import EnvSpec, MessageError, Weights
from zenzero.support import support_to_scalar


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers += [nn.LayerNorm(sizes[i + 1]), nn.ReLU()]
    return nn.Sequential(*layers)


def _scale_latent(latent: torch.Tensor) -> torch.Tensor:
    low = latent.min(dim=-1, keepdim=True).values
    high = latent.max(dim=-1, keepdim=True).values
    return (latent - low) / (high - low).clamp(min=1e-5)


class MuZeroNet(nn.Module):
    """The three MuZero functions; every output is batched along the first dimension."""

    def __init__(self, spec: EnvSpec, algo: AlgorithmConfig):
        super().__init__()
        self.num_actions = spec.num_actions
        self.value_support = algo.value_support_size
        self.reward_support = algo.reward_support_size
        obs_size = int(math.prod(spec.obs_shape))
        hidden, latent = algo.hidden_size, algo.latent_size
        self.representation = _mlp([obs_size, hidden, latent])
        self.dynamics = _mlp([latent + spec.num_actions, hidden, hidden, latent])
        self.reward_head = _mlp([latent, hidden, 2 * algo.reward_support_size + 1])
        self.prediction_trunk = _mlp([latent, hidden])
        self.policy_head = nn.Sequential(nn.ReLU(), nn.Linear(hidden, spec.num_actions))
        self.value_head = nn.Sequential(nn.ReLU(), nn.Linear(hidden, 2 * algo.value_support_size + 1))

    def represent(self, obs: torch.Tensor) -> torch.Tensor:
        """Returns the latent state [B, D] of observations [B, *obs_shape] (uint8 images are scaled to [0, 1])."""
        if obs.dtype == torch.uint8:
            obs = obs.float() / 255.0
        return _scale_latent(self.representation(obs.flatten(1)))

    def predict(self, latent: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Returns policy logits [B, A] and value logits [B, 2n+1]."""
        trunk = self.prediction_trunk(latent)
        return self.policy_head(trunk), self.value_head(trunk)

    def transition(self, latent: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Returns the next latent [B, D] and reward logits [B, 2n+1] after actions [B]."""
        onehot = nn.functional.one_hot(action, self.num_actions).to(latent.dtype)
        next_latent = _scale_latent(self.dynamics(torch.cat([latent, onehot], dim=-1)))
        return next_latent, self.reward_head(next_latent)


class InferenceModel:
    """Numpy in, numpy out wrapper of a MuZeroNet for search: no gradients, scalar values."""

    def __init__(self, net: MuZeroNet):
        self.net = net.eval()
        self.version = 0
        self.learner_step = 0

    @torch.no_grad()
    def initial(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Returns latent [B, D], policy logits [B, A] and values [B] for observations [B, *obs]."""
        obs = np.ascontiguousarray(obs if obs.dtype == np.uint8 else obs.astype(np.float32, copy=False))
        latent = self.net.represent(torch.from_numpy(obs))
        logits, value_logits = self.net.predict(latent)
        value = support_to_scalar(value_logits, self.net.value_support)
        return latent.numpy(), logits.numpy(), value.numpy()

    @torch.no_grad()
    def recurrent(self, latent: np.ndarray, actions: np.ndarray):
        """Returns next latent [B, D], rewards [B], policy logits [B, A] and values [B]."""
        next_latent, reward_logits = self.net.transition(torch.from_numpy(latent), torch.from_numpy(actions))
        logits, value_logits = self.net.predict(next_latent)
        reward = support_to_scalar(reward_logits, self.net.reward_support)
        value = support_to_scalar(value_logits, self.net.value_support)
        return next_latent.numpy(), reward.numpy(), logits.numpy(), value.numpy()

    def load(self, weights: Weights) -> None:
        """Loads published weights; raises MessageError if they do not fit this model."""
        load_params(self.net, weights.params)
        self.version = weights.version
        self.learner_step = weights.learner_step


def export_params(net: nn.Module) -> dict[str, np.ndarray]:
    """Returns the state dict as float32 numpy arrays (what `Weights.params` carries)."""
    return {name: t.detach().cpu().numpy().astype(np.float32, copy=True) for name, t in net.state_dict().items()}


def load_params(net: nn.Module, params: dict) -> None:
    """Loads `params` into `net`; raises MessageError naming the first key that does not fit."""
    check_params(net, params)
    net.load_state_dict({name: torch.from_numpy(np.array(value)) for name, value in params.items()})


def check_params(net: nn.Module, params: dict) -> None:
    """Raises MessageError naming the first key of `params` that does not fit `net`."""
    state = net.state_dict()
    missing = state.keys() - params.keys()
    if missing:
        raise MessageError(f"params: missing {sorted(missing)[:3]}")
    extra = params.keys() - state.keys()
    if extra:
        raise MessageError(f"params: unknown {sorted(extra)[:3]}")
    for name, tensor in state.items():
        if tuple(params[name].shape) != tuple(tensor.shape):
            raise MessageError(f"params[{name}]: expected shape {tuple(tensor.shape)}, got {params[name].shape}")
