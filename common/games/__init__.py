"""Board games with a copyable simulator, for AlphaZero search and for self-play through `GameEnv`.

A game is one file with a class that implements `Game`, and one line in `GAMES` (its `env.id`).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from zenzero.games.tictactoe import TicTacToe


class Game(Protocol):
    """A game state that search can copy and play on. Players are 0 and 1 (`to_play`), or -1 in a
    one-player game; rewards and outcomes are seen from the view the docstrings say."""

    num_actions: int

    def clone(self) -> "Game": ...
    def step(self, action: int) -> float: ...          # plays an action; returns the reward of the player who acted
    def legal_mask(self) -> np.ndarray: ...            # [A] bool
    def is_terminal(self) -> bool: ...
    def terminal_value(self) -> float: ...             # the outcome seen from the player to move at the end
    def to_play(self) -> int: ...                      # the player to move
    def observation(self) -> np.ndarray: ...           # planes seen from the player to move, float32


GAMES: dict[str, type] = {"tictactoe": TicTacToe}  # env.id -> game class
