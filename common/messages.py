"""The typed, versioned records that travel on the bus.

Every record encodes to a msgpack map {"schema", "kind", "sender", ...fields}. `decode_message`
checks the schema version and kind and each record's `validate` checks dtypes, shapes and finiteness;
any failure raises `MessageError`, which receivers count and drop (see `zenzero.service.DropCounter`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from zenzero.codec import DecodeError, decode, encode

SCHEMA_VERSION = 2


class MessageError(ValueError):
    """A received message is malformed, of another schema version, or fails validation."""


@dataclass(frozen=True)
class EnvSpec:
    """What receivers need to validate the arrays of an environment's messages.

    obs_dtype  "float32", or "uint8" for image observations (4x smaller in replay and on the bus)
    """

    obs_shape: tuple[int, ...]
    num_actions: int
    obs_dtype: str = "float32"

    def __post_init__(self):
        if self.obs_dtype not in OBS_DTYPES:
            raise ValueError(f"obs_dtype: expected one of {', '.join(OBS_DTYPES)}, got {self.obs_dtype!r}")


OBS_DTYPES = ("float32", "uint8")


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise MessageError(message)


def _check_array(name: str, value: Any, dtype: str, shape: tuple, *, finite: bool = False) -> None:
    """Checks dtype and shape (None in `shape` matches any size) of an array field."""
    _require(isinstance(value, np.ndarray), f"{name}: expected an array, got {type(value).__name__}")
    _require(value.dtype == np.dtype(dtype), f"{name}: expected dtype {dtype}, got {value.dtype}")
    ok = value.ndim == len(shape) and all(s is None or s == d for s, d in zip(shape, value.shape))
    _require(ok, f"{name}: expected shape {tuple('*' if s is None else s for s in shape)}, got {value.shape}")
    if finite and value.dtype.kind == "f":
        _require(bool(np.isfinite(value).all()), f"{name}: contains NaN or infinite values")


def _check_int(name: str, value: Any, *, min_value: int = 0) -> None:
    _require(isinstance(value, int) and not isinstance(value, bool) and value >= min_value,
             f"{name}: expected an integer >= {min_value}, got {value!r}")


def _check_obs(name: str, obs: Any, spec: "EnvSpec | None", leading: tuple) -> None:
    """Checks observations [*leading, *obs_shape] of the spec's dtype and shape (without a spec: any
    observation dtype and shape)."""
    if spec is not None:
        _check_array(name, obs, spec.obs_dtype, (*leading, *spec.obs_shape), finite=True)
        return
    _require(isinstance(obs, np.ndarray), f"{name}: expected an array, got {type(obs).__name__}")
    _require(obs.dtype.name in OBS_DTYPES, f"{name}: expected dtype {' or '.join(OBS_DTYPES)}, got {obs.dtype}")
    _check_array(name, obs, obs.dtype.name, (*leading, *(None,) * max(obs.ndim - len(leading), 0)), finite=True)


def _check_str(name: str, value: Any) -> None:
    _require(isinstance(value, str) and 0 < len(value) <= 256, f"{name}: expected a short string, got {value!r}")


@dataclass(frozen=True)
class Message:
    KIND: ClassVar[str] = ""

    sender: str

    def to_bytes(self) -> bytes:
        """Returns the encoded record."""
        body = {f.name: getattr(self, f.name) for f in fields(self)}
        body["schema"] = SCHEMA_VERSION
        body["kind"] = self.KIND
        return encode(body)

    def validate(self, spec: EnvSpec | None = None) -> None:
        """Raises MessageError if a field is of the wrong type, shape or range."""
        _check_str("sender", self.sender)


@dataclass(frozen=True)
class Segment(Message):
    """A piece of one episode played by a collector, with a tail of later steps for the targets.

    T steps are stored; the first `num_positions` are sampled for training, the rest are there so that
    n-step value targets and unrolls of the sampled positions can be computed.
    obs          [T+1, *obs_shape] float32 or uint8 (EnvSpec.obs_dtype): o_0 .. o_T (o_T follows the last action)
    actions      [T] int64
    rewards      [T] float32: reward after each action
    root_values  [T+1] float32: search value at each observation; the last is the value of o_T where the
                 episode was truncated there (its n-step targets bootstrap from it), 0 where it terminated,
                 and not used where the episode goes on (the next segment starts before o_T)
    policies     [T, A] float32: search visit distribution at each position
    legal_masks  [T, A] bool
    to_play      [T+1] int8: player to move at each observation (0 in single-player games)
    terminated   the episode ended at o_T by reaching a terminal state (values beyond are 0)
    incarnation  random per collector process start: (collector_id, incarnation, seq) names a segment
    """

    KIND: ClassVar[str] = "segment"

    collector_id: str
    incarnation: int
    seq: int
    model_version: int
    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    root_values: np.ndarray
    policies: np.ndarray
    legal_masks: np.ndarray
    to_play: np.ndarray
    num_positions: int
    terminated: bool

    @property
    def num_steps(self) -> int:
        return int(self.actions.shape[0])

    def validate(self, spec: EnvSpec | None = None) -> None:
        super().validate(spec)
        _check_str("collector_id", self.collector_id)
        _check_int("incarnation", self.incarnation)
        _check_int("seq", self.seq)
        _check_int("model_version", self.model_version)
        _check_array("actions", self.actions, "int64", (None,))
        steps = self.actions.shape[0]
        _require(steps >= 1, "actions: a segment needs at least one step")
        num_actions = spec.num_actions if spec else None
        _check_obs("obs", self.obs, spec, (steps + 1,))
        _check_array("rewards", self.rewards, "float32", (steps,), finite=True)
        _check_array("root_values", self.root_values, "float32", (steps + 1,), finite=True)
        _check_array("policies", self.policies, "float32", (steps, num_actions), finite=True)
        _check_array("legal_masks", self.legal_masks, "bool", (steps, self.policies.shape[1]))
        _check_array("to_play", self.to_play, "int8", (steps + 1,))
        _require(bool((self.policies >= 0).all()) and bool(np.allclose(self.policies.sum(axis=1), 1.0, atol=1e-3)),
                 "policies: each row must be a probability distribution")
        _require(bool(((self.actions >= 0) & (self.actions < self.policies.shape[1])).all()),
                 "actions: out of the action range")
        _check_int("num_positions", self.num_positions, min_value=1)
        _require(self.num_positions <= steps, f"num_positions: {self.num_positions} is above the {steps} steps")
        _require(isinstance(self.terminated, bool), "terminated: expected a bool")


@dataclass(frozen=True)
class Weights(Message):
    """Model parameters published by the learner.

    params   name -> float32 array, the model's state dict
    version  increases with every publication of one learner run (0: the initial weights)
    """

    KIND: ClassVar[str] = "weights"

    version: int
    learner_step: int
    params: dict

    def validate(self, spec: EnvSpec | None = None) -> None:
        super().validate(spec)
        _check_int("version", self.version)
        _check_int("learner_step", self.learner_step)
        _require(isinstance(self.params, dict) and len(self.params) > 0, "params: expected a non-empty mapping")
        for name, value in self.params.items():
            _check_str("params key", name)
            _require(isinstance(value, np.ndarray), f"params[{name}]: expected an array")
            _check_array(f"params[{name}]", value, "float32", (None,) * value.ndim, finite=True)


@dataclass(frozen=True)
class BatchRequest(Message):
    """The learner asks the arranger for one training batch of `batch_size` positions."""

    KIND: ClassVar[str] = "batch-request"

    batch_size: int

    def validate(self, spec: EnvSpec | None = None) -> None:
        super().validate(spec)
        _check_int("batch_size", self.batch_size, min_value=1)
        _require(self.batch_size <= 65536, f"batch_size: {self.batch_size} is above the limit of 65536")


@dataclass(frozen=True)
class Batch(Message):
    """Training targets for B positions unrolled K steps (k = 0 is the sampled position itself).

    obs                 [B, *obs_shape] float32 or uint8: observation at the sampled position
    actions             [B, K] int64: actions taken at positions t .. t+K-1 (random past the episode end)
    target_rewards      [B, K] float32 and reward_weights [B, K]: reward after the k-th action
    target_policies     [B, K+1, A] float32 and policy_weights [B, K+1]
    target_values       [B, K+1] float32: n-step value targets, bootstrapped from the search value stored
                        with the position n steps on, or from a reanalyzer's fresh value (see `Replay`)
    value_weights       [B, K+1] float32
    positions           [B] int64: replay position ids, for priority updates
    weights             [B] float32: importance weights of prioritized sampling (1 when uniform)
    """

    KIND: ClassVar[str] = "batch"

    batch_id: int
    obs: np.ndarray
    actions: np.ndarray
    target_rewards: np.ndarray
    reward_weights: np.ndarray
    target_policies: np.ndarray
    policy_weights: np.ndarray
    target_values: np.ndarray
    value_weights: np.ndarray
    positions: np.ndarray
    weights: np.ndarray

    def validate(self, spec: EnvSpec | None = None) -> None:
        super().validate(spec)
        _check_int("batch_id", self.batch_id)
        _check_array("actions", self.actions, "int64", (None, None))
        b, k = self.actions.shape
        num_actions = spec.num_actions if spec else None
        _check_obs("obs", self.obs, spec, (b,))
        for name in ("target_rewards", "reward_weights"):
            _check_array(name, getattr(self, name), "float32", (b, k), finite=True)
        _check_array("target_policies", self.target_policies, "float32", (b, k + 1, num_actions), finite=True)
        for name in ("policy_weights", "target_values", "value_weights"):
            _check_array(name, getattr(self, name), "float32", (b, k + 1), finite=True)
        _check_array("positions", self.positions, "int64", (b,))
        _check_array("weights", self.weights, "float32", (b,), finite=True)
        _require(bool((self.weights >= 0).all()), "weights: must be >= 0")
        _require(bool(((self.actions >= 0) & (self.actions < self.target_policies.shape[2])).all()),
                 "actions: out of the action range")


@dataclass(frozen=True)
class SegmentAck(Message):
    """The arranger has stored (durably) every segment of a collector incarnation up to `seq`."""

    KIND: ClassVar[str] = "segment-ack"

    collector_id: str
    incarnation: int
    seq: int

    def validate(self, spec: EnvSpec | None = None) -> None:
        super().validate(spec)
        _check_str("collector_id", self.collector_id)
        _check_int("incarnation", self.incarnation)
        _require(isinstance(self.seq, int) and not isinstance(self.seq, bool) and self.seq >= -1,
                 f"seq: expected an integer >= -1, got {self.seq!r}")


@dataclass(frozen=True)
class Priorities(Message):
    """New priorities from the learner for positions of a batch.

    positions   [N] int64: replay position ids (from Batch.positions)
    priorities  [N] float32: non-negative
    """

    KIND: ClassVar[str] = "priorities"

    batch_id: int
    positions: np.ndarray
    priorities: np.ndarray

    def validate(self, spec: EnvSpec | None = None) -> None:
        super().validate(spec)
        _check_int("batch_id", self.batch_id)
        _check_array("positions", self.positions, "int64", (None,))
        _check_array("priorities", self.priorities, "float32", (self.positions.shape[0],), finite=True)
        _require(bool((self.priorities >= 0).all()), "priorities: must be >= 0")


@dataclass(frozen=True)
class LimiterState(Message):
    """The arranger's rate limiter: counts in transitions, and whether inserts and samples are open."""

    KIND: ClassVar[str] = "limiter"

    inserts: int
    samples: int
    size: int
    samples_per_insert: float
    ratio: float
    insert_open: bool
    sample_open: bool

    def validate(self, spec: EnvSpec | None = None) -> None:
        super().validate(spec)
        for name in ("inserts", "samples", "size"):
            _check_int(name, getattr(self, name))
        for name in ("samples_per_insert", "ratio"):
            value = getattr(self, name)
            _require(isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value),
                     f"{name}: expected a finite number, got {value!r}")
        for name in ("insert_open", "sample_open"):
            _require(isinstance(getattr(self, name), bool), f"{name}: expected a bool")


