"""The entries of the table of algorithms, and the builders that read them (see the package's doc)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from zenzero.acting.agent import Agent
from zenzero.acting.policies import (
    AlphaZeroPolicy,
    GumbelAlphaZeroPolicy,
    GumbelPolicy,
    PuctPolicy,
    SampledAlphaZeroPolicy,
    SampledPolicy,
    StochasticPolicy,
)
from zenzero.config import Config, ConfigError
from zenzero.games import GAMES
from zenzero.learning.strategies import chance_terms, chance_unroll, learned_unroll, no_terms
from zenzero.models.capabilities import built_in_with, network_capabilities
from zenzero.models.protocol import AFTERSTATE, Model
from zenzero.search import SearchParams
from zenzero.specs import ActionSpec, DataSpec, EnvSpec

if TYPE_CHECKING:
    from zenzero.learning.trainer import Trainer


def no_rules(config: Config, env: EnvSpec) -> None:
    """The further config rules of an algorithm that has none beyond its entry's switches."""


def chance_rules(config: Config, env: EnvSpec) -> None:
    """Stochastic MuZero's: the env's own chance outcomes as codes need as many codes as the env has."""
    algo = config.algorithm
    if algo.true_chance_codes and algo.num_chance_outcomes != env.num_chance_outcomes:
        raise ConfigError(f"algorithm.true_chance_codes: the codes are the env's chance outcomes, of which "
                          f"{config.env.id!r} has {env.num_chance_outcomes}; set algorithm.num_chance_outcomes to "
                          f"that (it is {algo.num_chance_outcomes})")


@dataclass(frozen=True)
class Algorithm:
    """One variant of the family (see the package's doc); the switches' defaults are MuZero's."""

    name: str
    policy: type                       # its SearchPolicy class (`of(params, algo, action)` builds one)
    # what its data carry
    samples_actions: bool = False      # policies are over K sampled actions, which positions carry (width K)
    # how it trains
    unroll: Callable = learned_unroll  # (net, batch tensors, algo) -> the unroll's NetworkOutputs
    extra_terms: Callable = no_terms   # (algo) -> its loss terms beyond the common ones
    needs: frozenset = frozenset()     # the network capabilities it acts and trains with
    # its config rules
    plans_with_rules: bool = False     # a game's rules are its model: env.id a game, no dynamics, no reanalyze
    takes_value_prefix: bool = True    # EfficientZero's value prefix (algorithm.value_prefix_horizon) applies
    any_action_space: bool = False     # it searches sampled actions, so continuous and factored ones too
    chance_codes: bool = False         # it searches chance nodes (algorithm.true_chance_codes applies)
    rules: Callable = no_rules         # (config, env spec) -> None, raising ConfigError: its further rules

    def search_policy(self, config: Config, action: ActionSpec, *, num_simulations: int | None = None):
        """Returns its search policy with the config's knobs."""
        return self.policy.of(SearchParams.from_config(config.algorithm, num_simulations), config.algorithm, action)

    def data_spec(self, env: EnvSpec, config: Config) -> DataSpec:
        """Returns the data spec of a run of it on the env: the policies' width and the sampled actions."""
        k = config.algorithm.num_sampled_actions
        return DataSpec(env, k, k) if self.samples_actions else DataSpec(env, env.num_actions)


ALGORITHMS: dict[str, Algorithm] = {entry.name: entry for entry in (
    Algorithm("muzero", PuctPolicy),
    Algorithm("gumbel", GumbelPolicy),
    Algorithm("sampled", SampledPolicy, samples_actions=True, any_action_space=True),
    Algorithm("stochastic", StochasticPolicy, unroll=chance_unroll, extra_terms=chance_terms,
              needs=frozenset({AFTERSTATE}), takes_value_prefix=False, chance_codes=True, rules=chance_rules),
    Algorithm("alphazero", AlphaZeroPolicy, plans_with_rules=True, takes_value_prefix=False),
    Algorithm("gumbel_alphazero", GumbelAlphaZeroPolicy, plans_with_rules=True, takes_value_prefix=False),
    Algorithm("sampled_alphazero", SampledAlphaZeroPolicy, samples_actions=True, plans_with_rules=True,
              takes_value_prefix=False),
)}


