"""Zenoh sessions and the run's key expressions.

Every key expression of a run starts with `zenzero/<run>/`. Topics that must not lose data declare
congestion control BLOCK; best-effort topics (metrics) keep zenoh's default DROP, so that a slow
listener such as a monitor never slows the run.
"""

from __future__ import annotations

import json
import socket
import time
from typing import Callable, Iterator

import zenoh

from zenzero.bus.topics import ALIVE


def zenoh_config(mode: str, *, connect: list[str] = (), listen: list[str] = (),
                 multicast_scouting: bool = False, settings: dict | None = None) -> zenoh.Config:
    """Returns a zenoh.Config for a router, client or peer with the given endpoints, and `settings` (zenoh config
    paths to values: TLS files, access control; see zenzero.deploy.security) laid over it."""
    conf = zenoh.Config()
    for key, value in (settings or {}).items():
        conf.insert_json5(key, json.dumps(value))
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(multicast_scouting))
    if connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    if listen:
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    return conf


def free_tcp_endpoint(host: str = "127.0.0.1") -> str:
    """Returns a tcp/HOST:PORT endpoint on a port that is free now (for tests and parallel runs)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((host, 0))
        return f"tcp/{host}:{sock.getsockname()[1]}"


def endpoint_is_open(endpoint: str, timeout: float = 0.5) -> bool:
    """Returns whether something accepts TCP connections at a tcp/ or tls/HOST:PORT endpoint."""
    try:
        proto, _, address = endpoint.partition("/")
        host, _, port = address.rpartition(":")
        if proto not in ("tcp", "tls"):
            return True  # cannot probe other transports; let zenoh try
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            return True
    except (OSError, ValueError):
        return False


class Bus:
    """One zenoh session of a run, with the run's key expressions and typed topic declarations."""

    def __init__(self, run: str, session: zenoh.Session):
        self.run = run
        self.session = session
        self.queries_sent: dict[str, int] = {}  # topic -> queries sent by this session

    @classmethod
    def open(cls, run: str, mode: str, *, connect: list[str] = (), listen: list[str] = (),
             multicast_scouting: bool = False, settings: dict | None = None) -> "Bus":
        """Opens a session; raises zenoh.ZError if it cannot (with TLS: also when the router refuses the
        certificate)."""
        conf = zenoh_config(mode, connect=connect, listen=listen, multicast_scouting=multicast_scouting,
                            settings=settings)
        return cls(run, zenoh.open(conf))

    def key(self, *parts: str) -> str:
        """Returns the key expression zenzero/<run>/<parts...>."""
        return "/".join(("zenzero", self.run, *parts))

    def publisher(self, *parts: str, reliable: bool) -> zenoh.Publisher:
        """Declares a publisher; `reliable` topics block instead of dropping under congestion."""
        if reliable:
            return self.session.declare_publisher(self.key(*parts), congestion_control=zenoh.CongestionControl.BLOCK,
                                                  reliability=zenoh.Reliability.RELIABLE)
        return self.session.declare_publisher(self.key(*parts), congestion_control=zenoh.CongestionControl.DROP)

    def subscriber(self, *parts: str, latest: bool = False, capacity: int = 4096,
                   drop_oldest: bool = False) -> zenoh.Subscriber:
        """Declares a channel subscriber: a ring of one (latest wins), a FIFO of `capacity`, or with
        `drop_oldest` a ring of `capacity`. A full FIFO blocks the session's receiving thread until the
        service reads it, which stalls every other topic of that session too: a topic that anyone can flood
        and whose reader is slow (control, weights) takes a ring, which drops the oldest instead."""
        if latest:
            handler = zenoh.handlers.RingChannel(1)
        elif drop_oldest:
            handler = zenoh.handlers.RingChannel(capacity)
        else:
            handler = zenoh.handlers.FifoChannel(capacity)
        return self.session.declare_subscriber(self.key(*parts), handler)

    def queryable(self, *parts: str, capacity: int = 256) -> zenoh.Queryable:
        """Declares a queryable whose queries are read from a FIFO channel in the service loop."""
        return self.session.declare_queryable(self.key(*parts), zenoh.handlers.FifoChannel(capacity))

    def get(self, *parts: str, payload: bytes | None = None, timeout: float = 10.0):
        """Sends a query; returns the reply handler (iterate it, or call recv/try_recv)."""
        topic = "/".join(parts)
        self.queries_sent[topic] = self.queries_sent.get(topic, 0) + 1
        return self.session.get(self.key(*parts), zenoh.handlers.FifoChannel(16), payload=payload,
                                timeout=timeout, congestion_control=zenoh.CongestionControl.BLOCK)

    @staticmethod
    def replies(handler, idle: Callable[[], None], *, stop: Callable[[], bool] = lambda: False,
                poll_s: float = 0.002) -> Iterator[zenoh.Reply]:
        """Yields the replies of a query (the handler `get` returned) as they arrive, until the query ends
        (all answered, or its timeout) or `stop()` is true, calling `idle()` while none is waiting: a service
        that waits on a query keeps answering its own queryables meanwhile (the learner waiting for a batch
        still serves `weights/latest` to a worker that joined after its last publication), and a service asked
        to stop does not wait for the query's timeout."""
        while not stop():
            try:
                reply = handler.try_recv()
            except zenoh.ZError:  # the channel is closed: the query is over
                return
            if reply is None:
                idle()
                time.sleep(poll_s)
            else:
                yield reply

    def alive_token(self, service: str, ident: str) -> zenoh.LivelinessToken:
        """Declares this process's membership token alive/<service>/<id>."""
        return self.session.liveliness().declare_token(self.key(ALIVE, service, ident))

    def members(self, service: str = "*", timeout: float = 2.0) -> list[str]:
        """Returns the ids of the live members of a service (`*`: all, as service/id)."""
        replies = self.session.liveliness().get(self.key(ALIVE, service, "*"), timeout=timeout)
        prefix = self.key(ALIVE) + "/"
        names = []
        for reply in replies:
            if reply.ok is not None:
                name = str(reply.ok.key_expr)[len(prefix):]
                names.append(name if service == "*" else name.split("/", 1)[1])
        return sorted(names)

    def close(self) -> None:
        """Closes the session (always before the interpreter exits: a blocked recv would abort it)."""
        try:
            self.session.close()
        except zenoh.ZError:
            pass