@dataclass(frozen=True)
class Metrics(Message):
    """Scalars of one service: name -> number, and the host it runs on."""

    KIND: ClassVar[str] = "metrics"

    service: str
    host: str
    values: dict

    def validate(self, spec: EnvSpec | None = None) -> None:
        super().validate(spec)
        _check_str("service", self.service)
        _check_str("host", self.host)
        _require(isinstance(self.values, dict), "values: expected a mapping")
        for name, value in self.values.items():
            _check_str("values key", name)
            _require(isinstance(value, (int, float)) and not isinstance(value, bool),
                     f"values[{name}]: expected a number, got {value!r}")


CONTROL_COMMANDS = ("stop",)


@dataclass(frozen=True)
class Control(Message):
    """An operator's command to every service of the run, or to the services of one kind (`service`)."""

    KIND: ClassVar[str] = "control"

    command: str
    service: str = ""  # "": every service

    def validate(self, spec: EnvSpec | None = None) -> None:
        super().validate(spec)
        _require(self.command in CONTROL_COMMANDS,
                 f"command: expected one of {', '.join(CONTROL_COMMANDS)}, got {self.command!r}")
        _require(isinstance(self.service, str) and len(self.service) <= 64,
                 f"service: expected a service name or \"\", got {self.service!r}")


