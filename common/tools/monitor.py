"""`zenzero monitor`: a live view of a run, from this machine or another, built from the bus alone.

It only listens. One subscriber on `zenzero/<run>/**` counts every message (key, size, time) and one
liveliness subscriber follows the members; both use zenoh RingChannels, which drop the oldest sample in
this process when it falls behind, so a slow or stopped monitor never makes the run's BLOCK publishers
wait. Decoding is limited to the small `metrics` and `limiter` messages, in the monitor's own loop.

Request-reply topics (`batch`, `weights/latest`, `reanalyze/job`) are invisible to a subscriber: their
rates come from counters in the services' metrics (queries sent, counted by `Bus.get`; replies served,
where the serving service counts them), so they are as fresh as the metrics interval.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from collections import deque
from dataclasses import dataclass

import zenoh

from zenzero.bus import topics
from zenzero.bus.messages import LimiterState, MessageError, Metrics, decode_message
from zenzero.bus.session import Bus, endpoint_is_open
from zenzero.config import BusConfig
from zenzero.deploy.security import client_settings

TRAFFIC_RING = 4096     # samples held between two drains (a drain runs every POLL_S)
LIVELINESS_RING = 1024
POLL_S = 0.05
REFRESH_S = 1.0
RUN_WAIT_S = 5.0        # how long to look for a run when --run is not given
# a run's pub/sub topics in display order; those with no traffic yet are listed as silent
PUBSUB_TOPICS = (topics.SEGMENT, topics.SEGMENT_ACK, topics.WEIGHTS, topics.PRIORITIES, topics.LIMITER,
                 topics.METRICS, topics.REANALYZE_RESULT, topics.CONTROL)
# topics whose key has per-sender parts after the topic name
PREFIX_TOPICS = (topics.SEGMENT_ACK, topics.SEGMENT, topics.METRICS)


class MonitorError(Exception):
    """The monitor cannot show a run (no router, no run, several runs): the message says what to do."""


@dataclass(frozen=True)
class QueryTopic:
    """A request-reply topic and the metrics counters that stand for its traffic."""

    topic: str
    served_by: tuple[str, str] | None  # (service, cumulative counter of answered queries in its metrics)


QUERY_TOPICS = (QueryTopic(topics.BATCH, ("arranger", "batches_served")),
                QueryTopic(topics.WEIGHTS_LATEST, ("learner", "weights_latest_served")),
                QueryTopic(topics.REANALYZE_JOB, ("reanalyzer", "jobs_done")))


def topic_of(rest: str) -> str:
    """Returns the topic of a key below zenzero/<run>/ (`segment/c1` -> `segment`; unknown keys as they are)."""
    if rest in (topics.REANALYZE_RESULT, topics.REANALYZE_JOB, topics.WEIGHTS_LATEST):
        return rest
    head = rest.split("/", 1)[0]
    return head if head in PREFIX_TOPICS or "/" not in rest else rest


def split_key(key: str) -> tuple[str, str] | None:
    """Returns (run, rest) of a key zenzero/<run>/<rest>, or None for keys of other systems."""
    parts = key.split("/", 2)
    if len(parts) < 3 or parts[0] != "zenzero":
        return None
    return parts[1], parts[2]


# ---- snapshot records ---------------------------------------------------------------------------------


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


# ---- what the monitor accumulates ---------------------------------------------------------------------


@dataclass
class KeyTraffic:
    """Totals of one key expression since the monitor started."""

    messages: int = 0
    bytes: int = 0
    last: float = 0.0


class Traffic:
    """Counts messages and bytes per key below the run, and measures rates over a sliding window."""

    def __init__(self, window: float, now: float):
        self.window = window
        self.keys: dict[str, KeyTraffic] = {}
        self.marks: deque = deque([(now, {})])  # (time, {key: (messages, bytes)}), oldest first

    def add(self, rest: str, size: int, now: float) -> None:
        entry = self.keys.get(rest)
        if entry is None:
            entry = self.keys[rest] = KeyTraffic()
        entry.messages += 1
        entry.bytes += size
        entry.last = now

    def mark(self, now: float) -> None:
        """Records the totals now; keeps one mark at or before the start of the window."""
        self.marks.append((now, {k: (e.messages, e.bytes) for k, e in self.keys.items()}))
        while len(self.marks) > 2 and self.marks[1][0] <= now - self.window:
            self.marks.popleft()

    def row(self, topic: str, now: float) -> TopicRow | None:
        """Returns the topic's row, or None if no message of it was seen."""
        keys = [k for k in self.keys if topic_of(k) == topic]
        if not keys:
            return None
        since, base = self.marks[0]
        span = max(now - since, 1e-9)
        messages = sum(self.keys[k].messages for k in keys)
        size = sum(self.keys[k].bytes for k in keys)
        base_messages = sum(base.get(k, (0, 0))[0] for k in keys)
        base_bytes = sum(base.get(k, (0, 0))[1] for k in keys)
        return TopicRow(topic, "pubsub", (messages - base_messages) / span, (size - base_bytes) / span / 1e6,
                        now - max(self.keys[k].last for k in keys), messages=messages, keys=len(keys))


