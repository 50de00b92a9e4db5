"""Segments per second and MB/s from a collector host to the head over a plain TCP link, a mutual-TLS link, a
mutual-TLS link with the head's access control, and with its denial counting too (what `--role head` runs:
zenoh's access-control log read back), between two
network namespaces joined by a veth pair (needs root and iproute2; nothing leaves the namespaces). Shared
memory is off: namespaces share /dev/shm, which two hosts would not.

    sudo python bench/perf/tls.py [--seconds 8]

For CartPole-sized segments (200 positions of 4 floats) and Atari-sized ones (400 positions of 4 stacked
64x64 frames), the sender publishes real Segment messages with congestion control BLOCK as fast as the link
takes them, for `--seconds`; the head's router (its own session subscribes, as the arranger's would across
the loopback) counts what arrives. Prints each transport's rate and its ratio to plain TCP.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import zenoh

from zenzero.bus.session import Bus
from zenzero.deploy.certs import make_for_hosts
from zenzero.deploy.denials import LOG_FILTER, DenialCounter, OutputTap
from zenzero.deploy.hosts import load_hosts
from zenzero.deploy.identities import ROUTER, Credentials
from zenzero.deploy.security import access_control, client_tls, router_tls
from zenzero.testing.netns import Network
from zenzero.testing.peers import segment

RUN = "bench-tls"
SIZES = {"cartpole": ((4,), 2, 200), "atari": ((4, 64, 64), 6, 400)}  # obs shape, actions, positions
TRANSPORTS = ("tcp", "tls", "tls+acl", "tls+acl+count")


NO_SHM = {"transport/shared_memory/enabled": False}  # namespaces share /dev/shm: hosts would not


def receive(transport: str, address: str, certs: str, seconds: float) -> dict:
    """Runs the head: a router whose own subscriber counts segments until the sender has sent for `seconds`."""
    settings = dict(NO_SHM)
    if transport != "tcp":
        settings |= router_tls(Credentials.of(Path(certs) / "head", ROUTER))
        if transport.startswith("tls+acl"):
            settings["access_control"] = access_control(RUN, ["worker"], [])
        if transport == "tls+acl+count":
            counter = DenialCounter()
            OutputTap(counter.feed)
            zenoh.init_log_from_env_or(LOG_FILTER)
    proto = "tcp" if transport == "tcp" else "tls"
    bus = Bus.open(RUN, "router", listen=[f"{proto}/{address}:7447"], settings=settings)
    sub = bus.subscriber("segment", "*", capacity=100_000)
    print("ready", file=sys.stderr, flush=True)
    count = size = 0
    first = last = None
    idle_until = time.monotonic() + seconds + 30
    while time.monotonic() < idle_until:
        sample = sub.try_recv()
        if sample is None:
            if last is not None and time.monotonic() - last > 2.0:
                break
            time.sleep(0.001)
            continue
        now = time.monotonic()
        first = first or now
        last = now
        count += 1
        size += len(sample.payload)
    bus.close()
    span = (last - first) if first and last and last > first else float("nan")
    return {"segments": count, "bytes": size, "seconds": span}


def send(transport: str, address: str, certs: str, kind: str, seconds: float) -> None:
    settings = dict(NO_SHM)
    if transport != "tcp":
        settings |= client_tls(Credentials.of(Path(certs) / "worker", "collector"))
    proto = "tcp" if transport == "tcp" else "tls"
    bus = Bus.open(RUN, "client", connect=[f"{proto}/{address}:7447"], settings=settings)
    obs, actions, steps = SIZES[kind]
    payloads = [segment("worker-0", 1, i, steps, obs, actions).to_bytes() for i in range(4)]
    pub = bus.publisher("segment", "worker-0", reliable=True)
    time.sleep(1.0)  # the router's subscriber is known here before the first put
    deadline = time.monotonic() + seconds
    n = 0
    while time.monotonic() < deadline:
        pub.put(payloads[n % len(payloads)])
        n += 1
    time.sleep(0.5)
    bus.close()


def measure(net: Network, certs: str, transport: str, kind: str, seconds: float) -> dict:
    me = [sys.executable, __file__]
    head = net.run("head", *me, "--role", "receive", "--transport", transport, "--address", net.address,
                   "--certs", certs, "--seconds", str(seconds), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                   text=True)
    assert head.stderr.readline().strip() == "ready"
    subprocess.run(net.command("worker", *me, "--role", "send", "--transport", transport, "--address", net.address,
                               "--certs", certs, "--kind", kind, "--seconds", str(seconds)), check=True)
    _, err = head.communicate(timeout=seconds + 60)
    return json.loads(err.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--role", choices=("bench", "receive", "send"), default="bench")
    parser.add_argument("--transport", choices=TRANSPORTS, default="tcp")
    parser.add_argument("--address", default="")
    parser.add_argument("--certs", default="")
    parser.add_argument("--kind", choices=tuple(SIZES), default="cartpole")
    args = parser.parse_args()
    if args.role == "receive":
        print(json.dumps(receive(args.transport, args.address, args.certs, args.seconds)), file=sys.stderr, flush=True)
        os._exit(0)  # the tap's thread holds stdout (where it reads zenoh's log)
    if args.role == "send":
        send(args.transport, args.address, args.certs, args.kind, args.seconds)
        return 0
    net = Network(["worker"])
    try:
        net.up()
        with tempfile.TemporaryDirectory() as tmp:
            hosts_file = Path(tmp) / "hosts.yaml"
            hosts_file.write_text(json.dumps({"head": {"name": "head", "address": net.address},
                                              "workers": [{"name": "worker", "collectors": 1}]}))
            make_for_hosts(load_hosts(hosts_file))
            certs = str(Path(tmp) / "certs")
            print(f"{'segments':<9} {'transport':<13} {'segment MB':>10} {'segments/s':>11} {'MB/s':>8} "
                  f"{'vs tcp':>7}")
            for kind in SIZES:
                base = None
                for transport in TRANSPORTS:
                    r = measure(net, certs, transport, kind, args.seconds)
                    rate, mbs = r["segments"] / r["seconds"], r["bytes"] / r["seconds"] / 1e6
                    base = base or rate
                    print(f"{kind:<9} {transport:<13} {r['bytes'] / max(r['segments'], 1) / 1e6:>10.3f} "
                          f"{rate:>11.1f} {mbs:>8.1f} {rate / base:>7.2f}", flush=True)
    finally:
        net.down()
    return 0


if __name__ == "__main__":
    sys.exit(main())
