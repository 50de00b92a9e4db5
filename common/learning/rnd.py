"""RND curiosity (Burda et al. 2018, "Exploration by Random Network Distillation"), as the LightZero paper's
exploration study uses it: an intrinsic reward for reaching observations the learner has seen little of.

A fixed, randomly initialised target network maps the raw environment observation (not the latent state:
the paper found rewards of latent inputs noise-like) to a vector; a predictor network is trained to match
it. The predictor's squared error is large on observations it has rarely trained on and falls as it trains
on them. The intrinsic reward of the transition into observation o' is that error, min-max normalised
over the batch (`min_max`) and weighed by beta (`algorithm.rnd_weight`, 1/300: an episode of 300 steps
gains at most 1, the largest extrinsic return of MiniGrid). Inputs are normalised by their running mean
and variance (`RunningNorm`, as in the RND paper) before both networks.

Where the reward enters: **in the learner**, on each batch. The arranger sends the observations after the
actions that the batch's reward and n-step value targets count, with the targets' coefficients in those
rewards (`zenzero.bus.messages.NEXT_OBS`); the learner adds beta times the normalised errors through those
coefficients (`add_to_targets`), then trains the predictor on the same observations. Decided for
throughput and freshness: the learner already runs torch on every batch, the rewards come from the
newest predictor rather than the one of collection time, and nothing else changes (no second weights
topic, no torch in the arranger); the cost is K + n observations per sampled position on the bus instead
of one (MiniGrid's symbolic planes are 1,176 bytes: 3 MB a batch of 256 at K = n = 5). The model's reward
and value heads learn the sum, so the search plans towards novelty. The extrinsic return stays the env's
(the collectors' `train_return_mean`, the evaluator's `eval_return_mean`); the learner's metrics
`intrinsic_reward_mean` (per step) and `intrinsic_return` (the intrinsic share of the value targets of
the sampled positions) are the intrinsic ones.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from zenzero.config import AlgorithmConfig
from zenzero.models.parts import RunningNorm, as_float, mlp


def min_max(errors: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """Returns errors [B, M] scaled to [0, 1] by the smallest and largest of those with weight > 0 (0 where
    the weight is 0, and everywhere when they are all equal)."""
    valid = weights > 0
    if not valid.any():
        return torch.zeros_like(errors)
    low, high = errors[valid].min(), errors[valid].max()
    scaled = (errors - low) / (high - low) if high > low else torch.zeros_like(errors)
    return torch.where(valid, scaled, torch.zeros_like(errors))


class RND(nn.Module):
    """The target (fixed) and predictor networks over flattened observations, with input normalisation."""

    def __init__(self, obs_shape: tuple[int, ...], hidden: int, output: int):
        super().__init__()
        size = int(math.prod(obs_shape))
        self.norm = RunningNorm(size)
        self.target = mlp([size, hidden, hidden, output])
        self.predictor = mlp([size, hidden, hidden, output])
        for parameter in self.target.parameters():
            parameter.requires_grad_(False)

    def _inputs(self, obs: torch.Tensor) -> torch.Tensor:
        return self.norm(as_float(obs).flatten(1))

    def errors(self, obs: torch.Tensor) -> torch.Tensor:
        """Returns the predictor's mean squared error [N] on observations [N, *obs_shape] (with a gradient
        into the predictor only)."""
        x = self._inputs(obs)
        with torch.no_grad():
            target = self.target(x)
        return ((self.predictor(x) - target) ** 2).mean(-1)


class IntrinsicReward:
    """RND as the learner uses it: `step` gives a batch's intrinsic rewards and trains the predictor on them."""

    def __init__(self, obs_shape: tuple[int, ...], algo: AlgorithmConfig):
        self.weight = algo.rnd_weight
        self.rnd = RND(obs_shape, algo.rnd_hidden_size, algo.rnd_output_size)
        self.optimizer = torch.optim.Adam(self.rnd.predictor.parameters(), lr=algo.rnd_learning_rate)

    def step(self, next_obs: torch.Tensor, next_weights: torch.Tensor) -> tuple[torch.Tensor, float]:
        """next_obs [B, M, *obs_shape], next_weights [B, M] -> (beta times the min-max normalised errors [B, M],
        the predictor's loss before this step's update). The errors of all B x M observations are computed
        without a gradient; the input statistics and the predictor are updated with the first of each row,
        the observation the sampled position's action led to (B of them, so that the step costs a forward
        pass of the B x M and a training step of B: 10x less than training on all at K = n = 5)."""
        b, m = next_weights.shape
        with torch.no_grad():
            errors = self.rnd.errors(next_obs.reshape(b * m, *next_obs.shape[2:])).reshape(b, m)
        first, weights = next_obs[:, 0], next_weights[:, 0]
        if (weights > 0).any():
            self.rnd.norm.update(as_float(first[weights > 0]).flatten(1))
        loss = (self.rnd.errors(first) * weights).sum() / weights.sum().clamp(min=1.0)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        return self.weight * min_max(errors, next_weights), loss.item()

    def state(self) -> dict:
        return {"rnd": self.rnd.state_dict(), "rnd_optimizer": self.optimizer.state_dict()}

    def load_state(self, state: dict) -> None:
        """Restores a `state()`; raises ValueError if it does not fit this config."""
        if "rnd" not in state:
            raise ValueError("it has no RND state (its run had algorithm.rnd off)")
        try:
            self.rnd.load_state_dict(state["rnd"])
            self.optimizer.load_state_dict(state["rnd_optimizer"])
        except (RuntimeError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"its RND state does not fit this config: {exc}") from None


def add_to_targets(target_rewards: torch.Tensor, target_values: torch.Tensor, rewards: torch.Tensor,
                   reward_coefficients: torch.Tensor, value_coefficients: torch.Tensor
                   ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Returns the reward [B, K] and value [B, K+1] targets with rewards [B, M] of the learner's own added
    through the batch's coefficients (`zenzero.bus.messages.Batch`), and the value targets' added part."""
    added = torch.einsum("bkm,bm->bk", value_coefficients, rewards)
    return target_rewards + torch.einsum("bkm,bm->bk", reward_coefficients, rewards), target_values + added, added
