"""This system's CartPole against LightZero's own, on this machine, one after the other, N seeds each.

    python bench/studies/e2e.py --seeds 5 [--first-seed S] [--fresh-episodes 20] [--lightzero LIGHTZERO_VENV]
                                [--configs CONFIG ...] [--out DIR] [--json FILE] [--plot PNG]

For every config (default: the fast `configs/cartpole_muzero.yaml` and the sample-efficient
`configs/cartpole_muzero_efficient.yaml`) and seed, `zenzero launch CONFIG --set run.seed=SEED` until its
goal (20 evaluation episodes average at least 195); with `--lightzero`, LightZero 0.2.0's shipped CartPole
MuZero config through `bench/studies/lightzero_cartpole.py` in that venv until its own goal (its 3 evaluation
episodes average 200). Prints per seed and as medians the env steps and wall-clock seconds to each
system's goal, and for this system also the env steps the goal's weights were trained on (the evaluator
runs behind the learner; LightZero evaluates in line, where the two are the same). With `--plot`, writes
eval return against env steps for every system, the mean over seeds with a band of +-1 std (a run that
reached its goal counts at its last evaluation's return from there on). Each run's goal weights (the
evaluator's `weights_best.pt`, the first to reach the goal on its 20 episodes, which it replays every round)
and final weights are evaluated again offline on `--fresh-episodes` fresh episodes (`fresh_returns`), so
that "reached the goal" is not the best of many evaluations on the same episodes. `--first-seed` chooses
seeds that no config was tuned on (the CartPole configs were tuned on seeds 0-4). With `--out` a stopped
study goes on where it was: a seed's run already finished with the same settings is read, not launched.

LightZero in its own venv (it pulls a CUDA torch; the CPU one is put back): `python3 -m venv LZ &&
LZ/bin/pip install lightzero==0.2.0 && LZ/bin/pip install torch==2.13.0 --no-deps --force-reinstall`,
then `LZ/bin/pip uninstall -y` every `nvidia-*` package and `triton`.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from zenzero.tools.plot import eval_curve, monotone
from zenzero.tools.run_log import read_jsonl

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = [ROOT / "configs" / "cartpole_muzero.yaml", ROOT / "configs" / "cartpole_muzero_efficient.yaml"]
LIGHTZERO_GOAL = 200.0
LIGHTZERO_TAG = "evaluator_step/reward_mean"


@dataclass
class Run:
    """One seed of one system: its goal (None when not reached) and its eval curve."""

    system: str
    seed: int
    wall_s: float | None
    env_steps: int | None
    trained_on: int | None
    curve: tuple[np.ndarray, np.ndarray] = field(default_factory=lambda: (np.zeros(0), np.zeros(0)))
    note: str = ""
    run_dir: str = ""
    fresh: dict = field(default_factory=dict)  # checkpoint -> its returns on fresh episodes (`fresh_returns`)


def commit() -> str:
    """Returns the short hash of the repository's HEAD (what a study's runs ran)."""
    return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True).stdout.strip()


def fresh_returns(checkpoint: Path, run_seed: int, episodes: int) -> list[float]:
    """Returns a checkpoint's returns on `episodes` fresh episodes: the evaluator's code and search (no noise),
    on the episode seeds of the run's `offline_eval` stream (`zenzero.config.seeds`), which no training or
    in-run evaluation episode of the run shares."""
    from zenzero.acting.evaluation import evaluate
    from zenzero.config.seeds import service_seed
    from zenzero.tools.eval import evaluation_agent, load_for_eval

    _, config, spec, model = load_for_eval(checkpoint, None, [])
    seed = service_seed(run_seed, "offline_eval")
    agent, _ = evaluation_agent(config, spec, model, seed)
    return [float(x) for x in evaluate(config.env, agent, episodes, seed, num_envs=episodes).totals]


def evaluate_fresh(run: Run, episodes: int) -> None:
    """Fills `run.fresh` with the goal's weights' (weights_best.pt, when the goal was reached) and the final
    weights' returns on `episodes` fresh episodes."""
    if not run.run_dir or episodes <= 0:
        return
    names = (["weights_best.pt"] if run.env_steps is not None else []) + ["weights_final.pt"]
    for name in names:
        path = Path(run.run_dir) / name
        if path.exists():
            returns = fresh_returns(path, run.seed, episodes)
            run.fresh[name] = {"episodes": episodes, "returns": returns, "mean": float(np.mean(returns)),
                               "std": float(np.std(returns, ddof=1)) if episodes > 1 else 0.0}


def seed_dir(out: Path, config: Path, seed: int) -> Path:
    """The folder under which `run_zenzero` launches one seed of a config (its runs_dir)."""
    return out / config.stem / f"seed{seed}"


