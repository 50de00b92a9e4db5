"""The optimisation step: unroll the network over a batch, sum the enabled loss terms, step the optimiser.

Value targets come ready in the batch (bootstrapped from stored search values or a reanalyzer's fresh
ones), or, with `algorithm.value_bootstrap: target`, are recomputed here from the batch's bootstrap
observations by a target network, a copy of the network refreshed every `learner.target_update_interval`
steps (LightZero's choice). With `algorithm.rnd`, RND's intrinsic rewards are added to the reward and value
targets (`zenzero.learning.rnd`). With `algorithm.augmentation`, image observations are shifted and scaled at
random first (`zenzero.learning.augment`).
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Protocol

import numpy as np
import torch

from zenzero.bus.messages import BOOTSTRAPS, NEXT_OBS, Batch
from zenzero.config import AlgorithmConfig, Config, ConfigError
from zenzero.learning.augment import augment
from zenzero.learning.losses import BatchTensors, LossTerm, make_loss_terms, tensor
from zenzero.learning.optim import learning_rate_at, make_optimizer, set_learning_rate
from zenzero.learning.rnd import IntrinsicReward, add_to_targets
from zenzero.models.params import ParamsError, check_params
from zenzero.models.protocol import Network, NetworkOutput
from zenzero.models.registry import make_model
from zenzero.models.support import support_to_scalar
from zenzero.specs import DataSpec


class Training(Protocol):
    """What the trainer asks of an algorithm (its entry in the table of `zenzero.algorithms`): the network
    capabilities it needs, its unroll, and its loss terms beyond the common ones."""

    needs: frozenset[str]

    def unroll(self, net: Network, data: BatchTensors, algo: AlgorithmConfig) -> list[NetworkOutput]: ...
    def extra_terms(self, algo: AlgorithmConfig) -> list[LossTerm]: ...


class Trainer:
    """Owns the network, its optimiser and (with target bootstraps) its target network; `train_step`
    applies one batch, unrolled and scored as `algorithm` says (`zenzero.algorithms.make_trainer` builds
    the trainer of a config)."""

    def __init__(self, spec: DataSpec, config: Config, algorithm: Training, *, seed: int = 0):
        self.config = config.learner
        self.algo = config.algorithm
        self.algorithm = algorithm
        self.net = make_model(spec.env, config, needs=algorithm.needs, seed=seed)
        try:
            self.terms = make_loss_terms(config, spec, self.net, algorithm.extra_terms(config.algorithm))
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        self.optimizer = make_optimizer(self.net.parameters(), self.config)
        self.target_net = None
        if config.algorithm.value_bootstrap == "target":
            self.target_net = copy.deepcopy(self.net).eval()
        self.intrinsic = IntrinsicReward(spec.env.obs_shape, config.algorithm) if config.algorithm.rnd else None
        self.augmentation = tuple(config.algorithm.augmentation)
        if self.augmentation and len(spec.env.obs_shape) != 3:
            raise ConfigError(f"algorithm.augmentation: augments images [C, H, W]; this environment's observations "
                              f"are {spec.env.obs_shape}")
        self.generator = torch.Generator().manual_seed(seed)
        self.step = 0

    @property
    def extras(self) -> tuple[str, ...]:
        """Returns what the learner asks batches to carry: what its terms need (read from the terms each time,
        so that a term added to `terms` gets it), the bootstrap observations of a target network, RND's next
        observations."""
        needs = {need for term in self.terms for need in term.needs}
        if self.target_net is not None:
            needs.add(BOOTSTRAPS)
        if self.intrinsic is not None:
            needs.add(NEXT_OBS)
        return tuple(sorted(needs))

    @torch.no_grad()
    def bootstrapped_values(self, batch: Batch) -> np.ndarray:
        """Returns the batch's value targets [B, K+1] bootstrapped from the target network's values of its
        bootstrap observations."""
        b, k1 = batch.value_partials.shape
        obs = tensor(batch.bootstrap_obs).reshape(b * k1, *batch.bootstrap_obs.shape[2:])
        values = support_to_scalar(self.target_net.initial(obs).value_logits, self.target_net.value_support)
        return batch.value_partials + batch.bootstrap_discounts * values.numpy().reshape(b, k1)

    def train_step(self, batch: Batch) -> tuple[dict[str, float], np.ndarray]:
        """Applies one optimisation step; returns the step's losses and new priorities [B]
        (|predicted - target| value at the sampled positions, plus `learner.priority_reward_weight` times
        the largest |predicted - target| reward over each one's unroll)."""
        self.net.train()
        target_values = self.bootstrapped_values(batch) if self.target_net is not None else None
        data = BatchTensors.of(batch, target_values)
        intrinsic_metrics = {}
        if self.intrinsic is not None:
            data, intrinsic_metrics = self._add_intrinsic(batch, data)
        if self.augmentation:  # EfficientZero's: the observations and the consistency loss's targets alike
            unroll_obs = data.unroll_obs
            data = dataclasses.replace(data, obs=augment(data.obs, self.augmentation, self.generator),
                                       unroll_obs=None if unroll_obs is None else
                                       augment(unroll_obs, self.augmentation, self.generator))
        observe = getattr(self.net, "observe", None)
        if observe is not None:  # networks that learn the observations' statistics (normalize_obs)
            observe(data.obs)
        steps = self.algorithm.unroll(self.net, data, self.algo)
        with torch.no_grad():
            predicted = support_to_scalar(steps[0].value_logits, self.net.value_support)
            priorities = (predicted - data.target_values[:, 0]).abs()
            if self.config.priority_reward_weight:
                priorities += self.config.priority_reward_weight * reward_errors(steps, data, self.net).amax(1)
            priorities = priorities.numpy().astype(np.float32)
        per_term = {term.name: term(steps, data) for term in self.terms}
        per_sample = sum(term.weight * per_term[term.name] for term in self.terms)
        loss = (per_sample * data.importance_weights).mean()  # importance weights of prioritized sampling
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        set_learning_rate(self.optimizer, learning_rate_at(self.step, self.config))
        grad_norm = torch.nn.utils.clip_grad_norm_(self.net.parameters(), self.config.grad_clip)
        self.optimizer.step()
        self.step += 1
        if self.target_net is not None and self.step % self.config.target_update_interval == 0:
            self.target_net.load_state_dict(self.net.state_dict())
        return {
            "loss": loss.item(),
            "priority_mean": float(priorities.mean()),
            **{name: value.mean().item() for name, value in per_term.items()},
            "grad_norm": float(grad_norm),
            "learning_rate": self.optimizer.param_groups[0]["lr"],
            "value_target_mean": float(data.target_values[:, 0].mean()),
            **intrinsic_metrics,
        }, priorities

    def _add_intrinsic(self, batch: Batch, data: BatchTensors) -> tuple[BatchTensors, dict[str, float]]:
        """Returns the batch's tensors with RND's intrinsic rewards in the targets (having trained the
        predictor on them), and the intrinsic metrics."""
        if batch.next_obs is None:
            raise ValueError("algorithm.rnd: the batch lacks next_obs (the arranger did not send the NEXT_OBS extra)")
        weights = tensor(batch.next_weights)
        rewards, rnd_loss = self.intrinsic.step(tensor(batch.next_obs), weights)
        target_rewards, target_values, added = add_to_targets(
            data.target_rewards, data.target_values, rewards, tensor(batch.reward_coefficients),
            tensor(batch.value_coefficients))
        metrics = {"rnd_loss": rnd_loss,
                   "intrinsic_reward_mean": float((rewards * weights).sum() / weights.sum().clamp(min=1.0)),
                   "intrinsic_return": float(added[:, 0].mean())}
        return dataclasses.replace(data, target_rewards=target_rewards, target_values=target_values), metrics

    def state(self) -> dict:
        """Returns what a checkpoint holds: weights, optimiser state, step (and the target network's weights,
        RND's networks and optimiser)."""
        state = {"net": self.net.state_dict(), "optimizer": self.optimizer.state_dict(), "step": self.step}
        if self.target_net is not None:
            state["target_net"] = self.target_net.state_dict()
        if self.intrinsic is not None:
            state.update(self.intrinsic.state())
        return state

    def load_state(self, state) -> None:
        """Restores a `state()`; raises ValueError saying what does not fit this trainer's config."""
        if not isinstance(state, dict) or not {"net", "optimizer", "step"} <= state.keys():
            raise ValueError("not a learner checkpoint (expected a mapping with net, optimizer and step)")
        try:
            check_params(self.net, {name: np.asarray(t) for name, t in state["net"].items()})
        except (ParamsError, AttributeError, TypeError) as exc:
            raise ValueError(f"its network does not fit this config: {exc}") from None
        if not isinstance(state["step"], int) or state["step"] < 0:
            raise ValueError(f"step: expected an integer >= 0, got {state['step']!r}")
        self.net.load_state_dict(state["net"])
        try:
            self.optimizer.load_state_dict(state["optimizer"])
        except (ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"its optimizer state does not fit this config: {exc}") from None
        if self.intrinsic is not None:
            self.intrinsic.load_state(state)
        if self.target_net is not None:
            self.target_net.load_state_dict(state.get("target_net", state["net"]))
        self.step = state["step"]


def reward_errors(steps, data: BatchTensors, net) -> torch.Tensor:
    """Returns |predicted - target| reward [B, K] at each recurrent step of the unroll (0 past an episode's end)."""
    predicted = torch.stack([support_to_scalar(out.reward_logits, net.reward_support) for out in steps[1:]], 1)
    return (predicted - data.target_rewards).abs() * data.reward_weights
