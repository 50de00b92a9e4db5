"""The whole system launched for a short run: segments flow, the learner steps, new weights reach the
collectors and the evaluator reports; a collector started by hand joins the run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import torch
from conftest import (
    MetricsWatcher,
    alive,
    last_metrics,
    launch_command,
    quick_config_file,
    short_run,
    start_service,
    stop,
)

from zenzero.bus import topics
from zenzero.bus.messages import Control, Metrics, Weights
from zenzero.bus.session import free_tcp_endpoint
from zenzero.config import load_config
from zenzero.envs.factory import env_spec
from zenzero.models.params import export_params
from zenzero.models.registry import make_model
from zenzero.tools.launch import Progress
from zenzero.tools.run_log import EnvSteps


def test_launch_short_run(tmp_path):
    endpoint = free_tcp_endpoint()
    run = "e2e"
    # a goal out of reach, so that the run ends at learner.max_steps (a quick run can reach 195)
    launcher = subprocess.Popen(launch_command(endpoint, tmp_path / "runs", f"run.name={run}", "learner.max_steps=100",
                                               "run.max_wall_s=240", "run.progress_interval_s=2",
                                               "run.goal_return=1000"),
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    joined = None
    try:
        # a collector started by hand joins the running system once it is up
        out_lines = []
        for line in launcher.stdout:
            out_lines.append(line)
            if line.startswith("["):
                run_dir = next(tmp_path.glob("runs/*"))
                joined = start_service("collector", run_dir / "config.yaml", "by-hand", tmp_path, "--connect", endpoint)
                break
        out, _ = launcher.communicate(timeout=300)
        out = "".join(out_lines) + out
    finally:
        if launcher.poll() is None:
            launcher.kill()
    assert launcher.returncode == 0, out
    assert "stopping: learner finished" in out
    started = next(line for line in out.splitlines() if line.startswith("started "))
    pids = [int(part.split("pid ")[1].rstrip(")")) for part in started.split(", ")]
    assert len(set(pids)) == 5  # arranger, learner, 2 collectors, evaluator: one process each

    run_dir = next(tmp_path.glob("runs/*"))
    records = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    last = last_metrics(run_dir)
    assert last["arranger"]["inserted_positions"] > 0
    assert last["arranger"]["batches_served"] >= 100
    assert last["learner"]["learner_step"] >= 100
    for ident in ("collector-0", "collector-1", "by-hand"):
        assert last[ident]["env_steps"] > 0, ident
    assert max(r.get("model_version", 0) for r in records if r["id"].startswith("collector")) > 0
    assert "eval_return_mean" in last["evaluator"]
    assert (run_dir / "weights_final.pt").exists()
    best = torch.load(run_dir / "weights_best.pt", weights_only=True)  # the evaluator's best-scoring weights
    assert best["eval_return"] == max(r["eval_return_mean"] for r in records if "eval_return_mean" in r)
    assert f"(weights v{best['version']}); the evaluator keeps its best-scoring weights in" in out
    assert (run_dir / "logs" / "learner.log").read_text()
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["learner_step"] >= 100 and summary["env_steps"] > 0
    assert summary["best_eval"]["eval_return"] == best["eval_return"]
    assert summary["best_eval"]["weights_version"] == best["version"]
    stop(joined)


def _launch(tmp_path, extra: list[str]) -> tuple[subprocess.Popen, str]:
    endpoint = free_tcp_endpoint()
    process = subprocess.Popen(launch_command(endpoint, tmp_path / "runs", "run.progress_interval_s=1", *extra),
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return process, endpoint


def _wait_for_progress(process: subprocess.Popen, collecting: bool = False) -> list[str]:
    """Reads the launcher's output up to its first progress line (with env steps > 0 if `collecting`)."""
    lines = []
    for line in process.stdout:
        lines.append(line)
        if line.startswith("[") and (not collecting or "env steps 0 " not in line):
            return lines
    raise AssertionError("".join(lines))


def _service_pids(out: str) -> dict[str, int]:
    started = next(line for line in out.splitlines() if line.startswith("started "))
    return {part.split(" (pid ")[0]: int(part.split("pid ")[1].rstrip(")"))
            for part in started[len("started "):].split(", ")}


def test_with_restarts_off_a_crashed_service_stops_the_run_with_its_log(tmp_path):
    process, _ = _launch(tmp_path, ["run.max_wall_s=120", "run.restart_limit=0"])
    lines = _wait_for_progress(process, collecting=True)
    pids = _service_pids("".join(lines))
    os.kill(pids["collector-1"], signal.SIGKILL)
    out, _ = process.communicate(timeout=60)
    out = "".join(lines) + out
    assert process.returncode == 1, out
    assert "collector-1 failed (status -9); run.restart_limit is 0 (no restarts); its last log lines" in out
    assert "collector[collector-1] INFO" in out  # the tail of its log
    time.sleep(0.5)
    assert not any(alive(pid) for pid in pids.values())


