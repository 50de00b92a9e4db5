"""The agent (one search loop picked from config) and the cutting of played steps into segments."""

import numpy as np
import pytest
from conftest import CARTPOLE

from zenzero.acting.policies import AlphaZeroPolicy, Decision, GumbelPolicy, PuctPolicy, SampledPolicy
from zenzero.acting.segments import SegmentBuilder, final_values
from zenzero.algorithms import data_spec, make_agent
from zenzero.config import load_config
from zenzero.envs.adapters import GameEnv
from zenzero.envs.batch import EnvBatch, Observations, StepResult
from zenzero.models.protocol import AfterstateOutput, RecurrentOutput, RootOutput
from zenzero.models.registry import make_inference_model
from zenzero.specs import DataSpec, EnvSpec
from zenzero.testing.fakes import UniformModel

SPEC = DataSpec.discrete((1,), 2)


def _step(builder, t, done=False, terminated=False, n=1):
    observed = Observations(np.full((n, 1), float(t), np.float32), np.ones((n, 2), bool), np.full(n, -1, np.int8))
    decision = Decision(actions=np.full(n, t % 2), policy=np.full((n, 2), 0.5, np.float32),
                        root_values=np.full(n, float(t), np.float32))
    truncated = np.full(n, done and not terminated)
    step = StepResult(rows=np.arange(n), final=Observations(np.full((n, 1), t + 1.0, np.float32), np.ones((n, 2), bool),
                                                             np.full(n, -1, np.int8)),
                      rewards=np.full(n, float(t), np.float32), terminated=np.full(n, terminated), truncated=truncated,
                      chance=np.full(n, -1), returns=[])
    values = np.full(n, 1000.0 + t) if truncated.any() else None  # the search value of o_{t+1}
    return builder.add(observed, decision, step, 7, values)


def test_segments_carry_a_tail_and_the_episode_end():
    builder = SegmentBuilder("c", SPEC, 1, segment_length=200, tail=10)
    segments = []
    for t in range(450):
        segments += _step(builder, t, done=t == 449, terminated=t == 449)
    assert [s.num_positions for s in segments] == [200, 200, 50]
    assert [s.num_steps for s in segments] == [210, 210, 50]
    assert [s.seq for s in segments] == [0, 1, 2]
    first, second, last = segments
    assert first.obs[0, 0] == 0 and first.obs[-1, 0] == 210 and not first.terminated
    assert second.obs[0, 0] == 200 and second.obs[-1, 0] == 410
    assert last.obs[0, 0] == 400 and last.obs[-1, 0] == 450 and last.terminated
    assert np.array_equal(last.rewards, np.arange(400, 450, dtype=np.float32))
    # search values of every observation; the terminal one is worth 0
    assert np.array_equal(last.root_values, [*np.arange(400, 450), 0.0])
    assert np.array_equal(first.root_values[:210], np.arange(210))
    for s in segments:
        assert (s.to_play == -1).all() and s.sampled_actions is None and s.chance_outcomes is None
        s.validate(SPEC)


def test_an_episode_ending_inside_the_tail_splits_in_two():
    builder = SegmentBuilder("c", SPEC, 1, segment_length=200, tail=10)
    segments = []
    for t in range(205):
        segments += _step(builder, t, done=t == 204)
    assert [(s.num_positions, s.num_steps) for s in segments] == [(200, 205), (5, 5)]
    assert not segments[0].terminated and not segments[1].terminated  # truncated: values bootstrap from o_T
    assert segments[0].root_values[-1] == segments[1].root_values[-1] == 1204.0  # the search value of o_T
    assert np.array_equal(segments[1].root_values[:5], np.arange(200, 205))


def test_a_truncated_episode_needs_the_value_of_its_last_observation():
    builder = SegmentBuilder("c", SPEC, 1, segment_length=200, tail=10)
    with pytest.raises(ValueError, match="final_values"):
        observed = Observations(np.zeros((1, 1), np.float32), np.ones((1, 2), bool), np.full(1, -1, np.int8))
        step = StepResult(np.arange(1), observed, np.zeros(1, np.float32), np.zeros(1, bool), np.ones(1, bool),
                          np.full(1, -1), [])
        decision = Decision(np.zeros(1, np.int64), np.full((1, 2), 0.5, np.float32), np.zeros(1, np.float32))
        builder.add(observed, decision, step, 0, None)


def _cartpole_model(*overrides):
    config = load_config(CARTPOLE, ["algorithm.hidden_size=16", "algorithm.latent_size=8", *overrides])
    return config, make_inference_model(EnvSpec.discrete((4,), 3), config)


@pytest.mark.parametrize("search, policy",
                         [("muzero", PuctPolicy), ("gumbel", GumbelPolicy), ("sampled", SampledPolicy)])
