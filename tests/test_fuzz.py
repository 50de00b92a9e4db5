"""Hostile payloads of every message type (zenzero.testing.fuzz) are rejected with a MessageError, never anything
else, and never accepted as something they are not. bench/robustness/fuzz.py runs the same at 100,000 per type and
against live services."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CARTPOLE
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from zenzero.algorithms import data_spec
from zenzero.bus.messages import MessageError, decode_message
from zenzero.config import load_config
from zenzero.envs.factory import env_spec
from zenzero.testing.fuzz import mutate, valid_messages

CONFIG = load_config(CARTPOLE, ["arranger.min_size=10", "arranger.reanalyze_ratio=0.5", "learner.batch_size=8"])
SPEC = data_spec(env_spec(CONFIG.env), CONFIG)
VALID = valid_messages(SPEC, CONFIG)


def test_every_message_type_has_a_valid_seed():
    assert {t.__name__ for t in VALID} == {"Segment", "Weights", "BatchRequest", "Batch", "SegmentAck", "Priorities",
                                          "LimiterState", "Metrics", "Control", "ReanalyzeJob", "ReanalyzeResult"}
    for kind, message in VALID.items():
        assert isinstance(decode_message(message.to_bytes(), kind, SPEC), kind)


@pytest.mark.parametrize("kind", list(VALID), ids=lambda k: k.__name__)
@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1))
def test_hostile_payloads_are_rejected_cleanly(kind, seed):
    hostile = mutate(VALID[kind].to_bytes(), np.random.default_rng(seed))
    try:
        message = decode_message(hostile, kind, SPEC)
    except MessageError:
        return
    assert isinstance(message, kind)  # a mutation that is still a valid message of its kind


@given(payload=st.binary(max_size=2048))
@settings(max_examples=500, deadline=None)
def test_random_bytes_are_rejected_cleanly(payload):
    for kind in VALID:
        try:
            decode_message(payload, kind, SPEC)
        except MessageError:
            pass


def test_services_count_rejections_by_reason_in_a_bounded_set():
    import logging

    from zenzero.bus.runtime import MAX_REASONS, DropCounter, reason_key

    assert reason_key("obs: expected shape [5, 4], got [5, 3]") == reason_key("obs: expected shape [9, 4], got [1, 3]")
    drops = DropCounter(logging.getLogger("t"))
    rng = np.random.default_rng(0)
    segment = next(kind for kind in VALID if kind.__name__ == "Segment")
    for _ in range(2000):  # the decoders' own reasons for hostile segments
        try:
            decode_message(mutate(VALID[segment].to_bytes(), rng), segment, SPEC)
        except MessageError as exc:
            drops.drop("segment", str(exc))
    metrics = drops.metrics()
    by_reason = {k: v for k, v in metrics.items() if k.startswith("dropped_by/segment/")}
    assert sum(by_reason.values()) == metrics["dropped/segment"]
    assert 1 < len(by_reason) <= MAX_REASONS + 1
