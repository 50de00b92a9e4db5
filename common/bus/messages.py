"""The typed, versioned records that travel on the bus, and the data schema they share.

Every record encodes to a msgpack map {"schema", "kind", "sender", ...fields}. `decode_message`
checks the schema version and kind and each record's `validate` checks dtypes, shapes, ranges and
finiteness against the run's `DataSpec`; any failure raises `MessageError`, which receivers count and drop
(see `zenzero.bus.runtime.DropCounter`). docs/data.md describes the schema field by field.

Schema 3 (this one) carries what every variant needs: actions of any shape and dtype the action space
gives, the K sampled actions of sampled search, chance outcomes, the player to move (`ONE_PLAYER`, -1, in
one-player environments), legal masks from the env or game, and batches with the observations of every
unroll step or the bootstrap observations when a loss term asks for them (`BatchRequest.extras`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from zenzero.bus.codec import DecodeError, decode, encode
from zenzero.specs import OBS_DTYPES, DataSpec

SCHEMA_VERSION = 3

# what a batch can carry besides its targets, when the learner's loss terms ask for it
UNROLL_OBS = "unroll_obs"      # Batch.unroll_obs: the observations of unroll steps 1..K (consistency loss)
BOOTSTRAPS = "bootstraps"      # Batch.bootstrap_obs, value_partials, bootstrap_discounts (target network)
NEXT_OBS = "next_obs"          # Batch.next_obs, next_weights and the intrinsic coefficients (RND)
BATCH_EXTRAS = (UNROLL_OBS, BOOTSTRAPS, NEXT_OBS)


class MessageError(ValueError):
    """A received message is malformed, of another schema version, or fails validation."""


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


def _check_obs(name: str, obs: Any, spec: "DataSpec | None", leading: tuple) -> None:
    """Checks observations [*leading, *obs_shape] of the spec's dtype and shape (without a spec: any
    observation dtype and shape)."""
    if spec is not None:
        _check_array(name, obs, spec.env.obs_dtype, (*leading, *spec.env.obs_shape), finite=True)
        return
    _require(isinstance(obs, np.ndarray), f"{name}: expected an array, got {type(obs).__name__}")
    _require(obs.dtype.name in OBS_DTYPES, f"{name}: expected dtype {' or '.join(OBS_DTYPES)}, got {obs.dtype}")
    _check_array(name, obs, obs.dtype.name, (*leading, *(None,) * max(obs.ndim - len(leading), 0)), finite=True)


def _check_actions(name: str, actions: Any, spec: "DataSpec | None", leading: tuple) -> None:
    """Checks actions [*leading, *action_shape] of the action spec's dtype, inside the action space
    (without a spec: int64 indices >= 0 or finite float32 vectors of any shape)."""
    if spec is None:
        _require(isinstance(actions, np.ndarray) and actions.dtype.name in ("int64", "float32"),
                 f"{name}: expected an int64 or float32 array")
        _check_array(name, actions, actions.dtype.name, (*leading, *(None,) * max(actions.ndim - len(leading), 0)),
                     finite=True)
        _require(actions.dtype.kind == "f" or bool((actions >= 0).all()), f"{name}: out of the action range")
        return
    action = spec.action
    _check_array(name, actions, action.dtype, (*leading, *action.shape), finite=True)
    _require(bool(action.contains(actions).all()), f"{name}: out of the action range")


def _check_optional(name: str, value: Any, wanted: bool, why: str) -> bool:
    """Checks that a field is given exactly when `wanted`; returns whether it is given."""
    if wanted:
        _require(value is not None, f"{name}: missing ({why})")
    else:
        _require(value is None, f"{name}: expected none ({why})")
    return value is not None


def _check_distributions(name: str, policies: np.ndarray, rows: np.ndarray | None = None) -> None:
    """Checks that each row (each selected row) of [..., P] is a probability distribution."""
    chosen = policies if rows is None else policies[rows]
    _require(bool((chosen >= 0).all()) and bool(np.allclose(chosen.sum(axis=-1), 1.0, atol=1e-3)),
             f"{name}: each row must be a probability distribution")


def _check_players(name: str, to_play: np.ndarray, spec: "DataSpec | None") -> None:
    """Checks the player to move: -1 in one-player environments, 0 or 1 in two-player games."""
    players = [-1, 0, 1] if spec is None else [-1] if spec.env.num_players == 1 else [0, 1]
    if not np.isin(to_play, players).all():
        raise MessageError(f"{name}: expected players {players} (-1: one player), got {np.unique(to_play).tolist()}")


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

    def validate(self, spec: DataSpec | None = None) -> None:
        """Raises MessageError if a field is of the wrong type, shape or range."""
        _check_str("sender", self.sender)


@dataclass(frozen=True)
class Segment(Message):
    """A piece of one episode played by a collector, with a tail of later steps for the targets.

    T steps are stored; the first `num_positions` are sampled for training, the rest are there so that
    n-step value targets and unrolls of the sampled positions can be computed.
    obs              [T+1, *obs_shape] float32 or uint8 (EnvSpec.obs_dtype): o_0 .. o_T (o_T follows the
                     last action)
    actions          [T, *action_shape] int64 or float32 (ActionSpec.dtype), inside the action space
    rewards          [T] float32: reward after each action, for the player who acted
    root_values      [T+1] float32: search value at each observation; the last is the value of o_T where the
                     episode was truncated there (its n-step targets bootstrap from it), 0 where it
                     terminated, and not used where the episode goes on (the next segment starts before o_T)
    policies         [T, P] float32: search policy at each position (over the K sampled actions for sampled
                     search)
    sampled_actions  [T, K, *action_shape]: the actions the sampled search considered; None otherwise
    legal_masks      [T, L] bool: legal actions at each position (L = 0 for non-discrete action spaces)
    to_play          [T+1] int8: player to move at each observation (-1 in one-player environments)
    chance_outcomes  [T] int64: the chance outcome after each action, where the env exposes them; else None
    terminated       the episode ended at o_T by reaching a terminal state (values beyond are 0)
    incarnation      random per collector process start: (collector_id, incarnation, seq) names a segment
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
    sampled_actions: np.ndarray | None = None
    chance_outcomes: np.ndarray | None = None

    @property
    def num_steps(self) -> int:
        return int(self.rewards.shape[0]) if isinstance(self.rewards, np.ndarray) else 0

    def validate(self, spec: DataSpec | None = None) -> None:
        super().validate(spec)
        _check_str("collector_id", self.collector_id)
        _check_int("incarnation", self.incarnation)
        _check_int("seq", self.seq)
        _check_int("model_version", self.model_version)
        _check_array("rewards", self.rewards, "float32", (None,), finite=True)
        steps = self.rewards.shape[0]
        _require(steps >= 1, "rewards: a segment needs at least one step")
        _check_actions("actions", self.actions, spec, (steps,))
        _check_obs("obs", self.obs, spec, (steps + 1,))
        _check_array("root_values", self.root_values, "float32", (steps + 1,), finite=True)
        _check_array("policies", self.policies, "float32", (steps, spec.policy_size if spec else None), finite=True)
        _check_distributions("policies", self.policies)
        _check_array("legal_masks", self.legal_masks, "bool", (steps, spec.legal_size if spec else None))
        if spec is not None and spec.action.is_discrete and spec.num_sampled == 0:
            played = self.legal_masks[np.arange(steps), self.actions]
            _require(bool(played.all()), "actions: an illegal action was played")
        _check_array("to_play", self.to_play, "int8", (steps + 1,))
        _check_players("to_play", self.to_play, spec)
        if spec is None or _check_optional("sampled_actions", self.sampled_actions, spec.num_sampled > 0,
                                           "sampled search writes them"):
            if self.sampled_actions is not None:
                _check_actions("sampled_actions", self.sampled_actions, spec,
                               (steps, spec.num_sampled if spec else self.policies.shape[1]))
        chances = spec.env.num_chance_outcomes if spec else 0
        if spec is None or _check_optional("chance_outcomes", self.chance_outcomes, chances > 0,
                                           "environments that expose chance outcomes write them"):
            if self.chance_outcomes is not None:
                _check_array("chance_outcomes", self.chance_outcomes, "int64", (steps,))
                _require(bool(((self.chance_outcomes >= 0)
                               & ((chances == 0) | (self.chance_outcomes < chances))).all()),
                         "chance_outcomes: out of the range of chance outcomes")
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

    def validate(self, spec: DataSpec | None = None) -> None:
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
    """The learner asks the arranger for one training batch of `batch_size` positions, with the `extras`
    (of BATCH_EXTRAS) that its loss terms need."""

    KIND: ClassVar[str] = "batch-request"

    batch_size: int
    extras: list = ()

    def validate(self, spec: DataSpec | None = None) -> None:
        super().validate(spec)
        _check_int("batch_size", self.batch_size, min_value=1)
        _require(self.batch_size <= 65536, f"batch_size: {self.batch_size} is above the limit of 65536")
        _require(isinstance(self.extras, (list, tuple)) and all(e in BATCH_EXTRAS for e in self.extras),
                 f"extras: expected a list of {', '.join(BATCH_EXTRAS)}, got {self.extras!r}")


