"""Simulated collectors and a simulated learner that talk to a real arranger over the real bus (for the
benches and the limiter's tests), and `limiter_regime`, which measures the replay ratio the arranger keeps."""

from __future__ import annotations

import os
import random
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zenoh

from zenzero.bus import topics
from zenzero.bus.messages import (
    Batch,
    BatchRequest,
    LimiterState,
    Priorities,
    Segment,
    SegmentAck,
    decode_message,
)
from zenzero.bus.session import Bus, free_tcp_endpoint
from zenzero.config import load_config
from zenzero.replay.rate_limiter import SampleToInsertRatio, build_limiter
from zenzero.specs import DataSpec
from zenzero.testing import fakes


def obs_dtype(obs_shape: tuple) -> str:
    """Image-shaped observations are uint8 frames, as Atari's are; vectors float32."""
    return "uint8" if len(obs_shape) == 3 else "float32"


def data_spec(obs_shape: tuple, num_actions: int) -> DataSpec:
    return DataSpec.discrete(obs_shape, num_actions, obs_dtype(obs_shape))


def segment(collector: str, incarnation: int, seq: int, steps: int, obs_shape: tuple, num_actions: int) -> Segment:
    return fakes.segment(data_spec(obs_shape, num_actions), steps, seq=seq, collector=collector,
                         incarnation=incarnation, terminated=False, rng=np.random.default_rng(seq))


class Collector(threading.Thread):
    """Publishes segments (waiting for acks past `max_unacked`, and while the limiter closes inserts),
    at most `rate` segments per second (0: as fast as allowed)."""

    def __init__(self, bus: Bus, name: str, steps: int, obs_shape: tuple, num_actions: int, rate: float,
                 stop: threading.Event, max_unacked: int = 64):
        super().__init__(daemon=True)
        self.bus, self.name_, self.steps = bus, name, steps
        self.rate, self.stop, self.max_unacked = rate, stop, max_unacked
        self.incarnation = random.getrandbits(62)
        # one template, re-encoded with each seq: building random observations is not what is measured
        self.template = segment(name, self.incarnation, 0, steps, obs_shape, num_actions)
        self.sent = 0
        self.acked = -1

    def run(self) -> None:
        pub = self.bus.publisher(topics.SEGMENT, self.name_, reliable=True)
        acks = self.bus.subscriber(topics.SEGMENT_ACK, self.name_, latest=True)
        limiter = self.bus.subscriber(topics.LIMITER, latest=True)
        insert_open, next_time = True, time.monotonic()
        while not self.stop.is_set():
            if (s := acks.try_recv()) is not None:
                ack = decode_message(s.payload.to_bytes(), SegmentAck)
                if ack.incarnation == self.incarnation:
                    self.acked = max(self.acked, ack.seq)
            if (s := limiter.try_recv()) is not None:
                insert_open = decode_message(s.payload.to_bytes(), LimiterState).insert_open
            if self.sent - 1 - self.acked >= self.max_unacked or not insert_open or time.monotonic() < next_time:
                time.sleep(0.001)
                continue
            body = self.template.__dict__ | {"seq": self.sent}
            pub.put(Segment(**body).to_bytes())
            self.sent += 1
            if self.rate:
                next_time += 1.0 / self.rate


class Learner(threading.Thread):
    """Asks for batches one after the other (at most `rate` per second; 0: as fast as served) and sends
    priorities back."""

    def __init__(self, bus: Bus, batch_size: int, rate: float, stop: threading.Event, extras: tuple[str, ...] = ()):
        super().__init__(daemon=True)
        self.bus, self.batch_size, self.rate, self.stop = bus, batch_size, rate, stop
        self.extras = list(extras)  # of BATCH_EXTRAS, as a real learner's loss terms ask
        self.batches = 0
        self.bytes = 0

    def run(self) -> None:
        request = BatchRequest(sender="sim-learner", batch_size=self.batch_size, extras=self.extras).to_bytes()
        priorities = self.bus.publisher(topics.PRIORITIES, reliable=False)
        rng = np.random.default_rng(0)
        next_time = time.monotonic()
        while not self.stop.is_set():
            if self.rate and time.monotonic() < next_time:
                time.sleep(0.001)
                continue
            for reply in self.bus.get(topics.BATCH, payload=request, timeout=5.0):
                if reply.ok is None:
                    continue
                payload = reply.ok.payload.to_bytes()
                batch = decode_message(payload, Batch)
                self.batches += 1
                self.bytes += len(payload)
                priorities.put(Priorities(sender="sim-learner", batch_id=batch.batch_id, positions=batch.positions,
                                          priorities=rng.random(len(batch.positions), dtype=np.float32)).to_bytes())
            if self.rate:
                next_time += 1.0 / self.rate


