"""2048 as this project's own env, with its chance outcomes exposed (Stochastic MuZero's test bed; no
well-kept package has them).

The board is 4x4 exponents: 0 an empty cell, e the tile 2^e. A move (0 up, 1 right, 2 down, 3 left) slides
every tile as far as it goes that way; two equal tiles that meet merge into one of the next exponent, each
tile at most once a move, the pair nearest the wall first. The reward is the sum of the merged tiles'
values, and a move is legal if and only if it changes the board. After each move chance puts one tile on an
empty cell: the cell uniform among the empty ones, the tile 2^(i+1), i in [0, num_chances), with
`tile_probabilities` (default: 0.9 and 0.1 for num_chances 2, the original game's 2 and 4; uniform for
other counts). The chance outcome is cell * num_chances + i, in [0, 16 * num_chances), cells numbered row
by row. A game starts with two chance tiles and ends when no move is legal.

Observations are one-hot planes of the exponents, [PLANES, 4, 4] float32 (plane 0: the empty cells; tiles
past 2^(PLANES - 1) share the last plane). The rules work on N boards at once (`slide`, `legal_moves`,
`spawn`, `observe`): a move is a lookup of each row in a table of every row (`_row_table`), the boards
turned so that every move is a move left.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from zenzero.envs.base import EnvError, TimeStep
from zenzero.specs import ActionSpec, EnvSpec

SIZE = 4
PLANES = 16
MAX_EXPONENT = 16  # 2^16 = 65,536: two of them do not merge (a board holds one at most in practice)
BASE = MAX_EXPONENT + 1
ACTIONS = ("up", "right", "down", "left")


@lru_cache(maxsize=1)
def _row_table() -> tuple[np.ndarray, np.ndarray]:
    """Returns, for every row code (4 exponents in base BASE, the first the most significant), the code of
    the row moved left [BASE^4] and the move's reward [BASE^4]."""
    codes = np.arange(BASE**SIZE)
    rows = np.stack([(codes // BASE ** (SIZE - 1 - i)) % BASE for i in range(SIZE)], axis=1)
    moved = np.zeros_like(rows)
    rewards = np.zeros(len(codes), np.int64)
    for code, row in enumerate(rows.tolist()):
        tiles = [e for e in row if e]
        out, i = [], 0
        while i < len(tiles):
            if i + 1 < len(tiles) and tiles[i] == tiles[i + 1] and tiles[i] < MAX_EXPONENT:
                out.append(tiles[i] + 1)
                rewards[code] += 2 ** (tiles[i] + 1)
                i += 2
            else:
                out.append(tiles[i])
                i += 1
        moved[code, :len(out)] = out
    weights = BASE ** np.arange(SIZE - 1, -1, -1)
    return moved @ weights, rewards


def _encode(rows: np.ndarray) -> np.ndarray:
    return rows.astype(np.int64) @ (BASE ** np.arange(SIZE - 1, -1, -1))


def _decode(codes: np.ndarray) -> np.ndarray:
    return np.stack([(codes // BASE ** (SIZE - 1 - i)) % BASE for i in range(SIZE)], axis=-1).astype(np.int8)


def _turn(boards: np.ndarray, action: int) -> np.ndarray:
    """Returns the boards turned so that `action` becomes a move left (its own inverse: `_turn` again undoes it)."""
    if action == 0:  # up: columns read top to bottom become rows read left to right
        return boards.transpose(0, 2, 1)
    if action == 1:  # right
        return boards[:, :, ::-1]
    if action == 2:  # down: columns read bottom to top
        return boards.transpose(0, 2, 1)[:, :, ::-1]
    return boards


def _unturn(boards: np.ndarray, action: int) -> np.ndarray:
    if action == 2:
        return boards[:, :, ::-1].transpose(0, 2, 1)
    return _turn(boards, action)


def slide(boards: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Moves N boards [N, 4, 4] int8 by their actions [N]; returns the boards after the move (before chance),
    the rewards [N] int64 and whether each board changed [N] bool."""
    boards = np.asarray(boards, np.int8)
    actions = np.asarray(actions, np.int64)
    moved_codes, row_rewards = _row_table()
    out = boards.copy()
    rewards = np.zeros(len(boards), np.int64)
    for action in range(len(ACTIONS)):
        rows = np.flatnonzero(actions == action)
        if rows.size == 0:
            continue
        turned = _turn(boards[rows], action)
        codes = _encode(turned.reshape(-1, SIZE))
        moved = _decode(moved_codes[codes]).reshape(turned.shape)
        out[rows] = _unturn(moved, action)
        rewards[rows] = row_rewards[codes].reshape(len(rows), SIZE).sum(1)
    changed = (out != boards).any(axis=(1, 2))
    return out, rewards, changed


def legal_moves(boards: np.ndarray) -> np.ndarray:
    """Returns the legal moves of N boards [N, 4] bool: those that change the board."""
    n = len(boards)
    legal = np.zeros((n, len(ACTIONS)), bool)
    for action in range(len(ACTIONS)):
        legal[:, action] = slide(boards, np.full(n, action))[2]
    return legal


def chance_probabilities(num_chances: int, probabilities=None) -> np.ndarray:
    """Returns the probabilities of the tiles 2^1 .. 2^num_chances (see the module's doc); raises ValueError."""
    if not 1 <= num_chances <= 8:
        raise ValueError(f"num_chances: expected 1 to 8 tile values, got {num_chances}")
    if probabilities is None:
        return np.array([0.9, 0.1]) if num_chances == 2 else np.full(num_chances, 1.0 / num_chances)
    p = np.asarray(probabilities, np.float64)
    if p.shape != (num_chances,) or (p < 0).any() or not np.isclose(p.sum(), 1.0):
        raise ValueError(f"tile_probabilities: expected {num_chances} probabilities summing to 1, got {probabilities}")
    return p


def spawn(boards: np.ndarray, rng: np.random.Generator, probabilities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Puts one chance tile on an empty cell of each of N boards (each must have one); returns the boards and
    the chance outcomes [N] (cell * num_chances + tile index)."""
    boards = np.array(boards, np.int8)
    flat = boards.reshape(len(boards), -1)
    empty = flat == 0
    counts = empty.sum(1)
    if (counts == 0).any():
        raise ValueError("spawn: a board has no empty cell")
    pick = (rng.random(len(boards)) * counts).astype(np.int64)            # the pick-th empty cell of each board
    cells = (empty.cumsum(1) == (pick + 1)[:, None]).argmax(1)
    tiles = np.minimum((rng.random((len(boards), 1)) > probabilities.cumsum()[None]).sum(1), len(probabilities) - 1)
    flat[np.arange(len(boards)), cells] = tiles + 1
    return boards, cells * len(probabilities) + tiles


def observe(boards: np.ndarray) -> np.ndarray:
    """Returns the one-hot planes of N boards [N, PLANES, 4, 4] float32."""
    exponents = np.minimum(np.asarray(boards, np.int64), PLANES - 1)
    return (exponents[:, None] == np.arange(PLANES)[None, :, None, None]).astype(np.float32)


class Game2048:
    """2048 behind `zenzero.envs.base.Env` (env.id `2048`); env.kwargs: `num_chances` (2: tiles 2 and 4),
    `tile_probabilities`, `max_moves` (0: none; a game cut there is truncated)."""

    def __init__(self, num_chances: int = 2, tile_probabilities: list[float] | None = None, max_moves: int = 0):
        self.probabilities = chance_probabilities(num_chances, tile_probabilities)
        if max_moves < 0:
            raise ValueError(f"max_moves: expected 0 (none) or more, got {max_moves}")
        self.max_moves = max_moves
        self.spec = EnvSpec((PLANES, SIZE, SIZE), ActionSpec("discrete", (), len(ACTIONS)),
                            num_chance_outcomes=SIZE * SIZE * num_chances)
        self.rng = np.random.default_rng()
        self.board = np.zeros((SIZE, SIZE), np.int8)
        self.moves = 0

    def _timestep(self, reward: float = 0.0, chance: int = -1):
        legal = legal_moves(self.board[None])[0]
        terminated = not legal.any()
        truncated = not terminated and self.max_moves > 0 and self.moves >= self.max_moves
        return TimeStep(observe(self.board[None])[0], legal if not terminated else np.ones(len(ACTIONS), bool),
                        reward=reward, terminated=terminated, truncated=truncated, chance=chance)

    def reset(self, seed: int | None = None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        boards = np.zeros((1, SIZE, SIZE), np.int8)
        for _ in range(2):
            boards, _ = spawn(boards, self.rng, self.probabilities)
        self.board, self.moves = boards[0], 0
        return self._timestep()

    def step(self, action):
        action = int(action)
        if not 0 <= action < len(ACTIONS):
            raise EnvError(f"env.id '2048': action {action} is not one of 0..3 ({', '.join(ACTIONS)})")
        boards, rewards, changed = slide(self.board[None], np.array([action]))
        if not changed[0]:
            raise EnvError(f"env.id '2048': move {ACTIONS[action]} changes nothing here (not legal)")
        boards, chance = spawn(boards, self.rng, self.probabilities)
        self.board, self.moves = boards[0], self.moves + 1
        return self._timestep(float(rewards[0]), int(chance[0]))

    def score_tile(self) -> int:
        """Returns the largest tile on the board."""
        return int(2 ** self.board.max()) if self.board.any() else 0

    def game(self) -> None:
        return None

    def render(self):
        return None

    def close(self) -> None:
        pass
