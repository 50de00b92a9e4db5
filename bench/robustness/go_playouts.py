"""Our own Go rules against OpenSpiel's, over random playouts move by move (issue 11's rules bar).

    python bench/robustness/go_playouts.py [--games 10000] [--board-size 9] [--check-every 1] [--seed 0]

zenzero's Go (`zenzero.games.go.Go`) plays on OpenSpiel's state but adds rules of its own: positional
superko in the legal moves (OpenSpiel plays such a move and ends the game as a draw) and `area_score()`.
Each random game (uniform over our legal moves, a pass with probability 0.03) checks, at every move:

- our legal moves are OpenSpiel's, less exactly the moves that would repeat an earlier board: every move
  OpenSpiel allows is played on a clone of its state, and we refuse it if and only if that clone ends the
  game as a repetition draw (every `--check-every` moves; the played move is checked at every move);
- `to_play`, `is_terminal` and, at the end, `terminal_value` agree with OpenSpiel's state;

and at the end of every game (two passes, or the length limit) the sign of `area_score()` is OpenSpiel's
winner. Prints the counts and exits 1 on the first disagreement, with the board.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from zenzero.games import make_game


def playout(rng: np.random.Generator, board_size: int, check_every: int) -> dict:
    game = make_game("go", board_size=board_size, komi=7.5)
    counts = {"moves": 0, "checked": 0, "refused": 0}
    while not game.is_terminal():
        ours, theirs = game.legal_mask(), np.asarray(game.state.legal_actions_mask(), bool)
        assert not (ours & ~theirs).any(), "a move we allow that OpenSpiel refuses"
        assert game.to_play() == game.state.current_player()
        points = np.flatnonzero(theirs) if counts["moves"] % check_every == 0 else np.flatnonzero(theirs & ~ours)
        for point in points:
            child = game.state.clone()
            child.apply_action(int(point))
            repeats = point != game.pass_action and child.is_terminal() and child.returns() == [0.0, 0.0]
            assert ours[point] != repeats, f"{game.action_name(point)}: repeats {repeats}, ours {ours[point]}"
            counts["refused"] += int(repeats)
        counts["checked"] += counts["moves"] % check_every == 0
        moves = np.flatnonzero(ours[:-1])
        game.step(int(rng.choice(moves)) if moves.size and rng.random() < 0.97 else game.pass_action)
        counts["moves"] += 1
    returns = game.state.returns()
    assert returns != [0.0, 0.0], "the game ended in a repetition"
    assert np.sign(game.area_score()) == returns[0], f"area score {game.area_score()}, OpenSpiel {returns}"
    assert game.outcome(0) == returns[0] and game.terminal_value() == returns[game.to_play()]
    counts["passes"] = int(game.moves[-2:] == (game.pass_action, game.pass_action))
    counts["black_wins"] = int(returns[0] > 0)
    return counts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--games", type=int, default=10_000)
    parser.add_argument("--board-size", type=int, default=9)
    parser.add_argument("--check-every", type=int, default=1, help="check every legal move every N moves")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    totals = {"games": 0, "moves": 0, "checked": 0, "refused": 0, "passes": 0, "black_wins": 0}
    start = time.perf_counter()
    for game_index in range(args.games):
        try:
            counts = playout(rng, args.board_size, args.check_every)
        except AssertionError as error:
            print(f"game {game_index}: disagreement: {error}", file=sys.stderr)
            return 1
        totals["games"] += 1
        for key, value in counts.items():
            totals[key] += value
        if (game_index + 1) % max(1, args.games // 20) == 0:
            print(f"[{time.perf_counter() - start:7.0f} s] {totals}", flush=True)
    print(f"{args.games} random {args.board_size}x{args.board_size} games agree with OpenSpiel: {totals['moves']:,} "
          f"moves, every legal move checked at {totals['checked']:,} of them, {totals['refused']:,} superko "
          f"refusals, {totals['passes']:,} ended by two passes (the rest at the length limit), black won "
          f"{totals['black_wins']:,}; {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