class SenderMetrics:
    """One sender's metrics: the latest value of each name, and a short history for counter rates."""

    def __init__(self, service: str, ident: str):
        self.service = service
        self.ident = ident
        self.host: str | None = None
        self.values: dict = {}
        self.received = 0.0
        self.history: deque = deque()        # (time, values), oldest first
        self.grew_at: dict[str, float] = {}  # name -> when its value last increased

    def add(self, message: Metrics, now: float, window: float) -> None:
        for name, value in message.values.items():
            if value > self.values.get(name, value):
                self.grew_at[name] = now
        self.host = message.host
        self.values = {**self.values, **message.values}
        self.received = now
        self.history.append((now, message.values))
        while len(self.history) > 2 and self.history[1][0] <= now - window:
            self.history.popleft()

    def rate(self, name: str, now: float, window: float) -> float | None:
        """Returns the per-second growth of a cumulative counter over about the window (None: too few points)."""
        points = [(t, values[name]) for t, values in self.history if name in values]
        if not points:
            return None
        if points[-1][0] < now - window:
            return 0.0  # nothing from this sender within the window
        if len(points) < 2 or points[-1][0] <= points[0][0]:
            return None
        (t0, v0), (t1, v1) = points[0], points[-1]
        return max(0.0, (v1 - v0) / (t1 - t0))

    def uptime(self, now: float) -> float | None:
        """Returns the sender's uptime, from its last metrics message's uptime_s."""
        if "uptime_s" not in self.values:
            return None
        return float(self.values["uptime_s"]) + now - self.received


