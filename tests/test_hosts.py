"""A run across hosts from one hosts file, with security on: a head and two worker hosts, an intruder, a monitor,
and links that go down.

The hosts are network namespaces this test makes: the head holds the router's address (10.<n>.0.1 on its
loopback) and one veth link to each other host (10.<n>.<k>.0/24), through which they route to it; nothing
leaves them. Needs root and iproute2, as CI has.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import quick_config_file

from zenzero.deploy.certs import make_for_hosts
from zenzero.deploy.hosts import load_hosts
from zenzero.testing.intruder import FORGED_VERSION
from zenzero.testing.netns import Network
from zenzero.tools.run_log import read_jsonl

OUTAGE_S = 15.0


@pytest.fixture
def network():
    net = Network(["worker-1", "worker-2", "outsider"])
    try:
        net.up()
        yield net
    finally:
        net.down()


def last_metrics(run_dir: Path) -> dict[str, dict]:
    """Returns each sender's latest values so far, merged over its messages."""
    last: dict[str, dict] = {}
    for record in read_jsonl(run_dir / "metrics.jsonl"):
        last[record["id"]] = {**last.get(record["id"], {}), **record}
    return last


def _stored(run_dir: Path) -> dict[str, int]:
    """Returns the arranger's stored seq per collector id (summed over incarnations), as last reported."""
    arranger = last_metrics(run_dir).get("arranger", {})
    out: dict[str, int] = {}
    for key, value in arranger.items():
        if key.startswith("stored_seq/"):
            cid = key[len("stored_seq/"):].split("#")[0]
            out[cid] = out.get(cid, 0) + int(value) + 1
    return out


def _wait(what: str, predicate, timeout: float, head: subprocess.Popen):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        assert head.poll() is None, f"the head exited while waiting for {what}"
        time.sleep(0.5)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


def _learner_step(run_dir: Path) -> int:
    return int(last_metrics(run_dir).get("learner", {}).get("learner_step", 0))


