"""The learner's checkpoints (torch files): written atomically, read without running code from them.

In a run directory: `learner/checkpoint.pt` (weights, optimiser, step, weights version; what a resumed
run continues from) and `weights_final.pt` (weights, version and step; what `zenzero eval` plays).
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import torch


def save_checkpoint(state: dict, path: Path) -> None:
    """Writes a torch checkpoint so that a crash or a full disk mid-write leaves the previous file intact;
    raises OSError (the partial file removed) when it cannot be written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    try:
        torch.save(state, tmp)
        os.replace(tmp, path)
    except (OSError, RuntimeError) as exc:  # torch reports a failed write as RuntimeError
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise OSError(f"cannot write {path}: {exc}") from None


def read_checkpoint(path: Path):
    """Returns what a torch checkpoint holds (tensors and plain values only); raises ValueError saying why
    it cannot be read."""
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several unrelated types for a damaged or foreign file
        first_line = (str(exc).splitlines() or [""])[0][:160]
        raise ValueError(f"not a torch checkpoint file (torch.load with weights_only=True failed: "
                         f"{type(exc).__name__}: {first_line})") from None


class LearnerCheckpoints:
    """The learner's files in a run directory."""

    def __init__(self, run_dir: Path):
        self.checkpoint = Path(run_dir) / "learner" / "checkpoint.pt"
        self.final = Path(run_dir) / "weights_final.pt"

    def resume(self, trainer) -> tuple[int, bool] | None:
        """Loads the checkpoint into the trainer if there is one; returns the weights version it had published
        and whether it was saved at a clean stop (False: a periodic one, after which the learner may have
        published more versions before it died); None without a checkpoint. Raises ValueError saying what is
        wrong with the file."""
        if not self.checkpoint.exists():
            return None
        state = read_checkpoint(self.checkpoint)
        trainer.load_state(state)
        version = state.get("weights_version", -1)
        return (version if isinstance(version, int) else -1), state.get("clean_stop") is True

    def save(self, trainer, weights_version: int, clean_stop: bool = False) -> None:
        save_checkpoint({**trainer.state(), "weights_version": weights_version, "clean_stop": clean_stop},
                        self.checkpoint)

    def save_final(self, trainer, weights_version: int) -> None:
        save_checkpoint({"net": trainer.net.state_dict(), "version": weights_version, "step": trainer.step},
                        self.final)
