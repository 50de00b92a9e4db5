"""The samples-per-insert rate limiter, with DeepMind Reverb's `SampleToInsertRatio` rules.

Counts are in transitions (positions). With `spi` samples per insert, the error is
`inserts * spi - samples`:
- a sample of n is allowed while the replay holds at least `min_size` and `error - n >= min_diff`;
- an insert of n is allowed while `size + n <= min_size` (filling up to the minimum is always allowed),
  or while `error + n * spi <= max_diff`.
With a single `error_buffer` the band is `min_size * spi -/+ error_buffer`, as in Reverb.
"""

from __future__ import annotations

from dataclasses import dataclass


def smallest_error_buffer(samples_per_insert: float, max_insert: int, max_sample: int) -> float:
    """Returns the smallest error_buffer that cannot deadlock with inserts of up to `max_insert` and
    samples of up to `max_sample` transitions (Reverb's own floor is max(1, spi))."""
    return max(max(1.0, samples_per_insert), samples_per_insert * max_insert,
               (samples_per_insert * max_insert + max_sample) / 2.0)


class LimiterError(ValueError):
    """A limiter setting that could deadlock or is out of range; the message says why."""


@dataclass
class SampleToInsertRatio:
    samples_per_insert: float
    min_size: int
    min_diff: float
    max_diff: float
    inserts: int = 0
    samples: int = 0

    @classmethod
    def build(cls, samples_per_insert: float, min_size: int, error_buffer: float, *, max_insert: int = 1,
              max_sample: int = 1) -> "SampleToInsertRatio":
        """Returns a limiter, refusing settings that would deadlock.

        `max_insert` and `max_sample` are the largest single insert (a segment's positions) and sample
        (a batch's positions): the band must hold both, or a segment could never be inserted once the
        learner has caught up, nor a batch sampled before the collectors do.
        """
        if min_size < 1:
            raise LimiterError(f"min_size ({min_size}) must be a positive integer")
        if samples_per_insert <= 0:
            raise LimiterError(f"samples_per_insert ({samples_per_insert}) must be > 0")
        offset = samples_per_insert * min_size
        min_diff, max_diff = offset - error_buffer, offset + error_buffer
        needed = smallest_error_buffer(samples_per_insert, max_insert, max_sample)
        if error_buffer < needed:
            raise LimiterError(
                f"error_buffer {error_buffer:g} is too small: with segments of up to {max_insert} positions at "
                f"{samples_per_insert:g} samples per insert and batches of {max_sample}, inserts or samples could "
                f"block each other for ever (the first segment past min_size needs "
                f"{samples_per_insert * max_insert:g}, and the band must hold a segment plus a batch, "
                f"{samples_per_insert * max_insert + max_sample:g}); "
                f"use an error_buffer of at least {needed:g}")
        return cls(samples_per_insert, min_size, min_diff, max_diff)

    @property
    def error(self) -> float:
        return self.inserts * self.samples_per_insert - self.samples

    def can_insert(self, n: int, size: int) -> bool:
        """Returns whether n more transitions may be inserted into a replay of `size`."""
        return size + n <= self.min_size or self.error + n * self.samples_per_insert <= self.max_diff

    def can_sample(self, n: int, size: int) -> bool:
        """Returns whether n transitions may be sampled from a replay of `size`."""
        return size >= self.min_size and self.error - n >= self.min_diff

    def insert(self, n: int) -> None:
        self.inserts += n

    def sample(self, n: int) -> None:
        self.samples += n


def build_limiter(config) -> SampleToInsertRatio | None:
    """Returns the limiter of the config's replay ratio (None when arranger.replay_ratio is 0): samples per
    insert, counted in positions (an env step collected is one position inserted).

    Inserts come a segment at a time (up to collector.segment_length positions) and samples a batch at a
    time (learner.batch_size positions); an error_buffer of 0 picks twice the smallest safe band.
    """
    acfg = config.arranger
    if acfg.replay_ratio <= 0:
        return None
    biggest, batch = config.collector.segment_length, config.learner.batch_size
    buffer = acfg.error_buffer or 2.0 * smallest_error_buffer(acfg.replay_ratio, biggest, batch)
    return SampleToInsertRatio.build(acfg.replay_ratio, acfg.min_size, buffer, max_insert=biggest,
                                     max_sample=batch)
