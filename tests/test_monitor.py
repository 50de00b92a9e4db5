"""`zenzero monitor` against a short training run: every topic shows traffic and every service is a member;
a killed collector leaves the member list within 2 s; no router is a one-line error."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time

import pytest
from conftest import launch_command, start_service, stop

from zenzero.bus import topics
from zenzero.bus.session import Bus, free_tcp_endpoint
from zenzero.tools.monitor.state import Monitor

RUN = "monitored"
PUBSUB = (topics.SEGMENT, topics.SEGMENT_ACK, topics.WEIGHTS, topics.PRIORITIES, topics.LIMITER, topics.METRICS)
QUERIES = (topics.BATCH, topics.WEIGHTS_LATEST, topics.REANALYZE_JOB)


def monitor_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "zenzero.cli", "monitor", *args]


def _wait_for_line(path, pattern: str, process: subprocess.Popen, timeout: float) -> re.Match:
    """Returns the first match of `pattern` in the file the process writes to, failing if it exits first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        match = re.search(pattern, path.read_text())
        if match:
            return match
        assert process.poll() is None, path.read_text()
        time.sleep(0.2)
    raise AssertionError(f"no {pattern!r} after {timeout} s:\n{path.read_text()}")


@pytest.fixture(scope="module")
def training(tmp_path_factory):
    """Yields (endpoint, run dir root) of a quick run whose learner is stepping."""
    tmp = tmp_path_factory.mktemp("monitor")
    endpoint = free_tcp_endpoint()
    log = tmp / "launch.log"
    command = launch_command(endpoint, tmp / "runs", f"run.name={RUN}", "run.max_wall_s=120",
                             "run.progress_interval_s=0.5", "run.goal_return=1000000")
    with log.open("w") as out:
        launcher = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT)
    try:
        _wait_for_line(log, r"learner step [1-9]", launcher, timeout=60)
        yield endpoint, tmp
    finally:
        if launcher.poll() is None:
            launcher.send_signal(signal.SIGINT)
        try:
            launcher.wait(timeout=30)
        except subprocess.TimeoutExpired:
            launcher.kill()
            launcher.wait()


def test_snapshot_shows_every_topic_and_member(training):
    endpoint, _ = training
    as_json = subprocess.Popen(monitor_command("--connect", endpoint, "--run", RUN, "--once", "--json",
                                               "--window", "3"),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # without --run it finds the only run on the router; without --json it prints the tables
    as_tables = subprocess.Popen(monitor_command("--connect", endpoint, "--once", "--window", "1"),
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = as_json.communicate(timeout=30)
    assert as_json.returncode == 0, err
    snap = json.loads(out)
    assert snap["run"] == RUN
    for topic in PUBSUB:
        row = snap["topics"][topic]
        assert row["kind"] == "pubsub" and row["messages_per_s"] > 0 and row["mb_per_s"] > 0, (topic, row)
        assert row["last_s"] < 3
    assert snap["topics"][topics.SEGMENT]["keys"] == 2  # one key per collector
    for topic in QUERIES:
        assert snap["topics"][topic]["kind"] == "query", topic
    batch = snap["topics"][topics.BATCH]
    assert batch["messages_per_s"] > 0 and batch["replies_per_s"] > 0, batch
    assert "learner" in batch["source"] and "arranger" in batch["source"]

    members = {(m["service"], m["id"]): m for m in snap["members"]}
    assert set(members) >= {("arranger", "arranger"), ("learner", "learner"), ("collector", "collector-0"),
                            ("collector", "collector-1"), ("evaluator", "evaluator")}, members
    for key in (("arranger", "arranger"), ("learner", "learner"), ("collector", "collector-0")):
        assert members[key]["host"] and members[key]["uptime_s"] > 0, members[key]

    assert snap["limiter"]["size"] > 0 and snap["limiter"]["sample_open"]
    learner = snap["learner"]
    assert learner["learner_step"] > 0 and learner["steps_per_s"] > 0 and "loss" in learner["losses"]
    collectors = snap["collectors"]
    assert set(collectors["each"]) == {"collector-0", "collector-1"}
    assert collectors["env_steps_per_s"] > 0 and collectors["env_steps"] > 0

    tables, err = as_tables.communicate(timeout=30)
    assert as_tables.returncode == 0, err
    assert f"zenzero run {RUN}" in tables
    for word in ("segment-ack", "priorities", "collector-1", "evaluator", "learner", "limiter"):
        assert word in tables, word


def test_a_killed_collector_leaves_the_members_within_2_s(training):
    endpoint, tmp = training
    run_dir = next((tmp / "runs").glob("*"))
    extra = start_service("collector", run_dir / "config.yaml", "extra", tmp, "--connect", endpoint)
    bus = Bus.open(RUN, "client", connect=[endpoint])
    monitor = Monitor(bus, RUN, window=1.0)
    try:
        deadline = time.monotonic() + 40
        while "collector/extra" not in monitor.member_names():
            assert time.monotonic() < deadline and extra.poll() is None, (tmp / "extra.log").read_text()
            monitor.listen(0.1)
        assert "collector/collector-0" in monitor.member_names()
        extra.send_signal(signal.SIGKILL)
        killed = time.monotonic()
        while "collector/extra" in monitor.member_names() and time.monotonic() - killed < 10:
            monitor.listen(0.02)
        gone_after = time.monotonic() - killed
        print(f"the killed collector left the members after {gone_after * 1000:.0f} ms")
        assert gone_after < 2.0
        assert "collector/collector-0" in monitor.member_names()
        assert "extra" not in {c.id for c in monitor.snapshot().collectors}
    finally:
        stop(extra)
        monitor.close()
        bus.close()


def test_no_router_is_a_one_line_error():
    result = subprocess.run(monitor_command("--connect", free_tcp_endpoint(), "--once", "--json"),
                            capture_output=True, text=True, timeout=30)
    assert result.returncode == 1
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "no router answers at tcp/127.0.0.1:" in lines[0], result.stderr
