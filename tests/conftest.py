"""Shared fixtures: a zenoh router on a free loopback port, and small configs for quick runs."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import zenoh

from zenzero.bus import topics
from zenzero.bus.messages import Metrics, decode_message
from zenzero.bus.session import Bus, free_tcp_endpoint
from zenzero.config import load_config

ROOT = Path(__file__).resolve().parent.parent
CARTPOLE = ROOT / "configs" / "cartpole_muzero.yaml"

# A run small enough for two cores and seconds of CI time.
QUICK = [
    "algorithm.num_simulations=8", "algorithm.hidden_size=32", "algorithm.latent_size=16",
    "collector.num_envs=4", "arranger.min_size=64", "learner.batch_size=32",
    "learner.publish_interval=5", "learner.checkpoint_interval=20", "evaluator.episodes=3",
    "collector.metrics_interval_s=0.5", "arranger.metrics_interval_s=0.5", "learner.metrics_interval_s=0.5",
    "bus.connect_timeout_s=20",
]


@pytest.fixture(autouse=True)
def _torch_as_found():
    """Services running in the test process (LocalRun's threads, configure_torch) set torch's process-wide
    state: one thread and denormals flushed to zero. Put it back after each test, so that later tests (and
    hypothesis, which refuses to run with denormals flushed) see the process as it started."""
    threads = torch.get_num_threads()
    yield
    torch.set_flush_denormal(False)
    torch.set_num_threads(threads)


@pytest.fixture
def router():
    """Yields (endpoint, run name, router Bus) of a router started in this test process."""
    endpoint = free_tcp_endpoint()
    run = f"test-{os.getpid()}-{time.monotonic_ns() % 1_000_000}"
    bus = Bus.open(run, "router", listen=[endpoint])
    try:
        yield endpoint, run, bus
    finally:
        bus.close()


def quick_config_file(tmp_path: Path, run: str, endpoint: str, extra: list[str] = ()) -> Path:
    """Writes the quick CartPole config for a run on `endpoint` and returns its path."""
    import dataclasses

    import yaml

    config = load_config(CARTPOLE, [*QUICK, f"run.name={run}", f"bus.router={endpoint}", *extra])
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(dataclasses.asdict(config)))
    return path


def launch_command(endpoint: str, runs_dir: Path, *extra: str) -> list[str]:
    """Returns the `zenzero launch` command of a quick CartPole run on `endpoint`, writing under runs_dir."""
    items = [*QUICK, f"bus.router={endpoint}", f"run.runs_dir={runs_dir}", *extra]
    return [sys.executable, "-m", "zenzero.cli", "launch", str(CARTPOLE), *[f"--set={item}" for item in items]]


def last_metrics(run_dir: Path) -> dict[str, dict]:
    """Returns each sender's latest values, merged over its messages, from a run's metrics.jsonl."""
    import json

    last: dict[str, dict] = {}
    for line in (run_dir / "metrics.jsonl").read_text().splitlines():
        record = json.loads(line)
        last[record["id"]] = {**last.get(record["id"], {}), **record}
    return last


def start_service(service: str, config_path: Path, ident: str, log_dir: Path, *args: str) -> subprocess.Popen:
    """Starts `zenzero <service>` as its own process, logging to log_dir/<ident>.log."""
    log = (log_dir / f"{ident}.log").open("w")
    return subprocess.Popen([sys.executable, "-m", "zenzero.cli", service, "--config", str(config_path),
                             "--id", ident, *args], stdout=log, stderr=subprocess.STDOUT)


def stop(process: subprocess.Popen, timeout: float = 15.0) -> int:
    """Asks a service to stop with SIGTERM and returns its exit status."""
    if process.poll() is None:
        process.terminate()
    try:
        return process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        return process.wait()


def alive(pid: int) -> bool:
    """Whether a process of this machine is running (a zombie, exited but not yet reaped, is not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (OSError, IndexError):
        return False


class MetricsWatcher:
    """Keeps the latest metrics values of every sender of a run."""

    def __init__(self, bus: Bus):
        self.sub = bus.session.declare_subscriber(bus.key(topics.METRICS, "**"), zenoh.handlers.FifoChannel(10_000))
        self.latest: dict[str, dict] = {}

    def poll(self) -> None:
        while (sample := self.sub.try_recv()) is not None:
            m = decode_message(sample.payload.to_bytes(), Metrics)
            self.latest[m.sender] = {**self.latest.get(m.sender, {}), **m.values}

    def wait(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.poll()
            if predicate(self.latest):
                return True
            time.sleep(0.1)
        return False


def short_launch(tmp_path: Path, config: str, *overrides: str) -> Path:
    """Launches `config` for a short run (a few learner steps of small batches) to the learner's end; returns
    its run directory."""
    settings = [f"bus.router={free_tcp_endpoint()}", f"run.runs_dir={tmp_path / 'runs'}", "learner.max_steps=40",
                "learner.batch_size=32", "learner.publish_interval=20", "arranger.min_size=400",
                "evaluator.episodes=2", "run.max_wall_s=240", "run.progress_interval_s=2", *overrides]
    result = subprocess.run([sys.executable, "-m", "zenzero.cli", "launch", config, *[f"--set={o}" for o in settings]],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "stopping: learner finished" in result.stdout
    return next(tmp_path.glob("runs/*"))


def short_run(tmp_path: Path, config: str, *overrides: str) -> dict:
    """Launches `config` as `short_launch` does; returns the last metrics of every service."""
    return last_metrics(short_launch(tmp_path, config, *overrides))
