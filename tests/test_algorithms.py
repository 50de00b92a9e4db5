"""The table of algorithms: each variant in one entry, which every site reads instead of the algorithm's name."""

from __future__ import annotations

import ast

import numpy as np
import pytest
from conftest import CARTPOLE, ROOT

from zenzero.acting.policies import (
    AlphaZeroPolicy,
    GumbelAlphaZeroPolicy,
    GumbelPolicy,
    PuctPolicy,
    SampledAlphaZeroPolicy,
    SampledPolicy,
    StochasticPolicy,
)
from zenzero.algorithms import ALGORITHMS, algorithm_of, check_algorithm, data_spec, make_agent, make_trainer
from zenzero.config import AlgorithmConfig, ConfigError, load_config
from zenzero.envs.adapters import GameEnv
from zenzero.envs.batch import Observations
from zenzero.envs.factory import env_spec
from zenzero.models.registry import make_inference_model
from zenzero.specs import EnvSpec

POLICIES = {"muzero": PuctPolicy, "gumbel": GumbelPolicy, "sampled": SampledPolicy, "stochastic": StochasticPolicy,
            "alphazero": AlphaZeroPolicy, "gumbel_alphazero": GumbelAlphaZeroPolicy,
            "sampled_alphazero": SampledAlphaZeroPolicy}
SMALL = ["algorithm.hidden_size=16", "algorithm.latent_size=8", "algorithm.value_support_size=5",
         "algorithm.reward_support_size=2", "algorithm.num_simulations=6", "algorithm.num_sampled_actions=3",
         "algorithm.num_chance_outcomes=4"]


def _reads_of_the_algorithm_name(path) -> list[str]:
    """Returns where a module reads `algorithm.search` or compares something with an algorithm's name."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Attribute) and node.attr == "search":
            owner = node.value
            name = owner.attr if isinstance(owner, ast.Attribute) else getattr(owner, "id", None)
            if name in ("algorithm", "algo"):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} reads .search")
        if isinstance(node, ast.Compare):
            for operand in ast.walk(node):
                if isinstance(operand, ast.Constant) and operand.value in ALGORITHMS:
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno} compares with {operand.value!r}")
    return found


def test_no_module_but_the_table_reads_the_algorithms_name():
    sources = [p for folder in ("common", "services") for p in (ROOT / folder).rglob("*.py")
               if "algorithms" not in p.relative_to(ROOT).parts]
    assert len(sources) > 50
    reads = [where for path in sources for where in _reads_of_the_algorithm_name(path)]
    assert reads == []


def test_the_config_reference_names_every_entry_of_the_table():
    doc = AlgorithmConfig.__dataclass_fields__["search"].metadata["doc"]
    assert all(name in doc for name in ALGORITHMS)
    assert set(POLICIES) == set(ALGORITHMS)
    assert all(ALGORITHMS[name].policy is policy for name, policy in POLICIES.items())


def test_an_unknown_algorithm_is_refused_with_the_known_ones():
    with pytest.raises(ConfigError, match="algorithm.search: unknown algorithm 'mcts' \\(known: muzero, gumbel"):
        algorithm_of(load_config(CARTPOLE, ["algorithm.search=mcts"]))


def test_the_policy_width_is_the_entrys():
    env = EnvSpec.discrete((4,), 3)
    for name, entry in ALGORITHMS.items():
        spec = data_spec(env, load_config(CARTPOLE, [f"algorithm.search={name}", "algorithm.num_sampled_actions=7"]))
        assert (spec.policy_size, spec.num_sampled) == ((7, 7) if entry.samples_actions else (3, 0)), name


def _observations(env, n: int = 3) -> Observations:
    first = env.reset(seed=0)
    games = [env.game()] * n if env.game() is not None else None
    return Observations(np.stack([first.obs] * n), np.stack([first.legal] * n), np.full(n, first.to_play, np.int8),
                        games)


@pytest.mark.parametrize("name", list(ALGORITHMS))
def test_every_entry_acts_and_trains_through_its_own_parts(name):
    game = ALGORITHMS[name].plans_with_rules
    overrides = [*SMALL, f"algorithm.search={name}"]
    if game:
        overrides += ["env.id=tictactoe", "algorithm.unroll_steps=0", "algorithm.network=mlp"]
    if name == "stochastic":
        overrides += ["algorithm.chance_loss_weight=1"]
    config = load_config(CARTPOLE, overrides)
    env = GameEnv("tictactoe") if game else None
    spec_env = env.spec if game else env_spec(config.env)
    entry = check_algorithm(config, spec_env)
    model = make_inference_model(spec_env, config, needs=entry.needs)
    agent = make_agent(model, config, spec_env.action, np.random.default_rng(0))
    assert type(agent.policy) is POLICIES[name]
    if game:
        obs = _observations(env)
    else:
        obs = Observations(np.zeros((3, 4), np.float32), np.ones((3, 2), bool), np.full(3, -1, np.int8))
    decision = agent.act(obs, temperature=1.0)
    spec = data_spec(spec_env, config)
    assert decision.policy.shape == (3, spec.policy_size)
    assert np.allclose(decision.policy.sum(1), 1.0, atol=1e-5)
    trainer = make_trainer(spec, config)
    assert (trainer.algorithm is entry) and (hasattr(trainer.net, "afterstate_dynamics") == (name == "stochastic"))
    terms = {term.name for term in trainer.terms}
    assert ({"chance_loss", "afterstate_value_loss", "commitment_loss"} <= terms) == (name == "stochastic")
