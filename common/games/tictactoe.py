"""TicTacToe: players 0 and 1 alternate, 9 actions (cells 0-8, row by row)."""

from __future__ import annotations

import numpy as np

LINES = ((0, 1, 2), (3, 4, 5), (6, 7, 8), (0, 3, 6), (1, 4, 7), (2, 5, 8), (0, 4, 8), (2, 4, 6))


class TicTacToe:
    num_actions = 9

    def __init__(self, board: np.ndarray | None = None, player: int = 0):
        self.board = np.full(9, -1, np.int8) if board is None else np.asarray(board, np.int8).copy()  # -1 empty
        self.player = player

    @classmethod
    def from_string(cls, text: str) -> "TicTacToe":
        """'x.o......' style: x is player 0, o player 1; the player to move follows from the counts."""
        board = np.array([{"x": 0, "o": 1, ".": -1}[c] for c in text], np.int8)
        return cls(board, int((board == 0).sum() > (board == 1).sum()))

    def clone(self) -> "TicTacToe":
        return TicTacToe(self.board, self.player)

    def winner(self) -> int:
        """Returns the player with three in a row, or -1."""
        for a, b, c in LINES:
            if self.board[a] >= 0 and self.board[a] == self.board[b] == self.board[c]:
                return int(self.board[a])
        return -1

    def is_terminal(self) -> bool:
        return self.winner() >= 0 or not (self.board < 0).any()

    def legal_mask(self) -> np.ndarray:
        return (self.board < 0) & (not self.is_terminal())

    def step(self, action: int) -> float:
        if self.board[action] >= 0 or self.is_terminal():
            raise ValueError(f"action {action} is not legal here")
        self.board[action] = self.player
        self.player = 1 - self.player
        return 0.0

    def terminal_value(self) -> float:
        """The outcome for the player to move: -1 if the opponent just won, 0 for a draw."""
        w = self.winner()
        return 0.0 if w < 0 else (1.0 if w == self.player else -1.0)

    def to_play(self) -> int:
        return self.player

    def observation(self) -> np.ndarray:
        """Returns planes [3, 3, 3] float32: the stones of the player to move, the opponent's, and a plane of
        the player to move (all 0 for player 0, all 1 for player 1)."""
        board = self.board.reshape(3, 3)
        return np.stack([board == self.player, board == 1 - self.player,
                         np.full((3, 3), self.player, bool)]).astype(np.float32)
