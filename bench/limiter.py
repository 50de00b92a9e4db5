"""Samples per insert under the limiter, with collectors about 10x faster than the learner and with the
learner about 10x faster than the collectors: the real arranger over the real bus, simulated peers.

    python bench/limiter.py [--seconds 20] [--spi 16]

Prints, per regime, the measured samples per insert after the minimum size, and whether the limiter's
error (inserts * spi - samples) stayed inside its band all along.
"""

from __future__ import annotations

import argparse
import tempfile
import threading
import time
from pathlib import Path

import zenoh
from simulated import Collector, Learner, start_arranger

from zenzero.bus import topics
from zenzero.bus.messages import LimiterState, decode_message
from zenzero.bus.session import Bus, free_tcp_endpoint
from zenzero.config import load_config
from zenzero.replay.rate_limiter import build_limiter

ROOT = Path(__file__).resolve().parent.parent
SEGMENT, BATCH, MIN_SIZE = 50, 256, 2000


def regime(name: str, spi: float, collector_rate: float, learner_rate: float, seconds: float) -> None:
    endpoint = free_tcp_endpoint()
    overrides = [f"arranger.samples_per_insert={spi}", f"arranger.min_size={MIN_SIZE}", "arranger.capacity=200000",
                 f"collector.segment_length={SEGMENT}", f"learner.batch_size={BATCH}", f"bus.router={endpoint}",
                 "run.name=bench-limiter", "arranger.limiter_interval_s=0.1"]
    limiter = build_limiter(load_config(ROOT / "configs" / "cartpole_muzero.yaml", overrides))
    router = Bus.open("bench-limiter", "router", listen=[endpoint])
    stop = threading.Event()
    with tempfile.TemporaryDirectory() as tmp:
        arranger = start_arranger(ROOT / "configs" / "cartpole_muzero.yaml", endpoint, overrides,
                                  Path(tmp) / "arranger.log")
        states = []
        sub = router.session.declare_subscriber(router.key(topics.LIMITER), zenoh.handlers.FifoChannel(100_000))
        peers = Bus.open("bench-limiter", "client", connect=[endpoint])
        try:
            while not router.members("arranger", timeout=0.5):
                time.sleep(0.2)
            collectors = [Collector(peers, f"sim-{i}", SEGMENT, (4,), 2, collector_rate / 2, stop) for i in range(2)]
            learner = Learner(peers, BATCH, learner_rate, stop)
            for t in (*collectors, learner):
                t.start()
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                while (s := sub.try_recv()) is not None:
                    states.append(decode_message(s.payload.to_bytes(), LimiterState))
                time.sleep(0.05)
            stop.set()
            time.sleep(0.5)
        finally:
            peers.close()
            arranger.terminate()
            arranger.wait(timeout=20)
            router.close()
    past = [s for s in states if s.inserts >= MIN_SIZE and s.samples > 0]
    errors = [s.inserts * spi - s.samples for s in past]
    if not errors:
        print(f"{name:<32} sampling never started ({MIN_SIZE:,} inserts needed first): run longer than --seconds")
        return
    low, high = limiter.min_diff - BATCH, limiter.max_diff + SEGMENT * spi
    inside = all(low <= e <= high for e in errors)
    last = states[-1]
    ratio = last.samples / max(last.inserts - MIN_SIZE, 1)
    print(f"{name:<32} inserts {last.inserts:>8,} samples {last.samples:>10,}  samples per insert {ratio:6.2f} "
          f"(configured {spi:g}); error in [{min(errors):,.0f}, {max(errors):,.0f}], band "
          f"[{limiter.min_diff:,.0f}, {limiter.max_diff:,.0f}]: {'inside' if inside else 'OUTSIDE'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--spi", type=float, default=16.0)
    args = parser.parse_args()
    # balanced: spi * inserts/s == samples/s, i.e. collectors at 320 positions/s for 20 batches/s of 256
    balanced_inserts = 20 * BATCH / args.spi
    regime("collectors ~10x faster", args.spi, collector_rate=10 * balanced_inserts / SEGMENT, learner_rate=20,
           seconds=args.seconds)
    regime("learner ~10x faster", args.spi, collector_rate=balanced_inserts / SEGMENT,
           learner_rate=200, seconds=args.seconds)


if __name__ == "__main__":
    main()