class Monitor:
    """Listens to one run and returns snapshots; call `poll` often (it drains the zenoh rings).

    Counts are exact while fewer than TRAFFIC_RING messages arrive between two polls; beyond that the ring
    drops the oldest in this process, and the run itself is not slowed.
    """

    def __init__(self, bus: Bus, run: str, window: float = 3.0):
        if window <= 0:
            raise MonitorError(f"--window must be above 0 seconds, got {window:g}")
        if not run or any(c in run for c in "/*$#?@ "):
            raise MonitorError(f"--run {run!r} is not a run name (empty, or with one of / * $ # ? @ or a space)")
        self.run = run
        self.window = window
        self.bus = Bus(run, bus.session)
        now = time.monotonic()
        self.started = now
        self.traffic = Traffic(window, now)
        self.senders: dict[tuple[str, str], SenderMetrics] = {}
        self.members: dict[tuple[str, str], float] = {}  # (service, id) -> when the monitor saw it join
        self.limiter: tuple[LimiterState, float] | None = None
        self.bad_messages = 0  # metrics or limiter messages that did not decode
        self._last_mark = now
        self._alive_prefix = self.bus.key(topics.ALIVE) + "/"
        self._data = bus.session.declare_subscriber(self.bus.key("**"), zenoh.handlers.RingChannel(TRAFFIC_RING))
        self._alive = bus.session.liveliness().declare_subscriber(
            self.bus.key(topics.ALIVE, "**"), zenoh.handlers.RingChannel(LIVELINESS_RING), history=True)

    def poll(self) -> None:
        """Takes in what arrived since the last call: traffic counts, metrics, limiter state, members."""
        now = time.monotonic()
        while (sample := self._alive.try_recv()) is not None:
            self._on_liveliness(sample, now)
        while (sample := self._data.try_recv()) is not None:
            self._on_sample(sample, now)
        if now - self._last_mark >= POLL_S:
            self.traffic.mark(now)
            self._last_mark = now

    def _on_liveliness(self, sample: zenoh.Sample, now: float) -> None:
        key = str(sample.key_expr)
        service, _, ident = key[len(self._alive_prefix):].partition("/")
        if sample.kind == zenoh.SampleKind.DELETE:
            self.members.pop((service, ident), None)
        else:
            self.members.setdefault((service, ident), now)

    def _on_sample(self, sample: zenoh.Sample, now: float) -> None:
        parts = split_key(str(sample.key_expr))
        if parts is None:
            return
        rest = parts[1]
        self.traffic.add(rest, len(sample.payload), now)
        topic = topic_of(rest)
        try:
            if topic == topics.METRICS:
                self._on_metrics(decode_message(sample.payload.to_bytes(), Metrics), now)
            elif topic == topics.LIMITER:
                self.limiter = (decode_message(sample.payload.to_bytes(), LimiterState), now)
        except MessageError:
            self.bad_messages += 1

    def _on_metrics(self, message: Metrics, now: float) -> None:
        key = (message.service, message.sender)
        sender = self.senders.get(key)
        if sender is None:
            sender = self.senders[key] = SenderMetrics(*key)
        sender.add(message, now, self.window)

    def listen(self, seconds: float) -> None:
        """Polls for `seconds`."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            self.poll()
            time.sleep(min(POLL_S, left))
        self.poll()

    def member_names(self) -> list[str]:
        """Returns the live members as service/id, sorted."""
        return sorted(f"{service}/{ident}" for service, ident in self.members)

    # ---- the snapshot ---------------------------------------------------------------------------------

    def snapshot(self) -> Snapshot:
        """Returns what is known of the run now."""
        now = time.monotonic()
        rows = [row for topic in self._pubsub_topics() if (row := self.traffic.row(topic, now)) is not None]
        rows += [self._query_row(query, now) for query in QUERY_TOPICS]
        seen = {row.topic for row in rows}
        return Snapshot(
            run=self.run, time=time.time(), listened_s=now - self.started, window_s=self.window,
            topics=tuple(rows), silent_topics=tuple(t for t in PUBSUB_TOPICS if t not in seen),
            members=self._members(now), limiter=self._limiter(now), learner=self._learner(now),
            collectors=self._collectors(now), evaluator=self._evaluator(now), bad_messages=self.bad_messages,
            restarts=self._restarts(), acl_denied=self._acl_denied())

    def _restarts(self) -> dict:
        launcher = self.senders.get(("launcher", "launcher"))
        if launcher is None:
            return {}
        prefix = "restarts/"
        return {k[len(prefix):]: int(v) for k, v in sorted(launcher.values.items()) if k.startswith(prefix) and v}

    def _acl_denied(self) -> int | None:
        router = self.senders.get(("router", "router"))
        return None if router is None or "acl_denied" not in router.values else int(router.values["acl_denied"])

    def _pubsub_topics(self) -> list[str]:
        seen = {topic_of(k) for k in self.traffic.keys}
        return [t for t in PUBSUB_TOPICS if t in seen] + sorted(seen - set(PUBSUB_TOPICS))

    def _counter_rate(self, service: str | None, name: str, now: float) -> tuple[float | None, float | None, str]:
        """Returns (summed rate, seconds since it last grew, senders) of a counter over the senders that have it."""
        senders = [s for s in self.senders.values() if (service is None or s.service == service) and name in s.values]
        rates = [r for s in senders if (r := s.rate(name, now, self.window)) is not None]
        grew = [now - s.grew_at[name] for s in senders if name in s.grew_at]
        return (sum(rates) if rates else None), (min(grew) if grew else None), ", ".join(s.ident for s in senders)

    def _query_row(self, query: QueryTopic, now: float) -> TopicRow:
        sent_name = topics.QUERIES_SENT + query.topic
        sent, last, requesters = self._counter_rate(None, sent_name, now)
        source = f"{sent_name} of {requesters}" if requesters else f"no {sent_name} in any metrics yet"
        served = None
        if query.served_by is not None:
            service, name = query.served_by
            served, served_last, servers = self._counter_rate(service, name, now)
            source += f"; replies: {name} of {servers}" if servers else f"; no {service} reports {name}"
            if last is None:
                last = served_last
        else:
            source += "; replies: not counted by any service"
        return TopicRow(query.topic, "query", sent, None, last, replies_per_s=served, source=source)

    def _members(self, now: float) -> tuple[Member, ...]:
        members = []
        for service, ident in sorted(self.members):
            sender = self.senders.get((service, ident))
            members.append(Member(service, ident, sender.host if sender else None,
                                  sender.uptime(now) if sender else None))
        return tuple(members)

    def _limiter(self, now: float) -> LimiterView | None:
        if self.limiter is None:
            return None
        s, received = self.limiter
        return LimiterView(float(s.ratio), float(s.replay_ratio), s.inserts, s.samples, s.size,
                           s.insert_open, s.sample_open, now - received)

    def _latest(self, service: str, name: str) -> SenderMetrics | None:
        """Returns the sender of `service` whose metrics with `name` arrived last (the live one, if any is)."""
        senders = [s for s in self.senders.values() if s.service == service and name in s.values]
        senders.sort(key=lambda s: ((s.service, s.ident) in self.members, s.received))
        return senders[-1] if senders else None

    def _learner(self, now: float) -> LearnerView | None:
        s = self._latest("learner", "learner_step")
        if s is None:
            return None
        v = s.values
        losses = {k: float(x) for k, x in sorted(v.items()) if "loss" in k}
        steps_per_s = float(v["steps_per_s"]) if "steps_per_s" in v else s.rate("learner_step", now, self.window)
        return LearnerView(s.ident, int(v["learner_step"]), steps_per_s, _int_or_none(v.get("weights_version")),
                           losses, now - s.received)

    def _collectors(self, now: float) -> tuple[CollectorView, ...]:
        """Returns the live collectors with metrics (a collector that left no longer counts in the total)."""
        views = []
        for (service, ident), s in sorted(self.senders.items()):
            if service == "collector" and (service, ident) in self.members and "env_steps" in s.values:
                views.append(CollectorView(ident, int(s.values["env_steps"]), s.rate("env_steps", now, self.window),
                                           _int_or_none(s.values.get("model_version"))))
        return tuple(views)

    def _evaluator(self, now: float) -> EvalView | None:
        s = self._latest("evaluator", "eval_return_mean")
        if s is not None:
            v = s.values
            return EvalView(s.ident, float(v["eval_return_mean"]), _float_or_none(v.get("eval_return_std")),
                            _int_or_none(v.get("eval_episodes")), _int_or_none(v.get("model_version")),
                            _int_or_none(v.get("learner_step")), now - s.received, eval_sides(v))
        s = self._latest("evaluator", "last_eval_return_mean")  # no round ended while listening: its heartbeat
        if s is None:
            return None
        v = s.values
        return EvalView(s.ident, float(v["last_eval_return_mean"]), None, None,
                        _int_or_none(v.get("last_eval_version")), None, now - s.received)

    def close(self) -> None:
        for declared in (self._data, self._alive):
            try:
                declared.undeclare()
            except zenoh.ZError:
                pass


def _int_or_none(value) -> int | None:
    return None if value is None else int(value)


def _float_or_none(value) -> float | None:
    return None if value is None else float(value)


# ---- finding the run ----------------------------------------------------------------------------------


def runs_on_bus(bus: Bus, timeout: float = 1.0) -> list[str]:
    """Returns the names of the runs with at least one live member, from a liveliness query."""
    runs = set()
    for reply in bus.session.liveliness().get(f"zenzero/*/{topics.ALIVE}/**", timeout=timeout):
        if reply.ok is not None and (parts := split_key(str(reply.ok.key_expr))) is not None:
            runs.add(parts[0])
    return sorted(runs)


def pick_run(bus: Bus, endpoints: list[str], wait_s: float = RUN_WAIT_S) -> str:
    """Returns the only run in progress on the router; raises MonitorError if there is none or several."""
    deadline = time.monotonic() + wait_s
    while True:
        runs = runs_on_bus(bus)
        if len(runs) == 1:
            return runs[0]
        if len(runs) > 1:
            raise MonitorError(f"several runs on {', '.join(endpoints)}: {', '.join(runs)}; choose one with --run")
        if time.monotonic() > deadline:
            raise MonitorError(f"no run has members on {', '.join(endpoints)} after {wait_s:.0f} s "
                               "(is it launched? name it with --run to wait for it)")
        time.sleep(0.2)


def open_bus(endpoints: list[str], settings: dict | None = None) -> Bus:
    """Returns a client session on the router (`settings`: zenoh's, the TLS credentials of a monitor); raises
    MonitorError if no router answers or it refuses the session."""
    if not any(endpoint_is_open(e, timeout=1.0) for e in endpoints):
        raise MonitorError(f"no router answers at {', '.join(endpoints)} (is the run launched? "
                           "give its router with --connect tcp/HOST:PORT)")
    try:
        return Bus.open("*", "client", connect=endpoints, multicast_scouting=False, settings=settings)
    except zenoh.ZError as exc:
        raise MonitorError(f"cannot open a zenoh session on {', '.join(endpoints)}: {exc}") from exc


# ---- rendering ----------------------------------------------------------------------------------------


def _num(value, spec: str = ",.1f") -> str:
    return "-" if value is None else format(value, spec)


def _megabytes(value: float | None) -> str:
    if value is None:
        return "-"
    return "<0.001" if 0 < value < 0.001 else f"{value:.3f}"


def _duration(seconds: float | None) -> str:
    if seconds is None:
        return "-"
    if seconds < 120:
        return f"{seconds:.1f} s"
    minutes, secs = divmod(int(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}h{minutes:02d}m" if hours else f"{minutes}m{secs:02d}s"


def render(snap: Snapshot):
    """Returns the rich renderable of a snapshot: topics, members and training tables."""
    from rich.console import Group
    from rich.table import Table

    head = (f"[bold]zenzero run {snap.run}[/] · {time.strftime('%H:%M:%S', time.localtime(snap.time))} · "
            f"listening {_duration(snap.listened_s)} · rates over {snap.window_s:g} s")
    topic_table = Table(title="topics", title_justify="left", expand=False)
    topic_table.add_column("topic", no_wrap=True)
    for name, justify in (("kind", "left"), ("msg/s", "right"), ("MB/s", "right"), ("last", "right"),
                          ("replies/s", "right"), ("note", "left")):
        topic_table.add_column(name, justify=justify)
    notes = []
    for row in snap.topics:
        if row.kind == "query":
            notes.append(f"{row.topic}: {row.source}")
            note = f"see [{len(notes)}]"
        else:
            note = f"{row.keys} key{'s' if row.keys != 1 else ''}"
        topic_table.add_row(row.topic, row.kind, _num(row.messages_per_s), _megabytes(row.mb_per_s),
                            _duration(row.last_s), _num(row.replies_per_s), note,
                            style=None if row.messages_per_s else "dim")
    caption = [f"[{i}] {note}" for i, note in enumerate(notes, 1)]
    if snap.silent_topics:
        caption.append(f"no traffic seen on: {', '.join(snap.silent_topics)}")
    topic_table.caption, topic_table.caption_justify = "\n".join(caption), "left"
    member_table = Table(title=f"members ({len(snap.members)})", title_justify="left")
    for name in ("role", "id", "host", "uptime"):
        member_table.add_column(name)
    for m in snap.members:
        member_table.add_row(m.service, m.id, m.host or "-", _duration(m.uptime_s))
    return Group(head, topic_table, member_table, _training_table(snap))


def _training_table(snap: Snapshot):
    from rich.table import Table

    table = Table(title="training", title_justify="left", show_header=False)
    table.add_column("what", style="bold")
    table.add_column("value")
    lim = snap.limiter
    if lim is None:
        table.add_row("limiter", "-")
    else:
        state = f"inserts {'open' if lim.insert_open else '[red]closed[/]'}, samples " + \
                ("open" if lim.sample_open else "[red]closed[/]")
        target = f"target {lim.replay_ratio:g}" if lim.replay_ratio else "no limit"
        table.add_row("limiter", f"replay ratio {lim.ratio:.2f} ({target}) · {state} · "
                                 f"replay {lim.size:,} · inserts {lim.inserts:,} · samples {lim.samples:,}")
    learner = snap.learner
    if learner is None:
        table.add_row("learner", "-")
    else:
        losses = " · ".join(f"{k} {v:.4f}" for k, v in learner.losses.items())
        table.add_row("learner", f"step {learner.learner_step:,} · {_num(learner.steps_per_s, '.2f')} steps/s · "
                                 f"weights v{_num(learner.weights_version, 'd')}" + (f"\n{losses}" if losses else ""))
    for c in snap.collectors:
        table.add_row(f"collector {c.id}", f"{c.env_steps:,} env steps · {_num(c.env_steps_per_s)} /s · "
                                           f"weights v{_num(c.model_version, 'd')}")
    total = sum(c.env_steps for c in snap.collectors)
    table.add_row("collectors", f"{len(snap.collectors)} · {total:,} env steps · {_num(snap.env_steps_per_s)} /s")
    ev = snap.evaluator
    table.add_row("eval", "-" if ev is None else
                  f"return {ev.return_mean:.1f} ± {_num(ev.return_std)} over {_num(ev.episodes, 'd')} episodes · "
                  f"weights v{_num(ev.model_version, 'd')} (learner step {_num(ev.learner_step, ',d')}) · "
                  f"{_duration(ev.age_s)} ago"
                  + "".join(f" · {side} {value:.1f}" for side, value in ev.sides))
    if snap.restarts:
        table.add_row("restarts", " · ".join(f"{name} {n}" for name, n in snap.restarts.items()))
    if snap.acl_denied is not None:
        table.add_row("denied", f"{snap.acl_denied:,} messages dropped by the router's access control")
    return table


# ---- the command --------------------------------------------------------------------------------------


def _live(monitor: Monitor, as_json: bool) -> None:
    """Shows a snapshot every REFRESH_S until Ctrl-C (as JSON lines with `as_json`)."""
    if as_json:
        while True:
            monitor.listen(REFRESH_S)
            print(json.dumps(monitor.snapshot().to_json()), flush=True)
    from rich.live import Live

    with Live(render(monitor.snapshot()), auto_refresh=False, redirect_stdout=False) as live:
        while True:
            monitor.listen(REFRESH_S)
            live.update(render(monitor.snapshot()), refresh=True)


def main(args) -> int:
    """Runs `zenzero monitor`; returns the exit status (1 with a one-line message when it cannot)."""
    endpoints = list(args.connect) if args.connect else [BusConfig().router]
    bus = monitor = None
    try:
        try:
            settings = client_settings(getattr(args, "certs", None), "monitor")
        except FileNotFoundError as exc:
            raise MonitorError(str(exc)) from None
        bus = open_bus(endpoints, settings)
        run = args.run or pick_run(bus, endpoints, max(RUN_WAIT_S, args.window))
        monitor = Monitor(bus, run, args.window)
        if not args.once:
            _live(monitor, args.json)
        monitor.listen(args.window)
        snap = monitor.snapshot()
        if not snap.members:
            others = ", ".join(runs_on_bus(bus)) or "none"
            print(f"zenzero monitor: run {run} has no members on {', '.join(endpoints)} (runs with members: "
                  f"{others})", file=sys.stderr)
        if args.json:
            print(json.dumps(snap.to_json(), indent=2))
        else:
            from rich.console import Console
            Console().print(render(snap))
        return 0
    except MonitorError as exc:
        print(f"zenzero monitor: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    except BrokenPipeError:  # the reader of the JSON lines went away (`| head`)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        if monitor is not None:
            monitor.close()
        if bus is not None:
            bus.close()
