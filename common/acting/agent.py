"""The agent: acts for N observations with one batched search, the search loop picked from config once.

`make_agent(model, config, action_spec, rng)` chooses the `SearchPolicy` of `algorithm.search` (mctx's
habit: the strategy is passed in, with the search's knobs from config); the collector, the evaluator, the
reanalyzers and `zenzero eval` all act through `Agent.act`, never through a loop of their own:

    algorithm.search  policy              loop
    muzero            PuctPolicy          muzero_search (pUCT)
    gumbel            GumbelPolicy        muzero_search with the Gumbel rule
    sampled           SampledPolicy       sampled_search
    stochastic        StochasticPolicy    stochastic_search
    alphazero         AlphaZeroPolicy     alphazero_search (the game's rules)
    gumbel_alphazero  AlphaZeroPolicy     alphazero_search with the Gumbel rule
    sampled_alphazero AlphaZeroPolicy     alphazero_search over K sampled actions per node
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from zenzero.acting.exploration import epsilon_greedy
from zenzero.config import Config
from zenzero.envs.batch import Observations
from zenzero.envs.spec import ActionSpec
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


@dataclass(frozen=True)
class PuctPolicy:
    """MuZero: pUCT with Dirichlet noise at the root when exploring; plays from the visit counts."""

    params: SearchParams

    def __call__(self, model, obs, rng, temperature):
        noise = dirichlet_noise(rng, obs.legal, self.params.dirichlet_alpha) if temperature is not None else None
        result = muzero_search(model.initial(obs.obs), obs.legal, model.recurrent, self.params, noise=noise,
                               to_play=obs.to_play)
        return _decision(_choose(rng, result, obs.legal, temperature), result)


@dataclass(frozen=True)
class GumbelPolicy:
    """Gumbel MuZero: sequential halving over Gumbel-perturbed logits at the root (no noise when
    evaluating); plays the action it halves down to; the policy target is the improved policy."""

    params: SearchParams

    def __call__(self, model, obs, rng, temperature):
        scale = self.params.gumbel_scale if temperature is not None else 0.0
        gumbel = (rng.gumbel(size=obs.legal.shape) * scale).astype(np.float32)
        result = muzero_search(model.initial(obs.obs), obs.legal, model.recurrent, self.params, gumbel=gumbel,
                               to_play=obs.to_play)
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

    def __call__(self, model, obs, rng, temperature):
        noise = dirichlet_noise(rng, obs.legal, self.params.dirichlet_alpha) if temperature is not None else None
        result = stochastic_search(model.initial(obs.obs), obs.legal, model.afterstate, model.chance,
                                   self.num_chances, self.params, noise=noise, to_play=obs.to_play)
        return _decision(_choose(rng, result, obs.legal, temperature), result)


@dataclass(frozen=True)
class AlphaZeroPolicy:
    """AlphaZero: the game's own rules step the search (the observations must carry game states); the
    network only evaluates positions. With the Gumbel rule (Gumbel AlphaZero) it explores and plays as
    GumbelPolicy does; with `num_samples` K (Sampled AlphaZero) as SampledPolicy does; else as PuctPolicy."""

    params: SearchParams
    num_samples: int = 0
    sampling_temperature: float = 1.0

    def __call__(self, model, obs, rng, temperature):
        if obs.games is None:
            raise ValueError("algorithm.search 'alphazero' needs an environment with game states (env.id one of "
                             "zenzero.games.GAMES)")
        evaluate = SimulatorModel(model).evaluate
        if self.num_samples:
            result, sampled = alphazero_search(obs.games, evaluate, self.params,
                                               sampler=DiscreteSampler(self.num_samples, self.sampling_temperature),
                                               rng=rng, root_noise=temperature is not None)
            slots = _choose(rng, result, result.visit_counts > 0, temperature)
            return _decision(sampled[np.arange(len(slots)), slots], result, sampled)
        if self.params.gumbel:
            scale = self.params.gumbel_scale if temperature is not None else 0.0
            gumbel = (rng.gumbel(size=obs.legal.shape) * scale).astype(np.float32)
            result = alphazero_search(obs.games, evaluate, self.params, gumbel=gumbel)
            return _decision(result.action, result)
        noise = dirichlet_noise(rng, obs.legal, self.params.dirichlet_alpha) if temperature is not None else None
        result = alphazero_search(obs.games, evaluate, self.params, noise=noise)
        return _decision(_choose(rng, result, obs.legal, temperature), result)


class Agent:
    """Acts for N observations with a model and one search policy."""

    def __init__(self, model: Model, policy: SearchPolicy, rng: np.random.Generator, action: ActionSpec | None = None):
        self.model = model
        self.policy = policy
        self.rng = rng
        self.action = action

    def act(self, obs: Observations, *, temperature: float | None, epsilon: float = 0.0) -> Decision:
        """Searches from each observation and returns the actions to play with their training targets;
        `temperature` None evaluates (no noise, the most visited action). When exploring, `epsilon` is the
        probability of playing a uniformly random legal action instead (`zenzero.acting.exploration`)."""
        decision = self.policy(self.model, obs, self.rng, temperature)
        if temperature is None or epsilon <= 0.0:
            return decision
        action = self.action
        if action is None:  # an agent made without its action spec: discrete actions, from the legal masks
            if obs.legal.shape[1] == 0:
                raise ValueError("epsilon-greedy over continuous actions needs the agent's action spec "
                                 "(Agent(model, policy, rng, action))")
            action = ActionSpec("discrete", (), obs.legal.shape[1])
        return dataclasses.replace(decision, actions=epsilon_greedy(self.rng, decision.actions, obs.legal,
                                                                    action, epsilon))

    def values(self, obs: Observations) -> np.ndarray:
        """Returns the search values [N] of observations, searched without noise."""
        return self.act(obs, temperature=None).root_values


def search_policy(config: Config, action: ActionSpec, *, num_simulations: int | None = None) -> SearchPolicy:
    """Returns the search policy `algorithm.search` names, with the config's knobs."""
    algo = config.algorithm
    params = SearchParams.from_config(algo, num_simulations)
    if algo.search == "muzero":
        return PuctPolicy(params)
    if algo.search == "gumbel":
        return GumbelPolicy(params)
    if algo.search == "sampled":
        return SampledPolicy(params, action, algo.num_sampled_actions, algo.sampling_temperature)
    if algo.search == "stochastic":
        return StochasticPolicy(params, algo.num_chance_outcomes)
    return AlphaZeroPolicy(params, algo.num_sampled_actions if algo.search == "sampled_alphazero" else 0,
                           algo.sampling_temperature)


def make_agent(model: Model, config: Config, action: ActionSpec, rng: np.random.Generator, *,
               num_simulations: int | None = None) -> Agent:
    """Returns the agent of a config: its model with the search policy of `algorithm.search`."""
    return Agent(model, search_policy(config, action, num_simulations=num_simulations), rng, action)
