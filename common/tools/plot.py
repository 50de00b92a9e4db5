"""`zenzero plot RUN_DIR [RUN_DIR ...]`: learning and loss curves of runs, as one PNG.

Left panel: env steps -> evaluation return (`eval_return_mean` of the evaluator; the returns of the
evaluator's baselines as dashed lines), the env steps of an
evaluation being the run's total env steps when the learner first reported the weights it evaluated
(the evaluator runs behind the learner), from `metrics.jsonl` (`zenzero.tools.run_log.EnvSteps`: the
collectors' cumulative counts, continued across resumed launches). Right panel: learner step -> `loss` of the
learner. For many agents a middle panel: env steps -> each team's return (`eval_team_return_<team>`), or each
agent's where they form one team, and each team's against the evaluator's `versus` baselines.

Runs are grouped by their `config.yaml` without the keys that do not change what is learned
(`IGNORED_KEYS`: `run.name`, `run.seed`, the bus section, and how the run was driven: its directory, time
limit, goal and progress interval); a run directory without `config.yaml` is a group of its own. Each
group is one colour: a thin line per run, and the mean over the group's runs on a common grid (200 points
over the x range that all of them cover, each run interpolated linearly) with a band of +-1 standard
deviation (over runs, ddof 0) around it, as in the LightZero paper's figures. A group is labelled by the
config keys in which the groups differ, or by its run name when there is one group.
"""

from __future__ import annotations

import json
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from zenzero.tools.run_log import EnvSteps, read_jsonl

GRID_POINTS = 200
IGNORED_KEYS = ("run.name", "run.seed", "run.runs_dir", "run.max_wall_s", "run.progress_interval_s",
                "run.goal_return", "bus.router", "bus.mode", "bus.multicast_scouting", "bus.connect_timeout_s")


class PlotError(ValueError):
    """A run directory cannot be plotted; the message names it and says why."""


@dataclass
class RunCurves:
    """What `zenzero plot` draws of one run directory."""

    run_dir: Path
    name: str
    settings: dict                     # flattened config ("a.b" -> value) without IGNORED_KEYS; {} if none
    eval_steps: np.ndarray = field(default_factory=lambda: np.zeros(0))    # [E] total env steps
    eval_returns: np.ndarray = field(default_factory=lambda: np.zeros(0))  # [E] eval_return_mean
    loss_steps: np.ndarray = field(default_factory=lambda: np.zeros(0))    # [L] learner step
    losses: np.ndarray = field(default_factory=lambda: np.zeros(0))        # [L] loss
    sides: dict = field(default_factory=dict)      # team (or agent) -> (env steps [E], its eval return [E])
    baselines: dict = field(default_factory=dict)  # baseline name -> its eval return (the evaluator's last)

    @property
    def group_key(self) -> str:
        """Returns the key that runs of the same config share."""
        return json.dumps(self.settings, sort_keys=True, default=str) if self.settings else f"dir:{self.run_dir}"


def read_records(run_dir: Path) -> list[dict]:
    """Returns the records of `run_dir/metrics.jsonl`; raises PlotError if there is none."""
    path = run_dir / "metrics.jsonl"
    if not run_dir.is_dir():
        raise PlotError(f"{run_dir}: not a directory")
    try:
        records = read_jsonl(path)
    except OSError as exc:
        raise PlotError(f"{path}: cannot read the run's metrics: {exc.strerror}") from None
    if not records:
        raise PlotError(f"{path}: no metrics records (is it a run directory made by `zenzero launch`?)")
    return records


def eval_curve(records: list[dict], metric: str = "eval_return_mean") -> tuple[np.ndarray, np.ndarray]:
    """Returns (total env steps [E], the evaluator's `metric` [E], eval_return_mean by default) of the
    evaluator's records, in file order."""
    env_steps = EnvSteps()
    steps, returns = [], []
    for r in records:
        env_steps.update(r)
        if r["service"] == "evaluator" and metric in r:
            version = r.get("model_version")
            steps.append(env_steps.at_version(version if isinstance(version, int) else None))
            returns.append(float(r[metric]))
    return np.asarray(steps, dtype=float), np.asarray(returns, dtype=float)


def collection_curve(records: list[dict], metric: str = "train_return_mean") -> tuple[np.ndarray, np.ndarray]:
    """Returns (total env steps [C], the collectors' `metric` [C], by default their mean return over each one's
    last 20 episodes) at each collector record that carries it: the mean of every collector's latest value."""
    env_steps = EnvSteps()
    latest: dict[str, float] = {}
    steps, values = [], []
    for r in records:
        env_steps.update(r)
        if r["service"] == "collector" and metric in r:
            latest[r["id"]] = float(r[metric])
            steps.append(env_steps.total)
            values.append(float(np.mean(list(latest.values()))))
    return np.asarray(steps, dtype=float), np.asarray(values, dtype=float)


