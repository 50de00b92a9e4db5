"""The data schema (3): segments and batches of every variant round-trip through the codec, and bad values in
each field are refused with a message naming it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from zenzero.bus.messages import (
    BOOTSTRAPS,
    UNROLL_OBS,
    Batch,
    BatchRequest,
    MessageError,
    ReanalyzeJob,
    ReanalyzeResult,
    Segment,
    decode_message,
)
from zenzero.replay.replay import Replay
from zenzero.specs import ActionSpec, DataSpec, EnvSpec
from zenzero.testing.fakes import segment

CONTINUOUS = ActionSpec("continuous", (2,), 0, (-1.0, -2.0), (1.0, 2.0))
SPECS = {
    "discrete": DataSpec.discrete((4,), 3),
    "images": DataSpec.discrete((2, 8, 8), 3, "uint8"),
    "sampled-discrete": DataSpec(EnvSpec.discrete((4,), 6), policy_size=3, num_sampled=3),
    "sampled-continuous": DataSpec(EnvSpec((3,), CONTINUOUS), policy_size=4, num_sampled=4),
    "sampled-factored": DataSpec(EnvSpec((3,), ActionSpec("factored", (2,), 5)), policy_size=4, num_sampled=4),
    "two-player": DataSpec(EnvSpec.discrete((3, 3, 3), 9, num_players=2), 9),
    "chance": DataSpec(EnvSpec((16,), ActionSpec("discrete", (), 4), num_chance_outcomes=32), 4),
}


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)
    return a == b


def _round_trip(message, spec):
    back = decode_message(message.to_bytes(), type(message), spec)
    for field in dataclasses.fields(message):
        assert _same(getattr(message, field.name), getattr(back, field.name)), field.name
    return back


@pytest.mark.parametrize("name", sorted(SPECS))
def test_segments_and_batches_of_every_variant_round_trip(name):
    spec = SPECS[name]
    seg = segment(spec, 12, terminated=False)
    assert (seg.sampled_actions is not None) == (spec.num_sampled > 0)
    assert (seg.chance_outcomes is not None) == (spec.env.num_chance_outcomes > 0)
    _round_trip(seg, spec)
    replay = Replay(spec, capacity=100, discount=0.9, unroll_steps=3, td_steps=2, rng=np.random.default_rng(0))
    replay.insert(seg)
    batch = replay.sample(8, 0, "a", extras=(UNROLL_OBS, BOOTSTRAPS))
    assert batch.actions.shape == (8, 3, *spec.action.shape) and batch.actions.dtype == spec.action.dtype
    assert batch.unroll_obs.shape == (8, 3, *spec.env.obs_shape) and batch.unroll_obs.dtype == spec.env.obs_dtype
    assert batch.bootstrap_obs.shape == (8, 4, *spec.env.obs_shape)
    if spec.num_sampled:
        assert batch.sampled_actions.shape == (8, 4, spec.num_sampled, *spec.action.shape)
    if spec.env.num_chance_outcomes:
        assert batch.chance_outcomes.shape == (8, 3)
    _round_trip(batch, spec)
    _round_trip(replay.sample(8, 1, "a"), spec)  # without extras
    n = 5
    job = ReanalyzeJob(sender="a", job_id=1, obs=seg.obs[:n], legal_masks=seg.legal_masks[:n], to_play=seg.to_play[:n],
                       value_obs=seg.obs[:2])
    _round_trip(job, spec)
    result = ReanalyzeResult(sender="w", job_id=1, model_version=2, policies=seg.policies[:n],
                             values=np.zeros(2, np.float32),
                             sampled_actions=None if seg.sampled_actions is None else seg.sampled_actions[:n])
    _round_trip(result, spec)
    _round_trip(BatchRequest(sender="l", batch_size=8, extras=[UNROLL_OBS, BOOTSTRAPS]), spec)


def _refused(message, spec, field: str):
    with pytest.raises(MessageError, match=field):
        decode_message(message.to_bytes(), type(message), spec)


BAD_SEGMENT_FIELDS = {
    # spec: [(field, bad value)]
    "discrete": [("actions", np.full(12, 3, np.int64)), ("actions", np.zeros(12, np.float32)),
                 ("to_play", np.zeros(13, np.int8)), ("legal_masks", np.ones((12, 2), bool)),
                 ("sampled_actions", np.zeros((12, 3), np.int64)), ("chance_outcomes", np.zeros(12, np.int64))],
    "sampled-discrete": [("sampled_actions", None), ("sampled_actions", np.full((12, 3), 6, np.int64)),
                         ("sampled_actions", np.zeros((12, 2), np.int64)),
                         ("policies", np.full((12, 6), 1 / 6, np.float32))],
    "sampled-continuous": [("actions", np.full((12, 2), 1.5, np.float32)),  # dimension 0 is inside [-1, 1]
                           ("actions", np.zeros(12, np.float32)),
                           ("sampled_actions", np.full((12, 4, 2), np.nan, np.float32))],
    "sampled-factored": [("actions", np.full((12, 2), 5, np.int64)),
                         ("sampled_actions", np.zeros((12, 4, 3), np.int64))],
    "two-player": [("to_play", np.full(13, -1, np.int8)), ("to_play", np.full(13, 2, np.int8))],
    "chance": [("chance_outcomes", None), ("chance_outcomes", np.full(12, 32, np.int64)),
               ("chance_outcomes", np.zeros(11, np.int64))],
}


@pytest.mark.parametrize("name, field, value", [(n, f, v) for n, cases in BAD_SEGMENT_FIELDS.items() for f, v in cases])
def test_bad_values_in_each_segment_field_are_refused(name, field, value):
    spec = SPECS[name]
    _refused(dataclasses.replace(segment(spec, 12), **{field: value}), spec, field)


def test_an_illegal_played_action_is_refused():
    spec = SPECS["discrete"]
    seg = segment(spec, 12, actions=np.zeros(12, np.int64))
    legal = np.ones((12, 3), bool)
    legal[4, 0] = False
    _refused(dataclasses.replace(seg, legal_masks=legal), spec, "illegal action")


def test_bad_values_in_each_batch_field_are_refused():
    spec = SPECS["sampled-continuous"]
    replay = Replay(spec, capacity=100, discount=0.9, unroll_steps=3, td_steps=2, rng=np.random.default_rng(0))
    replay.insert(segment(spec, 12))
    batch: Batch = replay.sample(8, 0, "a", extras=(UNROLL_OBS, BOOTSTRAPS))
    cases = [("actions", np.full((8, 3, 2), 9.0, np.float32)), ("to_play", np.zeros((8, 4), np.int8)),
             ("importance_weights", -batch.importance_weights), ("sampled_actions", None),
             ("unroll_obs", np.full((8, 3, 3), np.inf, np.float32)), ("unroll_obs", np.zeros((8, 2, 3), np.float32)),
             ("value_partials", None), ("bootstrap_discounts", np.full((8, 4), 2.0, np.float32)),
             ("chance_outcomes", np.zeros((8, 3), np.int64)),
             ("target_policies", np.full((8, 4, 4), 0.5, np.float32))]
    for field, value in cases:
        _refused(dataclasses.replace(batch, **{field: value}), spec,
                 field if value is not None or field != "value_partials"
                 else "bootstrap_obs, value_partials and bootstrap_discounts")


def test_bad_requests_and_jobs_are_refused():
    spec = SPECS["two-player"]
    _refused(BatchRequest(sender="l", batch_size=8, extras=["everything"]), spec, "extras")
    seg = segment(spec, 6)
    job = ReanalyzeJob(sender="a", job_id=1, obs=seg.obs[:3], legal_masks=seg.legal_masks[:3],
                       to_play=np.full(3, -1, np.int8), value_obs=seg.obs[:1])
    _refused(job, spec, "to_play")
    _refused(dataclasses.replace(job, to_play=seg.to_play[:3], legal_masks=np.ones((3, 4), bool)), spec, "legal_masks")
    result = ReanalyzeResult(sender="w", job_id=1, model_version=0, policies=np.full((3, 9), 1 / 9, np.float32),
                             values=np.zeros(1, np.float32), sampled_actions=np.zeros((3, 9), np.int64))
    _refused(result, spec, "sampled_actions")


def test_a_message_of_schema_2_is_refused_with_the_versions():
    import msgpack

    with pytest.raises(MessageError, match="schema version 2, this build reads 3"):
        decode_message(msgpack.packb({"schema": 2, "kind": "segment"}), Segment)
