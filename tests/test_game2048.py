"""2048's rules (zenzero.envs.game2048): merges, no double merge, chance tile frequencies, game over, legal
masks, the chance outcome in each step, and N boards moved at once as one at a time."""

import numpy as np
import pytest
from scipy.stats import chi2

from zenzero.config import EnvConfig
from zenzero.envs.base import EnvError
from zenzero.envs.factory import make_env
from zenzero.envs.game2048 import PLANES, chance_probabilities, legal_moves, observe, slide, spawn

UP, RIGHT, DOWN, LEFT = range(4)


def board(rows):
    return np.array([rows], np.int8)


@pytest.mark.parametrize("row, moved, reward", [
    ([1, 1, 0, 0], [2, 0, 0, 0], 4),
    ([1, 0, 0, 1], [2, 0, 0, 0], 4),
    ([1, 1, 1, 1], [2, 2, 0, 0], 8),      # two pairs, each merged once
    ([1, 1, 2, 0], [2, 2, 0, 0], 4),      # the new 4 does not merge again with the 4 beside it
    ([2, 2, 2, 0], [3, 2, 0, 0], 8),      # the pair nearest the wall merges first
    ([2, 1, 1, 2], [2, 2, 2, 0], 4),
    ([3, 0, 3, 3], [4, 3, 0, 0], 16),
    ([1, 2, 3, 4], [1, 2, 3, 4], 0),      # nothing moves
    ([0, 0, 0, 5], [5, 0, 0, 0], 0),
])
def test_a_move_left_slides_and_merges_each_tile_at_most_once(row, moved, reward):
    after, rewards, changed = slide(board([row, [0] * 4, [0] * 4, [0] * 4]), [LEFT])
    assert after[0, 0].tolist() == moved and rewards[0] == reward and changed[0] == (row != moved)


def test_every_direction_is_the_move_left_of_the_board_turned_that_way():
    rng = np.random.default_rng(0)
    boards = rng.integers(0, 4, (50, 4, 4)).astype(np.int8)
    # (turn so that the move is a move left, and back)
    turns = {RIGHT: (lambda b: b[:, :, ::-1], lambda b: b[:, :, ::-1]),
             UP: (lambda b: b.transpose(0, 2, 1), lambda b: b.transpose(0, 2, 1)),
             DOWN: (lambda b: b.transpose(0, 2, 1)[:, :, ::-1], lambda b: b[:, :, ::-1].transpose(0, 2, 1))}
    for action, (turn, back) in turns.items():
        moved, rewards, _ = slide(boards, np.full(50, action))
        left, left_rewards, _ = slide(turn(boards), np.full(50, LEFT))
        assert np.array_equal(moved, back(left)) and np.array_equal(rewards, left_rewards)
    after, _, _ = slide(board([[1, 0, 0, 0], [1, 0, 0, 0], [2, 0, 0, 0], [2, 0, 0, 0]]), [UP])
    assert after[0, :, 0].tolist() == [2, 3, 0, 0]
    after, _, _ = slide(board([[1, 0, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0]]), [DOWN])
    assert after[0, :, 0].tolist() == [0, 0, 1, 2]
    after, _, _ = slide(board([[1, 1, 1, 0], [0] * 4, [0] * 4, [0] * 4]), [RIGHT])
    assert after[0, 0].tolist() == [0, 0, 1, 2]


def test_n_boards_move_at_once_as_one_at_a_time():
    rng = np.random.default_rng(1)
    boards = rng.integers(0, 5, (64, 4, 4)).astype(np.int8)
    actions = rng.integers(0, 4, 64)
    together = slide(boards, actions)
    for i in range(64):
        alone = slide(boards[i:i + 1], actions[i:i + 1])
        for a, b in zip(together, alone):
            assert np.array_equal(a[i], b[0])


def test_legal_moves_are_those_that_change_the_board_and_a_full_locked_board_is_game_over():
    legal = legal_moves(board([[1, 2, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]))
    assert legal[0].tolist() == [False, True, True, False]  # up and left change nothing
    locked = board([[1, 2, 1, 2], [2, 1, 2, 1], [1, 2, 1, 2], [2, 1, 2, 1]])
    assert not legal_moves(locked).any()
    env = make_env(EnvConfig(id="2048"))
    env.reset(seed=0)
    env.board = locked[0].copy()
    env.board[0, 0] = 0  # one empty cell: a move into it is the only way on
    step = env.step(LEFT)
    assert step.chance >= 0
    env.board = locked[0].copy()
    assert env._timestep().terminated
    env.board = board([[1, 2, 0, 0], [0] * 4, [0] * 4, [0] * 4])[0]
    with pytest.raises(EnvError, match="changes nothing"):
        env.step(UP)


def test_chance_tiles_follow_their_probabilities_and_cells_are_uniform():
    """Chi-square goodness of fit at the 0.1% level, for the tiles and for the cells."""
    rng = np.random.default_rng(2)
    n = 20_000
    for num_chances, expected in ((2, [0.9, 0.1]), (5, [0.2] * 5)):
        probabilities = chance_probabilities(num_chances)
        assert np.allclose(probabilities, expected)
        boards = np.zeros((n, 4, 4), np.int8)
        boards[:, 0, :2] = 3  # two cells taken: 14 empty ones
        after, outcomes = spawn(boards, rng, probabilities)
        cells, tiles = outcomes // num_chances, outcomes % num_chances
        assert (after.reshape(n, -1)[np.arange(n), cells] == tiles + 1).all()
        assert ((after != 0).sum((1, 2)) == 3).all() and not np.isin(cells, [0, 1]).any()
        for observed, p in ((np.bincount(tiles, minlength=num_chances), np.asarray(expected)),
                            (np.bincount(cells, minlength=16)[2:], np.full(14, 1 / 14))):
            statistic = ((observed - n * p) ** 2 / (n * p)).sum()
            assert statistic < chi2.ppf(0.999, len(p) - 1), (num_chances, observed)


def test_the_env_exposes_observations_legal_masks_and_chance_outcomes():
    env = make_env(EnvConfig(id="2048", kwargs={"num_chances": 5}))
    assert env.spec.obs_shape == (PLANES, 4, 4) and env.spec.num_actions == 4
    assert env.spec.num_chance_outcomes == 16 * 5
    step = env.reset(seed=3)
    assert (env.board > 0).sum() == 2 and step.obs[0].sum() == 14  # two tiles; plane 0: the empty cells
    assert np.array_equal(step.obs, observe(env.board[None])[0]) and step.obs.sum(0).max() == 1
    total = 0.0
    rng = np.random.default_rng(0)
    while not step.terminated:
        before = env.board.copy()
        action = int(rng.choice(np.flatnonzero(step.legal)))
        moved, reward, _ = slide(before[None], [action])
        step = env.step(action)
        cell, tile = divmod(step.chance, 5)
        assert moved[0].flat[cell] == 0 and env.board.flat[cell] == tile + 1  # the tile chance put down
        assert step.reward == reward[0]
        total += step.reward
    assert total > 0 and not legal_moves(env.board[None]).any()
    with pytest.raises(EnvError, match="num_chances: expected 1 to 8"):
        make_env(EnvConfig(id="2048", kwargs={"num_chances": 0}))
    with pytest.raises(EnvError, match="tile_probabilities"):
        make_env(EnvConfig(id="2048", kwargs={"tile_probabilities": [0.5, 0.6]}))
