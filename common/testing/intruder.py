"""What a host that should not act on a run tries, for the multi-host tests (tests/test_hosts.py):
`python -m zenzero.testing.intruder connect ENDPOINT [--certs DIR --role ROLE]` prints whether a session
opens; `... forge ENDPOINT RUN --certs DIR` connects with (a collector's) credentials and, for a few seconds,
republishes the real weights under a huge version, offers to answer `batch`, and publishes as another
host's collector and as the limiter; it prints, as JSON, what it did and how many batch queries reached it."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time

import zenoh

from zenzero.bus import topics
from zenzero.bus.messages import LimiterState, MessageError, Weights, decode_message
from zenzero.bus.session import Bus
from zenzero.deploy.security import client_settings

FORGED_VERSION = 1_000_000


def connect(endpoint: str, settings: dict | None) -> dict:
    try:
        bus = Bus.open("*", "client", connect=[endpoint], settings=settings)
    except zenoh.ZError as exc:
        return {"connected": False, "error": str(exc)}
    bus.close()
    return {"connected": True}


def forge(endpoint: str, run: str, settings: dict, seconds: float, impersonate: str) -> dict:
    bus = Bus.open(run, "client", connect=[endpoint], settings=settings)
    out = {"connected": True, "weights_heard": 0, "forged_weights_put": 0, "batch_queries_received": 0,
           "impersonated_segments_put": 0, "forged_limiter_put": 0}
    try:
        weights = bus.subscriber(topics.WEIGHTS, latest=True)
        batch = bus.queryable(topics.BATCH)
        forged_weights = bus.session.declare_publisher(bus.key(topics.WEIGHTS))
        other = bus.session.declare_publisher(bus.key(topics.SEGMENT, impersonate))
        limiter = bus.session.declare_publisher(bus.key(topics.LIMITER))
        deadline = time.monotonic() + seconds
        real = None
        while time.monotonic() < deadline:
            if (sample := weights.try_recv()) is not None:
                try:
                    real = decode_message(sample.payload.to_bytes(), Weights)
                    out["weights_heard"] += 1
                except MessageError:
                    pass
            if real is not None:
                forged_weights.put(dataclasses.replace(real, sender="learner", version=FORGED_VERSION).to_bytes())
                out["forged_weights_put"] += 1
            while (query := batch.try_recv()) is not None:
                out["batch_queries_received"] += 1
                query.drop()
            other.put(b"\x00" * 64)
            out["impersonated_segments_put"] += 1
            closed = LimiterState(sender="arranger", inserts=0, samples=0, size=0, replay_ratio=0.0, ratio=0.0,
                                  insert_open=False, sample_open=False)
            limiter.put(closed.to_bytes())  # inserts closed: the collectors would stop
            out["forged_limiter_put"] += 1
            time.sleep(0.2)
    finally:
        bus.close()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m zenzero.testing.intruder")
    parser.add_argument("action", choices=("connect", "forge"))
    parser.add_argument("endpoint")
    parser.add_argument("run", nargs="?", default="*")
    parser.add_argument("--certs", default=None)
    parser.add_argument("--role", default="collector")
    parser.add_argument("--ca-only", action="store_true", help="TLS with the CA's certificate but no own one")
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--impersonate", default="other-0", help="the collector id whose segments it forges")
    args = parser.parse_args(argv)
    settings = client_settings(args.certs, args.role) if args.certs and not args.ca_only else None
    if args.ca_only:
        settings = {"transport/link/tls/root_ca_certificate": f"{args.certs}/ca.pem"}
    if args.action == "connect":
        result = connect(args.endpoint, settings)
    else:
        result = forge(args.endpoint, args.run, settings, args.seconds, args.impersonate)
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