def test_an_env_step_budget_ends_the_run_after_evaluating_its_final_weights(tmp_path):
    """run.max_env_steps: the launcher stops the run once the collectors have made that many env steps."""
    endpoint = free_tcp_endpoint()
    result = subprocess.run(launch_command(endpoint, tmp_path / "runs", "run.name=budget", "run.max_env_steps=2000",
                                           "run.max_wall_s=240", "run.progress_interval_s=2", "run.goal_return=1000"),
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "stopping: run.max_env_steps = 2,000 reached" in result.stdout
    summary = json.loads(next(tmp_path.glob("runs/*/summary.json")).read_text())
    assert 2000 <= summary["env_steps"] < 2000 + 4000  # at most a few segments of the collectors' 16 envs on
    last = last_metrics(next(tmp_path.glob("runs/*")))
    assert "eval_return_mean" in last["evaluator"]


def test_the_evaluator_turns_to_the_final_weights_when_the_launcher_asks(router, tmp_path):
    """Control evaluate-final (sent by the launcher once the learner has stopped): an evaluator in a round on older
    weights drops it, and one waiting out evaluator.min_interval_s stops waiting, to evaluate the final weights."""
    endpoint, run, bus = router
    evaluators = {"in-a-round": ["evaluator.episodes=16", "evaluator.num_simulations=3000"],  # minutes a round
                  "waiting": ["evaluator.episodes=2", "evaluator.min_interval_s=600"]}
    procs = {}
    for ident, extra in evaluators.items():
        (tmp_path / ident).mkdir()
        config_path = quick_config_file(tmp_path / ident, run, endpoint, extra)
        procs[ident] = start_service("evaluator", config_path, ident, tmp_path)
    config = load_config(config_path)
    params = export_params(make_model(env_spec(config.env), config, seed=0))
    watcher = MetricsWatcher(bus)
    weights = bus.publisher(topics.WEIGHTS, reliable=True)
    control = bus.publisher(topics.CONTROL, reliable=True)
    try:
        # weights v0 until both are at work on them: one in its long round, the other done and waiting
        deadline = time.monotonic() + 90
        while not watcher.wait(lambda m: "in-a-round" in m and m.get("waiting", {}).get("model_version") == 0, 0.5):
            assert time.monotonic() < deadline and all(p.poll() is None for p in procs.values()), watcher.latest
            weights.put(Weights(sender="learner", version=0, learner_step=0, params=params).to_bytes())
        weights.put(Weights(sender="learner", version=1, learner_step=10, params=params).to_bytes())
        # newer weights alone change neither
        assert not watcher.wait(lambda m: m["waiting"]["model_version"] == 1, 3)
        control.put(Control(sender="launcher", command="evaluate-final", service="evaluator").to_bytes())
        assert watcher.wait(lambda m: m["waiting"]["model_version"] == 1 and m["waiting"]["eval_rounds"] == 2, 30), \
            watcher.latest["waiting"]
        log = tmp_path / "in-a-round.log"
        deadline = time.monotonic() + 30
        while "dropped the round of weights v0 for the final weights" not in log.read_text():
            assert time.monotonic() < deadline, log.read_text()[-2000:]
            time.sleep(0.2)
        assert "eval_return_mean" not in watcher.latest["in-a-round"]  # its round of v0 never finished
        assert watcher.latest["waiting"]["eval_round_s"] > 0  # how long the launcher waits for a final round
    finally:
        codes = {ident: stop(p) for ident, p in procs.items()}
    assert codes == {"in-a-round": 0, "waiting": 0}, codes


def test_the_final_evaluation_waits_twice_the_longest_round_when_that_is_longer_than_the_config_says():
    progress = Progress(started=time.monotonic(), steps=EnvSteps())
    assert progress.final_eval_wait_s(60.0) == 60.0  # no round yet: the config's wait
    for round_s in (20.0, 45.0, 10.0):
        progress.update(Metrics(sender="evaluator", service="evaluator", host="h",
                                values={"eval_return_mean": 1.0, "model_version": 3, "eval_round_s": round_s}))
    assert progress.eval_version == 3 and progress.eval_round_s == 45.0  # the longest, not the last
    assert progress.final_eval_wait_s(60.0) == 90.0
    assert progress.final_eval_wait_s(300.0) == 300.0


@pytest.mark.parametrize("search", ["alphazero", "sampled_alphazero"])
def test_alphazero_self_play_on_a_board_game_end_to_end(tmp_path, search):
    """One network plays both sides of TicTacToe through the collectors; the evaluator plays a fixed opponent
    half the games as each side and rates the agent on a ladder."""
    endpoint = free_tcp_endpoint()
    overrides = [f"bus.router={endpoint}", f"run.runs_dir={tmp_path / 'runs'}", f"algorithm.search={search}",
                 "algorithm.num_sampled_actions=4", "learner.max_steps=60", "learner.batch_size=64",
                 "learner.publish_interval=20", "arranger.min_size=200", "evaluator.episodes=10",
                 "evaluator.opponent=random", "evaluator.ladder=[random, lookahead]", "evaluator.ladder_games=4",
                 "run.goal_return=2", "run.max_wall_s=240", "run.progress_interval_s=2"]
    result = subprocess.run([sys.executable, "-m", "zenzero.cli", "launch", "configs/tictactoe_alphazero.yaml",
                             *[f"--set={o}" for o in overrides]], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "stopping: learner finished" in result.stdout
    run_dir = next(tmp_path.glob("runs/*"))
    last = last_metrics(run_dir)
    assert last["learner"]["learner_step"] >= 60 and "reward_loss" not in last["learner"]
    evaluator = last["evaluator"]
    assert evaluator["eval_episodes"] == 10 and -1 <= evaluator["eval_return_mean"] <= 1
    first = [evaluator[f"eval_first_{name}_rate"] for name in ("win", "draw", "loss")]
    assert sum(first) == pytest.approx(1.0)
    assert {"eval_elo", "eval_score_vs_random", "eval_score_vs_lookahead"} <= evaluator.keys()
    assert "ladder rated from its round robin: random 0, lookahead" in (run_dir / "logs" / "evaluator.log").read_text()


@pytest.mark.parametrize("bins", [0, 11])
def test_sampled_efficientzero_on_continuous_actions_end_to_end(tmp_path, bins):
    """Pendulum: the collectors search K sampled actions (Gaussian, or 11 bins), segments carry them, the
    learner trains the policy on them with the value prefix and the consistency loss."""
    last = short_run(tmp_path, "configs/pendulum_sampled_efficientzero.yaml", f"env.action_bins={bins}",
                     "algorithm.num_simulations=10", "algorithm.num_sampled_actions=5")
    learner = last["learner"]
    assert learner["learner_step"] >= 40
    assert {"policy_loss", "value_prefix_loss", "consistency_loss", "policy_entropy_loss"} <= learner.keys()
    assert -2000 < last["evaluator"]["eval_return_mean"] <= 0  # Pendulum's rewards are in [-16.3, 0]


def test_stochastic_muzero_on_2048_end_to_end(tmp_path):
    """The collectors search with afterstates and chance nodes, segments carry 2048's chance outcomes, the
    learner trains the chance encoder, the afterstates and the commitment (learned codes: the config ships
    with the env's own, which need no encoder)."""
    last = short_run(tmp_path, "configs/game2048_stochastic_muzero.yaml", "algorithm.num_simulations=10",
                     "algorithm.hidden_size=64", "algorithm.latent_size=32", "algorithm.true_chance_codes=false")
    assert last["learner"]["learner_step"] >= 40
    assert {"chance_loss", "afterstate_value_loss", "commitment_loss", "reward_loss"} <= last["learner"].keys()
    assert last["evaluator"]["eval_return_mean"] > 0  # 2048's score: the merged tiles


def test_minigrid_with_rnd_and_epsilon_greedy_end_to_end(tmp_path):
    """MiniGrid's one-hot views travel as uint8 planes; the arranger sends the observations after each counted
    action and the targets' coefficients, the learner adds RND's intrinsic rewards and trains its predictor;
    the collectors explore epsilon-greedily on the paper's temperature schedule; the MiniGrid configs train
    MuZero with SSL, so the batches carry the unroll's observations too."""
    last = short_run(tmp_path, "configs/minigrid/empty8x8_intrinsic.yaml", "algorithm.num_simulations=8",
                     "algorithm.epsilon=0.1", "algorithm.hidden_size=32", "algorithm.rnd_hidden_size=32")
    learner = last["learner"]
    assert learner["learner_step"] >= 40
    assert {"rnd_loss", "intrinsic_reward_mean", "intrinsic_return", "consistency_loss"} <= learner.keys()
    assert 0 < learner["intrinsic_reward_mean"] <= 1 / 300
    assert last["collector-0"]["epsilon"] == 0.1 and last["collector-0"]["temperature"] == 1.0
    assert 0 <= last["evaluator"]["eval_return_mean"] <= 1