_VERSUS = re.compile(r"^eval_vs_(.+)_team_return_(.+)$")


def side_curves(records: list[dict]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Returns the evaluator's return curve of each team (`eval_team_return_<team>`), or of each agent
    (`eval_agent_return_<agent>`) where the agents form one team, and of each team against a baseline
    (`eval_vs_<baseline>_team_return_<team>`, as "<team> vs <baseline>"); {} for one-agent environments."""
    names = {k for r in records if r["service"] == "evaluator" for k in r}
    prefix = "eval_team_return_" if any(k.startswith("eval_team_return_") for k in names) else "eval_agent_return_"
    sides = {k[len(prefix):]: eval_curve(records, k) for k in sorted(names) if k.startswith(prefix)}
    for key in sorted(names):
        if (match := _VERSUS.match(key)) is not None:
            sides[f"{match.group(2)} vs {match.group(1)}"] = eval_curve(records, key)
    return sides


_BASELINE_TEAM = re.compile(r"^baseline_(.+)_team_return_(.+)$")


def baseline_returns(records: list[dict]) -> dict[str, float]:
    """Returns the mean return of each baseline the evaluator measured (`baseline_<name>_return_mean`), and
    of each team under it (`baseline_<name>_team_return_<team>`, as "<name>: <team>")."""
    out = {}
    for r in records:
        if r["service"] == "evaluator":
            for k, v in r.items():
                if k.startswith("baseline_") and k.endswith("_return_mean"):
                    out[k[len("baseline_"):-len("_return_mean")]] = float(v)
                elif (match := _BASELINE_TEAM.match(k)) is not None:
                    out[f"{match.group(1)}: {match.group(2)}"] = float(v)
    return out


def loss_curve(records: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """Returns (learner step [L], loss [L]) of the learner's records that carry a loss."""
    pairs = [(float(r["learner_step"]), float(r["loss"])) for r in records
             if r["service"] == "learner" and "loss" in r and "learner_step" in r]
    return (np.asarray([p[0] for p in pairs]), np.asarray([p[1] for p in pairs])) if pairs else (np.zeros(0),) * 2


def flatten(data: dict, prefix: str = "") -> dict:
    """Returns a nested mapping as {"a.b.c": value}."""
    flat = {}
    for key, value in data.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict) and value:
            flat.update(flatten(value, path))
        else:
            flat[path] = value
    return flat


def read_run(run_dir: str | Path) -> RunCurves:
    """Returns the curves and the config settings of one run directory; raises PlotError."""
    run_dir = Path(run_dir)
    records = read_records(run_dir)
    settings, name = {}, run_dir.name
    config_path = run_dir / "config.yaml"
    if config_path.exists():
        try:
            config = yaml.safe_load(config_path.read_text())
        except yaml.YAMLError as exc:
            raise PlotError(f"{config_path}: not valid YAML: {exc}") from None
        if isinstance(config, dict):
            flat = flatten(config)
            name = str(flat.get("run.name", name))
            settings = {k: v for k, v in flat.items() if k not in IGNORED_KEYS}
    eval_steps, eval_returns = eval_curve(records)
    loss_steps, losses = loss_curve(records)
    return RunCurves(run_dir, name, settings, eval_steps, eval_returns, loss_steps, losses, side_curves(records),
                     baseline_returns(records))


def group_runs(runs: list[RunCurves]) -> list[list[RunCurves]]:
    """Returns the runs grouped by config, groups in the order of their first run."""
    groups: dict[str, list[RunCurves]] = {}
    for run in runs:
        groups.setdefault(run.group_key, []).append(run)
    return list(groups.values())


def group_labels(groups: list[list[RunCurves]]) -> list[str]:
    """Returns one label per group: the settings in which the groups differ, and the number of runs."""
    keys = sorted({k for g in groups for k in g[0].settings})
    differing = [k for k in keys if len({json.dumps(g[0].settings.get(k), default=str) for g in groups}) > 1]
    labels = []
    for g in groups:
        parts = [f"{k}={g[0].settings.get(k)}" for k in differing[:3]] if len(groups) > 1 else []
        head = ", ".join(parts) if parts else g[0].name
        labels.append(f"{head} ({len(g)} run{'s' if len(g) > 1 else ''})")
    return labels