def run_zenzero(config: Path, seed: int, out: Path, extra: list[str], max_wall_s: float,
                keep_finished: bool = False) -> Run:
    """Launches one seed of a config under out; with keep_finished, a run already finished there with the same
    settings (config, seed, budget and extra overrides, kept in the seed folder's launch.json) is read instead."""
    runs_dir = seed_dir(out, config, seed)
    overrides = [f"run.seed={seed}", f"run.runs_dir={runs_dir}", "run.progress_interval_s=30",
                 f"run.max_wall_s={max_wall_s}", *extra]
    launch = {"config": str(config), "overrides": overrides}
    record = runs_dir / "launch.json"
    if keep_finished and (done := latest_run(runs_dir)) is not None:  # a stopped study goes on where it was
        if record.exists() and json.loads(record.read_text()) == launch:
            print(f"{config.stem} seed {seed}: kept {done}")
            return zenzero_result(config.stem, seed, done)
        print(f"{config.stem} seed {seed}: {done} was launched with other settings than {launch}: launching again")
    runs_dir.mkdir(parents=True, exist_ok=True)
    record.write_text(json.dumps(launch))
    cmd = [sys.executable, "-m", "zenzero.cli", "launch", str(config), *[f"--set={o}" for o in overrides]]
    started = time.time()
    code = subprocess.run(cmd, check=False).returncode
    run_dir = latest_run(runs_dir)
    if run_dir is None or run_dir.stat().st_mtime < started:
        # the launch stopped before its run began (a bad --set, a busy port): keep the others' results
        return Run(config.stem, seed, None, None, None, note=f"no run directory (launch exited {code})")
    return zenzero_result(config.stem, seed, run_dir)


def latest_run(seed_dir: Path) -> Path | None:
    """Returns the newest run directory with a summary under a seed's folder (None when there is none)."""
    run_dirs = [d for d in seed_dir.iterdir() if (d / "summary.json").exists()] if seed_dir.is_dir() else []
    return max(run_dirs, key=lambda d: d.stat().st_mtime, default=None)


def zenzero_result(system: str, seed: int, run_dir: Path) -> Run:
    """Returns the goal and the eval curve of one of this system's run directories."""
    summary = json.loads((run_dir / "summary.json").read_text())
    goal = summary.get("goal_reached")
    curve = eval_curve(read_jsonl(run_dir / "metrics.jsonl"))
    if not goal:
        return Run(system, seed, None, None, None, curve, summary.get("reason", ""), run_dir=str(run_dir))
    return Run(system, seed, goal["wall_s"], goal["env_steps"], goal["weights_env_steps"], curve,
               run_dir=str(run_dir))


