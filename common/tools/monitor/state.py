"""What `zenzero monitor` accumulates from the bus: traffic per key, each sender's metrics, the limiter's
state and the members (`Monitor`), and the snapshots it returns of them."""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import zenoh

from zenzero.bus import topics
from zenzero.bus.messages import LimiterState, MessageError, Metrics, decode_message
from zenzero.bus.session import Bus
from zenzero.tools.monitor.snapshot import (
    CollectorView,
    EvalView,
    LearnerView,
    LimiterView,
    Member,
    Snapshot,
    TopicRow,
    eval_sides,
)

TRAFFIC_RING = 4096     # samples held between two drains (a drain runs every POLL_S)
LIVELINESS_RING = 1024
POLL_S = 0.05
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
