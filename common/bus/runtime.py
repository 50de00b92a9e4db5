"""What every service shares with its run: the bus session, its membership token, the stop flag, its
metrics, the counting of messages it had to drop, and timers for "every N seconds".

A runtime is a context manager. `ServiceRuntime.open` connects a service process to the run's router
(what `zenzero <service>` does); `ServiceRuntime(service, config, bus=...)` puts a service on a session
that already exists, so that several services can run as threads of one process over one loopback
session (`zenzero.local`). Signals are the CLI's business: it calls `stop`.
"""

from __future__ import annotations

import logging
import os
import re
import socket
import sys
import time
from pathlib import Path
from typing import TypeVar

import zenoh

from zenzero.bus import topics
from zenzero.bus.messages import Control, Message, MessageError, Metrics, decode_message
from zenzero.bus.session import Bus, endpoint_is_open
from zenzero.config import Config
from zenzero.specs import DataSpec

HOST = socket.gethostname()[:256] or "unknown"
LAUNCHER = "launcher"  # the membership alive/launcher/<launch id> of the launcher of a run
M = TypeVar("M", bound=Message)


def setup_logging(name: str) -> logging.Logger:
    """Returns the service's logger, writing timestamped lines to stderr."""
    logging.basicConfig(level=os.environ.get("ZENZERO_LOG", "INFO"), stream=sys.stderr,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s", datefmt="%H:%M:%S")
    return logging.getLogger(name)


def default_id(service: str) -> str:
    return f"{service}-{HOST}-{os.getpid()}"


MAX_REASONS = 16  # distinct reasons counted per kind; the rest count as "other"


def reason_key(reason: str) -> str:
    """Returns a rejection's reason as a short metric name: its words, without the numbers, names and values
    that differ from one message to the next (`obs: expected shape [5, 4], got [5, 3]` -> `obs_expected_shape_got`)."""
    words = re.sub(r"'[^']*'|\"[^\"]*\"|\[[^\]]*\]|\([^)]*\)|-?\d[\d.e+-]*", " ", reason.lower())
    return "_".join(re.findall(r"[a-z]+", words))[:48] or "unreadable"


class DropCounter:
    """Counts dropped messages by kind and by reason, and logs the first of each kind."""

    def __init__(self, log: logging.Logger):
        self.log = log
        self.counts: dict[str, int] = {}
        self.reasons: dict[tuple[str, str], int] = {}

    def drop(self, kind: str, reason: str) -> None:
        if kind not in self.counts:
            self.log.warning("dropped a %s message: %s (further drops of this kind are only counted)", kind, reason)
        self.counts[kind] = self.counts.get(kind, 0) + 1
        key = reason_key(reason)
        if (kind, key) not in self.reasons and sum(k == kind for k, _ in self.reasons) >= MAX_REASONS:
            key = "other"
        self.reasons[(kind, key)] = self.reasons.get((kind, key), 0) + 1

    def metrics(self) -> dict[str, int]:
        """Returns `dropped/<kind>` (all of a kind) and `dropped_by/<kind>/<reason>`."""
        return {**{f"dropped/{kind}": n for kind, n in self.counts.items()},
                **{f"dropped_by/{kind}/{why}": n for (kind, why), n in self.reasons.items()}}


class Timer:
    """`due()` is True once every `seconds` (the first time `seconds` after it was made)."""

    def __init__(self, seconds: float):
        self.seconds = seconds
        self.last = time.monotonic()

    def due(self) -> bool:
        now = time.monotonic()
        if now - self.last >= self.seconds:
            self.last = now
            return True
        return False


class ServiceRuntime:
    """One service's place in a run: `with ServiceRuntime(...) as runtime:` declares its membership, its
    control subscriber and its metrics publisher, and undeclares them (and closes a session it owns) on exit."""

    def __init__(self, service: str, config: Config, *, bus: Bus, ident: str | None = None,
                 run_dir: str | Path | None = None, owns_bus: bool = False, endpoints: list[str] = (),
                 parent_pid: int | None = None, spec: DataSpec | None = None):
        self.service = service
        self.ident = ident or default_id(service)
        if not self.ident or any(c in self.ident for c in "/*$#?@ "):
            raise SystemExit(f"{service}: --id {self.ident!r} may not be empty or contain / * $ # ? @ or spaces "
                             "(it becomes part of key expressions)")
        self.config = config
        self._spec = spec
        self.bus = bus
        self.run_dir = Path(run_dir) if run_dir else None
        self.owns_bus = owns_bus
        self.endpoints = list(endpoints)
        self.log = setup_logging(f"{service}[{self.ident}]")
        self.drops = DropCounter(self.log)
        self.started = time.monotonic()
        self.parent_pid = parent_pid  # the launcher's: the service stops once it is gone
        self._stop_reason: str | None = None
        self.requests: set[str] = set()  # control commands other than stop sent to this service, for it to act on

    @classmethod
    def open(cls, service: str, config: Config, *, ident: str | None = None, connect: list[str] | None = None,
             run_dir: str | Path | None = None, settings: dict | None = None,
             parent_pid: int | None = None, spec: DataSpec | None = None) -> "ServiceRuntime":
        """Returns the runtime of a service process with a session of its own to the run's router (waiting up
        to bus.connect_timeout_s for the router to answer); `settings` are zenoh's (the TLS credentials of a
        multi-host run)."""
        endpoints = list(connect) if connect else [config.bus.router]
        deadline = time.monotonic() + config.bus.connect_timeout_s
        while not any(endpoint_is_open(e) for e in endpoints):
            if parent_pid is not None and os.getppid() != parent_pid:
                raise SystemExit(f"{service}: its launcher (pid {parent_pid}) is gone")
            if time.monotonic() > deadline:
                raise SystemExit(f"{service}: no router answers at {', '.join(endpoints)} after "
                                 f"{config.bus.connect_timeout_s:.0f} s (is the run launched?)")
            time.sleep(0.2)
        try:
            bus = Bus.open(config.run.name, config.bus.mode, connect=endpoints,
                           multicast_scouting=config.bus.multicast_scouting, settings=settings)
        except zenoh.ZError as exc:
            raise SystemExit(f"{service}: cannot open a session to {', '.join(endpoints)}: {exc} (with TLS: is "
                             "this host's certificate signed by the run's CA?)") from None
        return cls(service, config, bus=bus, ident=ident, run_dir=run_dir, owns_bus=True, endpoints=endpoints,
                   parent_pid=parent_pid, spec=spec)

    def __enter__(self) -> "ServiceRuntime":
        self.token = self.bus.alive_token(self.service, self.ident)
        self.control = self.bus.subscriber(topics.CONTROL, capacity=64, drop_oldest=True)
        self.metrics_publisher = self.bus.publisher(topics.METRICS, self.service, self.ident, reliable=False)
        # the launches of the run: a service belongs to the first it sees, and stops when another begins
        self.launches = self.bus.session.liveliness().declare_subscriber(
            self.bus.key(topics.ALIVE, LAUNCHER, "*"), zenoh.handlers.RingChannel(16), history=True)
        self.launch: str | None = None
        where = ", ".join(self.endpoints) or "a session shared in this process"
        self.log.info("up: run %s, connected to %s", self.config.run.name, where)
        return self

    def __exit__(self, *exc) -> None:
        for declared in (self.token, self.control, self.metrics_publisher, self.launches):
            try:
                declared.undeclare()
            except zenoh.ZError:
                pass
        if self.owns_bus:
            self.bus.close()
        self.log.info("closed")

    @property
    def spec(self) -> DataSpec:
        """Returns the run's data spec, which whoever opened the runtime gave it (`zenzero.algorithms.data_spec`)."""
        if self._spec is None:
            raise RuntimeError(f"{self.service}: this runtime was opened without the run's data spec (give spec=)")
        return self._spec

    def every(self, seconds: float) -> Timer:
        """Returns a timer that is due once every `seconds`."""
        return Timer(seconds)

    def stop(self, reason: str) -> None:
        """Asks the service to stop (a signal, a control message, a limit reached)."""
        if self._stop_reason is None:
            self._stop_reason = reason
            self.log.info("stopping: %s", reason)

    @property
    def running(self) -> bool:
        """Returns False once a stop was asked for (signal, control message or `stop`) or the launcher is gone."""
        if self.parent_pid is not None and self._stop_reason is None and os.getppid() != self.parent_pid:
            self.stop(f"its launcher (pid {self.parent_pid}) is gone")
        while (sample := self.launches.try_recv()) is not None:
            if sample.kind != zenoh.SampleKind.PUT:
                continue
            launch = str(sample.key_expr).rsplit("/", 1)[1]
            if self.launch is None:
                self.launch = launch
            elif launch != self.launch:
                # a new launch of the run (a head started again): what this service holds (weights, segments
                # not acknowledged, its episodes) belongs to the old one; a worker starts it again for the new
                self.stop(f"a new launch of the run began ({launch}; this service joined launch {self.launch})")
        while (sample := self.control.try_recv()) is not None:
            control = self.receive(sample, Control)
            if control is None or control.service not in ("", self.service):
                continue
            if control.command == "stop":
                self.stop(f"control stop from {control.sender}")
            else:
                self.requests.add(control.command)
        return self._stop_reason is None

    def receive(self, sample: zenoh.Sample, expected: type[M], spec: DataSpec | None = None) -> M | None:
        """Returns the validated message in a sample, or None after counting it as dropped."""
        return self.receive_payload(sample.payload.to_bytes(), expected, spec)

    def receive_payload(self, payload: bytes, expected: type[M], spec: DataSpec | None = None) -> M | None:
        """Returns the validated message in a payload, or None after counting it as dropped."""
        try:
            return decode_message(payload, expected, spec)
        except MessageError as exc:
            self.drops.drop(expected.KIND, str(exc))
            return None

    def publish_metrics(self, values: dict) -> None:
        """Publishes the service's scalars (best effort), with its drop counts, queries sent and uptime."""
        queries = {topics.QUERIES_SENT + topic: n for topic, n in self.bus.queries_sent.items()}
        values = {**values, **self.drops.metrics(), **queries, "uptime_s": time.monotonic() - self.started}
        self.metrics_publisher.put(Metrics(sender=self.ident, service=self.service, host=HOST,
                                           values=values).to_bytes())

    def wait_for_member(self, service: str, what: str) -> bool:
        """Waits until a member of `service` is alive; returns False if stopped first."""
        logged = False
        while self.running:
            if self.bus.members(service, timeout=1.0):
                return True
            if not logged:
                self.log.info("waiting for %s", what)
                logged = True
            time.sleep(0.2)
        return False
