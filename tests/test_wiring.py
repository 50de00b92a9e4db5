"""The same service code wired two ways: as threads of one process over one loopback session, on a fake
model and a fake env, and as processes on the real model and CartPole."""

from __future__ import annotations

import os
import time

import pytest
from conftest import CARTPOLE, QUICK, MetricsWatcher, quick_config_file, start_service, stop

from zenzero.config import load_config
from zenzero.local import LocalRun
from zenzero.replay.rate_limiter import build_limiter

FAKES = ["env.id=zenzero.testing.fakes:FakeEnv", "algorithm.network=zenzero.testing.fakes:FakeNetwork",
         "algorithm.value_support_size=5", "algorithm.reward_support_size=2", "collector.segment_length=8",
         "arranger.min_size=32", "evaluator.episodes=2", "evaluator.metrics_interval_s=0.5"]


def _trained(m: dict) -> bool:
    """A run that went round: collected, stored, served, trained, published, evaluated."""
    return (m.get("collector", {}).get("env_steps", 0) > 0 and m.get("collector", {}).get("model_version", 0) > 0
            and m.get("arranger", {}).get("batches_served", 0) > 0 and m.get("learner", {}).get("learner_step", 0) >= 20
            and m.get("evaluator", {}).get("eval_rounds", 0) >= 1)


def test_the_services_run_as_threads_of_one_process_on_a_fake_model_and_env():
    config = load_config(CARTPOLE, [*QUICK, *FAKES, f"run.name=local-{os.getpid()}-{time.monotonic_ns() % 10**6}"])
    with LocalRun(config) as run:
        assert run.wait(_trained, timeout=90), (run.metrics, run.errors)
        assert set(run.metrics) == {"arranger", "learner", "collector", "evaluator"}
        assert "dropped/segment" not in run.metrics["arranger"]  # the fake env's segments validate
    assert run.errors == {} and run.exit_codes == {name: 0 for name in run.threads}, (run.exit_codes, run.errors)


def test_the_same_services_run_as_processes_on_the_real_model(router, tmp_path):
    endpoint, run, bus = router
    config = quick_config_file(tmp_path, run, endpoint, ["evaluator.metrics_interval_s=0.5"])
    watcher = MetricsWatcher(bus)
    procs = {name: start_service(name, config, name, tmp_path)
             for name in ("arranger", "learner", "collector", "evaluator")}
    try:
        assert watcher.wait(_trained, 120), watcher.latest
    finally:
        codes = {name: stop(p) for name, p in procs.items()}
    assert all(code == 0 for code in codes.values()), codes


def test_the_sample_efficient_config_trains_with_its_consistency_loss_at_its_replay_ratio():
    """configs/cartpole_muzero_efficient.yaml, shrunk as the quick runs are but with its own replay ratio and
    loss: the learner trains on the consistency term, and the limiter holds the ratio it sets."""
    efficient = CARTPOLE.with_name("cartpole_muzero_efficient.yaml")
    config = load_config(efficient, [*QUICK, f"run.name=efficient-{os.getpid()}-{time.monotonic_ns() % 10**6}"])
    assert config.arranger.replay_ratio == 256 and config.algorithm.consistency_loss_weight == 2

    def trained(m: dict) -> bool:
        return _trained(m) and m["learner"].get("learner_step", 0) >= 60 and "consistency_loss" in m["learner"]

    with LocalRun(config) as run:
        assert run.wait(trained, timeout=120), (run.metrics, run.errors)
        limiter = {k[len("limiter/"):]: v for k, v in run.metrics["arranger"].items() if k.startswith("limiter/")}
    assert run.errors == {}, run.errors
    assert limiter["replay_ratio"] == 256
    # the collectors stopped where the band ends: inserts * 256 - samples within Reverb's band (at the start of a
    # run the band is wide against its few samples; test_replay_ratio measures the ratio over longer runs)
    band = build_limiter(config)
    assert band.min_diff <= limiter["inserts"] * 256 - limiter["samples"] <= band.max_diff, (limiter, band)


@pytest.mark.parametrize("name, term", [("cartpole_efficientzero.yaml", "value_prefix_loss"),
                                        ("cartpole_gumbel_muzero.yaml", "policy_loss")])
def test_the_family_configs_run_round_their_services(name, term):
    """EfficientZero (value prefix in the search, the arranger's targets and the learner) and Gumbel MuZero
    at few simulations, from their configs shrunk as the quick runs are."""
    run_name = f"run.name=family-{os.getpid()}-{time.monotonic_ns() % 10**6}"
    config = load_config(CARTPOLE.with_name(name), [*QUICK, run_name])

    def trained(m: dict) -> bool:
        return _trained(m) and term in m["learner"]

    with LocalRun(config) as run:
        assert run.wait(trained, timeout=120), (run.metrics, run.errors)
    assert run.errors == {}, run.errors


@pytest.mark.parametrize("name, extra", [
    ("minatar/breakout_efficientzero.yaml", ["collector.segment_length=50", "arranger.capacity=5000"]),
    ("atari/pong_efficientzero.yaml", ["algorithm.channels=16", "collector.segment_length=50", "arranger.capacity=5000",
                                       "algorithm.lstm_hidden_size=32", "algorithm.projection_size=32"]),
])
def test_the_image_configs_train_on_real_frames(name, extra):
    """MinAtar and Atari (real ALE frames, uint8 on the bus) through the conv network with EfficientZero's
    value prefix, consistency loss and (Atari) augmentation; shrunk, and without waiting for an evaluation
    (an Atari game is thousands of steps)."""
    run_name = f"run.name=images-{os.getpid()}-{time.monotonic_ns() % 10**6}"
    config = load_config(CARTPOLE.parent / name, [*QUICK, *extra, "arranger.replay_ratio=0", run_name])

    def trained(m: dict) -> bool:
        learner = m.get("learner", {})
        return learner.get("learner_step", 0) >= 10 and "value_prefix_loss" in learner and "consistency_loss" in learner

    with LocalRun(config) as run:
        assert run.wait(trained, timeout=150), (run.metrics, run.errors)
        assert "dropped/segment" not in run.metrics["arranger"]
    assert run.errors == {}, run.errors
