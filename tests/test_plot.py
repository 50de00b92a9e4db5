"""A run's metrics on disk (RunLog: metrics.jsonl and TensorBoard scalars), and `zenzero plot`: learning
curves of run directories, grouped by config, mean and +-1 std band."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import yaml
from conftest import CARTPOLE
from matplotlib.collections import PolyCollection
from PIL import Image

from zenzero.config import load_config
from zenzero.tools.plot import GRID_POINTS, eval_curve, learning_curves_figure, read_records
from zenzero.tools.run_log import RunLog


def write_run(run_dir, seed: int, overrides=(), ticks: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """Writes a run directory as the launcher would (config.yaml, metrics.jsonl) from a generated
    sequence; returns the (total env steps, eval return) of its evaluations, the truth to plot."""
    run_dir.mkdir(parents=True)
    config = load_config(CARTPOLE, [*overrides, f"run.seed={seed}", f"run.name=plot-{seed}"])
    (run_dir / "config.yaml").write_text(yaml.safe_dump(dataclasses.asdict(config), sort_keys=False))
    rng = np.random.default_rng(seed)
    env_steps = {"collector-0": 0, "collector-1": 0}
    truth, records, t = [], [], 1_800_000_000.0
    for tick in range(ticks):
        for ident, rate in (("collector-0", 100 + 10 * seed), ("collector-1", 150)):
            env_steps[ident] += rate
            records.append({"time": t, "service": "collector", "id": ident, "env_steps": env_steps[ident],
                            "episodes": tick, "host": "h"})
            t += 0.5
        records.append({"time": t, "service": "learner", "id": "learner", "learner_step": 10 * tick,
                        "loss": 5.0 / (1 + tick) + rng.uniform(0, 0.5), "policy_loss": 0.5, "value_loss": 1.0})
        if tick % 3 == 1:
            total = sum(env_steps.values())
            value = min(200.0, 10 + total / 40 + rng.uniform(-20, 20))
            truth.append((total, value))
            records.append({"time": t, "service": "evaluator", "id": "evaluator", "eval_return_mean": value,
                            "eval_return_std": 3.0, "model_version": tick, "learner_step": 10 * tick})
        t += 1.0
    (run_dir / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    steps, returns = np.array(truth).T
    return steps, returns


def plot_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "zenzero.cli", "plot", *args], capture_output=True, text=True,
                          timeout=60)


def bands(ax) -> list[np.ndarray]:
    """Returns the vertices [V, 2] of each fill_between band of an axes."""
    return [c.get_paths()[0].vertices for c in ax.collections if isinstance(c, PolyCollection)]


def test_plot_two_runs_of_one_config(tmp_path):
    a, b = tmp_path / "run-a", tmp_path / "run-b"
    truth = [write_run(a, seed=1), write_run(b, seed=2)]
    done = plot_cli(str(a), str(b))
    assert done.returncode == 0, done.stderr
    png = a / "learning_curves.png"
    assert done.stdout.strip() == str(png)
    with Image.open(png) as image:
        assert image.format == "PNG" and image.size[0] >= 800 and image.size[1] >= 300

    fig = learning_curves_figure([a, b])
    eval_ax, loss_ax = fig.axes[:2]
    curves = [line for line in eval_ax.get_lines() if len(line.get_xdata()) > 1]
    assert len(curves) >= 3  # one thin line per run, one mean
    # each run's thin line sits at the env steps summed over its collectors
    for steps, returns in truth:
        assert any(np.array_equal(line.get_xdata(), steps) and np.allclose(line.get_ydata(), returns)
                   for line in curves)
    [band] = bands(eval_ax)
    lo = max(s[0] for s, _ in truth)
    hi = min(s[-1] for s, _ in truth)
    grid = np.linspace(lo, hi, GRID_POINTS)
    runs = np.stack([np.interp(grid, s, r) for s, r in truth])
    # with two runs, mean +- std (ddof 0) is exactly the higher and the lower run
    assert np.isclose(band[:, 0].min(), lo) and np.isclose(band[:, 0].max(), hi)
    assert np.isclose(band[:, 1].max(), runs.max()) and np.isclose(band[:, 1].min(), runs.min())
    assert runs.max() - runs.min() > 5  # the band has a width to show
    assert len(bands(loss_ax)) == 1 and len(loss_ax.get_lines()) >= 3


def test_plot_groups_runs_by_config(tmp_path):
    dirs = [tmp_path / "r1", tmp_path / "r2", tmp_path / "r3"]
    write_run(dirs[0], seed=1)
    write_run(dirs[1], seed=2)
    write_run(dirs[2], seed=3, overrides=["algorithm.num_simulations=16"])
    out = tmp_path / "curves.png"
    done = plot_cli(*map(str, dirs), "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert out.exists()
    eval_ax = learning_curves_figure(dirs).axes[0]
    assert len(bands(eval_ax)) == 2
    labels = [text.get_text() for text in eval_ax.get_legend().get_texts()]
    assert labels == ["algorithm.num_simulations=50 (2 runs)", "algorithm.num_simulations=16 (1 run)"]


def test_plot_rejects_a_folder_without_metrics(tmp_path):
    empty = tmp_path / "not-a-run"
    empty.mkdir()
    done = plot_cli(str(empty))
    assert done.returncode == 2
    assert str(empty / "metrics.jsonl") in done.stderr and "Traceback" not in done.stderr


def test_run_log_writes_json_lines_and_tensorboard_scalars(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    log = RunLog(tmp_path, flush_s=0.0)  # flush on every message
    t0 = 1_800_000_000.0
    log.write("collector", "collector-0", {"env_steps": 400, "episodes": 3}, now=t0)
    log.write("collector", "collector-1", {"env_steps": 600, "episodes": 2}, now=t0 + 1)
    log.write("learner", "learner", {"learner_step": 70, "loss": 2.5, "steps_per_s": 9.0}, now=t0 + 2)
    log.write("evaluator", "evaluator", {"eval_return_mean": 42.0, "model_version": 3}, now=t0 + 3)
    log.write("collector", "collector-0", {"env_steps": 900}, now=t0 + 4)
    log.write("evaluator", "evaluator", {"eval_return_mean": 61.0, "model_version": 4}, now=t0 + 5)
    # flushed: a live TensorBoard sees the scalars before the log is closed
    live = EventAccumulator(str(tmp_path / "tensorboard"))
    live.Reload()
    assert [(e.step, e.value) for e in live.Scalars("evaluator/eval_return_mean")] == [(1000, 42.0), (1500, 61.0)]
    log.close()

    records = read_records(tmp_path)
    assert records[0]["service"] == "launcher" and records[0]["session_start"] == 1
    assert records[3] == {"time": t0 + 2, "service": "learner", "id": "learner", "learner_step": 70, "loss": 2.5,
                          "steps_per_s": 9.0}
    assert [tuple(a) for a in eval_curve(records)] == [(1000.0, 1500.0), (42.0, 61.0)]
    events = EventAccumulator(str(tmp_path / "tensorboard"))
    events.Reload()
    assert [(e.step, e.value, e.wall_time) for e in events.Scalars("learner/loss")] == [(70, 2.5, t0 + 2)]
    assert [e.step for e in events.Scalars("collector-0/env_steps")] == [400, 1500]
    assert {"collector-1/episodes", "learner/steps_per_s", "evaluator/model_version"} <= set(events.Tags()["scalars"])


def test_env_steps_go_on_across_a_resumed_launch_and_a_restarted_collector(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    t0 = 1_800_000_000.0
    first = RunLog(tmp_path, flush_s=0.0)
    first.write("collector", "collector-0", {"env_steps": 400}, now=t0)
    first.write("collector", "collector-1", {"env_steps": 600}, now=t0 + 1)
    first.write("evaluator", "evaluator", {"eval_return_mean": 50.0}, now=t0 + 2)
    first.close()
    resumed = RunLog(tmp_path, flush_s=0.0)  # `zenzero launch --resume`: new collector processes count from 0
    assert resumed.env_steps == 1000
    resumed.write("collector", "collector-0", {"env_steps": 700}, now=t0 + 3)   # above its old 400: still new
    resumed.write("collector", "collector-1", {"env_steps": 300}, now=t0 + 4)
    resumed.write("collector", "collector-1", {"env_steps": 100}, now=t0 + 5)   # restarted by hand
    resumed.write("evaluator", "evaluator", {"eval_return_mean": 90.0}, now=t0 + 6)
    assert resumed.env_steps == 1000 + 700 + 300 + 100
    resumed.close()
    records = read_records(tmp_path)
    assert [r["session_start"] for r in records if r["service"] == "launcher"] == [1, 2]
    assert [tuple(a) for a in eval_curve(records)] == [(1000.0, 2100.0), (50.0, 90.0)]
    events = EventAccumulator(str(tmp_path / "tensorboard"))
    events.Reload()
    assert [e.step for e in events.Scalars("evaluator/eval_return_mean")] == [1000, 2100]


def test_an_evaluation_is_placed_at_the_env_steps_its_weights_were_trained_on():
    records = [
        {"service": "collector", "id": "c", "env_steps": 100},
        {"service": "learner", "id": "learner", "learner_step": 10, "weights_version": 2},
        {"service": "collector", "id": "c", "env_steps": 300},
        {"service": "learner", "id": "learner", "learner_step": 30, "weights_version": 6},
        {"service": "collector", "id": "c", "env_steps": 700},
        {"service": "evaluator", "id": "e", "eval_return_mean": 20.0, "model_version": 2},
        {"service": "evaluator", "id": "e", "eval_return_mean": 30.0, "model_version": 4},  # between reports
        {"service": "evaluator", "id": "e", "eval_return_mean": 40.0, "model_version": 9},  # not reported yet
        {"service": "evaluator", "id": "e", "eval_return_mean": 50.0},                      # no version: now
    ]
    steps, returns = eval_curve(records)
    assert list(steps) == [100, 300, 700, 700] and list(returns) == [20, 30, 40, 50]
