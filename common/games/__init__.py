"""Board games with a copyable simulator, for AlphaZero search, self-play through `GameEnv`, evaluation
opponents and people (`zenzero play`, `zenzero gtp`).

The rules are OpenSpiel's (`zenzero.games.spiel`; what Go adds to them in `zenzero.games.go`); a game is a
few lines there and one line in `GAMES` (its `env.id`; `env.kwargs` go to its constructor, Gomoku's `size`
say). Nim (`zenzero.games.nim`, the subtraction game the learning tier trains AlphaZero on) has rules of its
own.
"""

from __future__ import annotations

from typing import Hashable, Protocol

import numpy as np

from zenzero.games.go import Go
from zenzero.games.nim import Nim
from zenzero.games.spiel import ConnectFour, Gomoku, SpielGame, TicTacToe


class Game(Protocol):
    """A game state that search can copy and play on. Players are 0 and 1 (`to_play`); rewards and outcomes
    are seen from the view the comments say."""

    num_actions: int

    def clone(self) -> "Game": ...
    def step(self, action: int) -> float: ...          # plays an action; returns the reward of the player who acted
    def legal_mask(self) -> np.ndarray: ...            # [A] bool (all False once the game is over)
    def acting_mask(self) -> np.ndarray: ...           # the legal moves an agent chooses among (Go's pass rule)
    def is_terminal(self) -> bool: ...
    def terminal_value(self) -> float: ...             # the outcome seen from the player to move at the end
    def to_play(self) -> int: ...                      # the player to move
    def outcome(self, player: int) -> float: ...       # a finished game's outcome for `player` (1, 0, -1)
    def observation(self) -> np.ndarray: ...           # planes seen from the player to move, float32
    def key(self) -> Hashable: ...                     # the same for the same position
    def render(self) -> str: ...                       # the board as text
    def action_name(self, action: int) -> str: ...     # a move as people write it
    def parse_action(self, text: str) -> int: ...      # its inverse; ValueError for text that names no move


GAMES: dict[str, type] = {  # env.id -> game class
    "tictactoe": TicTacToe,
    "connect_four": ConnectFour,
    "gomoku": Gomoku,
    "go": Go,
    "nim": Nim,
}


def make_game(env_id: str, **kwargs) -> Game:
    """Returns the starting position of the game `env_id` (of GAMES) with its parameters; raises ValueError
    naming what is wrong."""
    if env_id not in GAMES:
        raise ValueError(f"env.id {env_id!r} is not a game (games: {', '.join(GAMES)})")
    try:
        return GAMES[env_id](**kwargs)
    except TypeError as exc:
        raise ValueError(f"env.kwargs for {env_id!r}: {exc}") from None


__all__ = ["Game", "GAMES", "make_game", "SpielGame", "TicTacToe", "ConnectFour", "Gomoku", "Go", "Nim"]