def test_the_agent_picks_its_search_from_config_and_plays_legal_actions(search, policy):
    config, model = _cartpole_model(f"algorithm.search={search}", "algorithm.num_simulations=12",
                                    "algorithm.max_considered_actions=3", "algorithm.num_sampled_actions=2")
    spec = data_spec(EnvSpec.discrete((4,), 3), config)
    agent = make_agent(model, config, spec.action, np.random.default_rng(0))
    assert isinstance(agent.policy, policy)
    legal = np.array([[True, False, True]] * 5)
    obs = Observations(np.random.default_rng(1).normal(size=(5, 4)).astype(np.float32), legal, np.full(5, -1, np.int8))
    explore = agent.act(obs, temperature=1.0)
    assert explore.policy.shape == (5, spec.policy_size) and np.allclose(explore.policy.sum(1), 1)
    assert legal[np.arange(5), explore.actions].all()
    if search == "sampled":  # the targets are over the 2 sampled actions, which are legal
        assert explore.sampled_actions.shape == (5, 2) and legal[np.arange(5)[:, None], explore.sampled_actions].all()
    else:
        assert (explore.policy[:, 1] == 0).all() and explore.sampled_actions is None
    first, again = agent.act(obs, temperature=None), agent.act(obs, temperature=None)
    if search != "sampled":  # evaluation is deterministic (sampled search still samples its K actions)
        assert np.array_equal(first.actions, again.actions)


class _Dice:
    """A stochastic model: action a then a fair coin; reward a + coin. Chance outcomes 2."""

    version = learner_step = 0

    def initial(self, obs):
        n = len(obs)
        return RootOutput(np.zeros((n, 1), np.float32), np.zeros((n, 2), np.float32), np.zeros(n, np.float32))

    def afterstate(self, latent, action):
        n = len(latent)
        return AfterstateOutput(action[:, None].astype(np.float32), np.zeros((n, 2), np.float32),
                                np.zeros(n, np.float32))

    def chance(self, afterstate, outcome):
        n = len(afterstate)
        return RecurrentOutput(np.full((n, 1), 9.0, np.float32), (afterstate[:, 0] + outcome).astype(np.float32)
                               * (afterstate[:, 0] < 9), np.zeros((n, 2), np.float32), np.zeros(n, np.float32))

    def recurrent(self, latent, action):
        raise AssertionError("a stochastic search never calls recurrent")


def test_the_stochastic_agent_searches_chance_nodes():
    config = load_config(CARTPOLE, ["algorithm.search=stochastic", "algorithm.num_simulations=40",
                                    "algorithm.num_chance_outcomes=2", "algorithm.discount=1.0"])
    agent = make_agent(_Dice(), config, EnvSpec.discrete((1,), 2).action, np.random.default_rng(0))
    decision = agent.act(Observations(np.zeros((3, 1), np.float32), np.ones((3, 2), bool), np.full(3, -1, np.int8)),
                         temperature=None)
    assert (decision.actions == 1).all()  # action 1 is worth 1.5 in expectation, action 0 worth 0.5


def test_the_alphazero_agent_plays_with_the_rules_of_a_game():
    config = load_config(CARTPOLE, ["algorithm.search=alphazero", "algorithm.num_simulations=100",
                                    "algorithm.discount=1.0"])
    env = GameEnv("tictactoe")
    batch = EnvBatch([env], [0])
    agent = make_agent(UniformModel(), config, env.spec.action, np.random.default_rng(0))
    assert isinstance(agent.policy, AlphaZeroPolicy)
    for action in (0, 3, 1):  # x on 0 and 1, o on 3: x to move wins at 2
        batch.step(np.array([action]))
    observed = batch.observe()
    assert observed.to_play[0] == 1 and observed.games is not None
    batch.step(np.array([4]))  # o blocks nothing; x to move, 2 wins
    decision = agent.act(batch.observe(), temperature=None)
    assert decision.actions[0] == 2


def test_final_values_are_searched_where_an_episode_was_truncated():
    config, model = _cartpole_model("algorithm.num_simulations=4")
    agent = make_agent(model, config, EnvSpec.discrete((4,), 3).action, np.random.default_rng(0))
    final = Observations(np.zeros((3, 4), np.float32), np.ones((3, 3), bool), np.full(3, -1, np.int8))
    step = StepResult(np.arange(3), final, np.zeros(3, np.float32), np.array([True, False, False]),
                      np.array([False, True, False]), np.full(3, -1), [])
    values = final_values(agent, step)
    assert values[0] == 0 and values[2] == 0 and values[1] == pytest.approx(agent.values(final.select([1]))[0])
    assert final_values(agent, StepResult(np.arange(3), final, np.zeros(3, np.float32), np.zeros(3, bool),
                                          np.zeros(3, bool), np.full(3, -1), [])) is None


def test_evaluation_plays_the_most_visited_action_and_among_equals_the_one_of_highest_q():
    from zenzero.acting.policies import _choose
    from zenzero.search import SearchResult

    visits = np.array([[1, 1, 1, 0, 1], [3, 1, 0, 0, 0]])
    q = np.array([[0.1, 0.5, 0.2, 0.9, 0.4], [-0.5, 0.8, 0.0, 0.0, 0.0]])
    result = SearchResult(visit_counts=visits, root_values=np.zeros(2), q_values=q, policy=visits / 4,
                          action=np.zeros(2, np.int64))
    legal = np.array([[True, True, True, True, False], [True] * 5])
    # row 0: four slots of one visit (the fifth is illegal); the first of them would be slot 0
    assert _choose(np.random.default_rng(0), result, legal, None).tolist() == [1, 0]
