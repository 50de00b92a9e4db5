"""The LightZero paper's exploration study on MiniGrid: its seven strategies at one env-step budget, N seeds
each, as collection-return curves in one PNG (the paper's exploration figure) and a table.

    python bench/studies/exploration.py [--seeds 2] [--first-seed 0] [--budget 50000] [--max-wall-s 1500]
                                        [--out DIR] [--strategies NAME ...] [--collect DIR] [--plot PNG] [--json FILE]
    python bench/studies/exploration.py --worlds RUN_DIR [RUN_DIR ...] --plot PNG

Every strategy is a config of `configs/minigrid/` (`STRATEGIES`), launched as `zenzero launch CONFIG --set
run.seed=SEED --set run.max_env_steps=BUDGET --set run.goal_return=2` (no early stop at the goal, so that
every run has the same budget), one after the other, seed-major (`--strategies NAME ...`: only those, in that
order); a run already finished under `--out` (one with a summary) is kept, so a study that was stopped goes on
where it was. `--collect DIR` reads the runs of an earlier `--out DIR` (or of `bench/studies/study.py --out DIR`
with the same cell names) without running anything.
The curves: the collectors' mean return over their last 20 episodes (`train_return_mean`, extrinsic only)
against the run's env steps, mean over seeds with a +-1 std band. The table (bench/RESULTS.md's): per run the final
and highest collection return, the evaluator's final and best mean return, how many of its evaluations reached
0.9 and the env steps of the first that did.
Compare strategies by env steps, not wall-clock, when anything else shares the machine. `--worlds` draws the
collection and eval returns of any runs (DoorKey, KeyCorridor) side by side and prints their final returns.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
from e2e import ROOT, latest_run, run_zenzero

from zenzero.tools.plot import collection_curve, eval_curve, monotone
from zenzero.tools.run_log import EnvSteps, read_jsonl

CONFIGS = ROOT / "configs" / "minigrid"
STRATEGIES = {
    "Naive": "empty8x8_muzero.yaml",
    "NaiveDoubleSimulation": "empty8x8_naive_double_simulation.yaml",
    "FixedTemperature-1": "empty8x8_fixed_temperature.yaml",
    "PolicyEntropyRegularization-0.05": "empty8x8_entropy_0.05.yaml",
    "PolicyEntropyRegularization-0.005": "empty8x8_entropy_0.005.yaml",
    "EpsGreedy": "empty8x8_eps_greedy.yaml",
    "IntrinsicExploration": "empty8x8_intrinsic.yaml",
}
SOLVED = 0.9


def read(strategy: str, seed: int, run_dir: Path) -> dict:
    records = read_jsonl(run_dir / "metrics.jsonl")
    cx, cy = collection_curve(records)
    ex, ey = eval_curve(records)
    solved = [int(x) for x, y in zip(ex, ey) if y >= SOLVED]
    return {"strategy": strategy, "seed": seed, "run_dir": str(run_dir), "collection": [cx.tolist(), cy.tolist()],
            "eval": [ex.tolist(), ey.tolist()], "solved_at": solved[0] if solved else None}


def collect(out: Path) -> list[dict]:
    runs = []
    for strategy in STRATEGIES:
        for seed_dir in sorted((out / strategy).glob("**/seed*")):
            run_dir = latest_run(seed_dir)
            if run_dir is not None:
                runs.append(read(strategy, int(seed_dir.name[4:]), run_dir))
    return runs


def report(runs: list[dict]) -> str:
    """The table of bench/RESULTS.md: per run the final (and highest) collection return, the final and best
    eval return, how many evaluations reached SOLVED, the env steps made and those of the first that did."""
    lines = [f"{'strategy':<34} {'seed':>4} {'collect (highest)':>17} {'eval':>6} {'best':>6} "
             f"{f'evals>={SOLVED}':>10} {'env steps':>10} {f'eval>={SOLVED} at':>13}"]
    for strategy in STRATEGIES:
        mine = [r for r in runs if r["strategy"] == strategy]
        for r in mine:
            (cx, cy), (_, ey) = r["collection"], r["eval"]
            collection = f"{cy[-1]:.3f} ({max(cy):.3f})" if cy else "-"
            final, best = (f"{ey[-1]:.3f}", f"{max(ey):.3f}") if ey else ("-", "-")
            evals = f"{sum(y >= SOLVED for y in ey)} of {len(ey)}"
            solved = "-" if r["solved_at"] is None else f"{r['solved_at']:,}"
            lines.append(f"{strategy:<34} {r['seed']:>4} {collection:>17} {final:>6} {best:>6} {evals:>10} "
                         f"{int(cx[-1]) if cx else 0:>10,} {solved:>13}")
        finals = [r["eval"][1][-1] for r in mine if r["eval"][1]]
        if len(finals) > 1:
            lines.append(f"{strategy:<34} {'mean':>4} {'':>17} {statistics.mean(finals):>6.3f}  "
                         f"std {statistics.pstdev(finals):.3f}, solved {sum(r['solved_at'] is not None for r in mine)}"
                         f" of {len(mine)}")
    return "\n".join(lines)


def plot(runs: list[dict], path: Path, budget: int) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 5), dpi=100, layout="constrained")
    ax = fig.subplots()
    grid = np.linspace(0, budget, 200)
    for i, strategy in enumerate(STRATEGIES):
        curves = [monotone(np.asarray(r["collection"][0]), np.asarray(r["collection"][1]))
                  for r in runs if r["strategy"] == strategy and r["collection"][0]]
        if not curves:
            continue
        values = np.stack([np.interp(grid, x, y, left=np.nan, right=y[-1]) for x, y in curves])
        with warnings.catch_warnings():  # before a run's first episode its curve is NaN: the others' mean counts
            warnings.simplefilter("ignore", RuntimeWarning)
            mean, std = np.nanmean(values, 0), np.nanstd(values, 0)
        ax.plot(grid, mean, color=f"C{i}", linewidth=2.0, label=f"{strategy} ({len(curves)} seeds)")
        ax.fill_between(grid, mean - std, mean + std, color=f"C{i}", alpha=0.15, linewidth=0)
    ax.set_xlabel("env steps")
    ax.set_ylabel("collection return (mean of the last 20 episodes)")
    ax.set_title("MiniGrid-Empty-8x8: exploration strategies, mean over seeds, band ±1 std")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    fig.savefig(path)


def intrinsic_curve(records: list[dict]) -> tuple[list[int], list[float]]:
    """Returns (total env steps, the learner's intrinsic_reward_mean) at each learner record that has it."""
    env_steps, steps, values = EnvSteps(), [], []
    for r in records:
        env_steps.update(r)
        if r["service"] == "learner" and "intrinsic_reward_mean" in r:
            steps.append(env_steps.total)
            values.append(float(r["intrinsic_reward_mean"]))
    return steps, values


def plot_worlds(run_dirs: list[Path], path: Path) -> str:
    """Draws each run's collection return and eval return against env steps; returns a table of finals."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(15, 4.5), dpi=100, layout="constrained")
    collect_ax, eval_ax, intrinsic_ax = fig.subplots(1, 3)
    lines = [f"{'run':<56} {'env steps':>10} {'collect':>8} {'eval':>6} {'best eval':>9}"]
    for i, run_dir in enumerate(run_dirs):
        r = read(run_dir.name, 0, run_dir)
        (cx, cy), (ex, ey) = r["collection"], r["eval"]
        collect_ax.plot(cx, cy, color=f"C{i}", label=run_dir.name)
        eval_ax.plot(ex, ey, color=f"C{i}", marker="o", markersize=3, label=run_dir.name)
        intrinsic_ax.plot(*intrinsic_curve(read_jsonl(run_dir / "metrics.jsonl")), color=f"C{i}", label=run_dir.name)
        lines.append(f"{run_dir.name:<56} {int(cx[-1]) if cx else 0:>10,} {cy[-1] if cy else float('nan'):>8.3f} "
                     f"{ey[-1] if ey else float('nan'):>6.3f} {max(ey) if ey else float('nan'):>9.3f}")
    for ax, label in ((collect_ax, "collection return (mean of the last 20 episodes)"),
                      (eval_ax, "eval return (mean)"), (intrinsic_ax, "intrinsic reward per step (learner's batches)")):
        ax.set_xlabel("env steps")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.savefig(path)
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--first-seed", type=int, default=0,
                        help="seeds run are first-seed .. first-seed+seeds-1 (to add seeds to a saved study)")
    parser.add_argument("--budget", type=int, default=50_000, help="env steps a run (run.max_env_steps)")
    parser.add_argument("--max-wall-s", type=float, default=1500.0, help="a run stops after this long regardless")
    parser.add_argument("--set", dest="overrides", action="append", default=[], help="applied to every run")
    parser.add_argument("--out", type=Path, default=None, help="where the runs go (default: a temp dir)")
    parser.add_argument("--strategies", nargs="+", default=list(STRATEGIES), choices=list(STRATEGIES),
                        metavar="NAME", help="run only these, in this order (default: all seven)")
    parser.add_argument("--collect", type=Path, default=None, metavar="DIR", help="read an earlier --out's runs")
    parser.add_argument("--plot", type=Path, default=None, metavar="PNG")
    parser.add_argument("--json", type=Path, default=None, help="also write every run's curves as JSON")
    parser.add_argument("--worlds", type=Path, nargs="+", default=None, metavar="RUN_DIR",
                        help="plot these runs' curves instead (needs --plot)")
    args = parser.parse_args()
    if args.worlds:
        if not args.plot:
            parser.error("--worlds needs --plot PNG")
        print(plot_worlds(args.worlds, args.plot))
        return 0
    if args.collect is not None:
        runs = collect(args.collect)
    else:
        out = args.out or Path(tempfile.mkdtemp(prefix="zenzero-exploration-"))
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            for strategy in args.strategies:
                config = STRATEGIES[strategy]
                extra = [*args.overrides, f"run.max_env_steps={args.budget}", "run.goal_return=2"]
                run_zenzero(CONFIGS / config, seed, out / strategy, extra, args.max_wall_s, keep_finished=True)
        runs = collect(out)
        print(f"\nruns in {out}\n")
    print(report(runs))
    if args.json:
        args.json.write_text(json.dumps(runs))
    if args.plot:
        plot(runs, args.plot, args.budget)
        print(f"plot: {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
