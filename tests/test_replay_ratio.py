"""The replay ratio is kept by the real arranger over the bus, whether the collectors or the learner are
the faster side (simulated peers of `zenzero.testing.peers`)."""

from __future__ import annotations

import pytest
from conftest import CARTPOLE

from zenzero.testing.peers import limiter_regime

RATIO, SEGMENT, BATCH, MIN_SIZE = 16.0, 50, 256, 500
BALANCED = 20 * BATCH / RATIO  # positions/s that 20 batches/s of 256 sample at the ratio


@pytest.mark.parametrize("name, collector_rate, learner_rate", [
    ("collectors ~10x faster", 10 * BALANCED / SEGMENT, 20),
    ("learner ~10x faster", BALANCED / SEGMENT, 200),
])
def test_the_measured_replay_ratio_stays_inside_its_band(name, collector_rate, learner_rate, tmp_path):
    seen = limiter_regime(CARTPOLE, RATIO, collector_rate=collector_rate, learner_rate=learner_rate, seconds=8,
                          log_dir=tmp_path, segment=SEGMENT, batch=BATCH, min_size=MIN_SIZE, name=f"ratio-{name[:4]}")
    assert seen.errors(), f"{name}: sampling never started ({len(seen.states)} limiter states)"
    assert seen.inside(SEGMENT, BATCH), (name, min(seen.errors()), max(seen.errors()), seen.limiter)
    assert seen.measured == pytest.approx(RATIO, rel=0.15), (name, seen.measured)
    last = seen.states[-1]
    assert last.replay_ratio == RATIO and last.ratio == pytest.approx(seen.measured, rel=0.05)