@dataclass(frozen=True)
class Batch(Message):
    """Training targets for B positions unrolled K steps (k = 0 is the sampled position itself).

    obs                  [B, *obs_shape] float32 or uint8: observation at the sampled position
    actions              [B, K, *action_shape]: actions taken at positions t .. t+K-1 (random past the end)
    target_rewards       [B, K] float32 and reward_weights [B, K]: reward after the k-th action
    target_policies      [B, K+1, P] float32 and policy_weights [B, K+1]
    sampled_actions      [B, K+1, K_s, *action_shape]: the sampled actions the policy targets are over
                         (sampled search), else None
    target_values        [B, K+1] float32: n-step value targets, bootstrapped from the search value stored
                         with the position n steps on, or from a reanalyzer's fresh value (see `Replay`)
    value_weights        [B, K+1] float32
    to_play              [B, K+1] int8: the player to move at each unroll step (-1: one player)
    chance_outcomes      [B, K] int64: chance outcome after the k-th action, where the env exposes them
    positions            [B] int64: replay position ids, for priority updates
    importance_weights   [B] float32: importance weights of prioritized sampling (1 when uniform)
    With the extra UNROLL_OBS:
    unroll_obs           [B, K, *obs_shape]: the observations after each of the K actions
    With the extra BOOTSTRAPS (value targets recomputed by the learner's target network):
    bootstrap_obs        [B, K+1, *obs_shape]: the observation each value target bootstraps from
    value_partials       [B, K+1] float32 and bootstrap_discounts [B, K+1] float32: the target is
                         value_partials + bootstrap_discounts * value(bootstrap_obs)
    With the extra NEXT_OBS (rewards of the learner's own added to the targets: RND's intrinsic reward):
    next_obs             [B, M, *obs_shape], M = K + n: the observation after the action at t+j, for the
                         j < M actions that the reward and n-step value targets of the unroll count
    next_weights         [B, M] float32: 1 where that action was taken inside the episode, else 0
    reward_coefficients  [B, K, M] float32 and value_coefficients [B, K+1, M] float32: the targets are linear
                         in the rewards r_j of those actions; a reward r'_j of the learner's own adds
                         sum_j reward_coefficients[:, k, j] r'_j to target_rewards[:, k] (with a value prefix,
                         the sums since its reset) and sum_j value_coefficients[:, k, j] r'_j to
                         target_values[:, k] (discounted and signed as the n-step returns)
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
    to_play: np.ndarray
    positions: np.ndarray
    importance_weights: np.ndarray
    sampled_actions: np.ndarray | None = None
    chance_outcomes: np.ndarray | None = None
    unroll_obs: np.ndarray | None = None
    bootstrap_obs: np.ndarray | None = None
    value_partials: np.ndarray | None = None
    bootstrap_discounts: np.ndarray | None = None
    next_obs: np.ndarray | None = None
    next_weights: np.ndarray | None = None
    reward_coefficients: np.ndarray | None = None
    value_coefficients: np.ndarray | None = None

    @property
    def extras(self) -> tuple[str, ...]:
        """Returns the extras (of BATCH_EXTRAS) this batch carries."""
        return tuple(name for name, field in ((UNROLL_OBS, self.unroll_obs), (BOOTSTRAPS, self.bootstrap_obs),
                                              (NEXT_OBS, self.next_obs)) if field is not None)

    def validate(self, spec: DataSpec | None = None) -> None:
        super().validate(spec)
        _check_int("batch_id", self.batch_id)
        _check_array("target_rewards", self.target_rewards, "float32", (None, None), finite=True)
        b, k = self.target_rewards.shape
        _check_actions("actions", self.actions, spec, (b, k))
        _check_obs("obs", self.obs, spec, (b,))
        _check_array("reward_weights", self.reward_weights, "float32", (b, k), finite=True)
        _check_array("target_policies", self.target_policies, "float32", (b, k + 1, spec.policy_size if spec else None),
                     finite=True)
        for name in ("policy_weights", "target_values", "value_weights"):
            _check_array(name, getattr(self, name), "float32", (b, k + 1), finite=True)
        _check_distributions("target_policies", self.target_policies, self.policy_weights > 0)
        _check_array("to_play", self.to_play, "int8", (b, k + 1))
        _check_players("to_play", self.to_play, spec)
        _check_array("positions", self.positions, "int64", (b,))
        _check_array("importance_weights", self.importance_weights, "float32", (b,), finite=True)
        _require(bool((self.importance_weights >= 0).all()), "importance_weights: must be >= 0")
        if spec is None or _check_optional("sampled_actions", self.sampled_actions, spec.num_sampled > 0,
                                           "sampled search writes them"):
            if self.sampled_actions is not None:
                _check_actions("sampled_actions", self.sampled_actions, spec,
                               (b, k + 1, spec.num_sampled if spec else self.target_policies.shape[2]))
        chances = spec.env.num_chance_outcomes if spec else 0
        if spec is None or _check_optional("chance_outcomes", self.chance_outcomes, chances > 0,
                                           "environments that expose chance outcomes write them"):
            if self.chance_outcomes is not None:
                _check_array("chance_outcomes", self.chance_outcomes, "int64", (b, k))
                _require(bool((self.chance_outcomes >= 0).all()
                              and (chances == 0 or (self.chance_outcomes < chances).all())),
                         "chance_outcomes: out of the range of chance outcomes")
        if self.unroll_obs is not None:
            _check_obs("unroll_obs", self.unroll_obs, spec, (b, k))
        bootstraps = (self.bootstrap_obs, self.value_partials, self.bootstrap_discounts)
        _require(all(x is None for x in bootstraps) or all(x is not None for x in bootstraps),
                 "bootstrap_obs, value_partials and bootstrap_discounts: give all three or none")
        if self.bootstrap_obs is not None:
            _check_obs("bootstrap_obs", self.bootstrap_obs, spec, (b, k + 1))
            _check_array("value_partials", self.value_partials, "float32", (b, k + 1), finite=True)
            _check_array("bootstrap_discounts", self.bootstrap_discounts, "float32", (b, k + 1), finite=True)
            _require(bool((np.abs(self.bootstrap_discounts) <= 1.0).all()),
                     "bootstrap_discounts: must be in [-1, 1]")
        nexts = (self.next_obs, self.next_weights, self.reward_coefficients, self.value_coefficients)
        _require(all(x is None for x in nexts) or all(x is not None for x in nexts),
                 "next_obs, next_weights, reward_coefficients and value_coefficients: give all four or none")
        if self.next_obs is not None:
            _require(isinstance(self.next_weights, np.ndarray) and self.next_weights.ndim == 2,
                     "next_weights: expected an array [B, M]")
            m = self.next_weights.shape[1]
            _check_obs("next_obs", self.next_obs, spec, (b, m))
            _check_array("next_weights", self.next_weights, "float32", (b, m), finite=True)
            _check_array("reward_coefficients", self.reward_coefficients, "float32", (b, k, m), finite=True)
            _check_array("value_coefficients", self.value_coefficients, "float32", (b, k + 1, m), finite=True)


@dataclass(frozen=True)
class SegmentAck(Message):
    """The arranger has stored (durably) every segment of a collector incarnation up to `seq`."""

    KIND: ClassVar[str] = "segment-ack"

    collector_id: str
    incarnation: int
    seq: int

    def validate(self, spec: DataSpec | None = None) -> None:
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

    def validate(self, spec: DataSpec | None = None) -> None:
        super().validate(spec)
        _check_int("batch_id", self.batch_id)
        _check_array("positions", self.positions, "int64", (None,))
        _check_array("priorities", self.priorities, "float32", (self.positions.shape[0],), finite=True)
        _require(bool((self.priorities >= 0).all()), "priorities: must be >= 0")


@dataclass(frozen=True)
class LimiterState(Message):
    """The arranger's rate limiter: counts in positions (inserted: env steps collected; sampled: positions
    of batches), the configured replay ratio (0: no limit), the ratio measured since min_size, and whether
    inserts and samples are open."""

    KIND: ClassVar[str] = "limiter"

    inserts: int
    samples: int
    size: int
    replay_ratio: float
    ratio: float
    insert_open: bool
    sample_open: bool

    def validate(self, spec: DataSpec | None = None) -> None:
        super().validate(spec)
        for name in ("inserts", "samples", "size"):
            _check_int(name, getattr(self, name))
        for name in ("replay_ratio", "ratio"):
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

    def validate(self, spec: DataSpec | None = None) -> None:
        super().validate(spec)
        _check_str("service", self.service)
        _check_str("host", self.host)
        _require(isinstance(self.values, dict), "values: expected a mapping")
        for name, value in self.values.items():
            _check_str("values key", name)
            _require(isinstance(value, (int, float)) and not isinstance(value, bool),
                     f"values[{name}]: expected a number, got {value!r}")


# stop: the service stops; evaluate-final: the learner has stopped and published its final weights, so the
# evaluator drops a round in progress on older weights (and its wait between rounds) to evaluate them
CONTROL_COMMANDS = ("stop", "evaluate-final")


@dataclass(frozen=True)
class Control(Message):
    """An operator's command to every service of the run, or to the services of one kind (`service`)."""

    KIND: ClassVar[str] = "control"

    command: str
    service: str = ""  # "": every service

    def validate(self, spec: DataSpec | None = None) -> None:
        super().validate(spec)
        _require(self.command in CONTROL_COMMANDS,
                 f"command: expected one of {', '.join(CONTROL_COMMANDS)}, got {self.command!r}")
        _require(isinstance(self.service, str) and len(self.service) <= 64,
                 f"service: expected a service name or \"\", got {self.service!r}")


