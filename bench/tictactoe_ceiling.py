"""How often can a TicTacToe player that never loses beat the random player? (issue 11's bar asks 95%)

    python bench/tictactoe_ceiling.py

Exact expectations over the whole game tree (no sampling), half the games as each side, against a
uniformly random opponent, for three players:

- perfect: `zenzero.games.opponents.PerfectPlayer`, a random move among the negamax-best ones;
- best safe: among the negamax-best moves (so it never loses, to anyone), the one that wins most often
  against random: the ceiling of an agent that also meets the no-loss bar against the perfect player;
- best: the move that wins most often against random, whatever it risks against a perfect player.

Also the chance that 200 games of the best safe player measure at least 95% (binomial).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.stats import binom

from zenzero.games import make_game
from zenzero.games.opponents import PerfectPlayer

perfect = PerfectPlayer()
positions: dict = {}


def after(game, action):
    child = game.clone()
    child.step(int(action))
    positions.setdefault(child.key(), child)
    return child


@lru_cache(maxsize=None)
def win_chance(key, me: int, player: str) -> float:
    """P(`me` wins from this position against a uniformly random opponent), `player` choosing me's moves."""
    game = positions[key]
    if game.is_terminal():
        return float(game.outcome(me) > 0)
    legal = np.flatnonzero(game.legal_mask())
    if game.to_play() != me:
        return float(np.mean([win_chance(after(game, a).key(), me, player) for a in legal]))
    moves = legal if player == "best" else perfect.best_moves(game)
    chances = [win_chance(after(game, a).key(), me, player) for a in moves]
    return float(np.mean(chances)) if player == "perfect" else max(chances)


def main() -> None:
    root = make_game("tictactoe")
    positions[root.key()] = root
    print("player     as X     as O     both sides")
    for player in ("perfect", "best safe", "best"):
        name = "best" if player == "best" else player.split()[-1]
        x, o = win_chance(root.key(), 0, name), win_chance(root.key(), 1, name)
        print(f"{player:9s}  {x:.4f}   {o:.4f}   {(x + o) / 2:.4f}")
        if player == "best safe":
            safe_x, safe_o = x, o
    # 100 games as each side: P(at least 190 wins of 200)
    wins = np.arange(0, 101)
    px, po = binom.pmf(wins, 100, safe_x), binom.pmf(wins, 100, safe_o)
    total = np.convolve(px, po)
    print(f"P(best safe player wins >= 95% of 200 games) = {total[190:].sum():.3f}")


if __name__ == "__main__":
    main()
