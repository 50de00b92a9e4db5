"""The loss as a sum of terms (acme's habit: a loss is a small object holding its own hyperparameters).

A term is called with the network's unroll over a batch and the batch's tensors, and returns a loss per
sample [B]; the trainer sums `term.weight * term(...)` over the enabled terms (weight > 0), weighs each
sample by its importance weight and takes the mean. A term that needs more of the batch than the targets
names it in `needs` (of `zenzero.bus.messages.BATCH_EXTRAS`), and the learner asks the arranger for it.

MuZero's scaling of the unroll (MuZero paper, appendix G "Training", and its pseudocode's
`update_weights`): the loss of every recurrent step k >= 1 is scaled by 1/K, "so that the total gradient
has similar magnitude irrespective of how many steps we unroll for" (`over_unroll`); the gradient of the
hidden state passed into each further dynamics step is halved, "so that the total gradient applied to the
dynamics function stays constant" (`unroll`; the representation's output enters the first step
unscaled, as in the pseudocode; a value prefix's LSTM memory, packed in the latent, is not scaled, as in
EfficientZero).

Terms here: policy, value, reward (or EfficientZero's value prefix: the same term on the arranger's prefix
targets), policy entropy, and EfficientZero's consistency (MuZero w/ SSL). A term that needs the network
itself (not only its unroll) holds it. Stochastic MuZero's chance and commitment terms read the
`ChanceStep` of each step of its unroll (`stochastic_unroll`). Which unroll and which extra terms an
algorithm trains with is its entry's in the table of algorithms (`zenzero.algorithms`, through
`zenzero.learning.strategies`). RND is not a term of this loss: it changes
the targets and trains a predictor of its own (`zenzero.learning.rnd`, applied by the trainer).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import torch

from zenzero.bus.messages import UNROLL_OBS, Batch
from zenzero.config import Config
from zenzero.models.actions import ActionHead, action_head
from zenzero.models.protocol import ChanceStep, Network, NetworkOutput
from zenzero.models.support import scalar_to_support
from zenzero.specs import DataSpec


def tensor(array: np.ndarray) -> torch.Tensor:
    """Returns a tensor owning a copy of a (possibly read-only, decoded) array."""
    return torch.from_numpy(np.array(array, copy=True))


@dataclass(frozen=True)
class BatchTensors:
    """A batch's arrays as tensors (shapes as in `Batch`); `target_values` may be the learner's own
    (target-network bootstraps)."""

    obs: torch.Tensor
    actions: torch.Tensor
    target_rewards: torch.Tensor
    reward_weights: torch.Tensor
    target_policies: torch.Tensor
    policy_weights: torch.Tensor
    target_values: torch.Tensor
    value_weights: torch.Tensor
    importance_weights: torch.Tensor
    sampled_actions: torch.Tensor | None = None
    unroll_obs: torch.Tensor | None = None
    chance_outcomes: torch.Tensor | None = None

    @classmethod
    def of(cls, batch: Batch, target_values: np.ndarray | None = None) -> "BatchTensors":
        return cls(
            obs=tensor(batch.obs), actions=tensor(batch.actions), target_rewards=tensor(batch.target_rewards),
            reward_weights=tensor(batch.reward_weights), target_policies=tensor(batch.target_policies),
            policy_weights=tensor(batch.policy_weights),
            target_values=tensor(batch.target_values if target_values is None else target_values),
            value_weights=tensor(batch.value_weights), importance_weights=tensor(batch.importance_weights),
            sampled_actions=None if batch.sampled_actions is None else tensor(batch.sampled_actions),
            unroll_obs=None if batch.unroll_obs is None else tensor(batch.unroll_obs),
            chance_outcomes=None if batch.chance_outcomes is None else tensor(batch.chance_outcomes))


def scale_gradient(x: torch.Tensor, scale: float) -> torch.Tensor:
    """Returns x unchanged in the forward pass, with its gradient multiplied by `scale`."""
    return x * scale + x.detach() * (1.0 - scale)


def unroll(net: Network, obs: torch.Tensor, actions: torch.Tensor,
           value_prefix_horizon: int = 0) -> list[NetworkOutput]:
    """Returns the K + 1 steps of the network's unroll: from the observations [B, ...], then after each of
    the actions [B, K, ...]; the gradient of each hidden state passed on to a further dynamics step is halved
    (not a value prefix's memory's). With a value prefix, its memory restarts after every
    `value_prefix_horizon` steps, as in the search."""
    out = net.initial(obs)
    steps = [out]
    latent = out.latent
    for k in range(actions.shape[1]):
        if value_prefix_horizon:
            reset = torch.full((actions.shape[0],), k % value_prefix_horizon == 0)
            out = net.recurrent(latent, actions[:, k], reset=reset)
        else:
            out = net.recurrent(latent, actions[:, k])
        steps.append(out)
        latent = halve_state_gradient(net, out.latent)
    return steps


def halve_state_gradient(net: Network, latent: torch.Tensor) -> torch.Tensor:
    """Returns the latent passed on to the next dynamics step, its state's gradient halved: through the
    network's `scale_state_gradient` where it has one (a value prefix's memory packed in the latent keeps its
    whole gradient, as in EfficientZero), else the whole latent's."""
    scale = getattr(net, "scale_state_gradient", None)
    return scale_gradient(latent, 0.5) if scale is None else scale(latent, 0.5)


