"""How often can a TicTacToe player that never loses beat the random player (issue 11's bar asks 95%), and
how often do trained agents?

    python bench/probes/tictactoe_ceiling.py [CHECKPOINT ...] [--simulations N ...] [--gaps K]

Exact chances over the whole game tree (no sampling), half the games as each side, against a uniformly
random opponent and against the perfect player (`zenzero.games.opponents.PerfectPlayer`, a random move
among the negamax-best ones), for three reference players:

- perfect: the perfect player itself;
- best safe: among the negamax-best moves (so it never loses, to anyone), the one that wins most often
  against random: the ceiling of an agent that also meets the no-loss bar against the perfect player;
- best: the move that wins most often against random, whatever it risks against a perfect player;

and for each checkpoint's agent as the evaluator plays it (search without noise, the most visited move:
deterministic, so one search per position it meets), at each number of simulations given (default: the
evaluator's); with --gaps, the K positions where the agent gives away the most win chance against random next
to the best safe player (cells are numbered 0-8, row by row). Also the chance that 200 games of the best safe
player measure at least 95% (binomial).
"""

from __future__ import annotations

import argparse
from functools import lru_cache
from pathlib import Path
from typing import Callable

import numpy as np
from scipy.stats import binom

from zenzero.games import make_game
from zenzero.games.opponents import PerfectPlayer

perfect = PerfectPlayer()
# a player: a position -> (its candidate moves, how they combine: "mean" for a
# uniform choice, "best" for the one that wins most against random)
Player = Callable[[tuple, object], tuple[list[int], str]]
memo: dict = {}


def chances(game, me: int, mine: Player, theirs: Player) -> np.ndarray:
    """[won, drawn, lost] chances of player `me` from `game`, `mine` choosing its moves
    and `theirs` the opponent's."""
    key = (game.key(), me, mine, theirs)
    if key not in memo:
        if game.is_terminal():
            outcome = game.outcome(me)
            memo[key] = np.array([outcome > 0, outcome == 0, outcome < 0], float)
        else:
            candidates, combine = (mine if game.to_play() == me else theirs)(game)
            children = []
            for action in candidates:
                child = game.clone()
                child.step(int(action))
                children.append(child)
            if combine == "best":  # the move that wins most against random, whoever the opponent is
                children = [max(children, key=lambda c: chances(c, me, mine, random_player)[0])]
            memo[key] = np.mean([chances(c, me, mine, theirs) for c in children], axis=0)
    return memo[key]


def random_player(game):
    return np.flatnonzero(game.legal_mask()).tolist(), "mean"


def perfect_player(game):
    return perfect.best_moves(game), "mean"


def best_safe_player(game):
    return perfect.best_moves(game), "best"


def best_player(game):
    return np.flatnonzero(game.legal_mask()).tolist(), "best"


def agent_player(checkpoint: str, simulations: int) -> tuple[Player, int]:
    """The checkpoint's agent as `zenzero eval` plays it, and its number of simulations."""
    from zenzero.envs.batch import EnvBatch
    from zenzero.envs.factory import make_env
    from zenzero.tools.eval import evaluation_agent, load_for_eval

    _, config, spec, model = load_for_eval(checkpoint, None, [])
    agent, simulations = evaluation_agent(config, spec, model, 0, simulations)

    @lru_cache(maxsize=None)
    def decide(moves: tuple) -> int:
        batch = EnvBatch([make_env(config.env, training=False)], [0], auto_reset=False)
        try:
            for action in moves:
                batch.step(np.array([action]), np.array([0]))
            return int(agent.act(batch.observe(), temperature=None).actions[0])
        finally:
            batch.close()

    def play(game):
        return [decide(game.moves)], "mean"

    return play, simulations


def both_sides(player: Player) -> tuple[np.ndarray, np.ndarray]:
    """[won, drawn, lost] as X and as O against random, and the same against perfect."""
    root = make_game("tictactoe")
    against = []
    for opponent in (random_player, perfect_player):
        sides = [chances(root, me, player, opponent) for me in (0, 1)]
        against.append(np.array(sides))
    return against[0], against[1]


def row(name: str, player: Player) -> np.ndarray:
    random_, perfect_ = both_sides(player)
    x, o = random_[:, 0]
    print(f"{name:38s} {x:7.2%} {o:7.2%} {random_[:, 0].mean():7.2%} {random_[:, 2].mean():7.2%}"
          f" {perfect_[:, 2].mean():7.2%}")
    return random_


def gaps(player: Player) -> list[tuple[float, int, tuple, int, dict]]:
    """Where `player` loses win chance against random next to the best safe player: per position it meets
    (both sides), (the chance lost, weighted by how often random play reaches the position; the side; the moves
    there; its move; the best safe moves' win chances there), the costliest first."""
    found = []

    def walk(game, me, reach):
        if game.is_terminal():
            return
        if game.to_play() != me:
            legal = np.flatnonzero(game.legal_mask())
            for action in legal:
                child = game.clone()
                child.step(int(action))
                walk(child, me, reach / len(legal))
            return
        children = {}
        for action in set(perfect.best_moves(game)) | set(player(game)[0]):
            child = game.clone()
            child.step(int(action))
            children[int(action)] = child
        safe = {a: chances(children[a], me, best_safe_player, random_player)[0] for a in perfect.best_moves(game)}
        action = player(game)[0][0]
        lost = max(safe.values()) - safe.get(action, 0.0)  # a move that is not negamax-best may lose: counted as 0
        if lost > 1e-9:
            found.append((reach * lost / 2, me, game.moves, action, safe))
        walk(children[action], me, reach)

    for me in (0, 1):
        walk(make_game("tictactoe"), me, 1.0)
    return sorted(found, key=lambda gap: -gap[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="*", help="weights_*.pt of TicTacToe runs")
    parser.add_argument("--gaps", type=int, default=0,
                        help="also print the agent's this many costliest positions against the best safe player")
    parser.add_argument("--simulations", type=int, nargs="+", default=[0],
                        help="the agent's simulations (0: the evaluator's)")
    args = parser.parse_args()
    print(f"{'player':38s} {'won as X':>7s} {'as O':>7s} {'both':>7s} {'lost':>7s}  lost to perfect")
    print(f"{'':38s} {'(against random)':>31s}")
    row("perfect", perfect_player)
    safe = row("best safe", best_safe_player)
    row("best", best_player)
    for checkpoint in args.checkpoints:
        for simulations in args.simulations:
            player, simulations = agent_player(checkpoint, simulations)
            path = Path(checkpoint)
            row(f"{str(path.with_suffix(''))[-32:]} @{simulations}", player)
            if args.gaps:
                found = gaps(player)
                print(f"    {sum(g[0] for g in found):.2%} of win chance given away, summed over its positions; "
                      "the costliest:")
                for lost, me, moves, action, best in found[:args.gaps]:
                    chances_there = ", ".join(f"{a}: {c:.3f}" for a, c in sorted(best.items()))
                    print(f"    {lost:6.2%}  as {'XO'[me]} after {list(moves)}: plays {action}; "
                          f"best safe {{{chances_there}}}")
    # 100 games as each side: P(at least 190 wins of 200)
    wins = np.arange(0, 101)
    total = np.convolve(binom.pmf(wins, 100, safe[0, 0]), binom.pmf(wins, 100, safe[1, 0]))
    print(f"P(best safe player wins >= 95% of 200 games) = {total[190:].sum():.3f}")


if __name__ == "__main__":
    main()
