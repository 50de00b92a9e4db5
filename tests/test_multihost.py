"""Two hosts: the run launched on one, a collector started on another joins it over the network.

The hosts are two network namespaces this test makes (`zenzero.testing.netns`), joined by a veth pair with
addresses inside them; nothing leaves them. Needs root and iproute2, as CI has.
"""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import last_metrics, launch_command

from zenzero.testing.netns import Network


@pytest.fixture
def two_hosts():
    net = Network(["worker"])
    try:
        net.up()
        yield net
    finally:
        net.down()


def test_a_collector_on_another_host_joins_the_run(two_hosts, tmp_path):
    net = two_hosts
    endpoint = f"tcp/{net.address}:7447"
    command = launch_command(endpoint, tmp_path / "runs", "run.collectors=0", "learner.max_steps=40",
                             "run.max_wall_s=200", "run.progress_interval_s=1", "run.goal_return=1000")
    launcher = net.run("head", *command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    remote = None
    try:
        lines = []
        for line in launcher.stdout:
            lines.append(line)
            if line.startswith("["):
                break
        run_dir = next((tmp_path / "runs").glob("*"))
        log = (tmp_path / "remote.log").open("w")
        remote = net.run("worker", sys.executable, "-m", "zenzero.cli", "collector", "--config",
                         str(run_dir / "config.yaml"), "--connect", endpoint, "--id", "remote",
                         stdout=log, stderr=subprocess.STDOUT)
        out, _ = launcher.communicate(timeout=240)
        out = "".join(lines) + out
    finally:
        if launcher.poll() is None:
            launcher.kill()
        if remote is not None:
            remote.terminate()
            remote.wait(timeout=30)
    assert launcher.returncode == 0, out
    assert "stopping: learner finished" in out  # it could only train on the remote collector's segments
    last = last_metrics(run_dir)
    assert last["remote"]["env_steps"] > 0 and last["remote"]["model_version"] > 0
    stored = [v for k, v in last["arranger"].items() if k.startswith("stored_seq/remote#")]
    assert stored and stored[0] >= 0
    assert last["learner"]["learner_step"] >= 40