def test_a_secured_run_across_hosts_survives_intruders_and_outages(network, tmp_path):
    workers = ["worker-1", "worker-2"]
    hosts_file = tmp_path / "hosts.yaml"
    hosts_file.write_text(json.dumps({
        "head": {"name": "head", "address": network.address, "port": 7447},
        "workers": [{"name": w, "collectors": 1} for w in workers],
        "monitors": ["laptop"], "security": {"tls": True, "certs": "certs"}}))
    hosts = load_hosts(hosts_file)
    make_for_hosts(hosts)
    run = f"hosts-{os.getpid()}"
    config = quick_config_file(tmp_path, run, hosts.endpoint, [
        "learner.max_steps=100000", "run.max_wall_s=400", "run.progress_interval_s=2", "run.goal_return=1000",
        "collector.resend_after_s=3", "collector.max_unacked_segments=1000", "run.final_eval_timeout_s=0"])
    runs = tmp_path / "runs"
    zenzero = [sys.executable, "-m", "zenzero.cli"]
    head_log = (tmp_path / "head.log").open("w")
    head = network.run("head", *zenzero, "launch", str(config), "--role", "head", "--hosts", str(hosts_file),
                       f"--set=run.runs_dir={runs}", stdout=head_log, stderr=subprocess.STDOUT)
    procs = {}
    try:
        run_dir = _wait("the run directory", lambda: next(runs.glob(f"{run}-*"), None), 60, head)
        for w in workers:
            procs[w] = network.run(w, *zenzero, "launch", str(config), "--role", "worker", "--hosts",
                                   str(hosts_file), "--host", w, f"--set=run.runs_dir={tmp_path / w}",
                                   stdout=(tmp_path / f"{w}.log").open("w"), stderr=subprocess.STDOUT)
        ids = [f"{w}-0" for w in workers]
        _wait("segments from both workers", lambda: all(_stored(run_dir).get(c, 0) > 0 for c in ids), 120, head)
        _wait("the learner to step", lambda: _learner_step(run_dir) > 0, 60, head)

        # an outsider: no credentials at all, the CA's certificate but none of its own, plain TCP
        intruder = [sys.executable, "-m", "zenzero.testing.intruder"]
        certs = hosts.certs
        for extra in ([], ["--certs", str(certs / "worker-1"), "--ca-only"]):
            result = json.loads(network.output("outsider", *intruder, "connect", hosts.endpoint, *extra))
            assert not result["connected"], (extra, result)
        plain = json.loads(network.output("outsider", *intruder, "connect", f"tcp/{network.address}:7447"))
        assert not plain["connected"]
        # ... and with a worker's collector credentials copied onto it
        stolen = tmp_path / "stolen"
        shutil.copytree(certs / "worker-1", stolen)
        forged = json.loads(network.output("outsider", *intruder, "forge", hosts.endpoint, run, "--certs",
                                           str(stolen), "--impersonate", "worker-2-0", "--seconds", "8"))
        print("intruder with collector credentials:", forged)
        assert forged["weights_heard"] > 0 and forged["forged_weights_put"] > 0  # it tried
        assert forged["batch_queries_received"] == 0  # the learner's batch requests never reached it
        # a monitor with monitor credentials sees every topic
        snapshot = json.loads(network.output("outsider", *zenzero, "monitor", "--connect", hosts.endpoint,
                                             "--certs", str(certs / "laptop"), "--run", run, "--once", "--json"))
        seen = {name for name, t in snapshot["topics"].items() if (t.get("messages") or 0) > 0}
        print("the monitor saw:", sorted(seen))
        assert {"segment", "segment-ack", "weights", "priorities", "limiter", "metrics"} <= seen, snapshot["topics"]
        assert snapshot["acl_denied"] > 0  # the router's counts reach the monitor
        time.sleep(3)  # a router metrics interval
        router = last_metrics(run_dir).get("router", {})
        print("denied at the router:", {k: v for k, v in router.items() if k.startswith("acl_denied")})
        assert router.get("acl_denied/put/weights", 0) > 0
        assert router.get("acl_denied/declare_queryable/batch", 0) > 0
        assert router.get("acl_denied/put/segment/worker-2-0", 0) > 0
        assert router.get("acl_denied/put/limiter", 0) > 0

        # a worker's link down for 15 s: the other worker and the learner go on; it rejoins and delivers
        before = _stored(run_dir)
        step = _learner_step(run_dir)
        network.set_link("worker-1", up=False)
        time.sleep(OUTAGE_S)
        during = _stored(run_dir)
        assert during.get("worker-2-0", 0) > before["worker-2-0"]  # training went on throughout
        assert _learner_step(run_dir) > step
        network.set_link("worker-1", up=True)
        _wait("worker-1 to deliver again", lambda: _stored(run_dir).get("worker-1-0", 0) > during["worker-1-0"],
              60, head)
        # the head's links down for 15 s: both workers pause, then go on
        network.set_link("worker-1", up=False)
        network.set_link("worker-2", up=False)
        time.sleep(OUTAGE_S)
        paused = _stored(run_dir)
        network.set_link("worker-1", up=True)
        network.set_link("worker-2", up=True)
        _wait("both workers to deliver after the head's outage",
              lambda: all(_stored(run_dir).get(c, 0) > paused[c] for c in ids), 60, head)

        # the workers stop first (each acknowledges what it has), then the head
        for w in workers:
            procs[w].send_signal(signal.SIGTERM)
        for w in workers:
            procs[w].wait(timeout=60)
        time.sleep(2)
        head.send_signal(signal.SIGINT)
        head.wait(timeout=120)
    finally:
        for p in [*procs.values(), head]:
            if p.poll() is None:
                p.kill()
                p.wait()
        head_log.close()
    out = (tmp_path / "head.log").read_text()
    assert head.returncode == 130, out[-3000:]
    records = read_jsonl(run_dir / "metrics.jsonl")
    learner_versions = [r.get("weights_version", -1) for r in records if r["service"] == "learner"]
    collector_versions = [r["model_version"] for r in records if r["service"] == "collector" and "model_version" in r]
    assert collector_versions and max(collector_versions) <= max(learner_versions) < FORGED_VERSION
    last = last_metrics(run_dir)
    stored = _stored(run_dir)
    for cid in ids:
        c = last[cid]
        print(f"{cid}: produced {c['segments_sent']}, resent {c['segments_resent']}, unacknowledged at its stop "
              f"{c['segments_unacked']}, stored {stored[cid]}")
        assert c["segments_unacked"] == 0
        assert stored[cid] == c["segments_sent"]  # every segment produced, the outages' too, stored once
        assert c["segments_resent"] > 0  # the outages' segments came again after them
    print(f"arranger: duplicates dropped {last['arranger'].get('duplicates', 0)}; learner step "
          f"{last['learner']['learner_step']}")
