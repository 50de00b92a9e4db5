"""The search policies: how each variant of the family searches N observations and chooses their actions.

A `SearchPolicy` is mctx's strategy passed in: it picks its loop of `zenzero.search`, adds its root noise when
exploring and chooses the action; `of(params, algo, action)` builds it from config, and the table of
algorithms (`zenzero.algorithms`) names which one each variant uses. The collector, the evaluator, the
reanalyzers and `zenzero eval` all act through one of these inside `zenzero.acting.agent.Agent`.

    policy                  loop
    PuctPolicy              muzero_search (pUCT)
    GumbelPolicy            muzero_search with the Gumbel rule
    SampledPolicy           sampled_search
    StochasticPolicy        stochastic_search
    AlphaZeroPolicy         alphazero_search (the game's rules)
    GumbelAlphaZeroPolicy   alphazero_search with the Gumbel rule
    SampledAlphaZeroPolicy  alphazero_search over K sampled actions per node
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from zenzero.config import AlgorithmConfig
from zenzero.envs.batch import Observations
from zenzero.models.protocol import Model, RootOutput, SimulatorModel
from zenzero.search import (
    DiscreteSampler,
    FactoredSampler,
    GaussianSampler,
    SearchParams,
    SearchResult,
    alphazero_search,
    dirichlet_noise,
    muzero_search,
    sample_actions,
    sampled_search,
    stochastic_search,
)
from zenzero.specs import ActionSpec


@dataclass(frozen=True)
class Decision:
    """The agent's choice for N observations.

    actions          [N, *action_shape] of the action spec's dtype: the actions to play
    policy           [N, P] float32: the search policy, the training target (visit shares; Gumbel's improved
                     policy; for sampled search, shares over the K sampled actions)
    root_values      [N] float32: the searched value of each observation
    sampled_actions  [N, K, *action_shape]: the K actions the sampled search considered, else None
    """

    actions: np.ndarray
    policy: np.ndarray
    root_values: np.ndarray
    sampled_actions: np.ndarray | None = None


class SearchPolicy(Protocol):
    """One search loop with its knobs: searches N observations and chooses their actions. Exploring
    (`temperature` given) adds the loop's root noise and samples; evaluating (None) is deterministic."""

    def __call__(self, model: Model, obs: Observations, rng: np.random.Generator,
                 temperature: float | None) -> Decision: ...


def _choose(rng: np.random.Generator, result: SearchResult, legal: np.ndarray, temperature: float | None) -> np.ndarray:
    """Returns the visit-count choice per row: sampled at the temperature, or the most visited legal slot, the
    one of highest Q among equally visited ones (with fewer simulations than actions many slots end with one
    visit each; taking the first of them would play the lowest-numbered action, a1 in Go)."""
    if temperature is not None:
        return sample_actions(rng, result.visit_counts, temperature)
    counts = np.where(legal, result.visit_counts, -1)
    most = counts == counts.max(axis=1, keepdims=True)
    return np.where(most, result.q_values, -np.inf).argmax(axis=1).astype(np.int64)


def _decision(actions: np.ndarray, result: SearchResult, sampled: np.ndarray | None = None) -> Decision:
    return Decision(actions=actions, policy=result.policy.astype(np.float32),
                    root_values=result.root_values.astype(np.float32), sampled_actions=sampled)


def _dirichlet(rng: np.random.Generator, obs: Observations, params: SearchParams,
               temperature: float | None) -> np.ndarray | None:
    """Returns the root's Dirichlet noise [N, A] when exploring, else None."""
    return dirichlet_noise(rng, obs.legal, params.dirichlet_alpha) if temperature is not None else None


def _gumbel(rng: np.random.Generator, obs: Observations, params: SearchParams, temperature: float | None) -> np.ndarray:
    """Returns the Gumbel noise [N, A] of the root's sequential halving (0 when evaluating)."""
    scale = params.gumbel_scale if temperature is not None else 0.0
    return (rng.gumbel(size=obs.legal.shape) * scale).astype(np.float32)


def _games(obs: Observations):
    """Returns the observations' game states, which the search plans with; raises ValueError without them."""
    if obs.games is None:
        raise ValueError("this search plans with a game's rules, and the observations carry no game states (env.id "
                         "must be one of zenzero.games.GAMES)")
    return obs.games


@dataclass(frozen=True)
class PuctPolicy:
    """MuZero: pUCT with Dirichlet noise at the root when exploring; plays from the visit counts."""

    params: SearchParams

    @classmethod
    def of(cls, params: SearchParams, algo: AlgorithmConfig, action: ActionSpec) -> "PuctPolicy":
        return cls(params)

    def __call__(self, model, obs, rng, temperature):
        result = muzero_search(model.initial(obs.obs), obs.legal, model.recurrent, self.params,
                               noise=_dirichlet(rng, obs, self.params, temperature), to_play=obs.to_play)
        return _decision(_choose(rng, result, obs.legal, temperature), result)


@dataclass(frozen=True)
class GumbelPolicy:
    """Gumbel MuZero: sequential halving over Gumbel-perturbed logits at the root (no noise when
    evaluating); plays the action it halves down to; the policy target is the improved policy."""

    params: SearchParams

    @classmethod
    def of(cls, params: SearchParams, algo: AlgorithmConfig, action: ActionSpec) -> "GumbelPolicy":
        return cls(dataclasses.replace(params, gumbel=True))

    def __call__(self, model, obs, rng, temperature):
        result = muzero_search(model.initial(obs.obs), obs.legal, model.recurrent, self.params,
                               gumbel=_gumbel(rng, obs, self.params, temperature), to_play=obs.to_play)
        return _decision(result.action, result)