def lightzero_curve(exp: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Returns (env steps, mean eval return, wall time) of LightZero's evaluations, from its TensorBoard events."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    steps, returns, walls = [], [], []
    for events in sorted((exp / "log" / "serial").glob("events.out.tfevents.*")):
        acc = EventAccumulator(str(events), size_guidance={"scalars": 0})
        acc.Reload()
        if LIGHTZERO_TAG in acc.Tags()["scalars"]:
            for e in acc.Scalars(LIGHTZERO_TAG):
                steps.append(e.step)
                returns.append(e.value)
                walls.append(e.wall_time)
    order = np.argsort(walls, kind="stable")
    return (np.asarray(steps, float)[order], np.asarray(returns, float)[order], np.asarray(walls, float)[order])


def run_lightzero(venv: Path, seed: int, out: Path, max_wall_s: float) -> Run:
    exp = out / "lightzero" / f"seed{seed}"
    python = venv / "bin" / "python"
    script = Path(__file__).resolve().parent / "lightzero_cartpole.py"
    process = subprocess.Popen([str(python), str(script), "--seed", str(seed), "--exp", str(exp)],
                               start_new_session=True)
    try:
        process.wait(timeout=max_wall_s)
    except subprocess.TimeoutExpired:  # its evaluations so far are in its events; the goal was not reached in time
        os.killpg(process.pid, signal.SIGKILL)  # with its env subprocesses
        process.wait()
    return lightzero_result(seed, exp)


def lightzero_result(seed: int, exp: Path) -> Run:
    """Returns the goal and the eval curve of one LightZero run's folder."""
    steps, returns, walls = lightzero_curve(exp)
    start = json.loads(exp.with_name(exp.name + ".json").read_text())["start"]
    reached = np.flatnonzero(returns >= LIGHTZERO_GOAL)
    if reached.size == 0:
        return Run("lightzero", seed, None, None, None, (steps, returns), "goal not reached")
    i = reached[0]
    return Run("lightzero", seed, float(walls[i] - start), int(steps[i]), int(steps[i]), (steps, returns))


def _median(values) -> float | None:
    """Returns the median, a run that did not reach its goal counting as infinitely long (None when it is)."""
    median = statistics.median([float("inf") if v is None else v for v in values])
    return None if median == float("inf") else median


def _fmt(value, spec: str = ",.0f") -> str:
    return "-" if value is None else format(value, spec)


def report(runs: list[Run]) -> str:
    """Returns the per-seed table and the medians of each system."""
    lines = [f"{'system':<28} {'seed':>4} {'env steps to goal':>18} {'trained on':>11} {'wall s to goal':>15} "
             f"{'goal w. fresh':>13} {'final fresh':>11}  note"]
    systems = list(dict.fromkeys(r.system for r in runs))
    for system in systems:
        for r in (r for r in runs if r.system == system):
            goal, final = (r.fresh.get(name, {}).get("mean") for name in ("weights_best.pt", "weights_final.pt"))
            lines.append(f"{system:<28} {r.seed:>4} {_fmt(r.env_steps):>18} {_fmt(r.trained_on):>11} "
                         f"{_fmt(r.wall_s):>15} {_fmt(goal, '.1f'):>13} {_fmt(final, '.1f'):>11}  {r.note}")
    lines.append("")
    lines.append(f"{'median (a run short of its goal: infinite)':<28}")
    lines.append(f"{'':<28} {'runs':>4} {'env steps to goal':>18} {'trained on':>11} {'wall s to goal':>15}")
    medians = {}
    for system in systems:
        mine = [r for r in runs if r.system == system]
        reached = [r for r in mine if r.env_steps is not None]
        medians[system] = (_median([r.env_steps for r in mine]), _median([r.trained_on for r in mine]),
                           _median([r.wall_s for r in mine]))
        steps, trained, wall = medians[system]
        count = f"{len(reached)}/{len(mine)}"
        lines.append(f"{system:<28} {count:>4} {_fmt(steps):>18} {_fmt(trained):>11} {_fmt(wall):>15}")
    if "lightzero" in medians and medians["lightzero"][0] is not None:
        lz_steps, _, lz_wall = medians["lightzero"]
        lines.append("")
        for system in systems:
            steps, trained, wall = medians[system]
            if system == "lightzero" or trained is None or wall is None:
                continue
            lines.append(f"{system}: env steps at the goal's weights {trained / lz_steps:.2f}x LightZero's median, "
                         f"wall-clock {wall / lz_wall:.2f}x LightZero's")
    return "\n".join(lines)


def plot(runs: list[Run], path: Path, env: str = "CartPole-v0") -> None:
    """Writes eval return against env steps (log scale: the systems' runs span 1k to 100k env steps): per
    system the mean over seeds and a +-1 std band, each seed's curve faint."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.5), dpi=100, layout="constrained")
    draw_curves(fig.subplots(), runs, f"{env}: mean over seeds, band ±1 std")
    fig.savefig(path)


def draw_curves(ax, runs: list[Run], title: str, *, log_x: bool = True) -> None:
    """Draws each system's runs on `ax`: the mean over seeds on a grid of env steps (logarithmic from 100, or
    with `log_x` False linear from 0), a +-1 std band, and each seed's curve faint (before its first
    evaluation a run counts at its first return; after its last, at its last)."""
    systems = list(dict.fromkeys(r.system for r in runs))
    for i, system in enumerate(systems):
        curves = [monotone(*r.curve) for r in runs if r.system == system and len(r.curve[0])]
        if not curves:
            continue
        top = max(x[-1] for x, _ in curves)
        # from 100 env steps on the log axis: a run starts with an evaluation at 0
        grid = np.geomspace(100.0, max(top, 200.0), 300) if log_x else np.linspace(0.0, top, 300)
        values = np.stack([np.interp(grid, x, y) for x, y in curves])
        mean, std = values.mean(0), values.std(0)
        color = f"C{i}"
        for x, y in curves:
            ax.plot(x, y, color=color, linewidth=0.6, alpha=0.3)
        seeds = f"{len(curves)} seed{'' if len(curves) == 1 else 's'}"
        ax.plot(grid, mean, color=color, linewidth=2.0, label=f"{system} ({seeds})")
        ax.fill_between(grid, mean - std, mean + std, color=color, alpha=0.2, linewidth=0)
    if log_x:
        ax.set_xscale("log")
    ax.set_xlim(left=100.0 if log_x else 0.0)
    ax.set_xlabel("env steps (log scale)" if log_x else "env steps")
    ax.set_ylabel("eval return (mean)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")


def write_json(runs: list[Run], path: Path) -> None:
    path.write_text(json.dumps([{"system": r.system, "seed": r.seed, "wall_s": r.wall_s, "env_steps": r.env_steps,
                                 "trained_on": r.trained_on, "note": r.note, "run_dir": r.run_dir,
                                 "fresh": r.fresh, "commit": commit(),
                                 "curve": [r.curve[0].tolist(), r.curve[1].tolist()]} for r in runs]))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--first-seed", type=int, default=0,
                        help="seeds first-seed .. first-seed + seeds - 1 (report on seeds that no config was tuned on)")
    parser.add_argument("--fresh-episodes", type=int, default=20,
                        help="evaluate each run's goal weights and final weights offline on this many fresh episodes "
                             "(0: none)")
    parser.add_argument("--lightzero", type=Path, default=None, metavar="VENV",
                        help="a venv with the PyPI package lightzero (0.2.0) installed")
    parser.add_argument("--configs", type=Path, nargs="*", default=CONFIGS, help="none: LightZero alone")
    parser.add_argument("--set", dest="overrides", action="append", default=[], help="applied to every config")
    parser.add_argument("--out", type=Path, default=None, help="where the runs' directories go (default: a temp dir)")
    parser.add_argument("--plot", type=Path, default=None, metavar="PNG")
    parser.add_argument("--title", default="CartPole-v0", help="the environment named in the plot's title")
    parser.add_argument("--max-wall-s", type=float, default=600.0,
                        help="a run that has not reached its goal after this long stops and counts as not reaching it")
    parser.add_argument("--json", type=Path, default=None, help="also write every run's goal and curve as JSON")
    parser.add_argument("--from-json", type=Path, nargs="+", default=None, metavar="JSON",
                        help="print the report (and --plot) of runs saved with --json, without running anything")
    parser.add_argument("--collect", type=Path, default=None, metavar="OUT",
                        help="read the runs an earlier --out folder holds (this system's and LightZero's), "
                             "without running anything")
    args = parser.parse_args()
    if args.from_json is not None or args.collect is not None:
        runs = saved_runs(args.from_json or [], args.collect)
    else:
        if args.lightzero is not None and not (args.lightzero / "bin" / "python").exists():
            parser.error(f"--lightzero {args.lightzero}: no bin/python in it (give the venv's folder)")
        out = args.out or Path(f"/tmp/zenzero-e2e-{time.strftime('%Y%m%d-%H%M%S')}")
        out.mkdir(parents=True, exist_ok=True)
        runs = []
        seeds = range(args.first_seed, args.first_seed + args.seeds)
        for config in args.configs:
            for seed in seeds:
                run = run_zenzero(config, seed, out, args.overrides, args.max_wall_s, keep_finished=True)
                evaluate_fresh(run, args.fresh_episodes)
                runs.append(run)
                if args.json:  # after every run: an interrupted study keeps what it measured
                    write_json(runs, args.json)
        if args.lightzero is not None:
            runs += [run_lightzero(args.lightzero, seed, out, args.max_wall_s) for seed in seeds]
        print(f"\nruns in {out}\n")
    print(report(runs))
    if args.plot:
        plot(runs, args.plot, args.title)
        print(f"\nplot: {args.plot}")
    if args.json:
        write_json(runs, args.json)
    ran = args.from_json is None and args.collect is None
    return 0 if not ran or all(r.env_steps is not None for r in runs) else 1  # a report of saved runs: 0


def add_study_args(parser: argparse.ArgumentParser) -> None:
    """Adds the options every study of several runs takes: --out, --json, --from-json, --plot."""
    parser.add_argument("--out", type=Path, default=None, help="where the runs go (default: a temp dir)")
    parser.add_argument("--json", type=Path, default=None, help="also write every run's result and curve as JSON")
    parser.add_argument("--from-json", nargs="*", type=Path, default=None, help="report runs saved with --json")
    parser.add_argument("--plot", type=Path, default=None, metavar="PNG")


def saved_runs(json_paths: list[Path], out: Path | None) -> list[Run]:
    """Returns the runs saved with --json, and those an earlier --out folder holds."""
    runs = []
    for path in json_paths:
        runs += [Run(r["system"], r["seed"], r["wall_s"], r["env_steps"], r["trained_on"],
                     (np.asarray(r["curve"][0]), np.asarray(r["curve"][1])), r["note"], r.get("run_dir", ""),
                     r.get("fresh", {}))
                 for r in json.loads(path.read_text())]
    if out is not None:
        for system in sorted(p for p in out.iterdir() if p.is_dir() and p.name != "lightzero"):
            for seed_dir in sorted(system.glob("seed*")):
                run_dir = latest_run(seed_dir)
                if run_dir is not None:
                    runs.append(zenzero_result(system.name, int(seed_dir.name[4:]), run_dir))
        for exp in sorted((out / "lightzero").glob("seed*.json")):
            runs.append(lightzero_result(int(exp.stem[4:]), exp.with_suffix("")))
    return runs

if __name__ == "__main__":
    sys.exit(main())
