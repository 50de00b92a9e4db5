"""Faults during a run: services killed with SIGKILL are restarted by the launcher and the run goes on (the
learner and the arranger from their checkpoints, the weight version never going back); a service that keeps
crashing ends the run with a clear message; a killed launcher leaves no orphans; Ctrl-C (SIGINT to the launcher's
process group) and SIGHUP stop every process of a run."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from conftest import alive, launch_command

from zenzero.bus.session import free_tcp_endpoint
from zenzero.tools.run_log import read_jsonl


class Launch:
    """A `zenzero launch` whose output is read as it comes, with the pids it reports."""

    def __init__(self, tmp_path: Path, *overrides: str):
        self.runs = tmp_path / "runs"
        self.endpoint = free_tcp_endpoint()
        command = launch_command(self.endpoint, self.runs, "run.collectors=1", "run.progress_interval_s=1",
                                 "run.goal_return=1000", "run.restart_backoff_s=0.5", "run.final_eval_timeout_s=0",
                                 *overrides)
        # a process group of its own, as a shell gives a command it runs: Ctrl-C goes to that whole group
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                        process_group=0)
        self.lines: list[str] = []
        self.pids: dict[str, int] = {}
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.process.stdout:
            self.lines.append(line)
            if line.startswith("started "):
                self.pids.update({n: int(p) for n, p in re.findall(r"(\S+) \(pid (\d+)\)", line)})
            elif line.startswith("restarted "):
                name, pid = re.match(r"restarted (\S+) \(pid (\d+)\)", line).groups()
                self.pids[name] = int(pid)

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def wait_for(self, what: str, predicate, timeout: float = 90.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if (value := predicate()):
                return value
            assert self.process.poll() is None, f"the launcher exited waiting for {what}:\n{self.output[-3000:]}"
            time.sleep(0.2)
        raise AssertionError(f"timed out waiting for {what}:\n{self.output[-3000:]}")

    def run_dir(self) -> Path:
        return self.wait_for("the run directory", lambda: next(self.runs.glob("*"), None))

    def records(self) -> list[dict]:
        return read_jsonl(self.run_dir() / "metrics.jsonl")

    def latest(self, sender: str) -> dict:
        last: dict = {}
        for r in self.records():
            if r["id"] == sender:
                last.update(r)
        return last

    def kill(self, name: str) -> int:
        pid = self.pids[name]
        os.kill(pid, signal.SIGKILL)
        self.wait_for(f"{name} to be restarted", lambda: self.pids[name] != pid)
        return pid

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait(timeout=60)


def test_killed_services_are_restarted_and_the_run_goes_on(tmp_path):
    run = Launch(tmp_path, "learner.max_steps=100000", "learner.checkpoint_interval=10", "run.max_wall_s=300")
    try:
        run.wait_for("a learner checkpoint", lambda: run.latest("learner").get("learner_step", 0) >= 20)
        inserts_before = None
        for name in ("collector-0", "learner", "arranger", "evaluator"):
            step = run.latest("learner").get("learner_step", 0)
            if name == "arranger":
                inserts_before = run.latest("arranger")["limiter/inserts"]
            run.kill(name)
            # the run goes on: the learner steps again after each restart
            run.wait_for(f"the learner to step after {name} was killed",
                         lambda s=step: run.latest("learner").get("learner_step", 0) > s + 5 or
                         run.process.poll() is not None, timeout=120)
        monitor = subprocess.run([sys.executable, "-m", "zenzero.cli", "monitor", "--connect", run.endpoint, "--once",
                                  "--json", "--window", "2"], capture_output=True, text=True, timeout=60)
        # the services share the launcher's session (one autogroup: `nice zenzero launch` lowers them all) but
        # not its process group, so that Ctrl-C at a terminal, sent to the whole group, reaches the launcher alone
        assert {os.getsid(pid) for pid in run.pids.values()} == {os.getsid(run.process.pid)}
        assert run.process.pid not in {os.getpgid(pid) for pid in run.pids.values()}
        # the run stops as asked once all four came back (waiting for the learner to finish took 3 minutes)
        os.killpg(run.process.pid, signal.SIGINT)  # Ctrl-C
        code = run.process.wait(timeout=90)
    finally:
        run.close()
    out = run.output
    assert code == 130 and "stopping: stopped by SIGINT" in out, out[-3000:]
    assert not [n for n, p in run.pids.items() if alive(p)], "services outlived the run's Ctrl-C"
    for name in ("collector-0", "learner", "arranger", "evaluator"):
        assert f"{name} died (status -9); restarting" in out and f"restarted {name}" in out
    assert "| restarts 4" in out
    assert monitor.returncode == 0, monitor.stderr
    assert json.loads(monitor.stdout)["restarts"] == {"arranger": 1, "collector-0": 1, "evaluator": 1,
                                                      "learner": 1}, monitor.stdout
    records = run.records()
    launcher = [r for r in records if r["service"] == "launcher"]
    assert launcher[-1]["restarts"] == 4 and launcher[-1]["restarts/learner"] == 1
    # the weight version never goes back, across the learner's restart from its checkpoint
    versions = [r["weights_version"] for r in records if r["service"] == "learner" and "weights_version" in r]
    assert versions == sorted(versions), versions
    assert "resumed from" in (run.run_dir() / "logs" / "learner.log").read_text()
    # the arranger restarted from its store: the limiter's counts went on from where they were
    arranger = [r for r in records if r["service"] == "arranger" and "limiter/inserts" in r]
    restart = next(i for i in range(1, len(arranger)) if arranger[i]["uptime_s"] < arranger[i - 1]["uptime_s"])
    assert inserts_before and min(r["limiter/inserts"] for r in arranger[restart:]) >= inserts_before


def test_a_service_that_keeps_crashing_ends_the_run(tmp_path):
    run = Launch(tmp_path, "run.restart_limit=1", "run.max_wall_s=200", "learner.max_steps=100000")
    try:
        run.wait_for("the collector to play", lambda: run.latest("collector-0").get("env_steps", 0) > 0)
        run.kill("collector-0")
        run.wait_for("the restarted collector to start", lambda: alive(run.pids["collector-0"]))
        time.sleep(1.0)
        os.kill(run.pids["collector-0"], signal.SIGKILL)
        code = run.process.wait(timeout=120)
    finally:
        run.close()
    assert code == 1, run.output[-3000:]
    assert "collector-0 failed (status -9); it crashed 2 times within run.restart_window_s" in run.output
    assert "its last log lines" in run.output


def test_a_killed_launcher_leaves_no_orphans_and_sighup_stops_cleanly(tmp_path):
    first = Launch(tmp_path / "a", "run.max_wall_s=200", "learner.max_steps=100000")
    try:
        first.wait_for("the learner to step", lambda: first.latest("learner").get("learner_step", 0) > 0)
        services = dict(first.pids)
        first.process.send_signal(signal.SIGKILL)
        first.process.wait(timeout=30)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and any(alive(p) for p in services.values()):
            time.sleep(0.2)
        assert not [n for n, p in services.items() if alive(p)], "services outlived their killed launcher"
    finally:
        first.close()
    second = Launch(tmp_path / "b", "run.max_wall_s=200", "learner.max_steps=100000")
    try:
        second.wait_for("the learner to step", lambda: second.latest("learner").get("learner_step", 0) > 0)
        second.process.send_signal(signal.SIGHUP)
        code = second.process.wait(timeout=90)
    finally:
        second.close()
    assert code == 130 and "stopping: stopped by SIGHUP" in second.output, second.output[-3000:]
    summary = json.loads((second.run_dir() / "summary.json").read_text())
    assert summary["reason"] == "stopped by SIGHUP"
    assert not [n for n, p in second.pids.items() if alive(p)]


def test_an_unwritable_run_directory_is_one_clear_error(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    command = launch_command(free_tcp_endpoint(), blocker / "runs")
    out = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "cannot write the run directory" in out.stderr and "run.runs_dir" in out.stderr
    assert "Traceback" not in out.stderr


def test_a_checkpoint_that_cannot_be_written_keeps_the_previous_one(tmp_path):
    import pytest
    import torch

    from zenzero.learning.checkpoint import read_checkpoint, save_checkpoint

    path = tmp_path / "checkpoint.pt"
    save_checkpoint({"step": 1, "w": torch.ones(3)}, path)
    (tmp_path / "checkpoint.pt.tmp").mkdir()  # the write cannot happen (as on a full disk)
    with pytest.raises(OSError, match="cannot write"):
        save_checkpoint({"step": 2, "w": torch.zeros(3)}, path)
    assert read_checkpoint(path)["step"] == 1


def test_a_service_stops_when_a_new_launch_of_its_run_begins(router, tmp_path):
    from conftest import quick_config_file

    from zenzero.bus.runtime import LAUNCHER, ServiceRuntime
    from zenzero.bus.session import Bus
    from zenzero.config import load_config

    endpoint, run, bus = router
    config = load_config(quick_config_file(tmp_path, run, endpoint))
    first = bus.alive_token(LAUNCHER, "launch-a")
    client = Bus.open(run, "client", connect=[endpoint])
    try:
        with ServiceRuntime("collector", config, bus=client, ident="c") as runtime:
            deadline = time.monotonic() + 5
            while runtime.launch is None and time.monotonic() < deadline:
                assert runtime.running
                time.sleep(0.05)
            assert runtime.launch == "launch-a"
            first.undeclare()  # the head went away ...
            time.sleep(0.3)
            assert runtime.running
            second = bus.alive_token(LAUNCHER, "launch-b")  # ... and was launched again
            deadline = time.monotonic() + 5
            while runtime.running and time.monotonic() < deadline:
                time.sleep(0.05)
            assert not runtime.running
            assert "a new launch of the run began (launch-b" in runtime._stop_reason
            second.undeclare()
    finally:
        client.close()
