"""Environments that fail: one that raises, returns NaN, or hangs past the collector's step timeout is reset
and its episode dropped; the other environments and the collector go on."""

from __future__ import annotations

import numpy as np
from conftest import CARTPOLE, last_metrics, launch_command

from zenzero.acting.segments import SegmentBuilder
from zenzero.algorithms import data_spec
from zenzero.bus.session import free_tcp_endpoint
from zenzero.config import EnvConfig, load_config
from zenzero.envs.batch import EnvBatch
from zenzero.envs.factory import env_spec
from zenzero.testing.fakes import UniformModel  # noqa: F401  (the fakes module must import cleanly)

FLAKY = "zenzero.testing.fakes:FlakyCartPole"


def _run(kwargs: dict, steps: int, timeout_s: float = 0.0):
    config = EnvConfig(id=FLAKY, kwargs=kwargs)
    envs = EnvBatch.make(config, 3, seed=0, step_timeout_s=timeout_s)
    run_config = load_config(CARTPOLE, [f"env.id={FLAKY}"])
    spec = data_spec(env_spec(config), run_config)
    builder = SegmentBuilder("c", spec, len(envs), segment_length=10, tail=2)
    segments, broken, rng = [], 0, np.random.default_rng(0)
    from zenzero.acting.policies import Decision

    for _ in range(steps):
        rows = envs.active
        observed = envs.observe(rows)
        actions = rng.integers(0, 2, len(rows))
        decision = Decision(actions=actions, policy=np.full((len(rows), 2), 0.5, np.float32),
                            root_values=np.zeros(len(rows), np.float32))
        step = envs.step(actions, rows)
        broken += int(step.broken.sum())
        segments += builder.add(observed, decision, step, 0, np.zeros(len(rows), np.float32))
    return envs, builder, segments, broken


def test_an_env_that_raises_or_returns_nan_is_reset_and_its_episode_dropped():
    envs, builder, segments, broken = _run({"raise_every": 7, "nan_every": 11}, steps=60)
    assert broken > 0 and envs.failed == broken
    assert any("RuntimeError: FlakyCartPole" in f for f in envs.failures)
    assert any("NaN" in f for f in envs.failures)
    assert builder.dropped_steps > 0
    for s in segments:  # what was sent is whole and valid: no step of a failed episode in it
        assert np.isfinite(s.obs).all()
        s.validate()


def test_a_step_past_the_timeout_fails_like_one_that_raises():
    envs, _, _, broken = _run({"hang_every": 5, "hang_s": 5.0}, steps=8, timeout_s=0.2)
    assert broken > 0 and any("EnvTimeout" in f and "0.2 s" in f for f in envs.failures)


def test_a_collector_with_flaky_envs_goes_on(tmp_path):
    import subprocess

    command = launch_command(free_tcp_endpoint(), tmp_path / "runs", f"env.id={FLAKY}",
                             "env.kwargs={raise_every: 97, nan_every: 131}", "run.collectors=1",
                             "learner.max_steps=40", "run.goal_return=1000", "run.max_wall_s=200",
                             "run.final_eval_timeout_s=0")
    out = subprocess.run(command, capture_output=True, text=True, timeout=240)
    assert out.returncode == 0 and "stopping: learner finished" in out.stdout, out.stdout[-3000:] + out.stderr[-3000:]
    assert "restart" not in out.stdout  # the collector never died of its envs
    run_dir = next((tmp_path / "runs").glob("*"))
    collector = last_metrics(run_dir)["collector-0"]
    assert collector["env_failures"] > 0 and collector["env_steps_dropped"] > 0
    log = (run_dir / "logs" / "collector-0.log").read_text()
    assert "its episode is dropped and the env reset" in log