def start_arranger(config_path: Path, endpoint: str, overrides: list[str], log_path: Path,
                   import_path: Path | None = None) -> subprocess.Popen:
    """Starts the real arranger as its own process (`import_path`: a folder its env's module is found in)."""
    args = [sys.executable, "-m", "zenzero.cli", "arranger", "--config", str(config_path), "--connect", endpoint,
            "--id", "arranger", *[f"--set={o}" for o in overrides]]
    env = None
    if import_path is not None:
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(import_path),
                                                                           os.environ.get("PYTHONPATH")]))}
    return subprocess.Popen(args, stdout=log_path.open("w"), stderr=subprocess.STDOUT, env=env)


def wait_for_member(bus: Bus, service: str, process: subprocess.Popen, log_path: Path, timeout_s: float = 60.0) -> None:
    """Waits until `process` (a `service`) is a member of the run; raises RuntimeError with its log's end if it
    exits or does not join within `timeout_s`: nothing waits for a process that is gone."""
    deadline = time.monotonic() + timeout_s
    while not bus.members(service, timeout=0.5):
        if process.poll() is not None or time.monotonic() > deadline:
            why = f"exited with status {process.returncode}" if process.poll() is not None else \
                f"did not join within {timeout_s:.0f} s"
            tail = "\n".join(Path(log_path).read_text(errors="replace").splitlines()[-15:])
            raise RuntimeError(f"the {service} {why}; the end of its log ({log_path}):\n{tail}")
        time.sleep(0.2)


@dataclass(frozen=True)
class Regime:
    """What `limiter_regime` saw: every limiter state the arranger published, and the limiter it runs."""

    states: list[LimiterState]
    limiter: SampleToInsertRatio
    min_size: int

    def errors(self) -> list[float]:
        """Returns the limiter's error (inserts * ratio - samples) of each state past min_size."""
        ratio = self.limiter.samples_per_insert
        return [s.inserts * ratio - s.samples for s in self.states if s.inserts >= self.min_size and s.samples > 0]

    def inside(self, segment: int, batch: int) -> bool:
        """Returns whether every error stayed inside the band, give or take one segment and one batch (a
        state is published after the insert or sample that moved it)."""
        low = self.limiter.min_diff - batch
        high = self.limiter.max_diff + segment * self.limiter.samples_per_insert
        errors = self.errors()
        return bool(errors) and all(low <= e <= high for e in errors)

    @property
    def measured(self) -> float:
        """Returns the replay ratio measured over the run (sampled positions per position past min_size)."""
        last = self.states[-1]
        return last.samples / max(last.inserts - self.min_size, 1)


def limiter_regime(config_path: Path, ratio: float, *, collector_rate: float, learner_rate: float, seconds: float,
                   log_dir: Path, segment: int = 50, batch: int = 256, min_size: int = 2000, collectors: int = 2,
                   name: str = "limiter-regime") -> Regime:
    """Runs the real arranger at `ratio` with simulated collectors (segments of `segment` positions,
    `collector_rate` segments/s in all) and a simulated learner (`learner_rate` batches/s of `batch`) for
    `seconds`; returns the limiter states it published."""
    endpoint = free_tcp_endpoint()
    overrides = [f"arranger.replay_ratio={ratio}", f"arranger.min_size={min_size}", "arranger.capacity=200000",
                 f"collector.segment_length={segment}", f"learner.batch_size={batch}", f"bus.router={endpoint}",
                 f"run.name={name}", "arranger.limiter_interval_s=0.1"]
    limiter = build_limiter(load_config(config_path, overrides))
    router = Bus.open(name, "router", listen=[endpoint])
    stop = threading.Event()
    states: list[LimiterState] = []
    arranger = start_arranger(config_path, endpoint, overrides, Path(log_dir) / "arranger.log")
    sub = router.session.declare_subscriber(router.key(topics.LIMITER), zenoh.handlers.FifoChannel(100_000))
    peers = Bus.open(name, "client", connect=[endpoint])
    try:
        wait_for_member(router, "arranger", arranger, Path(log_dir) / "arranger.log")
        threads = [Collector(peers, f"sim-{i}", segment, (4,), 2, collector_rate / collectors, stop)
                   for i in range(collectors)]
        threads.append(Learner(peers, batch, learner_rate, stop))
        for t in threads:
            t.start()
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            while (s := sub.try_recv()) is not None:
                states.append(decode_message(s.payload.to_bytes(), LimiterState))
            time.sleep(0.05)
        stop.set()
        for t in threads:
            t.join(timeout=10)
    finally:
        peers.close()
        arranger.terminate()
        arranger.wait(timeout=20)
        router.close()
    return Regime(states, limiter, min_size)
