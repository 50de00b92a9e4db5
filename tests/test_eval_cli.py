"""`zenzero eval CHECKPOINT`: return statistics of a saved network, a recorded GIF, clear errors."""

from __future__ import annotations

import dataclasses
import logging
import re
import subprocess
import sys

import numpy as np
import pytest
import torch
import yaml
from conftest import CARTPOLE, QUICK
from PIL import Image

from zenzero import cli
from zenzero.config import load_config
from zenzero.envs.factory import env_spec
from zenzero.learning.checkpoint import BestWeights
from zenzero.models.registry import make_model
from zenzero.tools.eval import ProgressLine, return_statistics

CARTPOLE_FRAME = (600, 400)  # gymnasium's CartPole rgb_array rendering, width x height


@pytest.fixture
def run_dir(tmp_path):
    """Returns a run directory with config.yaml and a fresh network saved as weights_final.pt."""
    config = load_config(CARTPOLE, QUICK)
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(dataclasses.asdict(config)))
    torch.manual_seed(0)
    net = make_model(env_spec(config.env), config)
    torch.save({"net": net.state_dict(), "version": 7, "step": 35}, tmp_path / "weights_final.pt")
    return tmp_path


def eval_cli(*args: str) -> subprocess.CompletedProcess:
    """Runs `zenzero eval ARGS` as its own process."""
    return subprocess.run([sys.executable, "-m", "zenzero.cli", "eval", *args], capture_output=True, text=True,
                          timeout=120)


def eval_in_process(capsys, *args: str) -> tuple[int, str]:
    """Runs `zenzero eval ARGS` through the same entry point in this process; returns (status, stderr)."""
    status = cli.main(["eval", *args])
    return status, capsys.readouterr().err


def test_eval_prints_consistent_statistics_and_records_a_gif(run_dir):
    gif = run_dir / "out.gif"
    done = eval_cli(str(run_dir / "weights_final.pt"), "--episodes", "3", "--record", str(gif))
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert "learner step 35, weights v7" in out
    returns = [float(x) for x in re.search(r"^returns: (.*)$", out, re.M).group(1).split()]
    assert len(returns) == 3
    assert all(r == int(r) and 1 <= r <= 200 for r in returns)  # CartPole-v0: +1 a step, 200 steps at most
    stats = {name.lower(): float(value) for name, value in
             re.findall(r"(mean|std|median|IQM|min|max) (-?[\d.]+)", out)}
    stats["cvar"] = float(re.search(r"CVaR 10% (-?[\d.]+)", out).group(1))
    assert stats["min"] <= stats["cvar"] <= stats["iqm"] <= stats["max"]
    assert stats["min"] <= stats["mean"] <= stats["max"] and stats["min"] <= stats["median"] <= stats["max"]
    assert stats["mean"] == pytest.approx(np.mean(returns), abs=0.006)
    assert stats["std"] == pytest.approx(np.std(returns), abs=0.006)
    assert stats["min"] == min(returns) and stats["max"] == max(returns) and stats["cvar"] == min(returns)

    recorded = re.search(r"recorded episode .*: return (\d+), (\d+) steps, (\d+) frames", out)
    assert recorded, out
    episode_return, steps, frames = map(int, recorded.groups())
    assert episode_return == steps and frames == steps + 1  # the reset frame, then one frame a step
    with Image.open(gif) as image:
        assert image.format == "GIF" and image.is_animated
        assert image.n_frames == frames
        assert image.size == CARTPOLE_FRAME


def test_a_long_evaluation_prints_its_progress_to_stderr(capsys):
    line = ProgressLine(interval_s=0.0)
    line(3, 10)
    line(7, 10)
    out = capsys.readouterr()
    assert out.out == "" and re.fullmatch(r"\[ +\d+ s\] 3 of 10 finished\n\[ +\d+ s\] 7 of 10 finished\n", out.err)
    quiet = ProgressLine(interval_s=3600.0)
    quiet(1, 10)
    assert capsys.readouterr().err == ""


