"""Parts every network is built from: MLPs, latent scaling, observation normalisation (`RunningNorm`), and the
two optional heads of EfficientZero.

- `ProjectionHeads` (with `algorithm.consistency_loss_weight` above 0): the consistency loss's projection
  and prediction heads, read through `project`.
- `ValuePrefix` (with `algorithm.value_prefix_horizon` above 0): EfficientZero's reward head, an LSTM over
  the unroll's latent states that predicts the value prefix, the sum of the rewards since the LSTM was
  last reset (EfficientZero paper, section 4.2). Its memory (h, c) travels packed behind the latent
  state in one flat latent [B, S + 2L], so that the search's node table and the trainer's unroll carry it
  like any latent (`zenzero.models.protocol`). A network step takes `reset` [B] bool: the rows whose
  memory restarts at zero before this step (the search resets below every node at a depth that is a
  multiple of the horizon; the trainer after every `horizon` unroll steps).

`Heads` is what a network gets for both: `split` a latent into its state and memory, `reward` of a
dynamics step (the reward head's logits, or the value prefix's and the new packed latent), `project`, and
`scale_state_gradient`, the unroll's gradient scaling of the state alone.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from zenzero.config import AlgorithmConfig


def mlp(sizes: list[int]) -> nn.Sequential:
    """Returns Linear layers of the given sizes, with LayerNorm and ReLU between them (none after the last)."""
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers += [nn.LayerNorm(sizes[i + 1]), nn.ReLU()]
    return nn.Sequential(*layers)


HEADS = ("policy_head", "value_head", "reward_head", "prefix")


@torch.no_grad()
def zero_last_layers(net: nn.Module, heads: tuple[str, ...] = HEADS) -> None:
    """Zeroes the weights and bias of the last Linear layer of each of the network's `heads` it has
    (`algorithm.zero_init_heads`, LightZero's default): an untrained network then predicts a uniform policy
    and zero values and rewards, so that its first searches spread their visits instead of following
    arbitrary initial predictions (on MiniGrid one initialisation predicted a reward of 1.4 for turning left
    and 1.1-1.2 for the rest, and its collectors turned on the spot for 50,000 env steps)."""
    for name in heads:
        head = getattr(net, name, None)
        linears = [m for m in head.modules() if isinstance(m, nn.Linear)] if isinstance(head, nn.Module) else []
        if linears:
            linears[-1].weight.zero_()
            linears[-1].bias.zero_()


def scale_latent(latent: torch.Tensor) -> torch.Tensor:
    """Returns each sample's latent min-max scaled to [0, 1] over all its features."""
    flat = latent.flatten(1)
    low = flat.min(dim=1).values.view(-1, *([1] * (latent.dim() - 1)))
    high = flat.max(dim=1).values.view(-1, *([1] * (latent.dim() - 1)))
    return (latent - low) / (high - low).clamp(min=1e-5)


def unscaled(latent: torch.Tensor) -> torch.Tensor:
    """Returns the latent as it is (`algorithm.latent_scale: none`)."""
    return latent


# algorithm.latent_scale -> the scaling the networks apply to every latent state they make
LATENT_SCALES = {"minmax": scale_latent, "none": unscaled}


def as_float(obs: torch.Tensor) -> torch.Tensor:
    """Returns observations as float32; uint8 images are scaled to [0, 1] (in place in the new tensor: a
    second tensor of a large batch costs more in fresh pages than the arithmetic, 24 ms against 4 for 2,560
    observations of 1,176 bytes)."""
    return obs.float().mul_(1.0 / 255.0) if obs.dtype == torch.uint8 else obs.float()


class RunningNorm(nn.Module):
    """Observation normalisation (`algorithm.normalize_obs`): (x - mean) / std per feature, clipped to
    +-CLIP, with the mean and variance of the observations the learner has trained on (`update`, once a
    batch, by Chan's parallel merge; the count stops at MAX_COUNT so that later data keeps a weight). They are
    buffers: published with the weights, so collectors, the evaluator and reanalyzers normalise as the
    learner does, and saved in checkpoints. Before the first update it is the identity (mean 0, variance 1)."""

    CLIP = 10.0
    MAX_COUNT = 1e6

    def __init__(self, size: int):
        super().__init__()
        self.register_buffer("mean", torch.zeros(size))
        self.register_buffer("var", torch.ones(size))
        self.register_buffer("count", torch.zeros(()))

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merges the statistics of a batch x [N, size] into the running ones."""
        n = x.shape[0]
        batch_mean, batch_var = x.mean(0), x.var(0, unbiased=False)
        total = self.count + n
        delta = batch_mean - self.mean
        m2 = self.var * self.count + batch_var * n + delta**2 * self.count * n / total
        self.mean += delta * n / total
        self.var.copy_(m2 / total)
        self.count.fill_(min(float(total), self.MAX_COUNT))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean).div_(torch.sqrt(self.var + 1e-8)).clamp_(-self.CLIP, self.CLIP)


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


class ValuePrefix(nn.Module):
    """EfficientZero's value prefix: an LSTM cell over `features(state)` of each latent state the dynamics
    reach, its output through LayerNorm, ReLU and an MLP to the categorical value prefix [B, 2m+1]."""

    def __init__(self, state_shape: tuple[int, ...], features: nn.Module, feature_size: int, algo: AlgorithmConfig):
        super().__init__()
        self.state_shape = tuple(state_shape)
        self.state_size = math.prod(self.state_shape)
        self.memory_size = algo.lstm_hidden_size
        self.features = features
        self.lstm = nn.LSTMCell(feature_size, self.memory_size)
        self.head = nn.Sequential(nn.LayerNorm(self.memory_size), nn.ReLU(),
                                  mlp([self.memory_size, algo.hidden_size, 2 * algo.reward_support_size + 1]))

    def pack(self, state: torch.Tensor, memory: tuple[torch.Tensor, torch.Tensor] | None = None) -> torch.Tensor:
        """state [B, *state_shape] and memory (h, c) [B, L] (None: zeros) -> latent [B, S + 2L]."""
        flat = state.flatten(1)
        if memory is None:
            zeros = flat.new_zeros(flat.shape[0], self.memory_size)
            memory = (zeros, zeros)
        return torch.cat([flat, *memory], dim=1)

    def unpack(self, latent: torch.Tensor) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """latent [B, S + 2L] -> state [B, *state_shape], memory (h, c) [B, L]."""
        s, m = self.state_size, self.memory_size
        if latent.dim() != 2 or latent.shape[1] != s + 2 * m:
            raise ValueError(f"value prefix: expected latents [B, {s + 2 * m}] (state {s} + memory {2 * m}), "
                             f"got {tuple(latent.shape)}")
        state = latent[:, :s].reshape(-1, *self.state_shape)
        return state, (latent[:, s:s + m], latent[:, s + m:])

    def forward(self, next_state: torch.Tensor, memory: tuple[torch.Tensor, torch.Tensor],
                reset: torch.Tensor | None) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """Returns the value prefix logits of the step that reached next_state, and the new memory; rows of
        `reset` [B] bool start from zero memory."""
        h, c = memory
        if reset is not None:
            keep = (~reset.bool()).to(h.dtype)[:, None]
            h, c = h * keep, c * keep
        h, c = self.lstm(self.features(next_state), (h, c))
        return self.head(h), (h, c)


class Heads:
    """What a network with `self.reward_head` (per-step rewards) or `self.prefix` (a `ValuePrefix`, or None), and
    `self.projection = projection_heads(...)`, gets: latents with the value prefix's memory packed in, one
    `reward` step for both kinds of reward head, and `project` for the consistency loss."""

    prefix: ValuePrefix | None
    reward_head: nn.Module | None
    projection: ProjectionHeads | None

    def latent_of(self, state: torch.Tensor) -> torch.Tensor:
        """Returns the latent of an initial state: the state itself, or packed with zero memory."""
        return state if self.prefix is None else self.prefix.pack(state)

    def state_of(self, latent: torch.Tensor) -> torch.Tensor:
        """Returns the latent state of a latent (without a value prefix's memory)."""
        return latent if self.prefix is None else self.prefix.unpack(latent)[0]

    def split(self, latent: torch.Tensor):
        """Returns (state, memory) of a latent; memory is None without a value prefix."""
        return (latent, None) if self.prefix is None else self.prefix.unpack(latent)

    def scale_state_gradient(self, latent: torch.Tensor, scale: float) -> torch.Tensor:
        """Returns the latent unchanged, with the gradient of its state multiplied by `scale` and its value
        prefix's memory's left as it is (EfficientZero halves the hidden state's gradient at each unroll step,
        not the LSTM's: its memory only carries the reward sum along)."""
        if self.prefix is None:
            return latent * scale + latent.detach() * (1.0 - scale)
        s = self.prefix.state_size
        state = latent[:, :s]
        return torch.cat([state * scale + state.detach() * (1.0 - scale), latent[:, s:]], dim=1)

    def reward(self, next_state: torch.Tensor, memory, reset: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
        """Returns the reward (or value prefix) logits of the step that reached next_state, and its latent."""
        if self.prefix is None:
            if reset is not None:
                raise ValueError("reset: this network predicts per-step rewards (algorithm.value_prefix_horizon is 0)")
            return self.reward_head(next_state), next_state
        logits, memory = self.prefix(next_state, memory, reset)
        return logits, self.prefix.pack(next_state, memory)

    def project(self, latent: torch.Tensor, with_prediction: bool) -> torch.Tensor:
        """latent [B, ...] -> [B, projection_size]: the consistency loss's projection (and prediction head)."""
        if self.projection is None:
            raise RuntimeError("this network has no projection heads (algorithm.consistency_loss_weight is 0)")
        return self.projection(self.state_of(latent), with_prediction)
