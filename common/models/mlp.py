"""MuZero's three functions as MLPs, for vector observations: representation h, dynamics g and prediction f.

Latent states are min-max scaled to [0, 1] per sample, as in the MuZero paper, so that the dynamics
network's inputs stay in the same range however deep the unroll (`algorithm.latent_scale`; none leaves them
unscaled, for values that hang on small differences between states: the LayerNorm inside the MLPs keeps the
activations in range). Values and rewards are categorical over the supports of `zenzero.models.support`.
Any action space: the policy head and the dynamics' action input come from its `zenzero.models.actions`
head (categorical, factored or Gaussian). Observations are normalised by running statistics with
`algorithm.normalize_obs` (`RunningNorm`). When its algorithm needs chance nodes (`needs` holds
`protocol.AFTERSTATE`: Stochastic MuZero), Stochastic MuZero's parts: afterstate dynamics and prediction
(chance logits and Q), a chance encoder (a two-layer MLP, the LightZero paper's, of the observations before
and after the transition: the Stochastic MuZero paper's e(o<=t+1), since which tile chance placed shows only
against the board it was placed on), and dynamics from (afterstate, code). EfficientZero's projection heads
and value prefix are there when the config turns them on (`zenzero.models.parts`).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from zenzero.config import AlgorithmConfig
from zenzero.models.actions import action_head
from zenzero.models.parts import LATENT_SCALES, Heads, RunningNorm, ValuePrefix, as_float, mlp, projection_heads
from zenzero.models.protocol import AFTERSTATE, NetworkOutput
from zenzero.specs import EnvSpec


class MLPNetwork(Heads, nn.Module):
    """Implements `zenzero.models.protocol.Network` for vector (or flattened) observations."""

    def __init__(self, spec: EnvSpec, algo: AlgorithmConfig, needs: frozenset[str] = frozenset()):
        super().__init__()
        self.action_head = action_head(spec.action)
        self.value_support = algo.value_support_size
        self.reward_support = algo.reward_support_size
        obs_size = int(math.prod(spec.obs_shape))
        hidden, latent = algo.hidden_size, algo.latent_size
        self.obs_norm = RunningNorm(obs_size) if algo.normalize_obs else None
        self.scale_latent = LATENT_SCALES[algo.latent_scale]
        self.representation = mlp([obs_size, hidden, latent])
        self.num_codes = algo.num_chance_outcomes if AFTERSTATE in needs else 0
        # the dynamics step from (state, action), or for Stochastic MuZero from (afterstate, chance code)
        self.dynamics = mlp([latent + (self.num_codes or self.action_head.feature_size), hidden, hidden, latent])
        self.prefix = ValuePrefix((latent,), nn.Identity(), latent, algo) if algo.value_prefix_horizon else None
        self.reward_head = mlp([latent, hidden, 2 * algo.reward_support_size + 1]) if self.prefix is None else None
        self.prediction_trunk = mlp([latent, hidden])
        self.policy_head = nn.Sequential(nn.ReLU(), nn.Linear(hidden, self.action_head.size))
        self.value_head = nn.Sequential(nn.ReLU(), nn.Linear(hidden, 2 * algo.value_support_size + 1))
        self.projection = projection_heads(latent, algo)
        if self.num_codes:  # Stochastic MuZero's afterstates and chance encoder
            self.afterstate_dynamics = mlp([latent + self.action_head.feature_size, hidden, hidden, latent])
            self.afterstate_trunk = mlp([latent, hidden])
            self.chance_head = nn.Sequential(nn.ReLU(), nn.Linear(hidden, self.num_codes))
            self.q_head = nn.Sequential(nn.ReLU(), nn.Linear(hidden, 2 * algo.value_support_size + 1))
            self.encoder = mlp([2 * obs_size, hidden, self.num_codes])  # the paper's two-layer MLP

    def _predict(self, state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        trunk = self.prediction_trunk(state)
        return self.action_head.params(self.policy_head(trunk)), self.value_head(trunk)

    def initial(self, obs: torch.Tensor) -> NetworkOutput:
        """obs [B, *obs_shape] -> latent [B, D] (D + 2L with a value prefix), policy [B, P], value [B, 2n+1]."""
        state = self.scale_latent(self.representation(self._inputs(obs)))
        return NetworkOutput(self.latent_of(state), *self._predict(state))

    def _inputs(self, obs: torch.Tensor) -> torch.Tensor:
        """Returns observations as the flat float inputs of the representation and the chance encoder
        (normalised with normalize_obs)."""
        x = as_float(obs).flatten(1)
        return x if self.obs_norm is None else self.obs_norm(x)

    def observe(self, obs: torch.Tensor) -> None:
        """Updates the observation statistics with a training batch's observations (with normalize_obs)."""
        if self.obs_norm is not None:
            self.obs_norm.update(as_float(obs).flatten(1))

    def afterstate(self, latent: torch.Tensor, action: torch.Tensor) -> NetworkOutput:
        """Stochastic MuZero: latent, action [B, *action_shape] -> the afterstate [B, D], its chance logits
        [B, C] (as policy_logits) and its value Q (as value_logits)."""
        self._require_chance()
        features = self.action_head.features(action).to(latent.dtype)
        after = self.scale_latent(self.afterstate_dynamics(torch.cat([latent, features], dim=-1)))
        trunk = self.afterstate_trunk(after)
        return NetworkOutput(after, self.chance_head(trunk), self.q_head(trunk))

    def chance(self, afterstate: torch.Tensor, code: torch.Tensor) -> NetworkOutput:
        """Stochastic MuZero: afterstate, code ([B] int64, or [B, C] one-hot floats) -> next latent, policy,
        value and reward."""
        self._require_chance()
        if code.dtype == torch.int64:
            code = nn.functional.one_hot(code, self.num_codes)
        next_state = self.scale_latent(self.dynamics(torch.cat([afterstate, code.to(afterstate.dtype)], dim=-1)))
        reward, next_latent = self.reward(next_state, None, None)
        return NetworkOutput(next_latent, *self._predict(next_state), reward_logits=reward)

    def encode(self, obs: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        """Stochastic MuZero's chance encoder: the observations before and after a transition [B, *obs_shape]
        -> the code logits of its chance outcome [B, C]."""
        self._require_chance()
        return self.encoder(torch.cat([self._inputs(obs), self._inputs(next_obs)], dim=-1))

    def _require_chance(self) -> None:
        if not self.num_codes:
            raise TypeError("this network was built without afterstate and chance steps (its algorithm does not "
                            "search chance nodes)")

    def recurrent(self, latent: torch.Tensor, action: torch.Tensor, reset: torch.Tensor | None = None) -> NetworkOutput:
        """latent, action [B, *action_shape] (and with a value prefix reset [B] bool) -> next latent, policy,
        value and reward (or value prefix) [B, 2m+1]."""
        if self.num_codes:
            raise TypeError("a Stochastic MuZero network steps through afterstate and chance, not recurrent")
        state, memory = self.split(latent)
        features = self.action_head.features(action).to(state.dtype)
        next_state = self.scale_latent(self.dynamics(torch.cat([state, features], dim=-1)))
        reward, next_latent = self.reward(next_state, memory, reset)
        return NetworkOutput(next_latent, *self._predict(next_state), reward_logits=reward)
