"""The MuZero loss and optimisation step, independent of the bus."""

from __future__ import annotations

import numpy as np
import torch

from zenzero.config import AlgorithmConfig, LearnerConfig
from zenzero.messages import Batch, EnvSpec, MessageError
from zenzero.model import MuZeroNet, check_params
from zenzero.support import scalar_to_support, support_to_scalar


def _tensor(array: np.ndarray) -> torch.Tensor:
    """Returns a tensor owning a copy of a (possibly read-only, decoded) array."""
    return torch.from_numpy(np.array(array, copy=True))


def _scale_gradient(x: torch.Tensor, scale: float) -> torch.Tensor:
    return x * scale + x.detach() * (1.0 - scale)


def _cross_entropy(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    return -(target * torch.log_softmax(logits, dim=-1)).sum(-1)


class MuZeroTrainer:
    """Owns the network and the optimiser; `train_step` applies one batch.

    Value targets come ready in the batch (bootstrapped from stored search values or a reanalyzer's fresh
    ones), so the learner keeps no target network and a batch holds one observation per position.
    """

    def __init__(self, spec: EnvSpec, algo: AlgorithmConfig, learner: LearnerConfig, seed: int = 0):
        torch.manual_seed(seed)
        self.algo = algo
        self.config = learner
        self.net = MuZeroNet(spec, algo)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=learner.learning_rate,
                                          weight_decay=learner.weight_decay)
        self.step = 0

    def train_step(self, batch: Batch) -> tuple[dict[str, float], np.ndarray]:
        """Applies one optimisation step; returns the step's losses and new priorities [B]
        (|predicted - target| value at the sampled positions)."""
        algo = self.algo
        self.net.train()
        value_target = _tensor(batch.target_values)
        actions = _tensor(batch.actions)
        target_policy = _tensor(batch.target_policies)
        policy_w = _tensor(batch.policy_weights)
        value_w = _tensor(batch.value_weights)
        reward_w = _tensor(batch.reward_weights)
        value_support = scalar_to_support(value_target, algo.value_support_size)
        reward_support = scalar_to_support(_tensor(batch.target_rewards), algo.reward_support_size)

        latent = self.net.represent(_tensor(batch.obs))
        policy_logits, value_logits = self.net.predict(latent)
        with torch.no_grad():
            predicted = support_to_scalar(value_logits, algo.value_support_size)
            priorities = (predicted - value_target[:, 0]).abs().numpy().astype(np.float32)
        policy_loss = _cross_entropy(policy_logits, target_policy[:, 0]) * policy_w[:, 0]
        value_loss = _cross_entropy(value_logits, value_support[:, 0]) * value_w[:, 0]
        reward_loss = torch.zeros_like(value_loss)
        unroll = actions.shape[1]
        for k in range(1, unroll + 1):
            latent, reward_logits = self.net.transition(_scale_gradient(latent, 0.5), actions[:, k - 1])
            policy_logits, value_logits = self.net.predict(latent)
            scale = 1.0 / unroll
            policy_loss = policy_loss + scale * _cross_entropy(policy_logits, target_policy[:, k]) * policy_w[:, k]
            value_loss = value_loss + scale * _cross_entropy(value_logits, value_support[:, k]) * value_w[:, k]
            reward_loss = reward_loss + scale * _cross_entropy(reward_logits, reward_support[:, k - 1]) * reward_w[:, k - 1]
        per_sample = (algo.policy_loss_weight * policy_loss + algo.value_loss_weight * value_loss
                      + algo.reward_loss_weight * reward_loss)
        loss = (per_sample * _tensor(batch.weights)).mean()  # importance weights of prioritized sampling
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        grad_norm = torch.nn.utils.clip_grad_norm_(self.net.parameters(), self.config.grad_clip)
        self.optimizer.step()
        self.step += 1
        return {
            "loss": loss.item(),
            "priority_mean": float(priorities.mean()),
            "policy_loss": policy_loss.mean().item(),
            "value_loss": value_loss.mean().item(),
            "reward_loss": reward_loss.mean().item(),
            "grad_norm": float(grad_norm),
            "value_target_mean": float(value_target[:, 0].mean()),
        }, priorities

    def state(self) -> dict:
        """Returns what a checkpoint holds: weights, optimiser state and step."""
        return {"net": self.net.state_dict(), "optimizer": self.optimizer.state_dict(), "step": self.step}

    def load_state(self, state) -> None:
        """Restores a `state()`; raises ValueError saying what does not fit this trainer's config."""
        if not isinstance(state, dict) or not {"net", "optimizer", "step"} <= state.keys():
            raise ValueError("not a learner checkpoint (expected a mapping with net, optimizer and step)")
        try:
            check_params(self.net, {name: np.asarray(t) for name, t in state["net"].items()})
        except (MessageError, AttributeError, TypeError) as exc:
            raise ValueError(f"its network does not fit this config: {exc}") from None
        if not isinstance(state["step"], int) or state["step"] < 0:
            raise ValueError(f"step: expected an integer >= 0, got {state['step']!r}")
        self.net.load_state_dict(state["net"])
        try:
            self.optimizer.load_state_dict(state["optimizer"])
        except (ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"its optimizer state does not fit this config: {exc}") from None
        self.step = state["step"]