def algorithm_of(config: Config) -> Algorithm:
    """Returns the entry `algorithm.search` names; raises ConfigError if it names none."""
    name = config.algorithm.search
    if name not in ALGORITHMS:
        raise ConfigError(f"algorithm.search: unknown algorithm {name!r} (known: {', '.join(ALGORITHMS)})")
    return ALGORITHMS[name]


def _names(wanted: Callable[[Algorithm], bool], quote: bool = False) -> str:
    """Names the entries for which `wanted` holds, for an error message: 'muzero, gumbel and sampled'."""
    names = [repr(name) if quote else name for name, entry in ALGORITHMS.items() if wanted(entry)]
    return ", ".join(names[:-1]) + " and " + names[-1] if len(names) > 1 else "".join(names)


def check_algorithm(config: Config, env: EnvSpec) -> Algorithm:
    """Returns the config's algorithm after checking the config against its rules (and the environment's
    spec); raises ConfigError naming the keys of a combination that would be meaningless."""
    entry, algo = algorithm_of(config), config.algorithm
    search = f"algorithm.search {entry.name!r}"
    for capability in sorted(entry.needs - network_capabilities(algo.network)):
        raise ConfigError(f"{search} needs a network with {capability} steps, which algorithm.network "
                          f"{algo.network!r} has not; {built_in_with(capability)} have them")
    if algo.value_prefix_horizon and not entry.takes_value_prefix:
        raise ConfigError(f"algorithm.value_prefix_horizon: {search} does not take a value prefix "
                          f"({_names(lambda e: e.takes_value_prefix)} do)")
    if algo.true_chance_codes and not entry.chance_codes:
        raise ConfigError(f"algorithm.true_chance_codes: {search} searches no chance nodes "
                          f"({_names(lambda e: e.chance_codes)} does)")
    if entry.plans_with_rules:
        if config.env.id not in GAMES:
            raise ConfigError(f"{search} plans with a game's rules: env.id must be one of {', '.join(GAMES)}, "
                              f"got {config.env.id!r}")
        if config.arranger.reanalyze_ratio > 0:
            raise ConfigError(f"arranger.reanalyze_ratio: {search} plans with the games' rules, whose states "
                              "reanalyze jobs do not carry; set it to 0")
    elif algo.unroll_steps == 0:
        raise ConfigError(f"algorithm.unroll_steps: 0 trains no dynamics, which {search} plans with; only the "
                          f"searches with the game's rules as the model ({_names(lambda e: e.plans_with_rules)}) "
                          "train without one")
    if not env.action.is_discrete and not entry.any_action_space:
        sampling = _names(lambda e: e.any_action_space, quote=True)
        raise ConfigError(f"{search} searches over every action, which {env.action.kind} actions "
                          f"{env.action.shape} have too many of; use {sampling} (K actions sampled at each node)")
    entry.rules(config, env)
    return entry


def data_spec(env: EnvSpec, config: Config) -> DataSpec:
    """Returns the data spec of a run of `config` on the environment (what its messages carry)."""
    return algorithm_of(config).data_spec(env, config)


def make_agent(model: Model, config: Config, action: ActionSpec, rng: np.random.Generator, *,
               num_simulations: int | None = None) -> Agent:
    """Returns the agent of a config: its model with the search policy of the config's algorithm."""
    return Agent(model, algorithm_of(config).search_policy(config, action, num_simulations=num_simulations), rng,
                 action)


def make_trainer(spec: DataSpec, config: Config, *, seed: int = 0) -> Trainer:
    """Returns the trainer of a config: its network, unroll and loss terms as the config's algorithm says."""
    from zenzero.learning.trainer import Trainer  # torch, which the checks above do without

    return Trainer(spec, config, algorithm_of(config), seed=seed)
