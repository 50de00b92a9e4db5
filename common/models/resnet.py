"""MuZero's three functions as residual conv networks, for image observations [C, H, W] (the MuZero /
EfficientZero Atari design, at EfficientZero's size by default).

- representation: with `algorithm.downsample`, strided convs and average pooling cut the frame 16-fold
  (96x96 -> 6x6, 64x64 -> 4x4), with residual blocks between: conv s2 -> C/2, block, conv s2 -> C, block,
  pool s2, block, pool s2; without it (board games), one 3x3 conv to C; then `res_blocks` blocks;
- dynamics: the latent and one constant plane per feature of the action (one-hot for discrete actions;
  `zenzero.models.actions`) through a 3x3 conv added to the latent, then
  `res_blocks` blocks; the reward head is a 1x1 conv to `head_channels` and an MLP;
- prediction: `res_blocks` blocks, then policy and value heads like the reward head.
Latents are min-max scaled to [0, 1] per sample, as in `zenzero.models.mlp`. With a value prefix
(`zenzero.models.parts.ValuePrefix`) its LSTM reads the reward head's 1x1 conv, flattened, and latents
are flat [B, C*h*w + 2L].
"""

from __future__ import annotations

import torch
from torch import nn

from zenzero.config import AlgorithmConfig
from zenzero.models.actions import action_head
from zenzero.models.parts import LATENT_SCALES, Heads, ValuePrefix, as_float, mlp, projection_heads
from zenzero.models.protocol import NetworkOutput
from zenzero.specs import EnvSpec


def _conv_bn(c_in: int, c_out: int, *, kernel: int = 3, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, kernel, stride=stride, padding=kernel // 2, bias=False),
                         nn.BatchNorm2d(c_out))


class ResidualBlock(nn.Module):
    """Two 3x3 convs with batch norm, added to the input: relu(x + bn(conv(relu(bn(conv(x))))))."""

    def __init__(self, channels: int):
        super().__init__()
        self.first = _conv_bn(channels, channels)
        self.second = _conv_bn(channels, channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(x + self.second(torch.relu(self.first(x))))


def _blocks(channels: int, count: int) -> nn.Sequential:
    return nn.Sequential(*[ResidualBlock(channels) for _ in range(count)])


class DownSample(nn.Module):
    """Cuts height and width 16-fold: conv s2 -> C/2, block, conv s2 -> C, block, pool s2, block, pool s2."""

    def __init__(self, c_in: int, channels: int):
        super().__init__()
        half = max(1, channels // 2)
        self.layers = nn.Sequential(
            _conv_bn(c_in, half, stride=2), nn.ReLU(), ResidualBlock(half),
            _conv_bn(half, channels, stride=2), nn.ReLU(), ResidualBlock(channels),
            nn.AvgPool2d(3, stride=2, padding=1), ResidualBlock(channels),
            nn.AvgPool2d(3, stride=2, padding=1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layers(x)


class _Head(nn.Module):
    """A 1x1 conv to a few channels, then an MLP to `out` features."""

    def __init__(self, channels: int, head_channels: int, area: int, hidden: int, out: int):
        super().__init__()
        self.conv = nn.Sequential(_conv_bn(channels, head_channels, kernel=1), nn.ReLU())
        self.fc = mlp([head_channels * area, hidden, out])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc(self.conv(x).flatten(1))


class ResNetNetwork(Heads, nn.Module):
    """Implements `zenzero.models.protocol.Network` for observations [C, H, W] (uint8 frames or float planes)."""

    def __init__(self, spec: EnvSpec, algo: AlgorithmConfig, needs: frozenset[str] = frozenset()):
        super().__init__()
        self.action_head = action_head(spec.action)
        if len(spec.obs_shape) != 3:
            raise ValueError(f"algorithm.network 'resnet': needs observations [C, H, W], got {spec.obs_shape}")
        self.value_support = algo.value_support_size
        self.reward_support = algo.reward_support_size
        c_in, channels = spec.obs_shape[0], algo.channels
        self.scale_latent = LATENT_SCALES[algo.latent_scale]
        stem = DownSample(c_in, channels) if algo.downsample else nn.Sequential(_conv_bn(c_in, channels), nn.ReLU())
        self.representation = nn.Sequential(stem, _blocks(channels, algo.res_blocks))
        with torch.no_grad():
            self.latent_shape = tuple(self.representation.eval()(torch.zeros(1, *spec.obs_shape)).shape[1:])
        self.representation.train()
        area = self.latent_shape[1] * self.latent_shape[2]
        if area < 1:
            raise ValueError(f"algorithm.downsample: observations {spec.obs_shape} are too small to downsample")
        self.action_conv = _conv_bn(channels + self.action_head.feature_size, channels)
        self.dynamics = _blocks(channels, algo.res_blocks)
        if algo.value_prefix_horizon > 0:  # the LSTM reads a 1x1 conv like the reward head's
            conv = nn.Sequential(_conv_bn(channels, algo.head_channels, kernel=1), nn.ReLU(), nn.Flatten())
            self.prefix, self.reward_head = ValuePrefix(self.latent_shape, conv, algo.head_channels * area, algo), None
        else:
            self.prefix = None
            self.reward_head = _Head(channels, algo.head_channels, area, algo.hidden_size,
                                     2 * algo.reward_support_size + 1)
        self.prediction = _blocks(channels, algo.res_blocks)
        self.policy_head = _Head(channels, algo.head_channels, area, algo.hidden_size, self.action_head.size)
        self.value_head = _Head(channels, algo.head_channels, area, algo.hidden_size, 2 * algo.value_support_size + 1)
        self.projection = projection_heads(channels * area, algo)

    def _predict(self, latent: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        trunk = self.prediction(latent)
        return self.action_head.params(self.policy_head(trunk)), self.value_head(trunk)

    def initial(self, obs: torch.Tensor) -> NetworkOutput:
        """obs [B, C, H, W] -> latent [B, channels, h, w] (flat with a value prefix), policy [B, A], value."""
        state = self.scale_latent(self.representation(as_float(obs)))
        return NetworkOutput(self.latent_of(state), *self._predict(state))

    def recurrent(self, latent: torch.Tensor, action: torch.Tensor, reset: torch.Tensor | None = None) -> NetworkOutput:
        """latent, action [B] int64 (and with a value prefix reset [B] bool) -> next latent, policy, value and
        reward (or value prefix) [B, 2m+1]."""
        state, memory = self.split(latent)
        planes = self.action_head.features(action).to(state.dtype)[:, :, None, None]
        planes = planes.expand(-1, -1, *state.shape[2:])
        hidden = torch.relu(state + self.action_conv(torch.cat([state, planes], dim=1)))
        next_state = self.scale_latent(self.dynamics(hidden))
        reward, next_latent = self.reward(next_state, memory, reset)
        return NetworkOutput(next_latent, *self._predict(next_state), reward_logits=reward)
