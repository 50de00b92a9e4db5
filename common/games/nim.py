"""Nim as a subtraction game: one pile of stones, each move takes 1 to `max_take` of them, and whoever takes
the last stone wins. The player to move loses exactly when the pile is a multiple of max_take + 1 (whatever
they take, the opponent takes the rest of max_take + 1), so the game is solved, and a perfect player is
cheap; yet from a pile of 20 or so a search of a few dozen simulations does not see the end, so an agent has
to learn which piles lose (the learning tier's game for AlphaZero, `tests/test_learning_tier.py`).

Rules in plain Python (OpenSpiel's `nim` has several piles and takes any number, so it is not this game):
the MCTS opponent, which runs OpenSpiel's bot, cannot play it.
"""

from __future__ import annotations

import numpy as np


class Nim:
    """A position of the subtraction game behind `zenzero.games.Game`. Action i takes i + 1 stones; players
    0 and 1 alternate, 0 first. Observations [pile + 1] float32: the stones left, one-hot (the game is the
    same for both players, so there is nothing else to see)."""

    def __init__(self, pile: int = 21, max_take: int = 3):
        pile, max_take = int(pile), int(max_take)
        if pile < 1 or max_take < 1:
            raise ValueError(f"pile and max_take: expected at least 1 each, got {pile} and {max_take}")
        self.pile, self.max_take = pile, max_take
        self.num_actions = max_take
        self.left = pile
        self.player = 0

    def clone(self) -> "Nim":
        other = object.__new__(Nim)
        other.__dict__.update(self.__dict__)
        return other

    def step(self, action: int) -> float:
        """Takes action + 1 stones for the player to move; returns 0 (the outcome is `terminal_value`)."""
        action = int(action)
        if not 0 <= action < self.num_actions or action + 1 > self.left:
            raise ValueError(f"action {action} (take {action + 1}) is not legal with {self.left} stones left")
        self.left -= action + 1
        self.player = 1 - self.player
        return 0.0

    def legal_mask(self) -> np.ndarray:
        return np.arange(1, self.num_actions + 1) <= self.left

    def acting_mask(self) -> np.ndarray:
        return self.legal_mask()

    def is_terminal(self) -> bool:
        return self.left == 0

    def terminal_value(self) -> float:
        """The outcome for the player to move: -1 once the pile is empty (the opponent took the last stone)."""
        return -1.0 if self.left == 0 else 0.0

    def to_play(self) -> int:
        return self.player

    def outcome(self, player: int) -> float:
        """The outcome of a finished game for `player` (1 win, -1 loss)."""
        value = self.terminal_value()
        return value if player == self.player else -value

    def observation(self) -> np.ndarray:
        obs = np.zeros(self.pile + 1, np.float32)
        obs[self.left] = 1.0
        return obs

    def key(self) -> tuple:
        return self.max_take, self.player, self.left

    def render(self) -> str:
        return f"{'|' * self.left or '-'} ({self.left} left, player {self.player} to move)"

    def action_name(self, action: int) -> str:
        return str(int(action) + 1)

    def parse_action(self, text: str) -> int:
        """Returns the action that takes the number of stones `text` says; raises ValueError if none."""
        try:
            take = int(text.strip())
        except ValueError:
            take = 0
        if not 1 <= take <= self.num_actions:
            raise ValueError(f"{text!r} is not a move of Nim (take 1 to {self.num_actions} stones)")
        return take - 1
