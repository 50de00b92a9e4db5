"""Arranger throughput: the real arranger over the real bus, driven by many simulated collectors and one
simulated learner at the same time, against this machine's learner speed measured in the same run.

    python bench/perf/arranger.py [--seconds 15]

For each observation size it prints inserted transitions per second, batches (256 x 5 unroll steps)
served per second, the learner's steps per second on such batches (Trainer.train_step, CPU: the MLP of
configs/cartpole_muzero.yaml for CartPole, the conv ResNet of configs/atari/pong_muzero.yaml for
Atari-sized frames; the simulated learner asks for the batch extras that learner asks, such as the
bootstrap observations of target-network values), and the ratio of the two. Goal: batches served at
least 3x faster than the learner consumes them.
"""

from __future__ import annotations

import argparse
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import zenoh

from zenzero.algorithms import make_trainer
from zenzero.bus import topics
from zenzero.bus.messages import Metrics, decode_message
from zenzero.bus.session import Bus, free_tcp_endpoint
from zenzero.config import load_config
from zenzero.models.registry import configure_torch
from zenzero.replay.replay import Replay
from zenzero.testing.peers import Collector, Learner, data_spec, segment, start_arranger, wait_for_member

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "cartpole_muzero.yaml"
ATARI = ROOT / "configs" / "atari" / "pong_muzero.yaml"
BATCH = 256


def learner_rate(obs_shape: tuple, seconds: float) -> tuple[float, tuple[str, ...]]:
    """Returns the learner steps per second of the shipped configs' model on batches of this observation
    shape (the CartPole MLP for vectors, the Atari conv network for frames), and the batch extras it asks."""
    configure_torch()
    config = load_config(CONFIG if len(obs_shape) == 1 else ATARI)
    spec = data_spec(obs_shape, 2)
    replay = Replay.of_config(spec, config, np.random.default_rng(0), prioritized=False, capacity=5000)
    for seq in range(8):
        replay.insert(segment("c", 0, seq, 50, obs_shape, 2))
    trainer = make_trainer(spec, config)
    batch = replay.sample(BATCH, 0, "bench", extras=trainer.extras)
    trainer.train_step(batch)
    done, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds or done < 3:
        trainer.train_step(batch)
        done += 1
    return done / (time.perf_counter() - start), trainer.extras


def serve_rate(obs_shape: tuple, collectors: int, steps: int, seconds: float, rate: float,
               extras: tuple[str, ...]) -> tuple[float, float, float]:
    """Returns (inserted transitions/s, batches served/s, MB/s of batches) with everything running at once."""
    endpoint = free_tcp_endpoint()
    overrides = [f"bus.router={endpoint}", "run.name=bench-arranger", "arranger.capacity=20000",
                 "arranger.min_size=1000", f"collector.segment_length={steps}", "arranger.metrics_interval_s=0.5",
                 f"env.id={'CartPole-v0' if obs_shape == (4,) else 'bench_env:Sized'}"]
    router = Bus.open("bench-arranger", "router", listen=[endpoint])
    stop = threading.Event()
    metrics = []
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "arranger.log"
        # the Atari-sized env is bench/perf/bench_env.py: found from any working directory
        arranger = start_arranger(CONFIG, endpoint, overrides, log, import_path=Path(__file__).resolve().parent)
        sub = router.session.declare_subscriber(router.key(topics.METRICS, "arranger", "*"),
                                                zenoh.handlers.FifoChannel(10_000))
        peers = Bus.open("bench-arranger", "client", connect=[endpoint])
        try:
            wait_for_member(router, "arranger", arranger, log)
            sims = [Collector(peers, f"sim-{i}", steps, obs_shape, 2, rate, stop) for i in range(collectors)]
            learner = Learner(peers, BATCH, 0, stop, extras)
            for t in (*sims, learner):
                t.start()
            time.sleep(2.0)  # fill past min_size
            start_batches, start_bytes, start = learner.batches, learner.bytes, time.monotonic()
            time.sleep(seconds)
            elapsed = time.monotonic() - start
            batches, mbytes = learner.batches - start_batches, (learner.bytes - start_bytes) / 1e6
            while (s := sub.try_recv()) is not None:
                metrics.append((time.monotonic(), decode_message(s.payload.to_bytes(), Metrics).values))
            stop.set()
            for t in (*sims, learner):
                t.join(timeout=10)
        finally:
            peers.close()
            arranger.terminate()
            arranger.wait(timeout=20)
            router.close()
    window = [m for t, m in metrics if t >= start - 1]
    inserted = ((window[-1]["inserted_positions"] - window[0]["inserted_positions"]) / max(elapsed, 1e-9)
                if len(window) > 1 else 0.0)
    return inserted, batches / elapsed, mbytes / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=15.0)
    args = parser.parse_args()
    print(f"{'observation':<14} {'inserted/s':>11} {'batches/s':>10} {'MB/s':>7} {'learner steps/s':>16} {'ratio':>6}")
    # 16 collectors, each sending 10x what a real CartPole collector makes (about 200 transitions/s)
    for obs_shape, collectors, steps, rate in (((4,), 16, 200, 10.0), ((4, 96, 96), 4, 20, 2.0)):
        consumed, extras = learner_rate(obs_shape, 5.0)
        inserted, served, mb = serve_rate(obs_shape, collectors, steps, args.seconds, rate, extras)
        label = "x".join(map(str, obs_shape))
        print(f"{label:<14} {inserted:>11,.0f} {served:>10.1f} {mb:>7.0f} {consumed:>16.2f} {served / consumed:>6.1f}")


if __name__ == "__main__":
    main()
