"""What `zenzero monitor` shows of a run at one moment (`Snapshot`), as plain frozen records: the rendering
(`zenzero.tools.monitor.view`) and `--json` (`Snapshot.to_json`) read them."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass


@dataclass(frozen=True)
class TopicRow:
    """One topic's traffic over the window; None where this kind of topic cannot tell."""

    topic: str
    kind: str                          # "pubsub" or "query"
    messages_per_s: float | None       # query topics: queries sent per second, from the requesters' metrics
    mb_per_s: float | None             # payload megabytes (1e6) per second; None for query topics
    last_s: float | None               # seconds since the last message (query topics: since a counter last grew)
    messages: int | None = None        # pub/sub: messages since the monitor started
    keys: int | None = None            # pub/sub: distinct key expressions (e.g. one per collector)
    replies_per_s: float | None = None  # query topics: answered queries per second, where a service counts them
    source: str = ""                   # query topics: which metrics the numbers come from


@dataclass(frozen=True)
class Member:
    """A live member of the run (a liveliness token), with what its metrics say about it."""

    service: str
    id: str
    host: str | None
    uptime_s: float | None


@dataclass(frozen=True)
class LimiterView:
    ratio: float
    replay_ratio: float
    inserts: int
    samples: int
    size: int
    insert_open: bool
    sample_open: bool
    age_s: float


@dataclass(frozen=True)
class LearnerView:
    id: str
    learner_step: int
    steps_per_s: float | None
    weights_version: int | None
    losses: dict            # name -> value, the learner's metrics whose name contains "loss"
    age_s: float


@dataclass(frozen=True)
class CollectorView:
    id: str
    env_steps: int
    env_steps_per_s: float | None
    model_version: int | None


@dataclass(frozen=True)
class EvalView:
    id: str
    return_mean: float
    return_std: float | None
    episodes: int | None
    model_version: int | None
    learner_step: int | None
    age_s: float
    sides: tuple[tuple[str, float], ...] = ()   # many agents: (team, or agent where one team, its mean return)


def eval_sides(values: dict) -> tuple[tuple[str, float], ...]:
    """Returns each team's mean eval return from an evaluator's metrics, or each agent's where the agents form
    one team (`zenzero.acting.evaluation.return_metrics`); () for one agent."""
    for prefix in ("eval_team_return_", "eval_agent_return_"):
        sides = tuple((k[len(prefix):], float(v)) for k, v in sorted(values.items()) if k.startswith(prefix))
        if sides:
            return sides
    return ()


@dataclass(frozen=True)
class Snapshot:
    """What the monitor knows of a run at one moment."""

    run: str
    time: float                 # unix time of the snapshot
    listened_s: float           # how long the monitor has listened
    window_s: float             # rates are measured over (about) this many seconds
    topics: tuple[TopicRow, ...]
    silent_topics: tuple[str, ...]  # pub/sub topics of a run on which nothing was seen yet
    members: tuple[Member, ...]
    limiter: LimiterView | None
    learner: LearnerView | None
    collectors: tuple[CollectorView, ...]
    evaluator: EvalView | None
    bad_messages: int           # metrics or limiter messages that did not decode
    restarts: dict = dataclasses.field(default_factory=dict)  # service name -> restarts by its launcher
    acl_denied: int | None = None  # messages the head's router denied (a run across hosts with security on)

    @property
    def env_steps_per_s(self) -> float | None:
        """Returns the collectors' env steps per second together (None if no collector has a rate yet)."""
        rates = [c.env_steps_per_s for c in self.collectors if c.env_steps_per_s is not None]
        return sum(rates) if rates else None

    def to_json(self) -> dict:
        """Returns the snapshot as plain JSON-able data: topics keyed by name, everything else as fields."""
        data = dataclasses.asdict(self)
        data["topics"] = {row.pop("topic"): row for row in data["topics"]}
        data["collectors"] = {
            "each": {row.pop("id"): row for row in data["collectors"]},
            "env_steps": sum(c.env_steps for c in self.collectors),
            "env_steps_per_s": self.env_steps_per_s,
        }
        return data
