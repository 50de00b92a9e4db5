"""What every service process shares: its session, membership token, stop handling, metrics and the
counting of messages it had to drop."""

from __future__ import annotations

import logging
import os
import signal
import socket
import sys
import time
from typing import TypeVar

import zenoh

from zenzero import bus as topics
from zenzero.bus import Bus, endpoint_is_open
from zenzero.config import Config
from zenzero.messages import Control, EnvSpec, Message, MessageError, Metrics, decode_message

HOST = socket.gethostname()[:256] or "unknown"
M = TypeVar("M", bound=Message)


def setup_logging(name: str) -> logging.Logger:
    """Returns the service's logger, writing timestamped lines to stderr."""
    logging.basicConfig(level=os.environ.get("ZENZERO_LOG", "INFO"), stream=sys.stderr,
                        format=f"%(asctime)s {name} %(levelname)s %(message)s", datefmt="%H:%M:%S")
    return logging.getLogger(name)


def default_id(service: str) -> str:
    return f"{service}-{HOST}-{os.getpid()}"


class DropCounter:
    """Counts dropped messages by kind and logs the first of each kind."""

    def __init__(self, log: logging.Logger):
        self.log = log
        self.counts: dict[str, int] = {}

    def drop(self, kind: str, reason: str) -> None:
        if kind not in self.counts:
            self.log.warning("dropped a %s message: %s (further drops of this kind are only counted)", kind, reason)
        self.counts[kind] = self.counts.get(kind, 0) + 1

    def metrics(self) -> dict[str, int]:
        return {f"dropped/{kind}": n for kind, n in self.counts.items()}


class ServiceRuntime:
    """Opens the bus for one service, declares its membership, and tells the loop when to stop."""

    def __init__(self, service: str, ident: str | None, config: Config, connect: list[str] | None = None):
        self.service = service
        self.ident = ident or default_id(service)
        if not self.ident or any(c in self.ident for c in "/*$#?@ "):
            raise SystemExit(f"{service}: --id {self.ident!r} may not be empty or contain / * $ # ? @ or spaces "
                             "(it becomes part of key expressions)")
        self.config = config
        self.log = setup_logging(f"{service}[{self.ident}]")
        self.drops = DropCounter(self.log)
        self.started = time.monotonic()
        self._stop_reason: str | None = None
        endpoints = list(connect) if connect else [config.bus.router]
        self._wait_for_router(endpoints)
        self.bus = Bus.open(config.run.name, config.bus.mode, connect=endpoints,
                            multicast_scouting=config.bus.multicast_scouting)
        self.token = self.bus.alive_token(service, self.ident)
        self.control = self.bus.subscriber(topics.CONTROL, capacity=64)
        self.metrics_publisher = self.bus.publisher(topics.METRICS, service, self.ident, reliable=False)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)
        self.log.info("up: run %s, connected to %s", config.run.name, ", ".join(endpoints))

    def _wait_for_router(self, endpoints: list[str]) -> None:
        deadline = time.monotonic() + self.config.bus.connect_timeout_s
        while not any(endpoint_is_open(e) for e in endpoints):
            if time.monotonic() > deadline:
                raise SystemExit(f"{self.service}: no router answers at {', '.join(endpoints)} after "
                                 f"{self.config.bus.connect_timeout_s:.0f} s (is the run launched?)")
            time.sleep(0.2)

    def _on_signal(self, signum, _frame) -> None:
        self.stop(f"signal {signal.Signals(signum).name}")

    def stop(self, reason: str) -> None:
        if self._stop_reason is None:
            self._stop_reason = reason
            self.log.info("stopping: %s", reason)

    @property
    def running(self) -> bool:
        """Returns False once a stop was asked for (signal, control message or `stop`)."""
        while (sample := self.control.try_recv()) is not None:
            control = self.receive(sample, Control)
            if control is not None and control.command == "stop" and control.service in ("", self.service):
                self.stop(f"control stop from {control.sender}")
        return self._stop_reason is None

    def receive(self, sample: zenoh.Sample, expected: type[M], spec: EnvSpec | None = None) -> M | None:
        """Returns the validated message in a sample, or None after counting it as dropped."""
        return self.receive_payload(sample.payload.to_bytes(), expected, spec)

    def receive_payload(self, payload: bytes, expected: type[M], spec: EnvSpec | None = None) -> M | None:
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
        self.metrics_publisher.put(Metrics(sender=self.ident, service=self.service, host=HOST, values=values).to_bytes())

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

    def close(self) -> None:
        try:
            self.token.undeclare()
        except zenoh.ZError:
            pass
        self.bus.close()
        self.log.info("closed")
