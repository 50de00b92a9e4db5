"""A board-game run's evaluations as one PNG: win rates against the evaluator's opponent (overall, moving
first, moving second) and, when the run had a ladder, the Elo-style ladder rating, against env steps.
Given several runs, their overall win rates side by side instead, one line each (`--labels`, one a run).

    python bench/studies/board_curves.py RUN_DIR [RUN_DIR ...] --out PNG [--title TEXT] [--labels A B ...]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from zenzero.tools.plot import eval_curve
from zenzero.tools.run_log import read_jsonl


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dirs", type=Path, nargs="+", metavar="RUN_DIR")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--title", default=None)
    parser.add_argument("--labels", nargs="+", default=None, help="one a run (default: the run directories' names)")
    args = parser.parse_args()
    if args.labels is not None and len(args.labels) != len(args.run_dirs):
        parser.error(f"--labels: {len(args.labels)} labels for {len(args.run_dirs)} runs")
    if len(args.run_dirs) > 1:
        return compare(args.run_dirs, args.labels or [d.name for d in args.run_dirs], args.out, args.title)
    run_dir = args.run_dirs[0]
    from matplotlib.figure import Figure

    rows = read_jsonl(run_dir / "metrics.jsonl")
    elo_x, elo_y = eval_curve(rows, "eval_elo")
    fig = Figure(figsize=(12 if len(elo_x) else 6.5, 4.2), dpi=100, layout="constrained")
    rates, elo = fig.subplots(1, 2) if len(elo_x) else (fig.subplots(), None)
    for metric, label in (("eval_win_rate", "all games"), ("eval_first_win_rate", "moving first"),
                          ("eval_second_win_rate", "moving second")):
        x, y = eval_curve(rows, metric)
        rates.plot(x, y, label=label, linewidth=2.0 if metric == "eval_win_rate" else 1.0)
    _win_rate_axes(rates, args.title or run_dir.name)
    if elo is not None:
        elo.plot(elo_x, elo_y, color="black", linewidth=2.0, label="agent")
        log = run_dir / "logs" / "evaluator.log"
        ladder = next((line.split(": ", 1)[1] for line in log.read_text().splitlines()
                       if "ladder rated from its round robin" in line), "") if log.exists() else ""
        for entry in filter(None, (e.strip() for e in ladder.split(","))):
            name, rating = entry.rsplit(" ", 1)
            elo.axhline(float(rating), linestyle="--", linewidth=0.8, color="grey")
            elo.text(elo_x[0], float(rating), f" {name}", va="bottom", fontsize=8, color="grey")
        elo.set_xlabel("env steps")
        elo.set_ylabel("Elo-style rating (ladder's first member at 0)")
        elo.grid(alpha=0.3)
        elo.set_title("rating on the evaluator's ladder")
    fig.savefig(args.out)
    print(f"plot: {args.out}")
    return 0


def _win_rate_axes(ax, title: str) -> None:
    """Labels, limits and titles a panel of win rates against env steps."""
    ax.set_xlabel("env steps")
    ax.set_ylabel("win rate against the evaluator's opponent")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title)


def compare(run_dirs: list[Path], labels: list[str], out: Path, title: str | None) -> int:
    """Plots each run's overall win rate against env steps, one line a run, and prints each run's rounds."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4.2), dpi=100, layout="constrained")
    ax = fig.subplots()
    for run_dir, label in zip(run_dirs, labels):
        x, y = eval_curve(read_jsonl(run_dir / "metrics.jsonl"), "eval_win_rate")
        ax.plot(x, y, marker="o", label=label)
        print(f"{label}: " + ", ".join(f"{rate:.0%} at {steps:,.0f}" for steps, rate in zip(x, y)))
    _win_rate_axes(ax, title or "win rate over training")
    fig.savefig(out)
    print(f"plot: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