def monotone(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Returns the points sorted by x, with the y of equal x averaged (so that x strictly increases)."""
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    unique, inverse = np.unique(x, return_inverse=True)
    sums = np.bincount(inverse, weights=y)
    return unique, sums / np.bincount(inverse)


def mean_band(curves: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Returns (grid [G], mean [G], std [G]) of the curves interpolated on the x range they all cover.

    Returns None when no curve has points or their x ranges do not overlap.
    """
    curves = [monotone(x, y) for x, y in curves if len(x)]
    if not curves:
        return None
    lo, hi = max(x[0] for x, _ in curves), min(x[-1] for x, _ in curves)
    if lo > hi:
        return None
    grid = np.linspace(lo, hi, GRID_POINTS) if hi > lo else np.array([lo])
    values = np.stack([np.interp(grid, x, y) for x, y in curves])  # [runs, G]
    return grid, values.mean(axis=0), values.std(axis=0)


def _draw(ax, groups: list[list[RunCurves]], labels: list[str], xy, xlabel: str, ylabel: str) -> None:
    colors = [f"C{i % 10}" for i in range(len(groups))]
    for group, label, color in zip(groups, labels, colors):
        curves = [xy(run) for run in group]
        for x, y in curves:
            if len(x):
                ax.plot(*monotone(x, y), color=color, linewidth=0.8, alpha=0.35)
        band = mean_band(curves)
        if band is not None:
            grid, mean, std = band
            ax.plot(grid, mean, color=color, linewidth=2.0, label=label)
            ax.fill_between(grid, mean - std, mean + std, color=color, alpha=0.2, linewidth=0)
    if not any(len(xy(run)[0]) for g in groups for run in g):
        ax.text(0.5, 0.5, "no records yet", transform=ax.transAxes, ha="center", va="center", color="gray")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small")


def _draw_baselines(ax, runs: list[RunCurves], teams: bool = False) -> None:
    """Draws each baseline's return (the mean over the runs that measured it) as a dashed line: the whole
    team's, or with `teams` each team's under it."""
    names = sorted({name for run in runs for name in run.baselines if (": " in name) == teams})
    for i, name in enumerate(names):
        value = float(np.mean([run.baselines[name] for run in runs if name in run.baselines]))
        ax.axhline(value, color="0.4", linestyle=("--", ":", "-.")[i % 3], linewidth=1.2,
                   label=f"{name} ({value:.1f})")
    if names:
        ax.legend(fontsize="small")


def _draw_sides(ax, groups: list[list[RunCurves]], labels: list[str]) -> None:
    """Draws the mean eval return of each team (or agent) per group: the group's colour, a style per side."""
    sides = sorted({side for g in groups for run in g for side in run.sides})
    styles = ("-", "--", ":", "-.")
    for color, group, label in zip((f"C{i % 10}" for i in range(len(groups))), groups, labels):
        for i, side in enumerate(sides):
            band = mean_band([run.sides[side] for run in group if side in run.sides])
            if band is not None:
                grid, mean, std = band
                ax.plot(grid, mean, color=color, linestyle=styles[i % len(styles)], linewidth=1.8,
                        label=f"{side}" if len(groups) == 1 else f"{label}: {side}")
                ax.fill_between(grid, mean - std, mean + std, color=color, alpha=0.12, linewidth=0)
    ax.set_xlabel("env steps")
    ax.set_ylabel("eval return (mean)")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small")


def learning_curves_figure(run_dirs: list[str | Path]):
    """Returns a matplotlib Figure: [0] env steps -> eval return (with the evaluator's baselines dashed),
    [1] learner step -> loss; for many agents a panel between them: env steps -> each team's (or agent's)
    eval return."""
    from matplotlib.figure import Figure  # no pyplot: no global state, no display needed

    runs = [read_run(d) for d in run_dirs]
    groups = group_runs(runs)
    labels = group_labels(groups)
    many = any(run.sides for run in runs)
    fig = Figure(figsize=(18 if many else 12, 4.5), dpi=100, layout="constrained")
    axes = fig.subplots(1, 3 if many else 2)
    eval_ax, loss_ax = axes[0], axes[-1]
    _draw(eval_ax, groups, labels, lambda r: (r.eval_steps, r.eval_returns), "env steps", "eval return (mean)")
    _draw_baselines(eval_ax, runs)
    eval_ax.set_title("evaluation return" + (" (all agents)" if many else ""))
    if many:
        _draw_sides(axes[1], groups, labels)
        _draw_baselines(axes[1], runs, teams=True)
        axes[1].set_title("evaluation return of each team (one team: of each agent)")
    _draw(loss_ax, groups, labels, lambda r: (r.loss_steps, r.losses), "learner step", "loss")
    loss_ax.set_title("training loss")
    fig.suptitle("mean over runs of the same config, band: ±1 std")
    return fig


def main(args) -> int:
    """`zenzero plot`: writes the PNG and prints its path; returns 0, or 2 for a bad run directory."""
    out = Path(args.out) if args.out else Path(args.run_dirs[0]) / "learning_curves.png"
    if out.suffix.lower() != ".png":
        print(f"zenzero plot: --out {out}: expected a .png file", file=sys.stderr)
        return 2
    try:
        fig = learning_curves_figure(args.run_dirs)
    except PlotError as exc:
        print(f"zenzero plot: {exc}", file=sys.stderr)
        return 2
    try:
        fig.savefig(out)
    except OSError as exc:
        print(f"zenzero plot: cannot write {out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(out)
    return 0