@dataclass(frozen=True)
class ReanalyzeJob(Message):
    """Observations whose targets a reanalyze worker recomputes with the newest weights.

    obs        [N, *obs_shape]: positions whose policy targets are searched again
    value_obs  [M, *obs_shape]: positions whose values bootstrap n-step value targets
    """

    KIND: ClassVar[str] = "reanalyze-job"

    job_id: int
    obs: np.ndarray
    value_obs: np.ndarray

    def validate(self, spec: EnvSpec | None = None) -> None:
        super().validate(spec)
        _check_int("job_id", self.job_id)
        _check_obs("obs", self.obs, spec, (None,))
        _check_obs("value_obs", self.value_obs, spec, (None,))


@dataclass(frozen=True)
class ReanalyzeResult(Message):
    """Fresh targets for the observations of a job.

    policies  [N, A] float32: search policies of `obs`, each row a distribution
    values    [M] float32: the network's values of `value_obs`
    """

    KIND: ClassVar[str] = "reanalyze-result"

    job_id: int
    model_version: int
    policies: np.ndarray
    values: np.ndarray

    def validate(self, spec: EnvSpec | None = None) -> None:
        super().validate(spec)
        _check_int("job_id", self.job_id)
        _check_int("model_version", self.model_version)
        _check_array("policies", self.policies, "float32", (None, spec.num_actions if spec else None), finite=True)
        _check_array("values", self.values, "float32", (None,), finite=True)
        _require(bool((self.policies >= 0).all()) and bool(np.allclose(self.policies.sum(axis=1), 1.0, atol=1e-3)),
                 "policies: each row must be a probability distribution")


