"""Real zenoh sessions on loopback: reliable topics lose nothing, queries answer, membership shows."""

import time

import numpy as np

from zenzero.bus import topics
from zenzero.bus.messages import Segment, decode_message
from zenzero.bus.session import Bus
from zenzero.specs import DataSpec
from zenzero.testing.fakes import segment


def _segment(seq: int) -> Segment:
    return segment(DataSpec.discrete((4,), 2), 5, seq=seq, collector="c1", incarnation=1, terminated=False,
                   rng=np.random.default_rng(seq))


def test_block_publisher_delivers_a_burst_in_order(router):
    endpoint, run, _ = router
    a = Bus.open(run, "client", connect=[endpoint])
    b = Bus.open(run, "client", connect=[endpoint])
    try:
        sub = b.subscriber(topics.SEGMENT, "*", capacity=10_000)
        time.sleep(0.5)
        pub = a.publisher(topics.SEGMENT, "c1", reliable=True)
        for seq in range(2000):
            pub.put(_segment(seq).to_bytes())
        received = []
        deadline = time.monotonic() + 20
        while len(received) < 2000 and time.monotonic() < deadline:
            sample = sub.try_recv()
            if sample is None:
                time.sleep(0.005)
                continue
            assert str(sample.key_expr) == f"zenzero/{run}/segment/c1"
            received.append(decode_message(sample.payload.to_bytes(), Segment).seq)
        assert received == list(range(2000))
    finally:
        a.close()
        b.close()


def test_query_and_liveliness(router):
    endpoint, run, router_bus = router
    a = Bus.open(run, "client", connect=[endpoint])
    b = Bus.open(run, "client", connect=[endpoint])
    try:
        queryable = b.queryable(topics.BATCH)
        token = b.alive_token("arranger", "arr-1")
        time.sleep(0.5)
        assert a.members("arranger") == ["arr-1"]
        assert router_bus.members() == ["arranger/arr-1"]
        handler = a.get(topics.BATCH, payload=b"ask", timeout=5)
        deadline = time.monotonic() + 5
        while (query := queryable.try_recv()) is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert query is not None and query.payload.to_bytes() == b"ask"
        query.reply(query.key_expr, b"answer")
        replies = [r.ok.payload.to_bytes() for r in handler if r.ok is not None]
        assert replies == [b"answer"]
        token.undeclare()
        time.sleep(0.3)
        assert a.members("arranger") == []
    finally:
        a.close()
        b.close()


def test_sessions_in_other_runs_do_not_hear_each_other(router):
    endpoint, run, _ = router
    a = Bus.open(run, "client", connect=[endpoint])
    other = Bus.open(run + "-other", "client", connect=[endpoint])
    try:
        sub = other.subscriber(topics.SEGMENT, "*")
        time.sleep(0.3)
        a.publisher(topics.SEGMENT, "c1", reliable=True).put(b"x")
        time.sleep(0.5)
        assert sub.try_recv() is None
    finally:
        a.close()
        other.close()
