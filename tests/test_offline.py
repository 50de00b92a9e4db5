"""Offline training: a run writes its segments to a dataset; a run without collectors trains from it,
with reanalyze on."""

from __future__ import annotations

import subprocess

from conftest import last_metrics, launch_command

from zenzero.bus.messages import Segment, decode_message
from zenzero.bus.session import free_tcp_endpoint
from zenzero.replay.store import read_records


def _launch(tmp_path, name: str, extra: list[str]) -> tuple[int, str, dict]:
    runs = tmp_path / name
    result = subprocess.run(launch_command(free_tcp_endpoint(), runs, "learner.max_steps=60", "run.max_wall_s=180",
                                           "run.goal_return=1000", *extra),  # ends at max_steps, not a goal
                            capture_output=True, text=True, timeout=300)
    return result.returncode, result.stdout + result.stderr, last_metrics(next(runs.glob("*")))


def test_a_run_without_collectors_trains_from_a_dataset(tmp_path):
    dataset = tmp_path / "cartpole.segments"
    code, out, _ = _launch(tmp_path, "online", [f"arranger.dataset_out={dataset}"])
    assert code == 0, out
    records, _ = read_records(dataset)
    segments = [decode_message(r, Segment) for r in records]
    positions = sum(s.num_positions for s in segments)
    assert positions > 64

    code, out, last = _launch(tmp_path, "offline", ["run.collectors=0", f"arranger.dataset_in={dataset}",
                                                    "arranger.reanalyze_ratio=0.5", "learner.max_steps=150"])
    assert code == 0, out
    assert "stopping: learner finished" in out
    assert not any(ident.startswith("collector") for ident in last)
    assert last["arranger"]["replay_positions"] == positions
    assert last["arranger"]["batches_served"] >= 150
    assert last["learner"]["learner_step"] >= 150
    assert last["arranger"]["reanalyzed_batches"] > 0 and last["reanalyzer-0"]["jobs_done"] > 0
    assert "eval_return_mean" in last["evaluator"]


def test_a_bad_dataset_is_refused_with_its_name(tmp_path):
    dataset = tmp_path / "bad.segments"
    dataset.write_bytes(b"\x05\x00\x00\x00hello")
    code, out, _ = _launch(tmp_path, "bad", ["run.collectors=0", f"arranger.dataset_in={dataset}"])
    assert code == 1
    assert f"arranger.dataset_in {dataset}: record 0 is not a valid segment" in out
