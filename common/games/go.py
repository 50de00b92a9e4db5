"""Go on OpenSpiel's rules (`zenzero.games.spiel.SpielGame`), with the rules zenzero adds: positional
superko (Zobrist hashes of every board of the game, checked exactly where one could come back), the
agent's pass rule, and the area count that rule reads.
"""

from __future__ import annotations

import functools

import numpy as np

from zenzero.games.spiel import SpielGame


@functools.lru_cache(maxsize=None)
def _board_tables(rows: int, cols: int) -> tuple[np.ndarray, tuple[tuple[int, ...], ...], tuple[tuple[int, ...], ...]]:
    """Returns Zobrist keys [2, rows * cols] uint64 (one per colour and point), the same as Python ints, and
    each point's neighbours."""
    keys = np.random.default_rng(20261215).integers(1, 2**63, size=(2, rows * cols), dtype=np.uint64)
    neighbours = tuple(tuple(r2 * cols + c2 for r2, c2 in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1))
                             if 0 <= r2 < rows and 0 <= c2 < cols) for r in range(rows) for c in range(cols))
    return keys, tuple(tuple(int(k) for k in row) for row in keys), neighbours


class Go(SpielGame):
    """Go on OpenSpiel's rules (area scoring, komi, suicide illegal, pass; the game ends after two passes or
    at `max_game_length` moves), with positional superko: a move that would recreate an earlier board is
    illegal (OpenSpiel itself plays it and ends the game as a draw; `legal_mask` leaves it out). Black is
    player 0. The observation adds the stones of the 7 positions before (AlphaGo Zero's history); `pass` is
    the last action.

    `pass_rule` is how the agent passes (`acting_mask`; the rules, opponents and people may always pass):
    "always" whenever the rules allow; "not_losing" only while the board's area count (`area_score`, every
    stone on the board alive, as the rules count at the end) does not lose for the player to move, or when
    pass is its only legal move. Under these rules a pass while behind on the count lets the opponent win by
    passing back, and an opponent that does not pass back (a random player) goes on taking points; with
    "not_losing" the agent plays on until the count is its own."""

    spiel_name = "go"
    top_row_first = False
    history = 7
    columns = "abcdefghjklmnopqrst"

    PASS_RULES = ("always", "not_losing")

    def __init__(self, pass_rule: str = "always", **params):
        if pass_rule not in self.PASS_RULES:
            raise ValueError(f"pass_rule: expected one of {', '.join(self.PASS_RULES)}, got {pass_rule!r}")
        super().__init__(**params)
        self.pass_rule = pass_rule
        self._keys, self._int_keys, self._neighbours = _board_tables(self.rows, self.cols)
        empty = self._points(self.state)
        self._hash = 0                         # Zobrist hash of the board (the empty board's: 0)
        self._hashes = frozenset({0})          # ... of every board of the game so far
        self._boards = frozenset({empty.tobytes()})  # every board of the game so far, exactly

    def _points(self, state) -> np.ndarray:
        """Returns [2, points] bool: black's and white's stones, in action order."""
        return self._tensor(state)[:2] > 0

    def step(self, action: int) -> float:
        before = self._points(self.state)
        super().step(action)
        if int(action) != self.pass_action:
            after = self._points(self.state)
            changed = before ^ after  # the stone played and the stones it captured
            self._hash ^= int(np.bitwise_xor.reduce(self._keys[changed], initial=np.uint64(0)))
            self._hashes = self._hashes | {self._hash}
            self._boards = self._boards | {after.tobytes()}
        return 0.0

    def _capturing_points(self, points: np.ndarray) -> set[int]:
        """Returns the points that are the last liberty of an opponent group (a stone there captures)."""
        opponent, occupied = points[1 - self.player], points[0] | points[1]
        seen, found = np.zeros(len(opponent), bool), set()
        for start in np.flatnonzero(opponent):
            if seen[start]:
                continue
            group, liberties, frontier = 0, set(), [int(start)]
            seen[start] = True
            while frontier and len(liberties) < 2:
                point = frontier.pop()
                group += 1
                for n in self._neighbours[point]:
                    if not occupied[n]:
                        liberties.add(n)
                    elif opponent[n] and not seen[n]:
                        seen[n] = True
                        frontier.append(n)
            if len(liberties) == 1:
                found |= liberties
        return found

    def _legal_mask(self) -> np.ndarray:
        mask = super()._legal_mask()
        if not mask.any():
            return mask
        # a board comes back only after a capture, or by a stone that captures nothing landing on a board
        # seen before (whose hash is then the current one with that stone added): check those moves exactly
        legal = mask[: self.pass_action]
        keys, current, hashes = self._int_keys[self.player], self._hash, self._hashes
        suspects = {p for p in np.flatnonzero(legal).tolist() if current ^ keys[p] in hashes}
        suspects |= {p for p in self._capturing_points(self._points(self.state)) if legal[p]}
        for point in suspects:
            child = self.state.clone()
            child.apply_action(point)
            if self._points(child).tobytes() in self._boards:
                mask[point] = False
        return mask

    def _acting_mask(self) -> np.ndarray:
        mask = self.legal_mask()
        if self.pass_rule == "not_losing" and mask[self.pass_action] and mask[: self.pass_action].any():
            score = self.area_score()
            if (score if self.player == 0 else -score) < 0:
                mask[self.pass_action] = False
        return mask

    def _params(self, board_size: int = 9, komi: float = 7.5, max_game_length: int | None = None) -> dict:
        if not 5 <= int(board_size) <= 19:
            raise ValueError(f"board_size: expected 5 to 19, got {board_size}")
        length = int(max_game_length) if max_game_length is not None else 4 * int(board_size) ** 2
        return {"board_size": int(board_size), "komi": float(komi), "max_game_length": length}

    @property
    def komi(self) -> float:
        return self.params["komi"]

    @property
    def pass_action(self) -> int:
        return self.rows * self.cols

    def action_name(self, action: int) -> str:
        return "pass" if int(action) == self.pass_action else super().action_name(action)

    def area_score(self) -> float:
        """Returns black's area minus white's minus komi (area scoring: a player's stones, and the empty
        points from which only that player's stones can be reached); > 0 means black is ahead."""
        stones = self.stones() > 0
        occupied = stones[0] | stones[1]
        score = float(stones[0].sum()) - float(stones[1].sum())
        seen = np.zeros_like(occupied)
        for start in zip(*np.nonzero(~occupied)):
            if seen[start]:
                continue
            region, borders, frontier = 0, set(), [start]
            seen[start] = True
            while frontier:
                r, c = frontier.pop()
                region += 1
                for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
                    if 0 <= nr < self.rows and 0 <= nc < self.cols:
                        if occupied[nr, nc]:
                            borders.add(0 if stones[0, nr, nc] else 1)
                        elif not seen[nr, nc]:
                            seen[nr, nc] = True
                            frontier.append((nr, nc))
            if borders == {0}:
                score += region
            elif borders == {1}:
                score -= region
        return score - self.komi
