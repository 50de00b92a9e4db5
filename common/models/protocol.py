"""The model protocol: what search, acting and training ask of a network, with typed outputs.

Two sides of one network:
- `Network` (torch, with gradients) is what the trainer unrolls: `initial(obs)` and `recurrent(latent,
  action)` return a `NetworkOutput` of logits. Every network file implements it; `registry.make_model`
  is the only place one is built.
- `Model` (numpy in, numpy out, no gradients) is what the search calls, on scalar values and rewards:
  `initial` -> `RootOutput`, `recurrent` -> `RecurrentOutput`, and for Stochastic MuZero `afterstate` ->
  `AfterstateOutput` and `chance` -> `RecurrentOutput`. `zenzero.models.inference.InferenceModel` wraps
  any Network as a Model; `SimulatorModel` (below) is AlphaZero's: the real rules instead of dynamics.

Latent states are one array per node ([B, ...]); a network that carries more recurrent state (the LSTM of
EfficientZero's value prefix, `zenzero.models.parts.ValuePrefix`) packs it into that array, and its
`recurrent` takes `reset` [B] bool, the rows whose memory restarts at zero before the step. Actions are
[B, *action_shape] of the action spec's dtype (int64 indices, float32 vectors). P, the width of the
policy parameters, is the number of actions for a categorical head (2 x D for a Gaussian, D x bins for a
factored head).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, Sequence

import numpy as np

if TYPE_CHECKING:
    import torch

    from zenzero.games import Game


# the optional parts of a network, which an algorithm may need (`zenzero.models.capabilities` reads which a
# network has; `zenzero.models.registry.make_model` passes the ones its algorithm needs to its constructor)
AFTERSTATE = "afterstate"      # `afterstate` and `chance` steps (Stochastic MuZero's chance nodes)
VALUE_PREFIX = "value_prefix"  # `recurrent` takes `reset` (EfficientZero's value prefix)


# numpy side: what the search reads


@dataclass(frozen=True)
class RootOutput:
    """The model's view of B root observations.

    latent         [B, ...] float32: hidden states
    policy_logits  [B, P] float32: prior policy parameters
    value          [B] float32: predicted values, from the view of the player to move
    """

    latent: np.ndarray
    policy_logits: np.ndarray
    value: np.ndarray


@dataclass(frozen=True)
class RecurrentOutput:
    """One step of the learned dynamics from B hidden states.

    latent         [B, ...] float32: the next hidden states
    reward         [B] float32: the reward of the step (the value prefix for a value-prefix model)
    policy_logits  [B, P] float32
    value          [B] float32
    """

    latent: np.ndarray
    reward: np.ndarray
    policy_logits: np.ndarray
    value: np.ndarray


@dataclass(frozen=True)
class AfterstateOutput:
    """Stochastic MuZero's afterstate after an action, before chance acts.

    afterstate     [B, ...] float32
    chance_logits  [B, C] float32: the distribution of the C chance outcomes
    value          [B] float32: the afterstate's value (Q of the action)
    """

    afterstate: np.ndarray
    chance_logits: np.ndarray
    value: np.ndarray


@dataclass(frozen=True)
class PredictionOutput:
    """A network's evaluation of N positions without a latent state (AlphaZero plans with the real rules).

    policy_logits  [N, A] float32
    value          [N] float32: from the view of each position's player to move
    """

    policy_logits: np.ndarray
    value: np.ndarray


class Model(Protocol):
    """A model the search can plan with; `version` and `learner_step` name the weights it holds."""

    version: int
    learner_step: int

    def initial(self, obs: np.ndarray) -> RootOutput: ...
    def recurrent(self, latent: np.ndarray, action: np.ndarray, reset: np.ndarray | None = None) -> RecurrentOutput: ...
    def afterstate(self, latent: np.ndarray, action: np.ndarray) -> AfterstateOutput: ...
    def chance(self, afterstate: np.ndarray, outcome: np.ndarray) -> RecurrentOutput: ...


class SimulatorModel:
    """AlphaZero's model: the game's own rules step the search, the network only evaluates positions.

    `evaluate(games)` returns the policy logits and values of each game's position, from the view of its
    player to move, as `zenzero.search.alphazero_search` asks.
    """

    def __init__(self, model: Model):
        self.model = model

    @property
    def version(self) -> int:
        return self.model.version

    @property
    def learner_step(self) -> int:
        return self.model.learner_step

    def evaluate(self, games: Sequence["Game"]) -> PredictionOutput:
        out = self.model.initial(np.stack([np.asarray(g.observation(), np.float32) for g in games]))
        return PredictionOutput(policy_logits=out.policy_logits, value=out.value)


# torch side: what the trainer unrolls


@dataclass(frozen=True)
class ChanceStep:
    """What Stochastic MuZero's unroll adds to each recurrent step (`zenzero.learning.losses.stochastic_unroll`):
    the afterstate of the step's action, and the chance code that led on from it.

    chance_logits  [B, C]: the afterstate prediction's distribution over the C codes (sigma)
    q_logits       [B, 2n+1]: the afterstate's value (Q of the action), categorical like value_logits
    code           [B, C]: the one-hot code the dynamics took (straight-through: the encoder's gradient)
    soft_code      [B, C]: the encoder's softmax, which the commitment loss pulls towards the one-hot code
    """

    chance_logits: "torch.Tensor"
    q_logits: "torch.Tensor"
    code: "torch.Tensor"
    soft_code: "torch.Tensor"


@dataclass(frozen=True)
class NetworkOutput:
    """One step of a network's unroll, as torch tensors that carry gradients.

    latent          [B, ...]: the hidden state
    policy_logits   [B, P]
    value_logits    [B, 2n+1]: categorical value over the value support (`zenzero.models.support`)
    reward_logits   [B, 2m+1]: categorical reward (or value prefix) of the step that led here; None at the
                    initial step
    chance          Stochastic MuZero's afterstate and chance code of the step that led here, else None
    """

    latent: "torch.Tensor"
    policy_logits: "torch.Tensor"
    value_logits: "torch.Tensor"
    reward_logits: "torch.Tensor | None" = None
    chance: ChanceStep | None = None


class Network(Protocol):
    """A trainable network (a torch.nn.Module). `value_support` and `reward_support` are the n and m of its
    categorical heads. `action_head` (`zenzero.models.actions`) says what its policy parameters mean and
    how it takes actions; a network without one is taken to have categorical logits over discrete actions.
    Networks with chance nodes (Stochastic MuZero) add `afterstate(latent, action)` (a NetworkOutput whose
    latent is the afterstate, policy_logits the chance logits and value_logits its value), `chance(afterstate,
    code)` (a NetworkOutput like `recurrent`'s; code [B] int64 indices, or [B, C] one-hot floats that carry
    a gradient) and `encode(obs, next_obs)` -> [B, C], the chance encoder's logits of the chance outcome of
    the transition between the two observations. Networks trained with the
    consistency loss add `project(latent, with_prediction)` -> [B, P] (`zenzero.models.parts.ProjectionHeads`).
    Networks with a value prefix take `reset` [B] bool in `recurrent` (see the module's doc) and have
    `scale_state_gradient(latent, scale)`, the latent with its state's gradient scaled and its memory's not
    (without it the trainer scales the whole latent). A network that
    keeps statistics of the observations (`zenzero.models.parts.RunningNorm`) has `observe(obs)`, which the
    trainer calls with each batch's observations before the unroll."""

    value_support: int
    reward_support: int

    def initial(self, obs: "torch.Tensor") -> NetworkOutput: ...
    def recurrent(self, latent: "torch.Tensor", action: "torch.Tensor") -> NetworkOutput: ...