def straight_through(logits: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Returns (code, soft): the one-hot code of the largest logit [B, C], whose gradient is the softmax's
    (the straight-through estimator), and the softmax itself."""
    soft = torch.softmax(logits, dim=-1)
    hard = torch.nn.functional.one_hot(soft.argmax(-1), soft.shape[-1]).to(soft.dtype)
    return hard + (soft - soft.detach()), soft  # exactly one-hot forward


def stochastic_unroll(net: Network, obs: torch.Tensor, actions: torch.Tensor, unroll_obs: torch.Tensor | None,
                      true_codes: torch.Tensor | None = None) -> list[NetworkOutput]:
    """Stochastic MuZero's unroll: after each action the afterstate, then the chance code of the transition
    (the encoder's of the observations before and after it, obs then unroll_obs [B, K, ...], straight-through;
    or the env's own outcomes true_codes [B, K]), then the dynamics from both. Step k >= 1 carries its
    `ChanceStep`; hidden states passed on are gradient-halved as in `unroll`."""
    out = net.initial(obs)
    steps = [out]
    latent = out.latent
    for k in range(actions.shape[1]):
        after = net.afterstate(latent, actions[:, k])
        if true_codes is not None:
            code = torch.nn.functional.one_hot(true_codes[:, k], after.policy_logits.shape[-1]).float()
            soft = code
        else:
            code, soft = straight_through(net.encode(obs if k == 0 else unroll_obs[:, k - 1], unroll_obs[:, k]))
        out = net.chance(after.latent, code)
        steps.append(dataclasses.replace(out, chance=ChanceStep(after.policy_logits, after.value_logits, code, soft)))
        latent = halve_state_gradient(net, out.latent)
    return steps


def over_unroll(per_step: list[torch.Tensor], first_is_initial: bool = True) -> torch.Tensor:
    """Returns the per-sample sum of step losses, each recurrent step's scaled by 1/K."""
    recurrent = per_step[1:] if first_is_initial else per_step
    k = max(len(recurrent), 1)
    total = per_step[0] if first_is_initial else torch.zeros_like(per_step[0])
    for loss in recurrent:
        total = total + loss / k
    return total


def cross_entropy(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    return -(target * torch.log_softmax(logits, dim=-1)).sum(-1)


def scalar_loss(logits: torch.Tensor, targets: torch.Tensor, support: int) -> torch.Tensor:
    """Returns the loss of a value or reward head against scalar targets [...]: cross-entropy with their
    two-hot encoding on a categorical support, or the squared error of a scalar head (support 0)."""
    if support == 0:
        return (logits[..., 0] - targets) ** 2
    return cross_entropy(logits, scalar_to_support(targets, support))


class LossTerm(Protocol):
    """One term of the loss: `weight` from config, the batch extras it `needs`, a loss per sample [B]."""

    name: str
    weight: float
    needs: tuple[str, ...]

    def __call__(self, steps: list[NetworkOutput], batch: BatchTensors) -> torch.Tensor: ...


@dataclass(frozen=True)
class PolicyLoss:
    """Cross-entropy between the search policy and the network's. For sampled search (Sampled MuZero) the
    targets are the search's shares over the K sampled actions, and the network's log-probabilities are read
    at those actions through its action head (`zenzero.models.actions`: categorical, factored or Gaussian):
    -sum_k target_k log pi(a_k). The correction beta_hat / beta of the Sampled MuZero paper is in the trees'
    priors (`zenzero.search.sampling`), so the visit shares already estimate the improved policy."""

    weight: float
    head: ActionHead = field(compare=False, repr=False)
    sampled: bool = False
    name: str = "policy_loss"
    needs: tuple[str, ...] = ()

    def __call__(self, steps, batch):
        losses = []
        for k, out in enumerate(steps):
            target = batch.target_policies[:, k]
            if self.sampled:
                loss = -(target * self.head.log_prob(out.policy_logits, batch.sampled_actions[:, k])).sum(-1)
            else:
                loss = cross_entropy(out.policy_logits, target)
            losses.append(loss * batch.policy_weights[:, k])
        return over_unroll(losses)


@dataclass(frozen=True)
class ValueLoss:
    """Cross-entropy between the categorical value and the two-hot n-step value target (the squared error
    of a scalar value head, support 0)."""

    weight: float
    support: int
    name: str = "value_loss"
    needs: tuple[str, ...] = ()

    def __call__(self, steps, batch):
        return over_unroll([scalar_loss(out.value_logits, batch.target_values[:, k], self.support)
                            * batch.value_weights[:, k] for k, out in enumerate(steps)])


@dataclass(frozen=True)
class RewardLoss:
    """Cross-entropy between the categorical reward of each recurrent step and the two-hot reward (with a
    value prefix, the arranger's targets are value prefixes and the term is named `value_prefix_loss`)."""

    weight: float
    support: int
    name: str = "reward_loss"
    needs: tuple[str, ...] = ()

    def __call__(self, steps, batch):
        return over_unroll([scalar_loss(out.reward_logits, batch.target_rewards[:, k - 1], self.support)
                            * batch.reward_weights[:, k - 1] for k, out in enumerate(steps) if k > 0],
                           first_is_initial=False)


@dataclass(frozen=True)
class EntropyBonus:
    """Minus the entropy of the network's policy (through its action head), so that minimising the loss keeps
    the policy wide (exploration; the LightZero paper's study uses weights 0.05 and 0.005)."""

    weight: float
    head: ActionHead = field(compare=False, repr=False)
    name: str = "policy_entropy_loss"
    needs: tuple[str, ...] = ()

    def __call__(self, steps, batch):
        return over_unroll([-self.head.entropy(out.policy_logits) * batch.policy_weights[:, k]
                            for k, out in enumerate(steps)])


@dataclass(frozen=True)
class ConsistencyLoss:
    """EfficientZero's temporal consistency (its paper, section 4.1): minus the cosine similarity between the
    predicted projection of the dynamics' latent after k actions and the projection of the representation of
    the observation actually reached k steps on, for k = 1..K, with no gradient through that target branch
    (SimSiam's stop-gradient). Steps past the episode's end weigh 0. The network must have `project`."""

    weight: float
    net: Network = field(compare=False, repr=False)
    name: str = "consistency_loss"
    needs: tuple[str, ...] = (UNROLL_OBS,)

    def __call__(self, steps, batch):
        b, k = batch.unroll_obs.shape[:2]
        with torch.no_grad():
            reached = self.net.initial(batch.unroll_obs.flatten(0, 1)).latent
            targets = self.net.project(reached, with_prediction=False).reshape(b, k, -1)
        losses = []
        for i in range(1, k + 1):
            predicted = self.net.project(steps[i].latent, with_prediction=True)
            similarity = torch.nn.functional.cosine_similarity(predicted, targets[:, i - 1], dim=-1)
            losses.append(-similarity * batch.policy_weights[:, i])
        return over_unroll(losses, first_is_initial=False)


@dataclass(frozen=True)
class ChanceLoss:
    """Stochastic MuZero's chance prediction: at each recurrent step, cross-entropy of the afterstate's chance
    logits against the code that followed it (no gradient into the code: the encoder learns from the
    dynamics and the commitment term)."""

    weight: float
    name: str = "chance_loss"
    needs: tuple[str, ...] = (UNROLL_OBS,)

    def __call__(self, steps, batch):
        return over_unroll([cross_entropy(out.chance.chance_logits, out.chance.code.detach())
                            * batch.reward_weights[:, k] for k, out in enumerate(steps[1:])], first_is_initial=False)


@dataclass(frozen=True)
class AfterstateValueLoss:
    """Stochastic MuZero's afterstate value: Q of the action taken at each unroll step against the value
    target of the position it was taken in (the target of that position's value), as `ValueLoss`."""

    weight: float
    support: int
    name: str = "afterstate_value_loss"
    needs: tuple[str, ...] = ()

    def __call__(self, steps, batch):
        return over_unroll([scalar_loss(out.chance.q_logits, batch.target_values[:, k], self.support)
                            * batch.value_weights[:, k] for k, out in enumerate(steps[1:])], first_is_initial=False)


@dataclass(frozen=True)
class CommitmentLoss:
    """Stochastic MuZero's commitment: the squared distance between the chance encoder's softmax and the
    one-hot code taken from it, so that the encoder commits to one code per transition."""

    weight: float
    name: str = "commitment_loss"
    needs: tuple[str, ...] = (UNROLL_OBS,)

    def __call__(self, steps, batch):
        return over_unroll([((out.chance.code.detach() - out.chance.soft_code) ** 2).sum(-1)
                            * batch.reward_weights[:, k] for k, out in enumerate(steps[1:])], first_is_initial=False)


def make_loss_terms(config: Config, spec: DataSpec, net: Network, extra: list[LossTerm] = ()) -> list[LossTerm]:
    """Returns the common terms the config enables and the algorithm's `extra` ones, those whose weight is
    above 0; raises ValueError when the network lacks what an enabled term needs."""
    algo = config.algorithm
    head = getattr(net, "action_head", None) or action_head(spec.action)
    terms = [PolicyLoss(algo.policy_loss_weight, head, sampled=spec.num_sampled > 0),
             ValueLoss(algo.value_loss_weight, algo.value_support_size),
             RewardLoss(algo.reward_loss_weight if algo.unroll_steps else 0.0,  # AlphaZero's no unroll: no rewards
                        algo.reward_support_size,
                        name="value_prefix_loss" if algo.value_prefix_horizon else "reward_loss"),
             EntropyBonus(algo.entropy_loss_weight, head), *extra]
    if algo.consistency_loss_weight > 0:
        if not callable(getattr(net, "project", None)):
            raise ValueError(f"algorithm.consistency_loss_weight: network {algo.network!r} has no projection heads "
                             "(a project(latent, with_prediction) method); mlp and resnet have them")
        terms.append(ConsistencyLoss(algo.consistency_loss_weight, net))
    return [term for term in terms if term.weight > 0]
