"""Gumbel AlphaZero with 16 simulations against AlphaZero with 16 and 100 on Connect Four, at the same
env-step budget: the lookahead bot's loss rate over training (issue 11; the paper's O7 for the rule-based
family).

    python bench/studies/board_sims.py [--budget 100000] [--seeds 1] [--first-seed 0] [--cells NAME ...] [--out DIR]
                                       [--json FILE] [--from-json FILE ...] [--plot PNG]

Each cell is `zenzero launch configs/connect_four_alphazero.yaml` with its search and simulations, the
evaluator playing the lookahead bot (100 games a round, half as each side) and no ladder, to
`run.max_env_steps`. --cells and --first-seed run part of the study (one JSON per part, merged with
--from-json): a cell of 100 simulations takes about 20 minutes here, one of 16 about 7. Prints each cell's
final win rate against the bot (the evaluator's, on the last weights) and the mean of its last three rounds,
and with --plot its win rate against env steps, the mean over seeds with a +-1 std band.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import tempfile
from pathlib import Path

from e2e import ROOT, Run, add_study_args, draw_curves, latest_run, run_zenzero, saved_runs, seed_dir, write_json

from zenzero.tools.plot import eval_curve
from zenzero.tools.run_log import read_jsonl

CONFIG = ROOT / "configs" / "connect_four_alphazero.yaml"
CELLS = {"gumbel_alphazero 16": ("gumbel_alphazero", 16), "alphazero 16": ("alphazero", 16),
         "alphazero 100": ("alphazero", 100)}
# a round every 15 s at most (the config's 4 minutes would give a 16-simulation run of 100,000 env steps, about
# 4 minutes here, one or two points); goal_return 2 is never reached, so every cell runs its whole budget
SETTINGS = ["evaluator.opponent=lookahead", "evaluator.ladder=[]", "evaluator.min_interval_s=15", "run.goal_return=2"]


def win_rate_curve(run_dir: Path):
    return eval_curve(read_jsonl(run_dir / "metrics.jsonl"), "eval_win_rate")


def seed_rates(rates: list[float]) -> str:
    """Each seed's rate and their mean: '50%, 63%  mean 56%' ('-' for none)."""
    if not rates:
        return "-"
    return f"{', '.join(f'{r:.0%}' for r in rates):<16} mean {statistics.mean(rates):.0%}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=100_000, help="env steps per run")
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--cells", nargs="+", choices=list(CELLS), default=list(CELLS), metavar="CELL",
                        help=f"which cells to run (default all: {', '.join(map(repr, CELLS))})")
    parser.add_argument("--max-wall-s", type=float, default=3 * 3600.0)
    add_study_args(parser)
    args = parser.parse_args()
    if args.from_json:
        runs = saved_runs(args.from_json, None)
    else:
        out = args.out or Path(tempfile.mkdtemp(prefix="zenzero-board-sims-"))
        runs: list[Run] = []
        for name in args.cells:
            search, sims = CELLS[name]
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                extra = [*SETTINGS, f"algorithm.search={search}", f"algorithm.num_simulations={sims}",
                         f"run.max_env_steps={args.budget}"]
                cell_out = out / name.replace(" ", "-")
                run = run_zenzero(CONFIG, seed, cell_out, extra, args.max_wall_s)
                run_dir = latest_run(seed_dir(cell_out, CONFIG, seed))
                curve = win_rate_curve(run_dir) if run_dir is not None else run.curve
                runs.append(dataclasses.replace(run, system=name, curve=curve))
                if args.json:
                    write_json(runs, args.json)
    # the last round is 100 games (a binomial standard error of about 5 points); the mean of the last three
    # rounds, on three successive weights, is steadier
    print(f"{'cell':<22} {'seeds':>5} {'final round against lookahead':<30} {'last 3 rounds':<24}")
    for name in dict.fromkeys(r.system for r in runs):
        curves = [r.curve[1] for r in runs if r.system == name and len(r.curve[1])]
        finals = [float(c[-1]) for c in curves]
        lasts = [statistics.mean(map(float, c[-3:])) for c in curves]
        print(f"{name:<22} {len(finals):>5} {seed_rates(finals):<30} {seed_rates(lasts)}")
    if args.plot:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(8, 4.5), dpi=100, layout="constrained")
        ax = fig.subplots()
        draw_curves(ax, runs, "Connect Four: win rate against the lookahead bot, mean over seeds", log_x=False)
        ax.set_ylabel("win rate against lookahead")
        fig.savefig(args.plot)
        print(f"plot: {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
