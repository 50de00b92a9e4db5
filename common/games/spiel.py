"""Board games on OpenSpiel's rules (`pyspiel`, C++ with Python bindings): one wrapper, `SpielGame`, and a
few lines per game saying which OpenSpiel game it is, where its stones are in OpenSpiel's observation
tensor, and how its moves are written. Go, which adds rules of its own (positional superko, a pass rule),
has its module: `zenzero.games.go`.

OpenSpiel's rules cost about 2-5 us per move from Python here (../shared/FACTS.md: 213k-436k random
moves/s with a clone before each), so AlphaZero's search plays its paths on them directly.

Observations are planes [C, rows, cols] float32 seen from the player to move: that player's stones, the
opponent's, then (Go) the same two planes for each of the `history` positions before, and last a plane
that is 1 where player 1 is to move. Moves are named as people write them: a column letter and a row
number counted from the bottom (Go skips the letter I, as GTP does; `pass`), or a column number for
Connect Four.
"""

from __future__ import annotations

import functools
import string

import numpy as np
import pyspiel
from open_spiel.python.observation import make_observation

MARKS = {0: "X", 1: "O"}  # how the players' stones are drawn


@functools.lru_cache(maxsize=None)
def load(name: str, params: tuple) -> pyspiel.Game:
    """Returns the OpenSpiel game `name` with `params` ((key, value) pairs), loaded once per process."""
    return pyspiel.load_game(name, dict(params))


@functools.lru_cache(maxsize=None)
def observer(name: str, params: tuple):
    """Returns an OpenSpiel observation of the game whose `set_from(state, player)` fills the numpy array
    `tensor` in C++ (50 times faster than `state.observation_tensor`, which builds a Python list); the array
    is reused, so callers copy what they keep."""
    return make_observation(load(name, params))


class SpielGame:
    """A position of an OpenSpiel two-player board game behind `zenzero.games.Game`.

    Subclasses set `spiel_name`, `stone_planes` (the planes of OpenSpiel's observation tensor holding
    player 0's and player 1's stones), `top_row_first` (whether row 0 of that tensor is the top of the
    board as drawn) and `history`, and may override `_params`, `action_name` and `parse_action`.
    """

    spiel_name = ""
    stone_planes = (0, 1)
    top_row_first = True
    history = 0
    columns = string.ascii_lowercase

    def __init__(self, **params):
        self.params = self._params(**params)
        key = tuple(sorted(self.params.items()))
        self.spiel = load(self.spiel_name, key)
        self._observer = observer(self.spiel_name, key)
        shape = self.spiel.observation_tensor_shape()
        self.rows, self.cols = self._board_shape(shape)
        self.num_actions = self.spiel.num_distinct_actions()
        self.state = self.spiel.new_initial_state()
        self.player = 0
        self.moves: tuple[int, ...] = ()
        self._mask: np.ndarray | None = None  # the legal moves, computed once per position
        self._acting: np.ndarray | None = None  # the moves the agent chooses among, likewise
        self._past: tuple[np.ndarray, ...] = ()  # stones [2, rows, cols] of the `history` positions before

    def _params(self, **params) -> dict:
        if params:
            raise ValueError(f"{type(self).__name__} takes no parameters, got {', '.join(params)}")
        return {}

    def _board_shape(self, shape: list[int]) -> tuple[int, int]:
        return int(shape[1]), int(shape[2])

    # the Game protocol

    def clone(self) -> "SpielGame":
        other = object.__new__(type(self))
        other.__dict__.update(self.__dict__)
        other.state = self.state.clone()
        return other

    def step(self, action: int) -> float:
        """Plays `action` for the player to move; returns 0 (the outcome is `terminal_value`)."""
        action = int(action)
        if not 0 <= action < self.num_actions or self.state.is_terminal() or not self.legal_mask()[action]:
            raise ValueError(f"action {action} ({self.action_name(action)}) is not legal here")
        if self.history:
            self._past = (self.stones(), *self._past)[: self.history]
        self.state.apply_action(action)
        self.player = 1 - self.player
        self.moves = (*self.moves, action)
        self._mask = self._acting = None
        return 0.0

    def legal_mask(self) -> np.ndarray:
        if self._mask is None:
            self._mask = self._legal_mask()
        return self._mask.copy()

    def acting_mask(self) -> np.ndarray:
        """The moves an agent chooses among (the root of its search): the legal moves, less any the game's
        acting rule leaves out (Go's `pass_rule`)."""
        if self._acting is None:
            self._acting = self._acting_mask()
        return self._acting.copy()

    def _acting_mask(self) -> np.ndarray:
        return self.legal_mask()

    def _legal_mask(self) -> np.ndarray:
        if self.state.is_terminal():
            return np.zeros(self.num_actions, bool)
        return np.asarray(self.state.legal_actions_mask(), bool)

    def is_terminal(self) -> bool:
        return self.state.is_terminal()

    def terminal_value(self) -> float:
        """The outcome for the player to move (-1 if the opponent just won, 0 for a draw)."""
        return float(self.state.returns()[self.player])

    def to_play(self) -> int:
        return self.player

    def outcome(self, player: int) -> float:
        """The outcome of a finished game for `player` (1 win, 0 draw, -1 loss)."""
        value = self.terminal_value()
        return value if player == self.player else -value

    def observation(self) -> np.ndarray:
        stones = self.stones()
        planes = [stones[self.player], stones[1 - self.player]]
        for i in range(self.history):
            past = self._past[i] if i < len(self._past) else np.zeros_like(stones)
            planes += [past[self.player], past[1 - self.player]]
        planes.append(np.full((self.rows, self.cols), float(self.player), np.float32))
        return np.stack(planes).astype(np.float32)

    def key(self) -> tuple:
        """A hashable key of the position: the player to move and the stones (not the history)."""
        return self.player, self.stones().tobytes()

    # what people see

    def _tensor(self, state) -> np.ndarray:
        """Returns OpenSpiel's observation tensor of `state` for player 0 [planes, rows * cols] (a view of a
        reused buffer)."""
        self._observer.set_from(state, 0)
        return self._observer.tensor.reshape(-1, self.rows * self.cols)

    def stones(self) -> np.ndarray:
        """Returns [2, rows, cols] float32: player 0's and player 1's stones, row 0 at the top as drawn."""
        tensor = self._tensor(self.state)[list(self.stone_planes)].reshape(2, self.rows, self.cols)
        return tensor if self.top_row_first else tensor[:, ::-1].copy()

    def render(self) -> str:
        """Returns the board as text: rows numbered from the bottom, columns lettered, X for player 0."""
        stones = self.stones()
        lines = []
        for r in range(self.rows):
            cells = ["X" if stones[0, r, c] else "O" if stones[1, r, c] else "." for c in range(self.cols)]
            lines.append(f"{self.rows - r:>2} {' '.join(cells)}")
        lines.append("   " + " ".join(self.columns[: self.cols]))
        return "\n".join(lines)

    def action_name(self, action: int) -> str:
        """Returns a grid move as column letter and row number from the bottom (b3)."""
        row, col = divmod(int(action), self.cols)
        if not 0 <= row < self.rows:
            return str(action)
        return f"{self.columns[col]}{self.rows - row if self.top_row_first else row + 1}"

    def parse_action(self, text: str) -> int:
        """Returns the action a move written as `action_name` writes it names; raises ValueError if none."""
        text = text.strip().lower()
        names = {self.action_name(a).lower(): a for a in range(self.num_actions)}
        if text not in names:
            raise ValueError(f"{text!r} is not a move of {type(self).__name__} (moves look like "
                             f"{self.action_name(0)} or {self.action_name(self.num_actions - 1)})")
        return names[text]