def make_sampler(action: ActionSpec, k: int, temperature: float = 1.0):
    """Returns the sampler of Sampled MuZero for an action space, drawing K actions from pi^(1/temperature):
    categorical draws for discrete actions, one categorical per dimension for factored ones, a tanh-squashed
    diagonal Gaussian for continuous ones (`zenzero.models.actions`, whose heads give the policy parameters)."""
    if action.kind == "discrete":
        return DiscreteSampler(k, temperature)
    if action.kind == "factored":
        return FactoredSampler(k, action.shape[0], action.num_actions, temperature)
    return GaussianSampler(k, action.low, action.high, temperature)


@dataclass(frozen=True)
class SampledPolicy:
    """Sampled MuZero: K actions sampled at each node from pi^(1/sampling_temperature); plays one of the root's
    K from their visit counts. Exploring, Dirichlet noise is mixed into the root's K priors, as into pUCT's.
    Illegal discrete actions are never sampled at the root."""

    params: SearchParams
    action: ActionSpec
    num_samples: int
    sampling_temperature: float = 1.0

    @classmethod
    def of(cls, params: SearchParams, algo: AlgorithmConfig, action: ActionSpec) -> "SampledPolicy":
        return cls(params, action, algo.num_sampled_actions, algo.sampling_temperature)

    def __call__(self, model, obs, rng, temperature):
        root = model.initial(obs.obs)
        if self.action.is_discrete:
            root = RootOutput(root.latent, np.where(obs.legal, root.policy_logits, -np.inf), root.value)
        sampler = make_sampler(self.action, self.num_samples, self.sampling_temperature)
        result, sampled = sampled_search(root, model.recurrent, sampler, self.params, rng,
                                         root_noise=temperature is not None, to_play=obs.to_play)
        slots = _choose(rng, result, result.visit_counts > 0, temperature)
        return _decision(sampled[np.arange(len(slots)), slots], result, sampled)


@dataclass(frozen=True)
class StochasticPolicy:
    """Stochastic MuZero: decision nodes over actions and chance nodes over the model's C outcomes."""

    params: SearchParams
    num_chances: int

    @classmethod
    def of(cls, params: SearchParams, algo: AlgorithmConfig, action: ActionSpec) -> "StochasticPolicy":
        return cls(params, algo.num_chance_outcomes)

    def __call__(self, model, obs, rng, temperature):
        result = stochastic_search(model.initial(obs.obs), obs.legal, model.afterstate, model.chance,
                                   self.num_chances, self.params, noise=_dirichlet(rng, obs, self.params, temperature),
                                   to_play=obs.to_play)
        return _decision(_choose(rng, result, obs.legal, temperature), result)


@dataclass(frozen=True)
class AlphaZeroPolicy:
    """AlphaZero: the game's own rules step the search (the observations must carry game states); the
    network only evaluates positions. Explores and plays as PuctPolicy does."""

    params: SearchParams

    @classmethod
    def of(cls, params: SearchParams, algo: AlgorithmConfig, action: ActionSpec) -> "AlphaZeroPolicy":
        return cls(params)

    def __call__(self, model, obs, rng, temperature):
        result = alphazero_search(_games(obs), SimulatorModel(model).evaluate, self.params,
                                  noise=_dirichlet(rng, obs, self.params, temperature))
        return _decision(_choose(rng, result, obs.legal, temperature), result)


@dataclass(frozen=True)
class GumbelAlphaZeroPolicy:
    """Gumbel AlphaZero: the game's rules with the Gumbel rule; explores and plays as GumbelPolicy does."""

    params: SearchParams

    @classmethod
    def of(cls, params: SearchParams, algo: AlgorithmConfig, action: ActionSpec) -> "GumbelAlphaZeroPolicy":
        return cls(dataclasses.replace(params, gumbel=True))

    def __call__(self, model, obs, rng, temperature):
        result = alphazero_search(_games(obs), SimulatorModel(model).evaluate, self.params,
                                  gumbel=_gumbel(rng, obs, self.params, temperature))
        return _decision(result.action, result)


@dataclass(frozen=True)
class SampledAlphaZeroPolicy:
    """Sampled AlphaZero: the game's rules over K legal actions sampled at each node; explores and plays as
    SampledPolicy does."""

    params: SearchParams
    num_samples: int
    sampling_temperature: float = 1.0

    @classmethod
    def of(cls, params: SearchParams, algo: AlgorithmConfig, action: ActionSpec) -> "SampledAlphaZeroPolicy":
        return cls(params, algo.num_sampled_actions, algo.sampling_temperature)

    def __call__(self, model, obs, rng, temperature):
        result, sampled = alphazero_search(_games(obs), SimulatorModel(model).evaluate, self.params,
                                           sampler=DiscreteSampler(self.num_samples, self.sampling_temperature),
                                           rng=rng, root_noise=temperature is not None)
        slots = _choose(rng, result, result.visit_counts > 0, temperature)
        return _decision(sampled[np.arange(len(slots)), slots], result, sampled)