@dataclass(frozen=True)
class ReanalyzeJob(Message):
    """Observations whose targets a reanalyze worker recomputes with the newest weights.

    obs          [N, *obs_shape]: positions whose policy targets are searched again
    legal_masks  [N, L] bool and to_play [N] int8: their legal actions and player to move
    value_obs    [M, *obs_shape]: positions whose values bootstrap n-step value targets
    """

    KIND: ClassVar[str] = "reanalyze-job"

    job_id: int
    obs: np.ndarray
    legal_masks: np.ndarray
    to_play: np.ndarray
    value_obs: np.ndarray

    def validate(self, spec: DataSpec | None = None) -> None:
        super().validate(spec)
        _check_int("job_id", self.job_id)
        _check_obs("obs", self.obs, spec, (None,))
        n = self.obs.shape[0]
        _check_array("legal_masks", self.legal_masks, "bool", (n, spec.legal_size if spec else None))
        _check_array("to_play", self.to_play, "int8", (n,))
        _check_players("to_play", self.to_play, spec)
        _check_obs("value_obs", self.value_obs, spec, (None,))


@dataclass(frozen=True)
class ReanalyzeResult(Message):
    """Fresh targets for the observations of a job.

    policies         [N, P] float32: search policies of `obs`, each row a distribution
    sampled_actions  [N, K, *action_shape]: the actions those policies are over (sampled search), else None
    values           [M] float32: the network's values of `value_obs`
    """

    KIND: ClassVar[str] = "reanalyze-result"

    job_id: int
    model_version: int
    policies: np.ndarray
    values: np.ndarray
    sampled_actions: np.ndarray | None = None

    def validate(self, spec: DataSpec | None = None) -> None:
        super().validate(spec)
        _check_int("job_id", self.job_id)
        _check_int("model_version", self.model_version)
        _check_array("policies", self.policies, "float32", (None, spec.policy_size if spec else None), finite=True)
        _check_distributions("policies", self.policies)
        _check_array("values", self.values, "float32", (None,), finite=True)
        if spec is None or _check_optional("sampled_actions", self.sampled_actions, spec.num_sampled > 0,
                                           "sampled search writes them"):
            if self.sampled_actions is not None:
                _check_actions("sampled_actions", self.sampled_actions, spec,
                               (self.policies.shape[0], spec.num_sampled if spec else self.policies.shape[1]))


def decode_message(payload: bytes, expected: type[Message], spec: DataSpec | None = None) -> Message:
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
    try:
        message.validate(spec)
    except MessageError:
        raise
    except (TypeError, ValueError, AttributeError, IndexError) as exc:  # a field of a type the checks did not expect
        raise MessageError(f"{kind}: {type(exc).__name__}: {exc}") from None
    return message


__all__ = ["SCHEMA_VERSION", "BATCH_EXTRAS", "UNROLL_OBS", "BOOTSTRAPS", "NEXT_OBS", "MessageError", "DataSpec",
           "Segment", "SegmentAck", "Weights", "BatchRequest", "Batch", "Priorities", "LimiterState", "ReanalyzeJob",
           "ReanalyzeResult", "Metrics", "Control", "decode_message"]