class TicTacToe(SpielGame):
    """TicTacToe: 9 actions, cells row by row from the top left; X (player 0) moves first."""

    spiel_name = "tic_tac_toe"
    stone_planes = (2, 1)  # OpenSpiel's planes: empty, nought (player 1), cross (player 0)

    @classmethod
    def from_string(cls, text: str) -> "TicTacToe":
        """Returns the position 'x.o......' (cells row by row from the top left; x is player 0), reached by
        playing x's and o's stones alternately; raises ValueError where that cannot be."""
        xs = [i for i, c in enumerate(text) if c == "x"]
        os_ = [i for i, c in enumerate(text) if c == "o"]
        if len(text) != 9 or set(text) - set("xo.") or len(xs) - len(os_) not in (0, 1):
            raise ValueError(f"{text!r} is not a TicTacToe position")
        game = cls()
        for i in range(len(os_)):
            game.step(xs[i])
            game.step(os_[i])
        if len(xs) > len(os_):
            game.step(xs[-1])
        return game


class ConnectFour(SpielGame):
    """Connect Four on 6 rows of 7: an action is a column (1-7 as written); four in a row wins."""

    spiel_name = "connect_four"
    top_row_first = False  # OpenSpiel's row 0 is the bottom one
    columns = "1234567"

    def action_name(self, action: int) -> str:
        return str(int(action) + 1)


class Gomoku(SpielGame):
    """Gomoku (free-style): five in a row on a board of `size` x `size` (15 by default; the paper: 6)."""

    spiel_name = "gomoku"

    def _params(self, size: int = 15, connect: int = 5) -> dict:
        if not 5 <= int(size) <= 19:
            raise ValueError(f"size: expected 5 to 19, got {size}")
        return {"size": int(size), "connect": int(connect)}

    def _board_shape(self, shape: list[int]) -> tuple[int, int]:
        return self.params["size"], self.params["size"]
