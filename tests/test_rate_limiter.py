"""The limiter against Reverb's SampleToInsertRatio rules, on generated sequences of inserts and samples."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zenzero.replay.rate_limiter import LimiterError, SampleToInsertRatio, smallest_error_buffer


def reverb_can_insert(inserts, samples, size, n, spi, min_size, min_diff, max_diff):
    # Reverb: inserts that keep the table at or below min_size_to_sample are always allowed
    return size + n <= min_size or (inserts + n) * spi - samples <= max_diff


def reverb_can_sample(inserts, samples, size, n, spi, min_size, min_diff, max_diff):
    return size >= min_size and inserts * spi - samples - n >= min_diff


operations = st.lists(st.tuples(st.sampled_from(["insert", "sample"]), st.integers(1, 300)), max_size=300)


@settings(max_examples=300, deadline=None)
@given(spi=st.floats(0.1, 64.0), min_size=st.integers(1, 2000), extra=st.floats(0.0, 5000.0), ops=operations)
def test_decisions_follow_reverb(spi, min_size, extra, ops):
    max_insert, max_sample = 200, 256
    buffer = smallest_error_buffer(spi, max_insert, max_sample) + extra
    limiter = SampleToInsertRatio.build(spi, min_size, buffer, max_insert=max_insert, max_sample=max_sample)
    assert (limiter.min_diff, limiter.max_diff) == (spi * min_size - buffer, spi * min_size + buffer)
    size = 0
    for op, n in ops:
        args = (limiter.inserts, limiter.samples, size, n, spi, min_size, limiter.min_diff, limiter.max_diff)
        if op == "insert":
            n = min(n, max_insert)
            args = (*args[:3], n, *args[4:])
            allowed = limiter.can_insert(n, size)
            assert allowed == reverb_can_insert(*args)
            if allowed:
                limiter.insert(n)
                size += n
        else:
            n = min(n, max_sample)
            args = (*args[:3], n, *args[4:])
            allowed = limiter.can_sample(n, size)
            assert allowed == reverb_can_sample(*args)
            if allowed:
                limiter.sample(n)
        # never outside the band once sampling has started
        if limiter.samples:
            assert limiter.error >= limiter.min_diff - 1e-9


@settings(max_examples=200, deadline=None)
@given(spi=st.floats(0.5, 32.0), min_size=st.integers(1, 1000), seed=st.integers(0, 10**6))
def test_the_band_admitted_by_build_never_deadlocks(spi, min_size, seed):
    """Whatever the order of arrivals, either an insert of a full segment or a full batch can proceed."""
    import random

    rng = random.Random(seed)
    limiter = SampleToInsertRatio.build(spi, min_size, smallest_error_buffer(spi, 200, 256), max_insert=200,
                                        max_sample=256)
    size = 0
    for _ in range(400):
        can_i, can_s = limiter.can_insert(200, size), limiter.can_sample(256, size)
        assert can_i or can_s
        if can_s and (not can_i or rng.random() < 0.5):
            limiter.sample(256)
        else:
            limiter.insert(200)
            size += 200


@pytest.mark.parametrize("spi, buffer, message", [
    (4.0, 100.0, "error_buffer 100 is too small: with segments of up to 200 positions at 4 samples per insert"),
    (0.0, 100.0, "samples_per_insert"),
])
def test_settings_that_could_deadlock_are_refused_with_a_reason(spi, buffer, message):
    with pytest.raises(LimiterError, match=message):
        SampleToInsertRatio.build(spi, 1000, buffer, max_insert=200, max_sample=256)


def test_a_config_that_could_deadlock_is_refused_at_start_with_exit_2():
    import subprocess
    import sys

    from conftest import CARTPOLE

    result = subprocess.run([sys.executable, "-m", "zenzero.cli", "arranger", "--config", str(CARTPOLE),
                             "--set", "arranger.replay_ratio=8", "--set", "arranger.error_buffer=10"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "config error: arranger.error_buffer: error_buffer 10 is too small" in result.stderr
    assert "could block each other for ever" in result.stderr