def test_return_statistics():
    stats = return_statistics([float(r) for r in range(1, 21)])  # 1..20
    assert stats["mean"] == 10.5 and stats["median"] == 10.5
    assert stats["iqm"] == np.mean(range(6, 16))  # the middle half: 6..15
    assert stats["cvar"] == 1.5  # the worst 10% of 20 returns: 1 and 2
    assert stats["std"] == pytest.approx(np.std(range(1, 21)))


def test_a_text_file_is_not_a_checkpoint(run_dir):
    bad = run_dir / "notes.pt"
    bad.write_text("these are not weights\n")
    done = eval_cli(str(bad), "--episodes", "1")
    assert done.returncode == 2
    assert str(bad) in done.stderr and "not a torch checkpoint" in done.stderr and "Traceback" not in done.stderr
    assert not done.stdout


def test_weights_of_another_model_do_not_fit(run_dir, capsys):
    config = load_config(CARTPOLE, [*QUICK, "algorithm.hidden_size=48"])
    wrong = run_dir / "wrong.pt"
    torch.save({"net": make_model(env_spec(config.env), config).state_dict()}, wrong)
    status, err = eval_in_process(capsys, str(wrong), "--episodes", "1")
    assert status == 2
    assert str(wrong) in err and "does not fit" in err and "expected shape (32, 4), got (48, 4)" in err


@pytest.mark.parametrize("problem, args, message", [
    ("a dict without 'net'", ["--episodes", "1"], "with the network's state dict under 'net'"),
    ("a video suffix", ["--record", "out.mp4"], "only .gif"),
    ("no config beside it", ["--episodes", "1"], "no config.yaml"),
])
def test_bad_input_exits_2_with_a_clear_message(tmp_path, run_dir, capsys, problem, args, message):
    checkpoint = run_dir / "weights_final.pt"
    if problem == "a dict without 'net'":
        checkpoint = run_dir / "other.pt"
        torch.save({"weights": {}}, checkpoint)
    if problem == "no config beside it":
        checkpoint = tmp_path / "deep" / "er" / "weights.pt"
        checkpoint.parent.mkdir(parents=True)
        checkpoint.write_bytes((run_dir / "weights_final.pt").read_bytes())
    status, err = eval_in_process(capsys, str(checkpoint), *args)
    assert status == 2
    assert message in err and err.count("\n") == 1


def test_the_best_weights_are_kept_across_a_resume_and_eval_plays_them(run_dir, capsys):
    log = logging.getLogger("test-best-weights")
    net = torch.nn.Linear(2, 1)
    best = BestWeights(run_dir, log)
    assert best.offer(net, 3, 30, 10.0) and not best.offer(net, 4, 40, 10.0) and not best.offer(net, 5, 50, -2.0)
    assert best.offer(net, 6, 60, 12.5)
    saved = torch.load(run_dir / "weights_best.pt", weights_only=True)
    assert (saved["version"], saved["step"], saved["eval_return"]) == (6, 60, 12.5)
    resumed = BestWeights(run_dir, log)  # a resumed run's evaluator goes on from the saved best
    assert resumed.eval_return == 12.5 and not resumed.offer(net, 7, 70, 11.0)
    torch.save({"net": net.state_dict(), "version": 1, "step": 1}, run_dir / "weights_best.pt")
    assert BestWeights(run_dir, log).eval_return == -np.inf  # no eval_return: replaced by the next round

    # a real network's best weights are what `zenzero eval` plays
    model = make_model(env_spec(load_config(CARTPOLE, QUICK).env), load_config(CARTPOLE, QUICK))
    assert BestWeights(run_dir, log).offer(model, 9, 90, 150.0)
    status, err = eval_in_process(capsys, str(run_dir / "weights_best.pt"), "--episodes", "2")
    assert status == 0, err