_KINDS = {cls.KIND: cls for cls in (Segment, SegmentAck, Weights, BatchRequest, Batch, Priorities, LimiterState,
                                     ReanalyzeJob, ReanalyzeResult, Metrics, Control)}


def decode_message(payload: bytes, expected: type[Message], spec: EnvSpec | None = None) -> Message:
    """Returns the validated record of type `expected` in `payload`; raises MessageError."""
    try:
        body = decode(payload)
    except DecodeError as exc:
        raise MessageError(str(exc)) from None
    _require(isinstance(body, dict), f"expected a map, got {type(body).__name__}")
    schema = body.pop("schema", None)
    _require(schema == SCHEMA_VERSION, f"schema version {schema!r}, this build reads {SCHEMA_VERSION}")
    kind = body.pop("kind", None)
    _require(kind == expected.KIND, f"expected a {expected.KIND} message, got kind {kind!r}")
    names = {f.name for f in fields(expected)}
    missing = names - body.keys()
    _require(not missing, f"{kind}: missing fields {sorted(missing)}")
    extra = body.keys() - names
    _require(not extra, f"{kind}: unknown fields {sorted(extra)}")
    message = expected(**body)
    message.validate(spec)
    return message


__all__ = ["SCHEMA_VERSION", "OBS_DTYPES", "MessageError", "EnvSpec", "Segment", "SegmentAck", "Weights", "BatchRequest", "Batch",
           "Priorities", "LimiterState", "ReanalyzeJob", "ReanalyzeResult", "Metrics", "Control", "decode_message"]
