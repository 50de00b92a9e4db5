"""The LightZero paper's observation O7: with few simulations Gumbel MuZero learns where MuZero's pUCT
struggles. Both searches, the same configs otherwise, the same env-step budget.

    python bench/studies/few_sims.py [--envs cartpole lunarlander] [--sims 2 5] [--seeds 3] [--first-seed 0]
                                     [--budget ENV_STEPS] [--set KEY=VALUE ...] [--out DIR] [--json FILE]
                                     [--from-json FILE ...] [--plot PNG]

For each env (its MuZero config: configs/cartpole_muzero.yaml, configs/lunarlander_muzero.yaml), number of
simulations, search (`muzero`, `gumbel`) and seed, one `zenzero launch` to the env's budget
(`run.max_env_steps`, 6,000 for CartPole and 100,000 for LunarLander, the budget its config's temperature
schedule is fitted to; --budget replaces it; a run that reaches its goal first stops there and counts at its
last return), at a replay ratio that makes both searches train as much per env step. Prints per cell each
seed's final eval return (the evaluator's, on the last weights) with the mean and standard deviation, and with
--plot one PNG: a panel per (env, simulations), each search's mean over seeds with a +-1 std band against env
steps. A run already finished under --out is read, not run again, so a stopped study goes on where it was;
--first-seed and --envs/--sims run part of one (one JSON per part, merged with --from-json).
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

# config, env-step budget, wall-clock cap per run, settings: a replay ratio, so that both searches train as
# much per env step (without one, collectors at 2 simulations outrun the learner and the budget buys few
# learner steps)
ENVS = {
    "cartpole": (ROOT / "configs" / "cartpole_muzero.yaml", 6_000, 600.0,
                 ["arranger.replay_ratio=64", "arranger.min_size=256", "run.collectors=1"]),
    "lunarlander": (ROOT / "configs" / "lunarlander_muzero.yaml", 100_000, 3600.0, []),
}
SEARCHES = ("muzero", "gumbel")


def system(env: str, sims: int, search: str) -> str:
    return f"{env} {search} {sims} sims"


def final_return(run: Run, last: int = 1) -> float | None:
    """The mean of the run's last `last` eval returns (None before its first evaluation)."""
    return float(np.mean(run.curve[1][-last:])) if len(run.curve[1]) else None


def report(runs: list[Run]) -> str:
    """Per cell: each seed's final eval return, their mean and std, and the mean over seeds of each seed's
    last three evaluations (steadier than one evaluation of a few episodes)."""
    lines = [f"{'cell':<32} {'seeds':>5} {'final eval returns':<30} {'mean':>8} {'std':>7} {'last 3':>8}"]
    for name in dict.fromkeys(r.system for r in runs):
        cell = [r for r in runs if r.system == name]
        finals = [final_return(r) for r in cell]
        known = [f for f in finals if f is not None]
        lasts = [f for f in (final_return(r, 3) for r in cell) if f is not None]
        mean = f"{statistics.mean(known):.1f}" if known else "-"
        std = f"{statistics.pstdev(known):.1f}" if known else "-"
        last3 = f"{statistics.mean(lasts):.1f}" if lasts else "-"
        shown = ", ".join("-" if f is None else f"{f:.1f}" for f in finals)
        lines.append(f"{name:<32} {len(finals):>5} {shown:<30} {mean:>8} {std:>7} {last3:>8}")
    return "\n".join(lines)


def plot(runs: list[Run], path: Path) -> None:
    from matplotlib.figure import Figure

    cell = {r.system: r.system.split() for r in runs}  # env, search, sims, "sims"
    panels = list(dict.fromkeys((cell[r.system][0], cell[r.system][2]) for r in runs))
    fig = Figure(figsize=(6 * len(panels), 4.2), dpi=100, layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(panels)))
    for ax, (env, sims) in zip(axes, panels):
        mine = [dataclasses.replace(r, system=cell[r.system][1]) for r in runs
                if (cell[r.system][0], cell[r.system][2]) == (env, sims)]
        draw_curves(ax, mine, f"{env}, {sims} simulations: mean over seeds, ±1 std")
    fig.savefig(path)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="*", default=list(ENVS), choices=list(ENVS))
    parser.add_argument("--sims", nargs="*", type=int, default=[2, 5])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--budget", type=int, default=None, help="env steps a run (default: the env's, above)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        help="applied to every run (bus.router=tcp/127.0.0.1:PORT runs two parts side by side)")
    add_study_args(parser)
    args = parser.parse_args()
    if args.from_json:
        runs = saved_runs(args.from_json, None)
    else:
        out = args.out or Path(tempfile.mkdtemp(prefix="zenzero-few-sims-"))
        runs = []
        for env in args.envs:
            config, budget, cap, settings = ENVS[env]
            for sims in args.sims:
                for search in SEARCHES:
                    for seed in range(args.first_seed, args.first_seed + args.seeds):
                        extra = [*settings, *args.overrides, f"algorithm.search={search}",
                                 f"algorithm.num_simulations={sims}", f"run.max_env_steps={args.budget or budget}"]
                        run = run_zenzero(config, seed, out / f"{env}-{search}-{sims}", extra, cap,
                                          keep_finished=True)
                        runs.append(dataclasses.replace(run, system=system(env, sims, search)))
                        if args.json:
                            write_json(runs, args.json)
    print(report(runs))
    if args.plot:
        plot(runs, args.plot)
        print(f"plot: {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
