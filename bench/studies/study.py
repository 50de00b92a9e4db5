"""A study of a few systems at one env-step budget, N seeds each: the paper's comparisons (O3 value prefix on
and off, O6 Gaussian against factored, O8 Stochastic MuZero against MuZero, O2 the consistency loss).

    python bench/studies/study.py --cell NAME=CONFIG[,KEY=VALUE ...] --cell ... [--seeds 2] [--first-seed 0]
                                  [--budget 50000] [--max-wall-s 3600] [--set KEY=VALUE ...] [--title TEXT]
                                  [--out DIR] [--json FILE] [--from-json FILE ...] [--plot PNG]
    python bench/studies/study.py --from-json A.json B.json --title ENV_A --title ENV_B --plot PNG

For every cell and seed one `zenzero launch CONFIG --set run.seed=SEED --set run.max_env_steps=BUDGET` with
the cell's settings and then --set's (a run that reaches its config's goal first stops there and counts at
its last return). Prints per cell each seed's final eval return (the evaluator's, on the last weights), the
best eval return of the run and the env steps the run made, with the mean and standard deviation of the
final returns; with --plot one PNG of each cell's mean eval return over seeds with a +-1 std band against
env steps. Runs one after the other: compare cells by env steps, not by wall-clock, when anything else
shares the machine. Reading several studies' JSON with one --title each draws one panel per study, side by
side in one PNG (O6: Pendulum and LunarLanderContinuous).

Example (O6 on Pendulum):

    python bench/studies/study.py --cell gaussian=configs/pendulum_sampled_efficientzero.yaml \\
        --cell factored=configs/pendulum_sampled_efficientzero_factored.yaml --budget 50000 --seeds 2 \\
        --title Pendulum-v1 --json bench/studies/o6_pendulum.json --plot bench/studies/o6_pendulum.png
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np
from e2e import ROOT, Run, add_study_args, draw_curves, run_zenzero, saved_runs, write_json


def parse_cell(text: str) -> tuple[str, Path, list[str]]:
    """Returns (name, config, settings) of NAME=CONFIG[,KEY=VALUE ...]."""
    name, sep, rest = text.partition("=")
    if not sep or not name or not rest:
        raise argparse.ArgumentTypeError(f"--cell {text!r}: expected NAME=CONFIG[,KEY=VALUE ...]")
    config, *settings = rest.split(",")
    path = Path(config) if Path(config).is_absolute() else ROOT / config
    if not path.exists():
        raise argparse.ArgumentTypeError(f"--cell {text!r}: no config {path}")
    return name, path, settings


def report(runs: list[Run]) -> str:
    lines = [f"{'cell':<24} {'seed':>4} {'final':>9} {'best':>9} {'env steps':>10}"]
    for name in dict.fromkeys(r.system for r in runs):
        mine = [r for r in runs if r.system == name]
        finals = []
        for r in mine:
            x, y = r.curve
            final = float(y[-1]) if len(y) else None
            finals += [final] if final is not None else []
            shown = "-" if final is None else f"{final:.1f}"
            best = f"{float(np.max(y)):.1f}" if len(y) else "-"
            steps = f"{int(x[-1]):,}" if len(x) else "-"
            lines.append(f"{name:<24} {r.seed:>4} {shown:>9} {best:>9} {steps:>10}  {r.note}")
        if finals:
            spread = statistics.pstdev(finals) if len(finals) > 1 else 0.0
            lines.append(f"{name:<24} {'mean':>4} {statistics.mean(finals):>9.1f} {'':>9} {'':>10}  std {spread:.1f}")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cell", type=parse_cell, action="append", default=[], metavar="NAME=CONFIG[,KEY=VALUE]")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--first-seed", type=int, default=0,
                        help="seeds run are first-seed .. first-seed+seeds-1 (to add seeds to a saved study)")
    parser.add_argument("--budget", type=int, default=50_000, help="env steps a run (run.max_env_steps)")
    parser.add_argument("--max-wall-s", type=float, default=3600.0, help="a run stops after this long regardless")
    parser.add_argument("--set", dest="overrides", action="append", default=[], help="applied to every cell")
    parser.add_argument("--title", action="append", default=[],
                        help="the environment named in the plot's title; with --from-json, one per file for a "
                             "panel per file")
    add_study_args(parser)
    args = parser.parse_args()
    if len(args.title) > 1 and len(args.title) != len(args.from_json or []):
        parser.error(f"{len(args.title)} --title given: give one per --from-json file "
                     f"({len(args.from_json or [])} given), or one --title for one panel")
    if args.from_json:
        studies = [saved_runs([path], None) for path in args.from_json]
        runs = [run for study in studies for run in study]
    else:
        if not args.cell:
            parser.error("give at least one --cell NAME=CONFIG (or --from-json)")
        out = args.out or Path(tempfile.mkdtemp(prefix="zenzero-study-"))
        runs = []
        # seed-major: a study cut short has every cell at its first seeds
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            for name, config, settings in args.cell:
                extra = [*settings, *args.overrides, f"run.max_env_steps={args.budget}"]
                run = run_zenzero(config, seed, out / name, extra, args.max_wall_s)
                runs.append(dataclasses.replace(run, system=name))
                if args.json:
                    write_json(runs, args.json)
        print(f"\nruns in {out}\n")
    # (title, runs) per panel: one per --from-json file when each has its --title, else all runs in one
    panels = list(zip(args.title, studies)) if len(args.title) > 1 else [(args.title[0] if args.title else "", runs)]
    for title, group in panels:
        print(f"{title}\n{report(group)}" if len(panels) > 1 else report(group))
    if args.plot:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7 * len(panels), 4.5), dpi=100, layout="constrained")
        for ax, (title, group) in zip(np.atleast_1d(fig.subplots(1, len(panels))), panels):
            draw_curves(ax, group, f"{title}: mean eval return over seeds, ±1 std".lstrip(": "), log_x=False)
        fig.savefig(args.plot)
        print(f"plot: {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
