"""The replay ratio under the limiter, with collectors about 10x faster than the learner and with the
learner about 10x faster than the collectors: the real arranger over the real bus, simulated peers.

    python bench/perf/limiter.py [--seconds 20] [--ratio 16]

Prints, per regime, the measured replay ratio (sampled positions per inserted one) after the minimum size,
and whether the limiter's error (inserts * ratio - samples) stayed inside its band all along.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from zenzero.testing.peers import limiter_regime

ROOT = Path(__file__).resolve().parents[2]
SEGMENT, BATCH, MIN_SIZE = 50, 256, 2000


def regime(name: str, ratio: float, collector_rate: float, learner_rate: float, seconds: float) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        seen = limiter_regime(ROOT / "configs" / "cartpole_muzero.yaml", ratio, collector_rate=collector_rate,
                              learner_rate=learner_rate, seconds=seconds, log_dir=Path(tmp), segment=SEGMENT,
                              batch=BATCH, min_size=MIN_SIZE, name="bench-limiter")
    errors, limiter = seen.errors(), seen.limiter
    if not errors:
        print(f"{name:<32} sampling never started ({MIN_SIZE:,} inserts needed first): run longer than --seconds")
        return
    last = seen.states[-1]
    print(f"{name:<32} inserts {last.inserts:>8,} samples {last.samples:>10,}  replay ratio {seen.measured:6.2f} "
          f"(configured {ratio:g}); error in [{min(errors):,.0f}, {max(errors):,.0f}], band "
          f"[{limiter.min_diff:,.0f}, {limiter.max_diff:,.0f}]: "
          f"{'inside' if seen.inside(SEGMENT, BATCH) else 'OUTSIDE'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--ratio", type=float, default=16.0, help="arranger.replay_ratio")
    args = parser.parse_args()
    # balanced: ratio * inserts/s == samples/s, i.e. collectors at 320 positions/s for 20 batches/s of 256
    balanced_inserts = 20 * BATCH / args.ratio
    regime("collectors ~10x faster", args.ratio, collector_rate=10 * balanced_inserts / SEGMENT, learner_rate=20,
           seconds=args.seconds)
    regime("learner ~10x faster", args.ratio, collector_rate=balanced_inserts / SEGMENT,
           learner_rate=200, seconds=args.seconds)


if __name__ == "__main__":
    main()
