"""What a network knows of its action space: the distribution its policy parameters stand for, and how an
action enters the dynamics. One interface (`ActionHead`) for the three kinds of `ActionSpec`:

    kind        head          policy parameters [B, P]                      dynamics input [B, F]
    discrete    Categorical   logits over the A actions (P = A)             one-hot (F = A)
    factored    Factored      logits over the bins of each of D dimensions  one-hot per dimension (F = D x bins)
                              (P = D x bins)
    continuous  Gaussian      means, then log standard deviations, of a     the action scaled to [-1, 1]
                              diagonal Gaussian squashed by tanh into       (F = D)
                              [low, high] (P = 2D)

The search's samplers (`zenzero.search.sampling`) draw from the same parameters in numpy; the trainer reads
log-probabilities at the sampled actions (Sampled MuZero's policy loss) and entropies through the head.
`ActionHead.params` turns a network's raw policy outputs into these parameters (the Gaussian's log
standard deviations are squashed into [LOG_STD_MIN, LOG_STD_MAX]). The Gaussian's entropy is that of the
Gaussian before the tanh (the squashed one has no closed form); it is what the entropy bonus keeps wide.
"""

from __future__ import annotations

import math
from typing import Protocol

import torch

from zenzero.specs import ActionSpec

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0
_LOG_STD_SHIFT = math.log(-LOG_STD_MIN / LOG_STD_MAX)  # sigmoid(shift) * (max - min) + min = 0
_EDGE = 1.0 - 1e-6  # actions on the bounds are read just inside them (atanh is infinite at +-1)


class ActionHead(Protocol):
    size: int          # P: the width of the policy parameters
    feature_size: int  # F: the width of an action as dynamics input

    def params(self, raw: torch.Tensor) -> torch.Tensor: ...
    def log_prob(self, params: torch.Tensor, actions: torch.Tensor) -> torch.Tensor: ...
    def entropy(self, params: torch.Tensor) -> torch.Tensor: ...
    def features(self, actions: torch.Tensor) -> torch.Tensor: ...


class Categorical:
    """Discrete actions: params [B, A] logits; actions [B, K] int64."""

    def __init__(self, num_actions: int):
        self.size = self.feature_size = num_actions

    def params(self, raw):
        return raw

    def log_prob(self, params, actions):
        """params [B, A], actions [B, K] -> [B, K]."""
        return torch.log_softmax(params, dim=-1).gather(-1, actions)

    def entropy(self, params):
        log_probs = torch.log_softmax(params, dim=-1)
        return -(log_probs.exp() * log_probs).sum(-1)

    def features(self, actions):
        """actions [B] -> one-hot [B, A]."""
        return torch.nn.functional.one_hot(actions, self.size).float()


class Factored:
    """D dimensions of `bins` choices each, independent given the state: params [B, D * bins] logits;
    actions [B, K, D] int64."""

    def __init__(self, dims: int, bins: int):
        self.dims, self.bins = dims, bins
        self.size = self.feature_size = dims * bins

    def params(self, raw):
        return raw

    def _log_softmax(self, params):
        return torch.log_softmax(params.reshape(*params.shape[:-1], self.dims, self.bins), dim=-1)

    def log_prob(self, params, actions):
        """params [B, D * bins], actions [B, K, D] -> [B, K]: the sum of each dimension's log-probability."""
        log_probs = self._log_softmax(params)[:, None].expand(-1, actions.shape[1], -1, -1)  # [B, K, D, bins]
        return log_probs.gather(-1, actions[..., None]).squeeze(-1).sum(-1)

    def entropy(self, params):
        log_probs = self._log_softmax(params)
        return -(log_probs.exp() * log_probs).sum((-2, -1))

    def features(self, actions):
        """actions [B, D] -> [B, D * bins]: one one-hot per dimension."""
        return torch.nn.functional.one_hot(actions, self.bins).float().flatten(-2)


class Gaussian:
    """Continuous actions in [low, high]: a = mid + half * tanh(u), u ~ N(mean, std) per dimension; params
    [B, 2D] (means, log standard deviations); actions [B, K, D] float32."""

    def __init__(self, low: tuple[float, ...], high: tuple[float, ...]):
        self.dims = len(low)
        self.size, self.feature_size = 2 * self.dims, self.dims
        low_t, high_t = torch.tensor(low, dtype=torch.float32), torch.tensor(high, dtype=torch.float32)
        self.mid, self.half = (high_t + low_t) / 2, (high_t - low_t) / 2

    def params(self, raw):
        """Returns (mean, log std) of raw outputs, the log std squashed into [LOG_STD_MIN, LOG_STD_MAX] with a
        raw 0 at log std 0: a new network's policy is wide (std 1 before the tanh), so that its samples
        reach the bounds of the action space."""
        mean, log_std = raw.split(self.dims, dim=-1)
        log_std = LOG_STD_MIN + (LOG_STD_MAX - LOG_STD_MIN) * torch.sigmoid(log_std + _LOG_STD_SHIFT)
        return torch.cat([mean, log_std], dim=-1)

    def scaled(self, actions):
        """Returns actions scaled from [low, high] to [-1, 1]."""
        return (actions - self.mid) / self.half

    def log_prob(self, params, actions):
        """params [B, 2D], actions [B, K, D] -> [B, K]: log N(u) - log|da/du| summed over dimensions."""
        mean, log_std = params[:, None, : self.dims], params[:, None, self.dims:]
        y = self.scaled(actions).clamp(-_EDGE, _EDGE)
        u = torch.atanh(y)
        normal = -0.5 * ((u - mean) / log_std.exp()) ** 2 - log_std - 0.5 * math.log(2 * math.pi)
        jacobian = torch.log1p(-y * y) + torch.log(self.half)
        return (normal - jacobian).sum(-1)

    def entropy(self, params):
        log_std = params[:, self.dims:]
        return (log_std + 0.5 * (1.0 + math.log(2 * math.pi))).sum(-1)

    def features(self, actions):
        """actions [B, D] -> [B, D] in [-1, 1]."""
        return self.scaled(actions.float())


def action_head(action: ActionSpec) -> ActionHead:
    """Returns the head of an action space (see the module's table)."""
    if action.kind == "discrete":
        return Categorical(action.num_actions)
    if action.kind == "factored":
        return Factored(action.shape[0], action.num_actions)
    return Gaussian(action.low, action.high)
