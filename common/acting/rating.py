"""Elo-style ratings against a fixed ladder of opponents (`evaluator.ladder`).

The ladder's members are rated once, from a round robin among themselves (Bradley-Terry maximum likelihood
on the Elo scale, the first member held at 0); the agent is then rated after each evaluation round from its
games against every member, their ratings held fixed. A game scores 1 for a win, 0.5 for a draw and 0 for a
loss; one virtual draw against each opponent keeps a player who wins (or loses) every game at a finite
rating.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

ELO_SCALE = 400.0


def expected_score(rating: float, opponent: float) -> float:
    return 1.0 / (1.0 + 10.0 ** ((opponent - rating) / ELO_SCALE))


def rate(games: list[tuple[float, float]]) -> float:
    """Returns the rating at which a player's expected score over `games` ((opponent's rating, score)
    pairs) equals its actual score, with one virtual draw against each distinct opponent."""
    games = list(games) + [(opponent, 0.5) for opponent in {o for o, _ in games}]
    actual = sum(score for _, score in games)
    low, high = -4000.0, 8000.0
    for _ in range(60):  # the expected score grows with the rating: bisection
        mid = (low + high) / 2
        if sum(expected_score(mid, opponent) for opponent, _ in games) < actual:
            low = mid
        else:
            high = mid
    return (low + high) / 2


def ladder_ratings(num_members: int, scores: dict[tuple[int, int], list[float]], sweeps: int = 100) -> list[float]:
    """Returns the members' ratings from their round robin: `scores[(i, j)]` holds i's score in each of its
    games against j. Member 0 is held at 0; the others are re-rated in turn until the ratings settle."""
    games: dict[int, list[tuple[int, float]]] = defaultdict(list)
    for (i, j), results in scores.items():
        games[i] += [(j, s) for s in results]
        games[j] += [(i, 1.0 - s) for s in results]
    ratings = np.zeros(num_members)
    for _ in range(sweeps):
        previous = ratings.copy()
        for member in range(1, num_members):
            ratings[member] = rate([(ratings[o], s) for o, s in games[member]])
        if np.abs(ratings - previous).max() < 0.01:
            break
    return ratings.tolist()
