"""At-least-once delivery of segments from a collector: keep each segment until the arranger
acknowledges it, pause when too many are unacknowledged or the limiter closes inserts, and resend
after an arranger restart or a silence."""

from __future__ import annotations

import random
import time
from collections import OrderedDict

import zenoh

from zenzero.bus import topics
from zenzero.bus.messages import LimiterState, Segment, SegmentAck
from zenzero.bus.runtime import ServiceRuntime


class SegmentSender:
    def __init__(self, runtime: ServiceRuntime, max_unacked: int, resend_after_s: float):
        self.runtime = runtime
        self.incarnation = random.getrandbits(62)
        self.max_unacked = max_unacked
        self.resend_after_s = resend_after_s
        self.publisher = runtime.bus.publisher(topics.SEGMENT, runtime.ident, reliable=True)
        self.acks = runtime.bus.subscriber(topics.SEGMENT_ACK, runtime.ident, latest=True)
        self.limiter = runtime.bus.subscriber(topics.LIMITER, latest=True)
        self.arrangers = runtime.bus.session.liveliness().declare_subscriber(
            runtime.bus.key(topics.ALIVE, "arranger", "*"), zenoh.handlers.FifoChannel(64))
        self.unacked: OrderedDict[int, bytes] = OrderedDict()
        self.acked = -1
        self.insert_open = True
        self.last_progress = time.monotonic()
        self.sent = self.resent = self.positions = self.bytes_sent = 0  # bytes: payloads put, resends too

    def send(self, segment: Segment) -> None:
        """Publishes a new segment and keeps it until acknowledged."""
        payload = segment.to_bytes()
        if not self.unacked:  # the silence that calls for a resend counts from the oldest unacknowledged send
            self.last_progress = time.monotonic()
        self.unacked[segment.seq] = payload
        self.publisher.put(payload)
        self.sent += 1
        self.positions += segment.num_positions
        self.bytes_sent += len(payload)

    def poll(self) -> None:
        """Reads acknowledgements, the limiter and arranger membership; resends when needed."""
        sample = self.acks.try_recv()
        if sample is not None:
            ack = self.runtime.receive(sample, SegmentAck)
            if ack is not None and ack.incarnation == self.incarnation and ack.seq > self.acked:
                self.acked = ack.seq
                self.last_progress = time.monotonic()
                while self.unacked and next(iter(self.unacked)) <= ack.seq:
                    self.unacked.popitem(last=False)
        sample = self.limiter.try_recv()
        if sample is not None:
            state = self.runtime.receive(sample, LimiterState)
            if state is not None:
                if state.insert_open and not self.insert_open:
                    self.last_progress = time.monotonic()  # the arranger stores again: its acks are due from now
                self.insert_open = state.insert_open
        rejoined = False
        while (sample := self.arrangers.try_recv()) is not None:
            rejoined |= sample.kind == zenoh.SampleKind.PUT
        # while the limiter holds inserts closed the arranger keeps what it got without acknowledging it: no
        # resends then (a 400-step Atari segment is 12 MB), only when it rejoins or stays silent once open
        silent = self.unacked and self.insert_open and time.monotonic() - self.last_progress > self.resend_after_s
        if self.unacked and (rejoined or silent):
            self.resend()

    def resend(self) -> None:
        for payload in self.unacked.values():
            self.publisher.put(payload)
            self.resent += 1
            self.bytes_sent += len(payload)
        self.last_progress = time.monotonic()

    @property
    def paused(self) -> str | None:
        """Returns why collecting should wait, or None."""
        if len(self.unacked) >= self.max_unacked:
            return f"{len(self.unacked)} segments wait for the arranger's acknowledgement"
        if not self.insert_open:
            return "the arranger's limiter has closed inserts"
        return None

    def flush(self, timeout_s: float) -> int:
        """Waits up to `timeout_s` for every segment to be acknowledged; returns how many were not."""
        deadline = time.monotonic() + timeout_s
        while self.unacked and time.monotonic() < deadline:
            self.poll()
            time.sleep(0.02)
        return len(self.unacked)
