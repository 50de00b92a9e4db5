"""`zenzero launch --resume RUN_DIR`: a stopped run continues from its checkpoints."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from conftest import CARTPOLE, launch_command

from zenzero import cli
from zenzero.bus.session import free_tcp_endpoint


def _learner_records(run_dir) -> list[dict]:
    records = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    return [r for r in records if r["service"] == "learner"]


def _resume(run_dir, endpoint: str, *overrides: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "zenzero.cli", "launch", "--resume", str(run_dir), f"--set=bus.router={endpoint}",
           *[f"--set={o}" for o in overrides]]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def stopped_run(tmp_path_factory) -> Path:
    """Returns the directory of a quick run that stopped at learner step 40 (copy it before changing it)."""
    runs = tmp_path_factory.mktemp("runs")
    first = subprocess.run(launch_command(free_tcp_endpoint(), runs, "learner.max_steps=40", "run.goal_return=1000"),
                           capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stdout + first.stderr
    (run_dir,) = runs.iterdir()
    return run_dir


def _copy(run_dir: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(run_dir, tmp_path / run_dir.name))


def test_a_stopped_run_resumes_where_it_stopped(stopped_run, tmp_path):
    endpoint = free_tcp_endpoint()
    run_dir = _copy(stopped_run, tmp_path)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["learner_step"] == 40
    checkpoint = torch.load(run_dir / "learner" / "checkpoint.pt", weights_only=True)
    assert checkpoint["step"] == 40
    version_before = checkpoint["weights_version"]
    records_before = len(_learner_records(run_dir))

    second = _resume(run_dir, endpoint, "learner.max_steps=80")
    assert second.returncode == 0, second.stdout + second.stderr
    assert "resuming run" in second.stdout
    learner_log = (run_dir / "logs" / "learner.log").read_text()
    assert f"resumed from {run_dir / 'learner' / 'checkpoint.pt'}: learner step 40, weights version {version_before}" \
        in learner_log
    arranger_log = (run_dir / "logs" / "arranger.log").read_text()
    restored = [int(n) for n in re.findall(r"restored (\d+) positions", arranger_log)]
    assert len(restored) == 2 and restored[0] == 0 and restored[1] > 0, restored
    after = _learner_records(run_dir)[records_before:]
    assert after and min(r["learner_step"] for r in after) >= 40 and max(r["learner_step"] for r in after) == 80
    assert min(r["weights_version"] for r in after) > version_before  # versions go on, never restart at 0
    resumed = json.loads((run_dir / "summary.json").read_text())
    assert resumed["learner_step"] == 80
    assert resumed["env_steps"] > summary["env_steps"] > 0  # new collector processes count on from the total
    assert torch.load(run_dir / "learner" / "checkpoint.pt", weights_only=True)["step"] == 80


def test_resume_refuses_what_it_cannot_continue(stopped_run, tmp_path, capsys):
    endpoint = free_tcp_endpoint()
    missing = _resume(tmp_path / "nowhere", endpoint)
    assert missing.returncode == 2 and "is not a run directory" in missing.stderr
    assert cli.main(["launch"]) == 2 and cli.main(["launch", str(CARTPOLE), "--resume", str(stopped_run)]) == 2
    assert "give either a CONFIG file or --resume RUN_DIR" in capsys.readouterr().err

    run_dir = _copy(stopped_run, tmp_path)
    checkpoint = run_dir / "learner" / "checkpoint.pt"
    checkpoint.write_bytes(b"not a checkpoint")
    broken = _resume(run_dir, endpoint)
    assert broken.returncode == 1
    assert f"cannot resume from {checkpoint}" in broken.stderr  # the learner's log tail, shown by the launcher

    state = {"net": {"nope": torch.zeros(2)}, "optimizer": {}, "step": 3}
    torch.save(state, checkpoint)
    foreign = _resume(run_dir, endpoint)
    assert foreign.returncode == 1 and "does not fit this config" in foreign.stderr
