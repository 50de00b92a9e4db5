"""Acting with search and cutting episodes into segments."""

import numpy as np
import pytest
from conftest import CARTPOLE

from zenzero.config import load_config
from zenzero.messages import EnvSpec
from zenzero.model import InferenceModel, MuZeroNet
from zenzero.search import SearchParams
from zenzero.selfplay import Decision, SearchAgent, SegmentBuilder


def _step(builder, t, done=False, terminated=False, n=1):
    obs = np.full((n, 1), float(t), np.float32)
    decision = Decision(actions=np.full(n, t % 2), policy=np.full((n, 2), 0.5), root_values=np.full(n, float(t)))
    truncated = np.full(n, done and not terminated)
    final_values = np.full(n, 1000.0 + t) if truncated.any() else None  # the search value of o_{t+1}
    return builder.add(obs, np.ones((n, 2), bool), decision, np.full(n, float(t), np.float32),
                       np.full((n, 1), t + 1.0, np.float32), np.full(n, terminated), truncated, 7, final_values)


def test_segments_carry_a_tail_and_the_episode_end():
    builder = SegmentBuilder("c", 1, segment_length=200, tail=10)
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
        s.validate(EnvSpec((1,), 2))


def test_an_episode_ending_inside_the_tail_splits_in_two():
    builder = SegmentBuilder("c", 1, segment_length=200, tail=10)
    segments = []
    for t in range(205):
        segments += _step(builder, t, done=t == 204)
    assert [(s.num_positions, s.num_steps) for s in segments] == [(200, 205), (5, 5)]
    assert not segments[0].terminated and not segments[1].terminated  # truncated: values bootstrap from o_T
    assert segments[0].root_values[-1] == segments[1].root_values[-1] == 1204.0  # the search value of o_T
    assert np.array_equal(segments[1].root_values[:5], np.arange(200, 205))


def test_a_truncated_episode_needs_the_value_of_its_last_observation():
    builder = SegmentBuilder("c", 1, segment_length=200, tail=10)
    decision = Decision(actions=np.zeros(1, np.int64), policy=np.full((1, 2), 0.5), root_values=np.zeros(1))
    with pytest.raises(ValueError, match="final_values"):
        builder.add(np.zeros((1, 1), np.float32), np.ones((1, 2), bool), decision, np.zeros(1, np.float32),
                    np.zeros((1, 1), np.float32), np.zeros(1, bool), np.ones(1, bool), 0, None)


@pytest.mark.parametrize("gumbel", [False, True])
def test_search_agent_plays_legal_actions_with_a_policy_target(gumbel):
    algo = load_config(CARTPOLE, ["algorithm.hidden_size=16", "algorithm.latent_size=8"]).algorithm
    model = InferenceModel(MuZeroNet(EnvSpec((4,), 3), algo))
    params = SearchParams(num_simulations=12, gumbel=gumbel, max_considered=3)
    agent = SearchAgent(model, params, np.random.default_rng(0))
    legal = np.array([[True, False, True]] * 5)
    obs = np.random.default_rng(1).normal(size=(5, 4)).astype(np.float32)
    explore = agent.act(obs, legal, temperature=1.0)
    assert explore.policy.shape == (5, 3) and np.allclose(explore.policy.sum(1), 1)
    assert (explore.policy[:, 1] == 0).all() and legal[np.arange(5), explore.actions].all()
    first, again = agent.act(obs, legal, temperature=None), agent.act(obs, legal, temperature=None)
    assert np.array_equal(first.actions, again.actions)  # evaluation is deterministic
