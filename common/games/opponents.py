"""Fixed opponents for evaluating board-game agents, picked by name (`evaluator.opponent`).

    random     a uniformly random legal move
    lookahead  wins at once if it can; else a move after which the opponent cannot win at once (so it
               blocks where it must); else random
    perfect    exact negamax over the whole game tree, a random move among the best (TicTacToe-sized games)
    mcts       OpenSpiel's MCTS with random rollouts, `simulations` per move (pure MCTS, no network);
               in a ladder, mctsN names it with N simulations (mcts200, mcts1000)

An opponent is called with a position whose player to move it is, and returns its move. `play_games` plays
two of them against each other (the ladder's own round robin, `zenzero.acting.rating`).
"""

from __future__ import annotations

import re
from typing import Callable, Protocol

import numpy as np
import pyspiel

from zenzero.games.spiel import SpielGame

OPPONENTS = ("random", "lookahead", "perfect", "mcts")


class Opponent(Protocol):
    name: str

    def __call__(self, game: SpielGame, rng: np.random.Generator) -> int: ...


def _legal(game: SpielGame) -> np.ndarray:
    return np.flatnonzero(game.legal_mask())


def _after(game: SpielGame, action: int) -> SpielGame:
    child = game.clone()
    child.step(int(action))
    return child


def _wins(game: SpielGame, action: int) -> bool:
    """Returns whether `action` ends the game with a win for the player who plays it."""
    child = _after(game, action)
    return child.is_terminal() and child.terminal_value() < 0


class RandomPlayer:
    name = "random"

    def __call__(self, game, rng):
        return int(rng.choice(_legal(game)))


class LookaheadPlayer:
    name = "lookahead"

    def __call__(self, game, rng):
        legal = _legal(game)
        winning = [a for a in legal if _wins(game, a)]
        if winning:
            return int(rng.choice(winning))
        safe = [a for a in legal if not self._lets_win(_after(game, a))]
        return int(rng.choice(safe if safe else legal))

    @staticmethod
    def _lets_win(child: SpielGame) -> bool:
        """Returns whether the player to move in `child` can win at once."""
        return not child.is_terminal() and any(_wins(child, r) for r in _legal(child))


class PerfectPlayer:
    """Negamax over every line of play, memoised by position; `value(game)` is the exact outcome for the
    player to move (1 win, 0 draw, -1 loss)."""

    name = "perfect"

    def __init__(self):
        self._values: dict = {}

    def value(self, game: SpielGame) -> float:
        key = game.key()
        if key not in self._values:
            if game.is_terminal():
                self._values[key] = game.terminal_value()
            else:
                self._values[key] = max(-self.value(_after(game, a)) for a in _legal(game))
        return self._values[key]

    def best_moves(self, game: SpielGame) -> list[int]:
        values = {int(a): -self.value(_after(game, a)) for a in _legal(game)}
        best = max(values.values())
        return [a for a, v in values.items() if v == best]

    def __call__(self, game, rng):
        return int(rng.choice(self.best_moves(game)))


class MCTSPlayer:
    """OpenSpiel's MCTSBot: UCT (c = 2) with one random rollout per leaf."""

    def __init__(self, simulations: int, seed: int = 0):
        self.simulations, self.seed = simulations, seed
        self.name = f"mcts{simulations}"
        self._bots: dict = {}

    def __call__(self, game, rng):
        if not isinstance(game, SpielGame):
            raise ValueError(f"the mcts opponent runs OpenSpiel's bot, which cannot play {type(game).__name__} (its "
                             "rules are not OpenSpiel's); use random, lookahead or perfect")
        bot = self._bots.get(id(game.spiel))
        if bot is None:
            evaluator = pyspiel.RandomRolloutEvaluator(1, self.seed)
            bot = pyspiel.MCTSBot(game.spiel, evaluator, 2.0, self.simulations, 1000, False, self.seed, False)
            self._bots[id(game.spiel)] = bot
        return int(bot.step(game.state))


def make_opponent(name: str, *, simulations: int = 200, seed: int = 0) -> Opponent:
    """Returns the opponent `name` (of OPPONENTS, or mctsN); raises ValueError for an unknown one."""
    if match := re.fullmatch(r"mcts(\d+)", name):
        return MCTSPlayer(int(match.group(1)), seed)
    if name == "random":
        return RandomPlayer()
    if name == "lookahead":
        return LookaheadPlayer()
    if name == "perfect":
        return PerfectPlayer()
    if name == "mcts":
        return MCTSPlayer(simulations, seed)
    raise ValueError(f"unknown opponent {name!r} (known: {', '.join(OPPONENTS)})")


def play_games(new_game: Callable[[], SpielGame], first: Opponent, second: Opponent, games: int,
               rng: np.random.Generator) -> list[float]:
    """Plays `games` games of `first` against `second`, `first` moving first in the even-numbered ones;
    returns `first`'s outcome of each (1 win, 0 draw, -1 loss)."""
    outcomes = []
    for i in range(games):
        game = new_game()
        players = (first, second) if i % 2 == 0 else (second, first)
        while not game.is_terminal():
            game.step(players[game.to_play()](game, rng))
        outcomes.append(game.outcome(i % 2))
    return outcomes
