"""kill -9 of the arranger in the middle of a run, then a restart: every segment a collector produced is
stored exactly once, the limiter's counts carry on, and training continues."""

from __future__ import annotations

import os
import signal
import time

from conftest import CARTPOLE, MetricsWatcher, quick_config_file, start_service, stop

from zenzero.bus import topics
from zenzero.bus.delivery import SegmentSender
from zenzero.bus.messages import LimiterState
from zenzero.bus.runtime import ServiceRuntime
from zenzero.bus.session import Bus
from zenzero.config import load_config
from zenzero.specs import DataSpec
from zenzero.testing.fakes import segment


def _stored_seq(arranger: dict, collector: str) -> int:
    keys = [k for k in arranger if k.startswith(f"stored_seq/{collector}#")]
    assert len(keys) == 1, keys
    return int(arranger[keys[0]])


def _poll_for(sender: SegmentSender, seconds: float, until=lambda: False) -> None:
    """Polls the sender for `seconds`, or until `until()`."""
    end = time.monotonic() + seconds
    while time.monotonic() < end and not until():
        sender.poll()
        time.sleep(0.01)


def test_kill_9_of_the_arranger_loses_and_duplicates_nothing(router, tmp_path):
    endpoint, run, bus = router
    config = quick_config_file(tmp_path, run, endpoint, [
        "arranger.snapshot_interval_s=2", "arranger.replay_ratio=4", "collector.resend_after_s=1",
        "arranger.metrics_interval_s=0.3", "collector.max_unacked_segments=16"])
    run_dir = tmp_path / "run"
    watcher = MetricsWatcher(bus)
    arranger = start_service("arranger", config, "arranger", tmp_path, "--run-dir", str(run_dir))
    learner = start_service("learner", config, "learner", tmp_path, "--run-dir", str(run_dir))
    collectors = {name: start_service("collector", config, name, tmp_path) for name in ("c0", "c1")}
    procs = [learner, *collectors.values()]
    try:
        assert watcher.wait(lambda m: m.get("arranger", {}).get("inserted_positions", 0) >= 600
                            and m.get("learner", {}).get("learner_step", 0) >= 5
                            and m["arranger"].get("uptime_s", 0) > 3, 120), watcher.latest
        before = dict(watcher.latest["arranger"])
        os.kill(arranger.pid, signal.SIGKILL)
        arranger.wait()
        steps_at_kill = watcher.latest["learner"]["learner_step"]
        time.sleep(2.0)  # collectors keep playing until too many segments wait for an acknowledgement
        watcher.latest.pop("arranger")
        arranger = start_service("arranger", config, "arranger", tmp_path, "--run-dir", str(run_dir))
        assert watcher.wait(lambda m: "arranger" in m, 60)
        first = dict(watcher.latest["arranger"])
        # the limiter's counts and the replay carried on from the snapshot and the log, not from zero
        assert first["limiter/inserts"] > 0 and first["limiter/samples"] > 0
        assert first["limiter/inserts"] >= before["limiter/inserts"] * 0.5
        # training continues and collection resumes
        assert watcher.wait(lambda m: m["learner"]["learner_step"] >= steps_at_kill + 20
                            and m["arranger"]["inserted_positions"] >= before["inserted_positions"] + 300, 120)
        for name, process in collectors.items():
            assert stop(process) == 0, name  # a collector waits a little for its last acknowledgements
        # segments held while the limiter closed inserts go in as the learner samples on
        assert watcher.wait(lambda m: m["arranger"]["pending_segments"] == 0, 60), watcher.latest["arranger"]
        time.sleep(1.0)
        final = watcher.latest["arranger"]
        assert final["evicted_positions"] == 0
        produced_positions = 0
        for name in collectors:
            c = watcher.latest[name]
            assert _stored_seq(final, name) == c["segments_sent"] - 1, (name, c, final)
            produced_positions += c["positions_sent"]
        assert final["inserted_positions"] == produced_positions, (final, produced_positions)
        assert any(watcher.latest[name]["segments_resent"] > 0 for name in collectors)
        print("recovery:",
              {k: final[k] for k in ("inserted_positions", "duplicates", "limiter/inserts", "limiter/samples")},
              {n: watcher.latest[n]["segments_resent"] for n in collectors},
              "first after restart:", first["inserted_positions"])
    finally:
        for process in [*procs, arranger]:
            stop(process)


def test_a_collector_does_not_resend_while_the_limiter_holds_inserts_closed(router):
    """While the limiter holds inserts closed the arranger keeps what it got without acknowledging it: the
    sender waits (a 400-step Atari segment is 12 MB) and resends only once inserts are open again and the
    arranger stays silent for resend_after_s."""
    endpoint, run, bus = router
    config = load_config(CARTPOLE, [f"run.name={run}"])
    limiter = bus.publisher(topics.LIMITER, reliable=True)

    def limiter_says(insert_open: bool) -> None:
        limiter.put(LimiterState(sender="arranger", inserts=100, samples=0, size=100, replay_ratio=64.0, ratio=0.0,
                                 insert_open=insert_open, sample_open=True).to_bytes())

    client = Bus.open(run, "client", connect=[endpoint])
    try:
        with ServiceRuntime("collector", config, bus=client, ident="c0") as runtime:
            sender = SegmentSender(runtime, max_unacked=8, resend_after_s=0.2)

            time.sleep(0.5)  # the subscriptions reach the router
            limiter_says(False)
            _poll_for(sender, 10.0, until=lambda: not sender.insert_open)  # the collector has heard it
            sender.send(segment(DataSpec.discrete((4,), 2), 10))
            _poll_for(sender, 1.5)  # seven resend periods, inserts closed
            assert not sender.insert_open and sender.paused is not None and sender.resent == 0
            limiter_says(True)
            _poll_for(sender, 0.1)
            assert sender.insert_open and sender.resent == 0  # the wait for acks starts when inserts open
            _poll_for(sender, 0.5)
            assert sender.resent >= 1  # open and silent: resent
    finally:
        client.close()


def test_a_segment_sent_after_a_quiet_spell_waits_resend_after_s_for_its_ack(router):
    """Games that end together send segments in bursts minutes apart (Go: 48 games of about 90 moves): the
    silence that calls for a resend counts from the first unacknowledged send, not from the last ack before
    the quiet spell (which resent every segment of such a burst at once)."""
    endpoint, run, bus = router
    config = load_config(CARTPOLE, [f"run.name={run}"])
    client = Bus.open(run, "client", connect=[endpoint])
    try:
        with ServiceRuntime("collector", config, bus=client, ident="c0") as runtime:
            sender = SegmentSender(runtime, max_unacked=8, resend_after_s=0.5)

            _poll_for(sender, 1.0)  # quiet: nothing sent, nothing to acknowledge, for twice resend_after_s
            sender.send(segment(DataSpec.discrete((4,), 2), 10))
            _poll_for(sender, 0.3)
            assert sender.resent == 0  # sent 0.3 s ago: not yet silent
            _poll_for(sender, 0.5)
            assert sender.resent == 1  # no arranger answered for 0.8 s: resent once
    finally:
        client.close()
