"""Prioritized sampling, importance weights and priority updates of the replay."""

import numpy as np

from zenzero.bus.messages import Segment
from zenzero.replay.replay import Replay
from zenzero.replay.sumtree import MaxTree, SumTree
from zenzero.specs import DataSpec
from zenzero.testing.fakes import segment

SPEC = DataSpec.discrete((1,), 2)
# chi-square critical values at p = 0.001
CRITICAL = {7: 24.32, 9: 27.88}


def _chi_square(counts: np.ndarray, expected: np.ndarray) -> float:
    return float(((counts - expected) ** 2 / expected).sum())


def _segment(t: int, seq: int = 0) -> Segment:
    return segment(SPEC, t, seq=seq, obs=np.zeros((t + 1, 1), np.float32), actions=np.zeros(t, np.int64))


def _replay(capacity=1000, prioritized=True, alpha=0.6, seed=0):
    return Replay(SPEC, capacity=capacity, discount=0.9, unroll_steps=1, td_steps=1,
                  rng=np.random.default_rng(seed), prioritized=prioritized, alpha=alpha)


def test_sum_tree_finds_proportional_leaves():
    tree = SumTree(5)
    tree.set(np.arange(5), np.array([1.0, 0.0, 3.0, 0.0, 6.0]))
    assert tree.total == 10.0
    assert list(tree.find(np.array([0.0, 0.99, 1.0, 3.99, 4.0, 9.99]))) == [0, 0, 2, 2, 4, 4]


def test_sampling_frequencies_follow_priority_to_the_alpha():
    replay = _replay()
    replay.insert(_segment(10))
    ids = np.arange(10, dtype=np.int64)  # ids of the first lap are the rows
    priorities = np.arange(1, 11, dtype=np.float32)
    replay.update_priorities(ids, priorities)
    counts = np.zeros(10)
    for i in range(200):
        positions = replay.sample(256, i, "a").positions
        counts += np.bincount(positions, minlength=10)
    expected = priorities ** 0.6 / (priorities ** 0.6).sum() * counts.sum()
    assert _chi_square(counts, expected) < CRITICAL[9], (counts, expected)


def test_uniform_sampling_when_priorities_are_off():
    replay = _replay(prioritized=False)
    replay.insert(_segment(8))
    counts = np.zeros(8)
    for i in range(100):
        batch = replay.sample(128, i, "a")
        assert np.all(batch.importance_weights == 1)
        counts += np.bincount(batch.positions, minlength=8)
    assert _chi_square(counts, np.full(8, counts.sum() / 8)) < CRITICAL[7]
    assert replay.update_priorities(np.arange(8, dtype=np.int64), np.ones(8, np.float32)) == (0, 8)


def test_importance_weights_hand_computed():
    replay = _replay(alpha=1.0)
    replay.insert(_segment(4))
    replay.update_priorities(np.arange(4, dtype=np.int64), np.array([1, 1, 2, 4], np.float32))
    batch = replay.sample(512, 0, "a", beta=0.5)
    probs = np.array([1, 1, 2, 4]) / 8.0
    expected = (4 * probs) ** -0.5
    expected /= expected[batch.positions].max()
    assert np.allclose(batch.importance_weights, expected[batch.positions], rtol=1e-4)
    assert batch.importance_weights.max() == 1.0


def test_max_tree_keeps_the_largest_leaf():
    tree = MaxTree(5)
    tree.set(np.arange(5), np.array([1.0, 0.0, 3.0, 0.0, 6.0]))
    assert tree.total == 6.0
    tree.set(np.array([4]), np.array([0.0]))
    assert tree.total == 3.0


def test_new_positions_get_the_current_maximum_priority_and_updates_for_evicted_ones_are_ignored():
    replay = _replay(capacity=10, alpha=1.0)
    replay.insert(_segment(5, seq=0))
    replay.update_priorities(np.arange(5, dtype=np.int64), np.array([1, 2, 9, 1, 1], np.float32))
    replay.insert(_segment(5, seq=1))  # 10 positions: at capacity
    new_rows = np.arange(6, 11)
    assert np.allclose(replay.tree.values(new_rows), 9.0, rtol=1e-5)  # the largest stored now
    replay.update_priorities(np.arange(6, 11, dtype=np.int64), np.full(5, 3.0, np.float32))
    replay.insert(_segment(5, seq=2))  # evicts segment 0, whose 9 was the largest ever
    assert replay.evicted_positions == 5 and replay.num_positions == 10
    assert np.allclose(replay.tree.values(np.arange(12, 17)), 3.0, rtol=1e-5)  # the largest stored now, not 9
    applied, ignored = replay.update_priorities(np.array([0, 1, 6], np.int64), np.ones(3, np.float32))
    assert (applied, ignored) == (1, 2)


def test_the_ring_wraps_and_keeps_every_segment_contiguous():
    replay = _replay(capacity=30)
    for seq in range(200):
        replay.insert(_segment(7, seq=seq))
    assert replay.num_positions <= 30 and replay.lap > 0
    batch = replay.sample(256, 0, "a")
    live = replay.ids[batch.positions % replay.rows] == batch.positions
    assert live.all()
    assert np.allclose(batch.target_values[:, 0], 1.0)  # reward 1, one TD step (values 0), inside its own segment
