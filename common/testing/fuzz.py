"""Hostile payloads for every message type: mutations of valid messages, for the fuzz test and
bench/robustness/fuzz.py.

`valid_messages(spec, config)` builds one valid message of each type a service accepts (Segment, Weights,
BatchRequest, Batch, SegmentAck, Priorities, LimiterState, Metrics, Control, ReanalyzeJob, ReanalyzeResult);
`mutate(payload, rng)` returns one hostile variant of its payload: random bytes, truncations, flipped bytes,
or a decoded body with a field dropped, added, retyped, reshaped, given the wrong dtype, NaN or infinity, a
huge or negative number, a huge string, an array header that claims gigabytes, or the wrong schema version.
"""

from __future__ import annotations

import logging
import warnings

import msgpack
import numpy as np

from zenzero.bus import codec
from zenzero.bus.messages import (
    SCHEMA_VERSION,
    BatchRequest,
    Control,
    LimiterState,
    Message,
    Metrics,
    Priorities,
    ReanalyzeResult,
    SegmentAck,
    Weights,
)
from zenzero.specs import DataSpec
from zenzero.testing import fakes


def valid_messages(spec: DataSpec, config) -> dict[type[Message], Message]:
    """Returns one valid message of each type, for the run `config` of `spec` (Batch and ReanalyzeJob come
    from a real arranger holding fake segments)."""
    from zenzero.replay.arranger import Arranger

    arranger = Arranger(spec, config, None, log=logging.getLogger("fuzz"), rng=np.random.default_rng(0))
    for seq in range(4):
        segment = fakes.segment(spec, 50, seq=seq, collector="c", incarnation=1, terminated=False)
        arranger.offer(segment, segment.to_bytes())
    arranger.store_pending()
    batch = arranger.sample(8, "arranger")
    job = arranger.make_job("arranger", now=0.0)
    out: dict[type[Message], Message] = {
        type(segment): segment,
        Weights: Weights(sender="learner", version=3, learner_step=30,
                         params={"a.weight": np.ones((4, 3), np.float32), "a.bias": np.zeros(4, np.float32)}),
        BatchRequest: BatchRequest(sender="learner", batch_size=8),
        type(batch): batch,
        SegmentAck: SegmentAck(sender="arranger", collector_id="c", incarnation=1, seq=3),
        Priorities: Priorities(sender="learner", batch_id=batch.batch_id, positions=batch.positions,
                               priorities=np.ones(len(batch.positions), np.float32)),
        LimiterState: LimiterState(sender="arranger", inserts=200, samples=100, size=200, replay_ratio=0.0,
                                   ratio=0.5, insert_open=True, sample_open=True),
        Metrics: Metrics(sender="c", service="collector", host="h", values={"env_steps": 10, "loss": 0.5}),
        Control: Control(sender="launcher", command="stop"),
    }
    if job is not None:
        out[type(job)] = job
        out[ReanalyzeResult] = ReanalyzeResult(
            sender="reanalyzer", job_id=job.job_id, model_version=0,
            policies=np.full((len(job.obs), spec.policy_size), 1.0 / spec.policy_size, np.float32),
            values=np.zeros(len(job.value_obs), np.float32))
    return out


_ARRAY_EXT = 1


def _hostile_value(value, rng: np.random.Generator):
    """Returns a hostile replacement for one field's value."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # casts of NaN and of out-of-range values are the point
        return _hostile(value, rng)


def _hostile(value, rng: np.random.Generator):
    choice = int(rng.integers(0, 16))
    if isinstance(value, np.ndarray) and choice < 8:
        a = np.array(value, copy=True)
        if choice == 0 and a.dtype.kind == "f" and a.size:
            a.reshape(-1)[rng.integers(0, a.size)] = (np.nan, np.inf, -np.inf)[int(rng.integers(0, 3))]
            return a
        if choice == 1:
            return a.astype(("float64", "int8", "int32", "uint8", "bool", "float16")[int(rng.integers(0, 6))])
        if choice == 2:
            return a.reshape(-1) if a.ndim > 1 else a.reshape(1, -1)
        if choice == 3 and a.size:
            return a[: int(rng.integers(0, a.shape[0]))] if a.ndim else a
        if choice == 4:
            return np.concatenate([a, a]) if a.ndim else a
        if choice == 5 and a.dtype.kind in "iu" and a.size:
            info = np.iinfo(a.dtype)
            a.reshape(-1)[rng.integers(0, a.size)] = (-1 if info.min < 0 else 0, info.max, info.min)[
                int(rng.integers(0, 3))]
            return a
        if choice == 6:
            return np.zeros((0,) + a.shape[1:], a.dtype)
        return a.tolist()
    return [None, -1, -(2**62), 2**63 - 1, 1e308, float("nan"), float("inf"), "x" * int(rng.integers(1, 200_000)),
            b"\x00" * 16, [], {}, {"k": [1, 2]}, True, 0.5, "", [[1], [2, 3]]][choice]


def _gigabyte_array() -> msgpack.ExtType:
    """An array header whose shape claims ~4 GB, with 8 bytes of data."""
    return msgpack.ExtType(_ARRAY_EXT, msgpack.packb(("<f4", [1 << 15, 1 << 15], b"\x00" * 8)))


def mutate(payload: bytes, rng: np.random.Generator) -> bytes:
    """Returns one hostile variant of a valid message's payload."""
    kind = int(rng.integers(0, 10))
    if kind == 0:
        return rng.bytes(int(rng.integers(0, 512)))
    if kind == 1:
        return payload[: int(rng.integers(0, len(payload)))]
    if kind == 2:
        b = bytearray(payload)
        for _ in range(int(rng.integers(1, 8))):
            b[int(rng.integers(0, len(b)))] = int(rng.integers(0, 256))
        return bytes(b)
    body = dict(codec.decode(payload))
    names = [k for k in body if k not in ("schema", "kind")]
    name = names[int(rng.integers(0, len(names)))]
    if kind == 3:
        del body[name]
    elif kind == 4:
        body[f"extra_{int(rng.integers(0, 100))}"] = 1
    elif kind == 5:
        body["schema"] = SCHEMA_VERSION + int(rng.integers(1, 5)) * (1 if rng.random() < 0.5 else -1)
    elif kind == 6:
        return msgpack.packb({**{k: v for k, v in body.items() if not isinstance(v, np.ndarray)},
                              name: _gigabyte_array()}, default=codec._default, use_bin_type=True)
    elif kind == 7:
        body["kind"] = ("segment", "weights", "batch", "nope", 7)[int(rng.integers(0, 5))]
    else:
        for _ in range(int(rng.integers(1, 3))):
            name = names[int(rng.integers(0, len(names)))]
            value = body[name]
            if isinstance(value, dict) and value:  # weights' params, metrics' values: a hostile entry
                key = list(value)[int(rng.integers(0, len(value)))]
                body[name] = {**value, key: _hostile_value(value[key], rng)}
            else:
                body[name] = _hostile_value(value, rng)
    try:
        return codec.encode(body)
    except (TypeError, ValueError, OverflowError):
        return msgpack.packb([body.get("kind"), name])  # what cannot be encoded is sent as garbage
